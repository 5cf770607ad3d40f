// The run store on its own: migrations, transactions, queue order, history rows,
// and what a restart finds (runs left running are never left running).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "config.hpp"
#include "embedded.hpp"
#include "executor.hpp"
#include "ids.hpp"
#include "sse.hpp"
#include "store.hpp"
#include "store_fixture.hpp"

using namespace tube::server;
using tube::server_test::make_run;
using tube::server_test::StoreDir;
using tube::test::TempDir;
namespace fs = std::filesystem;

namespace {

// "[step,0.5]" (appends: GCC 12 warns falsely on "literal" + std::string chains).
std::string row(int step) {
  std::string s = "[";
  s.append(std::to_string(step));
  s.append(",0.5]");
  return s;
}

}  // namespace

TEST(server_store, MigrationsRunOnceAndAreCounted) {
  TempDir dir;
  const std::string db = (dir.path() / "server.db").string();
  {
    Store s(db);
    EXPECT_EQ(s.schema_version(), Store::latest_schema_version());
    EXPECT_GE(Store::latest_schema_version(), 1);
  }
  Store again(db);  // re-opening applies nothing twice
  EXPECT_EQ(again.schema_version(), Store::latest_schema_version());
  {
    Db raw(db);
    Stmt s(raw, "PRAGMA journal_mode");
    s.step();
    EXPECT_EQ(s.text(0), "wal");
  }
}

// A data folder of a dem-server before launchers and campaigns (schema version 1):
// its runs are kept and work on through 002_launchers and 003_campaigns.
TEST(server_store, AVersionOneDatabaseIsBroughtForward) {
  TempDir dir;
  const std::string db = (dir.path() / "server.db").string();
  {
    Db raw(db);
    raw.exec(embedded_migrations().at(0).second);
    raw.exec("PRAGMA user_version = 1");
    raw.exec("INSERT INTO runs (id, seq, owner, kind, state, spec, engine_spec, threads, created_at, attempts, summary) "
             "VALUES ('" + std::string(32, 'a') + "', 1, 'ann', 'radial', 'succeeded', '{}', '{}', 1, 'T', 1, '{\"x\":1}'), "
             "('" + std::string(32, 'b') + "', 2, 'ann', 'radial', 'queued', '{}', '{}', 1, 'T', 0, NULL)");
  }
  Store s(db);
  EXPECT_EQ(s.schema_version(), Store::latest_schema_version());
  EXPECT_GE(Store::latest_schema_version(), 3);
  const auto done = s.get_run(std::string(32, 'a'));
  ASSERT_TRUE(done);
  EXPECT_EQ(done->state, "succeeded");
  EXPECT_EQ(*done->summary, "{\"x\":1}");
  EXPECT_EQ(done->launcher, "local");  // it ran as a child of the server
  EXPECT_FALSE(done->slurm_job_id);
  EXPECT_FALSE(done->campaign);
  const auto next = s.claim_next_queued(now_rfc3339());
  ASSERT_TRUE(next);
  EXPECT_EQ(next->id, std::string(32, 'b'));
  EXPECT_FALSE(next->launcher);
}

TEST(server_store, RefusesADatabaseFromANewerServer) {
  TempDir dir;
  const std::string db = (dir.path() / "server.db").string();
  { Store s(db); }
  {
    Db raw(db);
    raw.exec("PRAGMA user_version = 999");
  }
  try {
    Store s(db);
    FAIL() << "a newer schema was opened";
  } catch (const DbError& e) {
    EXPECT_NE(std::string(e.what()).find("newer"), std::string::npos) << e.what();
  }
}

TEST(server_store, QueueIsOldestFirstAndListsNewestFirstWithPages) {
  StoreDir sd;
  Store& s = sd.store;
  std::vector<std::string> ids;
  for (int k = 0; k < 5; ++k) {
    RunRecord r = make_run(k % 2 ? "ann" : "bob");
    s.insert_run(r);
    ids.push_back(r.id);
  }
  ListQuery q;
  q.limit = 2;
  auto page = s.list_runs(q);
  ASSERT_EQ(page.size(), 3u);  // limit + 1: there is a next page
  EXPECT_EQ(page[0].id, ids[4]);
  EXPECT_EQ(page[1].id, ids[3]);
  q.before_seq = page[1].seq;
  page = s.list_runs(q);
  EXPECT_EQ(page[0].id, ids[2]);
  q = ListQuery{};
  q.owner = "ann";
  EXPECT_EQ(s.list_runs(q).size(), 2u);
  EXPECT_EQ(s.count_unfinished("bob"), 3);

  auto first = s.claim_next_queued(now_rfc3339());
  ASSERT_TRUE(first);
  EXPECT_EQ(first->id, ids[0]);
  EXPECT_EQ(first->state, "running");
  EXPECT_EQ(first->attempts, 1);
  EXPECT_TRUE(s.cancel_if_queued(ids[1], now_rfc3339(), "test"));
  EXPECT_FALSE(s.cancel_if_queued(ids[0], now_rfc3339(), "test"));  // running: not here
  EXPECT_EQ(s.claim_next_queued(now_rfc3339())->id, ids[2]);
  const auto counts = s.count_by_state();
  EXPECT_EQ(counts.at("running"), 2);
  EXPECT_EQ(counts.at("canceled"), 1);
  EXPECT_EQ(counts.at("queued"), 2);
}

TEST(server_store, HistoryBatchesAndResumeTruncation) {
  StoreDir sd;
  Store& s = sd.store;
  RunRecord r = make_run();
  s.insert_run(r);
  RunBatch b;
  for (int k = 0; k < 1000; ++k) b.history.emplace_back(k * 10, row(k * 10));
  b.history_columns = R"(["step","time"])";
  b.progress = 0.5;
  s.apply_batch(r.id, b);
  EXPECT_EQ(s.history_count(r.id), 1000);
  // A resumed child repeats rows from step 5000 on: they replace the stored ones.
  RunBatch again;
  again.truncate_from_step = 5000;
  for (int k = 500; k < 1200; ++k) again.history.emplace_back(k * 10, row(k * 10));
  s.apply_batch(r.id, again);
  EXPECT_EQ(s.history_count(r.id), 1200);
  long prev = -1;
  bool increasing = true;
  s.for_each_history_row(r.id, [&](const std::string& data) {
    const long step = std::stol(data.substr(1));
    increasing = increasing && step > prev;
    prev = step;
  });
  EXPECT_TRUE(increasing);
  EXPECT_EQ(prev, 11990);
  const auto got = s.get_run(r.id);
  EXPECT_DOUBLE_EQ(got->progress, 0.5);
  EXPECT_EQ(got->history_columns, R"(["step","time"])");
  s.finish(r.id, "succeeded", "{}", std::nullopt, 0, now_rfc3339());
  EXPECT_TRUE(s.delete_run(r.id));
  EXPECT_EQ(s.history_count(r.id), 0);  // rows go with their run
}

TEST(server_store, RestartRecoveryLeavesNothingRunning) {
  StoreDir sd;
  ServerConfig cfg;
  cfg.data_dir = sd.dir.path().string();
  cfg.max_attempts = 2;
  Store& s = sd.store;
  // a: interrupted with a checkpoint -> queued to resume; b: without one -> queued
  // to start over (its rows cleared); c: interrupted too often -> failed.
  RunRecord a = make_run(), b = make_run(), c = make_run();
  for (RunRecord* r : {&a, &b, &c}) s.insert_run(*r);
  for (int k = 0; k < 3; ++k) s.claim_next_queued(now_rfc3339());
  {
    Db raw(sd.db);
    raw.exec("UPDATE runs SET attempts = 2 WHERE id = '" + c.id + "'");
  }
  RunBatch rows;
  rows.history.emplace_back(0, "[0]");
  s.apply_batch(b.id, rows);
  fs::create_directories(sd.dir.path() / "runs" / a.id);
  std::ofstream(sd.dir.path() / "runs" / a.id / "checkpoint") << "x";
  EventHub hub;
  Executor exec(s, hub, cfg, "/bin/false");
  exec.recover();
  EXPECT_EQ(s.get_run(a.id)->state, "queued");
  EXPECT_TRUE(s.get_run(a.id)->resume);
  EXPECT_EQ(s.get_run(b.id)->state, "queued");
  EXPECT_FALSE(s.get_run(b.id)->resume);
  EXPECT_EQ(s.history_count(b.id), 0);
  EXPECT_EQ(s.get_run(c.id)->state, "failed");
  EXPECT_NE(s.get_run(c.id)->error->find("interrupted"), std::string::npos);
  EXPECT_EQ(s.count_by_state().at("running"), 0);
}

TEST(server_store, TokensAreStoredAsHashesOnly) {
  StoreDir sd;
  Store& s = sd.store;
  s.add_token("ann", "hash-a", false, now_rfc3339());
  EXPECT_THROW(s.add_token("ann", "hash-b", false, now_rfc3339()), DbError);
  EXPECT_EQ(s.find_token("hash-a")->name, "ann");
  EXPECT_FALSE(s.find_token("ann"));
  EXPECT_TRUE(s.remove_token("ann"));
  EXPECT_EQ(s.token_count(), 0);
}
