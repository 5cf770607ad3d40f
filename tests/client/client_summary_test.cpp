// `demctl summary ID`: the summary with the units and meanings of the server's
// contract (GET /quantities), results first, internals only with --all; and
// `history --no-units` asks for the bare CSV names.
#include <gtest/gtest.h>

#include <sstream>

#include "commands.hpp"
#include "fake_transport.hpp"
#include "problem.hpp"

namespace tube::client {
namespace {

using testing::FakeTransport;

const char* kQuantities = R"({"history": {}, "history_patterns": {}, "summary": {
  "peak_force": {"unit": "N", "group": "result", "description": "radial: rupture force"},
  "fragment_sizes": {"unit": null, "group": "result", "description": "sectors in each fragment"},
  "bodies": {"unit": "-", "group": "run", "description": "bodies simulated"},
  "dt": {"unit": "s", "group": "internal", "description": "time step"}}})";

struct Out {
  int rc;
  std::string out, err;
};

Out run(FakeTransport& t, std::vector<std::string> argv) {
  std::istringstream in;
  std::ostringstream out, err;
  Io io{in, out, err, false, [](double) {}};
  const int rc = run_command(parse_args(argv, [](const char*) -> const char* { return nullptr; }), t, io);
  return {rc, out.str(), err.str()};
}

TEST(ClientSummary, FieldsWithTheirUnitsResultsFirstInternalsOnRequest) {
  FakeTransport t;
  t.on("GET /runs/r1", 200,
       R"({"id": "r1", "state": "succeeded", "summary": {"dt": 2e-7, "bodies": 12, "peak_force": 117.4, "fragment_sizes": [3, 3, 3, 3], "new_field": 1}})");
  t.on("GET /quantities", 200, kQuantities);
  const Out o = run(t, {"summary", "r1"});
  EXPECT_EQ(o.rc, kExitOk) << o.err;
  EXPECT_EQ(o.out,
            "# results\n"
            "fragment_sizes  [3,3,3,3]     sectors in each fragment\n"
            "new_field       1\n"
            "peak_force      117.4      N  radial: rupture force\n"
            "# run\n"
            "bodies          12         -  bodies simulated\n");
  EXPECT_NE(o.err.find("1 internal field(s) not shown (--all)"), std::string::npos) << o.err;
  const Out all = run(t, {"summary", "r1", "--all"});
  EXPECT_NE(all.out.find("# internals\ndt              2e-07      s  time step\n"), std::string::npos) << all.out;
}

TEST(ClientSummary, ARunWithoutASummaryIsSaidSo) {
  FakeTransport t;
  t.on("GET /runs/r2", 200, R"({"id": "r2", "state": "running", "summary": null})");
  const Out o = run(t, {"summary", "r2"});
  EXPECT_EQ(o.rc, kExitNotFound);
  EXPECT_NE(o.err.find("no summary yet (it is running"), std::string::npos) << o.err;
}

TEST(ClientSummary, HistoryWithoutUnits) {
  FakeTransport t;
  t.on("GET /runs/r1/history?format=csv&units=none", 200, "step,time\n0,0\n", "text/csv");
  const Out o = run(t, {"history", "r1", "--csv", "--no-units"});
  EXPECT_EQ(o.rc, kExitOk) << o.err;
  EXPECT_EQ(o.out, "step,time\n0,0\n");
}

}  // namespace
}  // namespace tube::client
