// What demctl prints: the run table, times, percentages, --columns, problem+json errors,
// exit codes, the progress bar.
#include <gtest/gtest.h>

#include <sstream>

#include "args.hpp"
#include "format.hpp"
#include "problem.hpp"
#include "progress.hpp"

namespace tube::client {
namespace {

using nlohmann::json;

TEST(ClientFormat, RunListsAreArraysOrObjectsWithRunsOrItems) {
  const json a = json::parse(R"([{"id":"a"}])");
  const json b = json::parse(R"({"runs":[{"id":"a"},{"id":"b"}],"next_page_token":"t2"})");
  const json c = json::parse(R"({"items":[{"id":"c"}],"next":null})");
  EXPECT_EQ(runs_of_list(a).size(), 1u);
  EXPECT_EQ(runs_of_list(b).size(), 2u);
  EXPECT_EQ(runs_of_list(c)[0]["id"], "c");
  EXPECT_EQ(next_page_token(b), "t2");
  EXPECT_EQ(next_page_token(c), "");
  EXPECT_EQ(next_page_token(a), "");
  EXPECT_THROW(runs_of_list(json::parse(R"({"runs":3})")), std::runtime_error);
  EXPECT_THROW(runs_of_list(json("x")), std::runtime_error);
}

TEST(ClientFormat, TableColumnsLineUp) {
  const std::vector<json> runs = {
      json::parse(R"({"id":"r1","kind":"radial","state":"running","progress":0.4237,"created":"2026-11-01T10:00:00Z"})"),
      json::parse(R"({"id":"r22222","kind":"deposition","state":"queued","progress":0,"created_at":1793534400})"),
      json::parse(R"({"id":"r3"})")};
  const std::string t = runs_table(runs);
  EXPECT_EQ(t,
            "ID      KIND        STATE    PROGRESS  CREATED\n"
            "r1      radial      running  42.4%     2026-11-01T10:00:00Z\n"
            "r22222  deposition  queued   0.0%      2026-11-01T12:00:00Z\n"
            "r3      -           -        -         -\n");
  EXPECT_EQ(runs_table({}), "ID  KIND  STATE  PROGRESS  CREATED\n");
}

TEST(ClientFormat, TimesAndPercents) {
  EXPECT_EQ(format_time(json(0)), "1970-01-01T00:00:00Z");
  EXPECT_EQ(format_time(json(1.9)), "1970-01-01T00:00:01Z");
  EXPECT_EQ(format_time(json("as sent")), "as sent");
  EXPECT_EQ(format_time(json()), "-");
  EXPECT_EQ(format_percent(json(1)), "100.0%");
  EXPECT_EQ(format_percent(json(0.0005)), "0.1%");
  EXPECT_EQ(format_percent(json("x")), "-");
}

TEST(ClientFormat, Columns) {
  EXPECT_EQ(parse_columns("step,time"), (std::vector<std::string>{"step", "time"}));
  EXPECT_EQ(parse_columns(" step , plate_force "), (std::vector<std::string>{"step", "plate_force"}));
  EXPECT_EQ(parse_columns("wall_top_fz"), (std::vector<std::string>{"wall_top_fz"}));
  for (const char* bad : {"", ",", "step,", "step,,time", "a b", "step;drop", "step,step"})
    EXPECT_THROW(parse_columns(bad), UsageError) << bad;
}

TEST(ClientFormat, StatusOfARunOrAnEvent) {
  const RunStatus r = status_of(json::parse(R"({"state":"failed","progress":0.3,"error":"overlap"})"));
  EXPECT_EQ(r.state, "failed");
  EXPECT_DOUBLE_EQ(r.progress, 0.3);
  EXPECT_EQ(r.error, "overlap");
  EXPECT_EQ(status_of(json::parse(R"({"error":{"message":"lost contact"}})")).error, "lost contact");
  EXPECT_DOUBLE_EQ(status_of(json::parse(R"({"fraction":0.7})")).progress, 0.7);
  const RunStatus none = status_of(json::parse(R"({"error":null})"));
  EXPECT_EQ(none.state, "");
  EXPECT_LT(none.progress, 0);
  EXPECT_EQ(none.error, "");
}

TEST(ClientProblem, ExitCodesByStatus) {
  EXPECT_EQ(exit_code_for_status(400), kExitInvalidSpec);
  EXPECT_EQ(exit_code_for_status(413), kExitInvalidSpec);
  EXPECT_EQ(exit_code_for_status(422), kExitInvalidSpec);
  EXPECT_EQ(exit_code_for_status(404), kExitNotFound);
  EXPECT_EQ(exit_code_for_status(401), kExitAuth);
  EXPECT_EQ(exit_code_for_status(403), kExitAuth);
  EXPECT_EQ(exit_code_for_status(409), kExitConflict);
  EXPECT_EQ(exit_code_for_status(429), kExitConflict);
  EXPECT_EQ(exit_code_for_status(500), kExitServer);
  EXPECT_EQ(exit_code_for_status(503), kExitServer);
  EXPECT_EQ(exit_code_for_status(418), kExitServer);
  // The numbers are a contract with scripts (demctl --help).
  EXPECT_EQ(kExitRunFailed, 1);
  EXPECT_EQ(kExitUsage, 2);
  EXPECT_EQ(kExitServer, 7);
}

TEST(ClientProblem, TitleDetailAndEachPointer) {
  const std::string body = R"({"type":"about:blank","title":"Invalid run spec","status":422,
    "detail":"2 errors","errors":[{"pointer":"/contact/kn","message":"must be > 0"},
                                  {"pointer":"","message":"unknown key 'x'"}]})";
  EXPECT_EQ(describe_problem(422, body),
            "Invalid run spec (HTTP 422): 2 errors\n"
            "  /contact/kn: must be > 0\n"
            "  (root): unknown key 'x'\n");
  EXPECT_EQ(describe_problem(404, R"({"title":"Not Found","status":404})"), "Not Found (HTTP 404)\n");
  EXPECT_EQ(describe_problem(502, "<html>Bad gateway</html>\nmore"), "HTTP 502: <html>Bad gateway</html>\n");
  EXPECT_EQ(describe_problem(500, ""), "HTTP 500\n");
}

TEST(ClientProgress, Bar) {
  EXPECT_EQ(progress_bar(0, 10), "[----------]   0.0%");
  EXPECT_EQ(progress_bar(0.42, 10), "[####------]  42.0%");
  EXPECT_EQ(progress_bar(1, 10), "[##########] 100.0%");
  EXPECT_EQ(progress_bar(7, 10), "[##########] 100.0%");
  EXPECT_EQ(progress_bar(-1, 4), "[----]   0.0%");
  EXPECT_EQ(progress_bar(std::nan(""), 4), "[----]   0.0%");
}

TEST(ClientProgress, TerminalRedrawsInPlace) {
  std::ostringstream out;
  ProgressReporter p(out, /*terminal=*/true, "r1");
  p.update(0.5, "running");
  p.update(1.0, "succeeded");
  p.finish();
  const std::string bar = progress_bar(0.5);
  EXPECT_EQ(out.str(), "\rr1 " + bar + " running" + "\rr1 " + progress_bar(1.0) + " succeeded" + "\n");
}

TEST(ClientProgress, LogsGetALinePerTenPercentOrStateChange) {
  std::ostringstream out;
  ProgressReporter p(out, /*terminal=*/false, "r1");
  p.update(0, "queued");
  p.update(0, "running");
  for (int i = 1; i <= 100; ++i) p.update(i / 100.0, "running");
  p.update(1, "succeeded");
  p.finish();
  const std::string s = out.str();
  EXPECT_EQ(std::count(s.begin(), s.end(), '\n'), 2 + 10 + 1) << s;
  EXPECT_EQ(s.find('\r'), std::string::npos);
}

}  // namespace
}  // namespace tube::client
