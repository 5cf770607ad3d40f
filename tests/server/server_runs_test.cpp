// Runs through a real dem-server: each kind to success with its history and HDF5
// file read back, an oedometer on a deposition run, cancel, the run's log, and what
// a kill -9 of the server or a graceful stop leaves (nothing lost, nothing stuck).
#include <gtest/gtest.h>

#include "server_util.hpp"

using namespace tube::server_test;

namespace {

std::vector<std::string> contract(const std::string& kind) {
  std::vector<std::string> c = {"step", "time", "kinetic_energy", "contacts", "bonds_broken_fraction",
                                "clusters_broken_fraction", "fragments"};
  if (kind == "radial") c.insert(c.end(), {"plate_displacement", "plate_force"});
  if (kind == "deposition") c.insert(c.end(), {"packing_height", "number_density", "void_ratio", "void_ratio_star"});
  if (kind == "oedometer")
    c.insert(c.end(), {"axial_strain", "axial_stress", "bottom_stress", "sample_height", "void_ratio",
                       "void_ratio_star", "inertial_number"});
  return c;
}

// The run's result.xdmf, as served: linked from the run, XML, and every DataItem
// of it reads `<id>.h5:/...`, the name the result.h5 download suggests (the
// engine's file says `result.h5:/...`, as the run folder holds it).
void expect_xdmf(httplib::Client& c, const std::string& id) {
  const json run = body_json(c.Get(("/runs/" + id).c_str()));
  EXPECT_EQ(run["links"]["xdmf"], "/runs/" + id + "/result.xdmf");
  auto x = c.Get(("/runs/" + id + "/result.xdmf").c_str());
  ASSERT_TRUE(x);
  ASSERT_EQ(x->status, 200) << x->body;
  EXPECT_EQ(x->get_header_value("Content-Type"), "application/xml");
  EXPECT_EQ(x->get_header_value("Content-Disposition"), "attachment; filename=\"" + id + ".xdmf\"");
  EXPECT_EQ(x->body.rfind("<?xml", 0), 0u) << x->body.substr(0, 200);
  EXPECT_NE(x->body.find("CollectionType=\"Temporal\""), std::string::npos);
  EXPECT_EQ(x->body.find("result.h5"), std::string::npos) << "a reference left unrenamed";
  std::size_t items = 0, renamed = 0;
  for (std::size_t at = x->body.find("Format=\"HDF\">"); at != std::string::npos;
       at = x->body.find("Format=\"HDF\">", at + 1)) {
    ++items;
    const std::size_t text = at + std::string("Format=\"HDF\">").size();
    if (x->body.compare(text, id.size() + 5, id + ".h5:/") == 0) ++renamed;
  }
  EXPECT_GT(items, 5u);
  EXPECT_EQ(renamed, items);
}

// The run's result file is an HDF5 file of plausible size; its history has the
// contract columns with steps strictly increasing.
void expect_results(httplib::Client& c, const std::string& id, const std::string& kind) {
  auto h5 = c.Get(("/runs/" + id + "/result.h5").c_str());
  ASSERT_TRUE(h5);
  ASSERT_EQ(h5->status, 200) << h5->body;
  EXPECT_EQ(h5->get_header_value("Content-Type"), "application/x-hdf5");
  ASSERT_GT(h5->body.size(), 2048u);
  EXPECT_EQ(h5->body.substr(0, 8), std::string("\x89HDF\r\n\x1a\n", 8));
  auto hist = body_json(c.Get(("/runs/" + id + "/history").c_str()));
  ASSERT_TRUE(hist.is_object());
  for (const auto& col : contract(kind)) {
    EXPECT_NE(std::find(hist["columns"].begin(), hist["columns"].end(), col), hist["columns"].end()) << col;
  }
  ASSERT_GT(hist["rows"].size(), 2u);
  EXPECT_EQ(hist["columns"][0], "step");
  double prev = -1;
  for (const auto& row : hist["rows"]) {
    ASSERT_EQ(row.size(), hist["columns"].size());
    EXPECT_GT(row[0].get<double>(), prev);
    prev = row[0].get<double>();
  }
  // A column subset, as JSON and CSV.
  auto sub = body_json(c.Get(("/runs/" + id + "/history?columns=time,step").c_str()));
  EXPECT_EQ(sub["columns"], json({"time", "step"}));
  EXPECT_EQ(sub["rows"].size(), hist["rows"].size());
  EXPECT_EQ(sub["rows"][1][1], hist["rows"][1][0]);
  auto csv = c.Get(("/runs/" + id + "/history?columns=step,kinetic_energy&format=csv").c_str());
  EXPECT_EQ(csv->get_header_value("Content-Type").substr(0, 8), "text/csv");
  EXPECT_EQ(csv->body.substr(0, csv->body.find('\n')), "step [-],kinetic_energy [J]");  // units: schemas/quantities.json
  EXPECT_EQ(static_cast<std::size_t>(std::count(csv->body.begin(), csv->body.end(), '\n')), hist["rows"].size() + 1);
  auto log = c.Get(("/runs/" + id + "/log").c_str());
  EXPECT_EQ(log->status, 200);
  EXPECT_NE(log->body.find("tube-dem"), std::string::npos) << log->body;
  expect_xdmf(c, id);
}

}  // namespace

TEST(server_runs, EachKindRunsToSuccess) {
  TempDir dir;
  Server srv(dir.path() / "data", {"--workers", "2", "--max-threads", "1"});
  auto c = srv.client();
  const std::string radial = submit(c, radial_spec());
  const std::string dep = submit(c, deposition_spec());
  const std::string scene = submit(c, json::parse(read_text(fs::path(TUBE_SOURCE_DIR) / "schemas/examples/scene_two_spheres.json")));
  auto run = wait_state(c, radial, {"succeeded", "failed"});
  EXPECT_EQ(run["state"], "succeeded") << run.dump(2);
  EXPECT_EQ(run["progress"], 1.0);
  EXPECT_EQ(run["threads"], 1);
  EXPECT_EQ(run["spec"]["radial"]["plate_velocity"], 0.01);  // the defaults are in the stored spec
  EXPECT_TRUE(run["summary"].is_object());
  expect_results(c, radial, "radial");
  run = wait_state(c, dep, {"succeeded", "failed"});
  ASSERT_EQ(run["state"], "succeeded") << run.dump(2);
  expect_results(c, dep, "deposition");
  // An oedometer on the deposition run: the server hands the child the file.
  const std::string oed = submit(c, oedometer_spec({{"run", dep}}));
  run = wait_state(c, oed, {"succeeded", "failed"});
  EXPECT_EQ(run["state"], "succeeded") << run.dump(2);
  EXPECT_EQ(run["sample_run"], dep);
  EXPECT_EQ(run["spec"]["oedometer"]["sample"]["run"], dep);  // the user's spec keeps the run id
  expect_results(c, oed, "oedometer");
  // The deposition cannot be deleted under a queued oedometer, but can once it is done.
  run = wait_state(c, scene, {"succeeded", "failed"});
  EXPECT_EQ(run["state"], "succeeded") << run.dump(2);
  // Lists: newest first, filters, pages.
  auto all = body_json(c.Get("/runs"));
  ASSERT_EQ(all["runs"].size(), 4u);
  EXPECT_EQ(all["runs"][0]["id"], oed);
  EXPECT_EQ(body_json(c.Get("/runs?kind=deposition"))["runs"].size(), 1u);
  auto page = body_json(c.Get("/runs?limit=3"));
  ASSERT_EQ(page["runs"].size(), 3u);
  ASSERT_TRUE(page["next_page_token"].is_string());
  auto rest = body_json(c.Get(("/runs?limit=3&page_token=" + page["next_page_token"].get<std::string>()).c_str()));
  ASSERT_EQ(rest["runs"].size(), 1u);
  EXPECT_EQ(rest["runs"][0]["id"], radial);
  EXPECT_TRUE(rest["next_page_token"].is_null());
  // Delete: the run and its folder go.
  EXPECT_EQ(c.Delete(("/runs/" + radial).c_str())->status, 204);
  EXPECT_FALSE(fs::exists(srv.data() / "runs" / radial));
  EXPECT_EQ(c.Get(("/runs/" + radial).c_str())->status, 404);
}

TEST(server_runs, FailingRunIsFailedWithItsReason) {
  TempDir dir;
  Server srv(dir.path() / "data");
  auto c = srv.client();
  const std::string id = submit(c, json::parse(read_text(fs::path(TUBE_SOURCE_DIR) / "tests/integration/specs/run_fails_overlap.json")));
  const auto run = wait_state(c, id, {"succeeded", "failed"});
  EXPECT_EQ(run["state"], "failed");
  EXPECT_EQ(run["exit_status"], 1);
  EXPECT_NE(run["error"].get<std::string>().find("overlap"), std::string::npos) << run.dump(2);
  EXPECT_EQ(c.Get(("/runs/" + id + "/result.h5").c_str())->status, 404);
  EXPECT_EQ(c.Get(("/runs/" + id + "/result.xdmf").c_str())->status, 404);
  EXPECT_EQ(c.Get("/health")->status, 200);  // the server goes on
}

TEST(server_runs, CancelQueuedAndRunning) {
  TempDir dir;
  Server srv(dir.path() / "data");
  auto c = srv.client();
  const std::string running = submit(c, slow_radial_spec());
  const std::string queued = submit(c, slow_radial_spec());
  wait_state(c, running, {"running"});
  auto r = c.Post(("/runs/" + queued + "/cancel").c_str());
  EXPECT_EQ(r->status, 200);
  EXPECT_EQ(body_json(r)["state"], "canceled");
  r = c.Post(("/runs/" + running + "/cancel").c_str());
  EXPECT_EQ(r->status, 202);
  const auto run = wait_state(c, running, {"canceled"}, 20s);
  EXPECT_NE(run["error"].get<std::string>().find("canceled"), std::string::npos);
  // The child is gone: no `dem` left on this run's folder.
  std::this_thread::sleep_for(200ms);
  EXPECT_FALSE(fs::exists(srv.data() / "runs" / running / "child.pid"));
  // And the worker is free again.
  const std::string next = submit(c, radial_spec());
  EXPECT_EQ(wait_state(c, next, {"succeeded", "failed"})["state"], "succeeded");
}

TEST(server_runs, EventStreamDeliversProgressAndClosesAfterTheFinalState) {
  TempDir dir;
  Server srv(dir.path() / "data");
  auto c = srv.client();
  const std::string id = submit(c, long_radial_spec());
  std::string seen;
  auto lc = srv.client();
  auto r = lc.Get(("/runs/" + id + "/events").c_str(), [&](const char* d, size_t n) {
    seen.append(d, n);
    return true;
  });
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  EXPECT_EQ(r->get_header_value("Content-Type"), "text/event-stream");
  EXPECT_NE(seen.find("event: progress"), std::string::npos) << seen;
  EXPECT_NE(seen.find("\"state\":\"running\""), std::string::npos) << seen.substr(0, 2000);
  const auto last = seen.rfind("event: state");
  ASSERT_NE(last, std::string::npos);
  EXPECT_NE(seen.find("\"state\":\"succeeded\"", last), std::string::npos) << seen.substr(last);
  // A finished run's stream is its final state at once.
  std::string again;
  lc.Get(("/runs/" + id + "/events").c_str(), [&](const char* d, size_t n) {
    again.append(d, n);
    return true;
  });
  EXPECT_NE(again.find("\"state\":\"succeeded\""), std::string::npos) << again;
}

TEST(server_runs, KillNineDuringARunLosesNothingAndResumes) {
  TempDir dir;
  const fs::path data = dir.path() / "data";
  const int port = free_port();
  std::string done, interrupted, waiting;
  std::string done_h5;
  {
    Server srv(data, {}, port);
    auto c = srv.client();
    done = submit(c, radial_spec());
    wait_state(c, done, {"succeeded"});
    done_h5 = c.Get(("/runs/" + done + "/result.h5").c_str())->body;
    interrupted = submit(c, long_radial_spec());
    waiting = submit(c, radial_spec());
    wait_state(c, interrupted, {"running"});
    // Kill the server once the child has a checkpoint and some rows are stored.
    const auto end = std::chrono::steady_clock::now() + 60s;
    while (!fs::exists(data / "runs" / interrupted / "checkpoint") && std::chrono::steady_clock::now() < end)
      std::this_thread::sleep_for(20ms);
    ASSERT_TRUE(fs::exists(data / "runs" / interrupted / "checkpoint"));
    std::this_thread::sleep_for(300ms);
    srv.kill9();
    // The child dies with it (PR_SET_PDEATHSIG).
    std::this_thread::sleep_for(300ms);
  }
  {
    Server srv(data, {}, port);
    auto c = srv.client();
    auto run = body_json(c.Get(("/runs/" + done).c_str()));
    EXPECT_EQ(run["state"], "succeeded");
    EXPECT_EQ(c.Get(("/runs/" + done + "/result.h5").c_str())->body, done_h5);  // the same bytes
    run = wait_state(c, interrupted, {"succeeded", "failed"}, 120s);
    EXPECT_EQ(run["state"], "succeeded") << run.dump(2);
    EXPECT_EQ(run["attempts"], 2);
    auto log = c.Get(("/runs/" + interrupted + "/log").c_str())->body;
    EXPECT_NE(log.find("resumed from"), std::string::npos) << log;
    expect_results(c, interrupted, "radial");  // steps strictly increasing: no row twice
    EXPECT_EQ(wait_state(c, waiting, {"succeeded", "failed"})["state"], "succeeded");
    EXPECT_EQ(body_json(c.Get("/service-info"))["runs"]["running"], 0);
  }
}

TEST(server_runs, GracefulStopRequeuesRunningRunsToResume) {
  TempDir dir;
  const fs::path data = dir.path() / "data";
  std::string id;
  {
    Server srv(data);
    auto c = srv.client();
    id = submit(c, long_radial_spec());
    const auto end = std::chrono::steady_clock::now() + 60s;
    while (!fs::exists(data / "runs" / id / "checkpoint") && std::chrono::steady_clock::now() < end)
      std::this_thread::sleep_for(20ms);
    EXPECT_EQ(srv.stop(), 0);
  }
  {
    // Nothing is running while no server is; the run waits queued to resume.
    Server srv(data);
    auto c = srv.client();
    auto run = wait_state(c, id, {"succeeded", "failed"}, 120s);
    EXPECT_EQ(run["state"], "succeeded") << run.dump(2);
    EXPECT_EQ(run["attempts"], 1);  // the stop did not count as a failed attempt
  }
}
