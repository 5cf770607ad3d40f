// dem-server --launcher slurm on a real single-node Slurm cluster (scripts/slurm-local.sh:
// munged, slurmctld and slurmd under a temporary folder, 2 CPUs on its node, no
// accounting). ctest starts the cluster once (the slurm_cluster fixture, TUBE_SLURM_DIR);
// run alone, this binary starts its own. Every run goes through the REST API:
// - each kind succeeds with the same history rows and the same result.h5 datasets
//   (bit for bit) as the local launcher gives for the same spec;
// - cancel reaches the engine as SIGTERM through the batch script (it checkpoints and
//   exits 143); a run pending in Slurm is taken out of the queue;
// - kill -9 of the server while jobs run: the jobs go on, the restarted server
//   re-attaches to the same jobs, and the stored rows are the result file's, none lost
//   or twice; a local server refuses the store meanwhile;
// - a job Slurm kills (scancel --signal=KILL), or whose engine dies at once (kill -9,
//   as on a failed node), is submitted again and resumes from its checkpoint; past
//   --max-attempts the run fails with Slurm's reason;
// - runs beyond the node's CPUs wait in Slurm, queued with Slurm's reason, and drain.
#include <gtest/gtest.h>
#include <hdf5.h>

#include <cstdio>
#include <map>
#include <set>

#include "server_util.hpp"

using namespace tube::server_test;

namespace {

// ---- the cluster ---------------------------------------------------------------

std::string shell_quote(const std::string& w) {
  std::string q = "'";
  for (char ch : w) q.append(ch == '\'' ? std::string("'\\''") : std::string(1, ch));
  q.append("'");
  return q;
}

// Runs a shell command; its stdout (stderr joins it), and the exit code.
std::string sh(const std::string& cmd, int* code = nullptr) {
  std::string out;
  if (FILE* p = ::popen((cmd + " 2>&1").c_str(), "r")) {
    char buf[4096];
    std::size_t n;
    while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) out.append(buf, n);
    const int st = ::pclose(p);
    if (code) *code = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  }
  return out;
}

class SlurmCluster : public ::testing::Environment {
 public:
  void SetUp() override {
    const char* given = std::getenv("TUBE_SLURM_DIR");
    if (given && *given) {
      dir_ = given;
    } else {
      own_ = std::make_unique<TempDir>("tube-slurm");
      // munged wants its socket's folders searchable by everyone (mkdtemp gives 0700).
      fs::permissions(own_->path(), fs::perms::owner_all | fs::perms::group_read | fs::perms::group_exec |
                                        fs::perms::others_read | fs::perms::others_exec);
      dir_ = own_->path() / "cluster";
      int code = 0;
      const std::string out = sh("bash " + shell_quote(std::string(TUBE_SOURCE_DIR) + "/scripts/slurm-local.sh") +
                                     " start " + shell_quote(dir_.string()),
                                 &code);
      ASSERT_EQ(code, 0) << "the test cluster did not start:\n" << out;
    }
    ::setenv("SLURM_CONF", (dir_ / "slurm.conf").c_str(), 1);
    ASSERT_TRUE(fs::exists(dir_ / "slurm.conf")) << dir_;
    int code = 0;
    const std::string out = sh("sinfo -h -N -o '%T %c'", &code);
    ASSERT_EQ(code, 0) << out;
  }
  void TearDown() override {
    if (own_) sh("bash " + shell_quote(std::string(TUBE_SOURCE_DIR) + "/scripts/slurm-local.sh") + " stop " +
                 shell_quote(dir_.string()));
  }

 private:
  fs::path dir_;
  std::unique_ptr<TempDir> own_;
};

const auto* const kCluster = ::testing::AddGlobalTestEnvironment(new SlurmCluster);

// The Slurm state of a job ("" once squeue no longer knows it).
std::string job_state(const std::string& job) {
  std::string s = sh("squeue -h -t all -j " + job + " -o '%T'");
  while (!s.empty() && (s.back() == '\n' || s.back() == ' ')) s.pop_back();
  return s.find("Invalid") == std::string::npos ? s : "";
}

// A dem-server with the Slurm launcher (polling often: the tests wait on it).
std::vector<std::string> slurm_args(std::vector<std::string> more = {}) {
  std::vector<std::string> a = {"--launcher", "slurm", "--slurm-poll", "0.3", "--slurm-settle", "3",
                                "--max-threads", "2", "--max-queued-per-user", "100"};
  a.insert(a.end(), more.begin(), more.end());
  return a;
}

// ---- results ----------------------------------------------------------------------

// Every dataset of an HDF5 file: path -> its raw bytes in the file's own type.
std::map<std::string, std::string> datasets(const fs::path& file) {
  std::map<std::string, std::string> out;
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  const hid_t f = H5Fopen(file.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (f < 0) {
    ADD_FAILURE() << "cannot open " << file;
    return out;
  }
  struct Ctx {
    std::map<std::string, std::string>* out;
  } ctx{&out};
  H5Ovisit(
      f, H5_INDEX_NAME, H5_ITER_NATIVE,
      [](hid_t root, const char* name, const H5O_info_t* info, void* data) -> herr_t {
        if (info->type != H5O_TYPE_DATASET) return 0;
        auto* c = static_cast<Ctx*>(data);
        const hid_t d = H5Dopen2(root, name, H5P_DEFAULT);
        const hid_t t = H5Dget_type(d);
        const hid_t s = H5Dget_space(d);
        const hssize_t n = H5Sget_simple_extent_npoints(s);
        std::string bytes(static_cast<std::size_t>(n) * H5Tget_size(t), '\0');
        if (H5Tis_variable_str(t) > 0) {
          bytes = "(variable-length strings)";
        } else if (n > 0 && H5Dread(d, t, H5S_ALL, H5S_ALL, H5P_DEFAULT, bytes.data()) < 0) {
          bytes = "(unreadable)";
        }
        (*c->out)[name] = bytes;
        H5Sclose(s), H5Tclose(t), H5Dclose(d);
        return 0;
      },
      &ctx);
  H5Fclose(f);
  return out;
}

// /history/<column> of a result file as doubles.
std::map<std::string, std::vector<double>> h5_history(const fs::path& file) {
  std::map<std::string, std::vector<double>> out;
  for (const auto& [name, bytes] : datasets(file)) {
    if (name.rfind("history/", 0) != 0) continue;
    std::vector<double> v(bytes.size() / sizeof(double));
    std::memcpy(v.data(), bytes.data(), v.size() * sizeof(double));
    out[name.substr(8)] = v;
  }
  return out;
}

// The stored rows equal the engine's own complete history in result.h5: every
// column, every row, in order: nothing lost and nothing stored twice.
void expect_rows_are_the_result_history(httplib::Client& c, const std::string& id, const fs::path& h5) {
  const json hist = body_json(c.Get(("/runs/" + id + "/history").c_str()));
  ASSERT_TRUE(hist.is_object());
  const auto ref = h5_history(h5);
  ASSERT_FALSE(ref.empty());
  const std::size_t n = ref.begin()->second.size();
  ASSERT_EQ(hist["rows"].size(), n) << "rows stored vs rows in result.h5";
  for (std::size_t k = 0; k < hist["columns"].size(); ++k) {
    const std::string col = hist["columns"][k];
    const auto it = ref.find(col);
    ASSERT_NE(it, ref.end()) << col;
    for (std::size_t r = 0; r < n; ++r) {
      const json& v = hist["rows"][r][k];
      ASSERT_TRUE(v.is_number()) << col << " row " << r;
      ASSERT_EQ(v.get<double>(), it->second[r]) << col << " row " << r;
    }
  }
}

// The same run on both launchers: the same rows, events and result datasets.
void expect_same_run(httplib::Client& local, const std::string& lid, const fs::path& ldata, httplib::Client& slurm,
                     const std::string& sid, const fs::path& sdata) {
  const json a = body_json(local.Get(("/runs/" + lid + "/history").c_str()));
  const json b = body_json(slurm.Get(("/runs/" + sid + "/history").c_str()));
  ASSERT_GT(a["rows"].size(), 2u);
  EXPECT_EQ(a, b) << "history of " << lid << " (local) and " << sid << " (slurm)";
  const auto da = datasets(ldata / "runs" / lid / "result.h5");
  const auto db = datasets(sdata / "runs" / sid / "result.h5");
  ASSERT_GT(da.size(), 5u);
  std::set<std::string> names_a, names_b;
  for (const auto& [k, v] : da) names_a.insert(k);
  for (const auto& [k, v] : db) names_b.insert(k);
  EXPECT_EQ(names_a, names_b);
  for (const auto& [name, bytes] : da) {
    const auto it = db.find(name);
    if (it != db.end()) {
      EXPECT_TRUE(bytes == it->second) << "dataset /" << name << " differs";
    }
  }
}

// Waits until `pred` holds (polling every 50 ms), up to `timeout`.
template <class P>
bool eventually(P pred, std::chrono::seconds timeout = 90s) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < end) {
    if (pred()) return true;
    std::this_thread::sleep_for(50ms);
  }
  return pred();
}

std::size_t rows_stored(httplib::Client& c, const std::string& id) {
  const json h = body_json(c.Get(("/runs/" + id + "/history?columns=step").c_str()));
  return h.is_object() ? h["rows"].size() : 0;
}

// The pid of the `dem run` process working on this run folder (the node is this
// machine): the engine runs in its run folder (sbatch --chdir), with relative paths.
pid_t engine_pid(const fs::path& run_dir) {
  std::error_code ec;
  const fs::path want = fs::canonical(run_dir, ec);
  for (const auto& e : fs::directory_iterator("/proc")) {
    const std::string name = e.path().filename();
    if (name.find_first_not_of("0123456789") != std::string::npos) continue;
    const std::string cmd = read_text(e.path() / "cmdline");
    if (cmd.find(bin("dem").string() + std::string("\0run\0", 5)) == 0 && fs::read_symlink(e.path() / "cwd", ec) == want &&
        !ec)
      return static_cast<pid_t>(std::stol(name));
  }
  return -1;
}

}  // namespace

TEST(server_slurm, EachKindMatchesTheLocalLauncherBitForBit) {
  TempDir dir;
  const fs::path ldata = dir.path() / "local", sdata = dir.path() / "slurm";
  Server local(ldata, {"--workers", "1", "--max-threads", "1"});
  Server slurm(sdata, slurm_args());
  auto lc = local.client();
  auto sc = slurm.client();
  EXPECT_EQ(body_json(sc.Get("/service-info"))["launcher"], "slurm");
  const json scene = json::parse(read_text(fs::path(TUBE_SOURCE_DIR) / "schemas/examples/scene_two_spheres.json"));
  std::map<std::string, std::pair<std::string, std::string>> ids;  // kind -> (local, slurm)
  for (const auto& [kind, spec] : std::vector<std::pair<std::string, json>>{
           {"radial", radial_spec()}, {"deposition", deposition_spec()}, {"scene", scene}})
    ids[kind] = {submit(lc, spec), submit(sc, spec)};
  for (const auto& [kind, pair] : ids) {
    EXPECT_EQ(wait_state(lc, pair.first, {"succeeded", "failed"}, 180s)["state"], "succeeded") << kind;
    const json run = wait_state(sc, pair.second, {"succeeded", "failed"}, 180s);
    ASSERT_EQ(run["state"], "succeeded") << kind << ": " << run.dump(2);
    EXPECT_EQ(run["launcher"], "slurm");
    EXPECT_TRUE(run["slurm_job_id"].is_string()) << run.dump(2);
    EXPECT_EQ(run["attempts"], 1);
    EXPECT_TRUE(run["started_at"].is_string());
    EXPECT_TRUE(run["queue_reason"].is_null());
    const std::string log = sc.Get(("/runs/" + pair.second + "/log").c_str())->body;
    EXPECT_NE(log.find("--- Slurm job " + run["slurm_job_id"].get<std::string>()), std::string::npos) << log;
    EXPECT_EQ(job_state(run["slurm_job_id"]), "COMPLETED");
  }
  // An oedometer on each server's deposition: the sample file comes from the run folder.
  const std::string loed = submit(lc, oedometer_spec({{"run", ids["deposition"].first}}));
  const std::string soed = submit(sc, oedometer_spec({{"run", ids["deposition"].second}}));
  EXPECT_EQ(wait_state(lc, loed, {"succeeded", "failed"}, 180s)["state"], "succeeded");
  EXPECT_EQ(wait_state(sc, soed, {"succeeded", "failed"}, 180s)["state"], "succeeded");
  ids["oedometer"] = {loed, soed};
  for (const auto& [kind, pair] : ids) {
    SCOPED_TRACE(kind);
    expect_same_run(lc, pair.first, ldata, sc, pair.second, sdata);
  }
  // /metrics counts the runs per launcher and state.
  const std::string m = sc.Get("/metrics")->body;
  EXPECT_NE(m.find("tube_runs_by_launcher{launcher=\"slurm\",state=\"succeeded\"} 4"), std::string::npos) << m;
  const std::string lm = lc.Get("/metrics")->body;
  EXPECT_NE(lm.find("tube_runs_by_launcher{launcher=\"local\",state=\"succeeded\"} 4"), std::string::npos) << lm;
}

TEST(server_slurm, CancelReachesTheEngineAsSigterm) {
  TempDir dir;
  // No hard stop within the test: the SIGTERM of the cancel alone must end the engine.
  Server srv(dir.path() / "data", slurm_args({"--cancel-grace", "300"}));
  auto c = srv.client();
  const std::string id = submit(c, slow_radial_spec());
  ASSERT_TRUE(eventually([&] { return rows_stored(c, id) > 2; })) << body_json(c.Get(("/runs/" + id).c_str())).dump(2);
  const json before = body_json(c.Get(("/runs/" + id).c_str()));
  EXPECT_EQ(before["state"], "running");
  const std::string job = before["slurm_job_id"];
  auto r = c.Post(("/runs/" + id + "/cancel").c_str());
  ASSERT_EQ(r->status, 202) << r->body;
  const json run = wait_state(c, id, {"canceled", "failed", "succeeded"}, 40s);
  ASSERT_EQ(run["state"], "canceled") << run.dump(2);
  // The engine saw SIGTERM (through the batch script), wrote its checkpoint and
  // exited 128 + 15: not killed.
  EXPECT_EQ(run["exit_status"], 143) << run.dump(2);
  const std::string log = c.Get(("/runs/" + id + "/log").c_str())->body;
  EXPECT_NE(log.find("stopped by signal 15"), std::string::npos) << log;
  EXPECT_TRUE(fs::exists(srv.data() / "runs" / id / "checkpoint"));
  EXPECT_EQ(read_text(srv.data() / "runs" / id / "attempt-1.exit"), "143\n");
  EXPECT_TRUE(eventually([&] {
    const std::string s = job_state(job);
    return s != "RUNNING" && s != "COMPLETING" && s != "PENDING";
  }, 30s)) << job_state(job);
  EXPECT_EQ(c.Post(("/runs/" + id + "/cancel").c_str())->status, 409);
}

TEST(server_slurm, KillNineOfTheServerReattachesToItsJobs) {
  TempDir dir;
  const fs::path data = dir.path() / "data";
  const int port = free_port();
  std::vector<std::string> ids, jobs;
  {
    Server srv(data, slurm_args(), port);
    auto c = srv.client();
    json slower = long_radial_spec();  // runs through both restarts
    slower["radial"]["plate_velocity"] = 0.004;
    ids.push_back(submit(c, slower));
    ids.push_back(submit(c, long_radial_spec()));
    for (const auto& id : ids) {
      ASSERT_TRUE(eventually([&] { return rows_stored(c, id) > 3; })) << id;
      jobs.push_back(body_json(c.Get(("/runs/" + id).c_str()))["slurm_job_id"]);
    }
    // A graceful stop first: the jobs go on, the next server follows them.
    EXPECT_EQ(srv.stop(), 0);
    EXPECT_EQ(job_state(jobs[0]), "RUNNING");
    srv.start();
    const std::size_t before = rows_stored(c, ids[0]);
    ASSERT_TRUE(eventually([&] { return rows_stored(c, ids[0]) > before; }, 60s));
    srv.kill9();
  }
  // The jobs go on without the server: their output files grow.
  const fs::path out0 = data / "runs" / ids[0] / "attempt-1.ndjson";
  const auto size0 = fs::file_size(out0);
  ASSERT_TRUE(eventually([&] { return fs::file_size(out0) > size0 || job_state(jobs[0]) == "COMPLETED"; }, 30s));
  // A local server must not take runs that Slurm jobs hold.
  const Output refused = run_server_command({"--data", data.string(), "--port", "0"}, dir.path());
  EXPECT_NE(refused.code, 0);
  EXPECT_NE(refused.err.find("held by Slurm jobs"), std::string::npos) << refused.err;
  {
    Server srv(data, slurm_args(), port);
    auto c = srv.client();
    for (std::size_t k = 0; k < ids.size(); ++k) {
      const json run = wait_state(c, ids[k], {"succeeded", "failed"}, 180s);
      ASSERT_EQ(run["state"], "succeeded") << run.dump(2);
      EXPECT_EQ(run["slurm_job_id"], jobs[k]);  // the same job, followed on
      EXPECT_EQ(run["attempts"], 1);
      expect_rows_are_the_result_history(c, ids[k], data / "runs" / ids[k] / "result.h5");
    }
    EXPECT_NE(srv.log().find("re-attached to slurm job " + jobs[0]), std::string::npos) << srv.log();
  }
}

TEST(server_slurm, AJobKilledBySlurmResumesFromItsCheckpoint) {
  TempDir dir;
  Server srv(dir.path() / "data", slurm_args());
  auto c = srv.client();
  // Two ways a job dies under a run: Slurm kills it (scancel --signal=KILL: Slurm
  // sends SIGTERM first, the engine checkpoints), and the engine dies at once
  // (kill -9, as on a failed node: it resumes from its last periodic checkpoint and
  // repeats the records after it).
  const std::string a = submit(c, long_radial_spec());
  const std::string b = submit(c, long_radial_spec());
  const fs::path da = srv.data() / "runs" / a, db = srv.data() / "runs" / b;
  ASSERT_TRUE(eventually([&] { return fs::exists(da / "checkpoint") && rows_stored(c, a) > 3; }));
  const std::string job_a = body_json(c.Get(("/runs/" + a).c_str()))["slurm_job_id"];
  sh("scancel --signal=KILL " + job_a);
  ASSERT_TRUE(eventually([&] { return fs::exists(db / "checkpoint") && rows_stored(c, b) > 3; }));
  const std::string job_b = body_json(c.Get(("/runs/" + b).c_str()))["slurm_job_id"];
  const pid_t pid = engine_pid(db);
  ASSERT_GT(pid, 0);
  ::kill(pid, SIGKILL);
  for (const auto& [id, job] : std::vector<std::pair<std::string, std::string>>{{a, job_a}, {b, job_b}}) {
    const json run = wait_state(c, id, {"succeeded", "failed"}, 180s);
    ASSERT_EQ(run["state"], "succeeded") << run.dump(2);
    EXPECT_EQ(run["attempts"], 2);
    EXPECT_NE(run["slurm_job_id"], job);  // a new job resumed it
    const std::string log = c.Get(("/runs/" + id + "/log").c_str())->body;
    EXPECT_NE(log.find("resumed from"), std::string::npos) << log;
    EXPECT_NE(log.find("attempt 2, resuming from the checkpoint"), std::string::npos) << log;
    expect_rows_are_the_result_history(c, id, srv.data() / "runs" / id / "result.h5");
  }
  EXPECT_EQ(read_text(db / "attempt-1.exit"), "137\n");  // the engine was killed
}

TEST(server_slurm, PastMaxAttemptsTheRunFailsWithSlurmsReason) {
  TempDir dir;
  Server srv(dir.path() / "data", slurm_args({"--max-attempts", "1"}));
  auto c = srv.client();
  const std::string id = submit(c, slow_radial_spec());
  ASSERT_TRUE(eventually([&] { return rows_stored(c, id) > 0; }));
  const std::string job = body_json(c.Get(("/runs/" + id).c_str()))["slurm_job_id"];
  sh("scancel " + job);
  const json run = wait_state(c, id, {"succeeded", "failed", "queued"}, 60s);
  ASSERT_EQ(run["state"], "failed") << run.dump(2);
  const std::string err = run["error"];
  EXPECT_NE(err.find("Slurm job " + job + " ended CANCELLED"), std::string::npos) << err;
  EXPECT_NE(err.find("interrupted 1 times"), std::string::npos) << err;
}

TEST(server_slurm, RunsBeyondTheNodesCpusWaitInSlurmAndDrain) {
  TempDir dir;
  Server srv(dir.path() / "data", slurm_args());
  auto c = srv.client();
  // The node has 2 CPUs: two 1-thread runs fit, a 2-thread run and the rest wait.
  std::vector<std::string> ids;
  for (int k = 0; k < 2; ++k) ids.push_back(submit(c, long_radial_spec()));
  json two = long_radial_spec();
  two["threads"] = 2;
  ids.push_back(submit(c, two));
  for (int k = 0; k < 2; ++k) ids.push_back(submit(c, radial_spec()));
  json waiting;
  ASSERT_TRUE(eventually([&] {
    waiting = body_json(c.Get(("/runs/" + ids[2]).c_str()));
    return waiting["queue_reason"] == "Resources" || waiting["queue_reason"] == "Priority";
  })) << waiting.dump(2);
  EXPECT_EQ(waiting["state"], "queued");
  EXPECT_TRUE(waiting["slurm_job_id"].is_string());
  EXPECT_EQ(job_state(waiting["slurm_job_id"]), "PENDING");
  EXPECT_EQ(waiting["threads"], 2);
  // The list and /metrics show them queued; the last is canceled while it waits.
  const json queued = body_json(c.Get("/runs?state=queued"));
  EXPECT_GE(queued["runs"].size(), 2u) << queued.dump(2);
  for (const auto& r : queued["runs"]) EXPECT_TRUE(r["queue_reason"].is_string()) << r.dump(2);
  const std::string m = c.Get("/metrics")->body;
  EXPECT_NE(m.find("tube_runs_by_launcher{launcher=\"slurm\",state=\"queued\"}"), std::string::npos) << m;
  const std::string last = ids.back();
  const json lr = body_json(c.Get(("/runs/" + last).c_str()));
  ASSERT_EQ(lr["state"], "queued") << lr.dump(2);
  ASSERT_EQ(c.Post(("/runs/" + last + "/cancel").c_str())->status, 202);
  const json canceled = wait_state(c, last, {"canceled", "succeeded", "failed"}, 60s);
  EXPECT_EQ(canceled["state"], "canceled");
  EXPECT_NE(canceled["error"].get<std::string>().find("canceled before it started"), std::string::npos)
      << canceled.dump(2);
  ids.pop_back();
  for (const auto& id : ids) {
    const json run = wait_state(c, id, {"succeeded", "failed"}, 240s);
    EXPECT_EQ(run["state"], "succeeded") << run.dump(2);
  }
  const json info = body_json(c.Get("/service-info"));
  EXPECT_EQ(info["runs"]["queued"], 0);
  EXPECT_EQ(info["runs"]["running"], 0);
}
