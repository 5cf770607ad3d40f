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

// A campaign and its members as insert_campaign wrote them, read back (through the
// read-only connections): the record, its members in submission order, the list newest
// first in pages per owner, and a write seen by the next read.
TEST(server_store, CampaignsReadBackAsWritten) {
  StoreDir sd;
  Store& s = sd.store;
  std::vector<CampaignRecord> made;
  for (int k = 0; k < 3; ++k) {
    CampaignRecord c;
    c.id = new_run_id();
    c.owner = k == 1 ? "bob" : "ann";
    c.name = "sweep " + std::to_string(k);
    c.request = R"({"base":{"kind":"radial"},"seeds":2})";
    c.parameters = "[]";
    c.seeds = "[1,2]";
    c.kinds = R"({"base":"radial"})";
    c.created_at = now_rfc3339();
    std::vector<RunRecord> members = {make_run(c.owner), make_run(c.owner)};
    for (std::size_t m = 0; m < members.size(); ++m) {
      members[m].campaign = c.id;
      members[m].campaign_member = R"({"stage":"base","index":)" + std::to_string(m) + "}";
    }
    ASSERT_TRUE(s.insert_campaign(c, members, 100));
    made.push_back(c);
  }
  const auto got = s.get_campaign(made[0].id);
  ASSERT_TRUE(got);
  EXPECT_EQ(got->seq, made[0].seq);
  EXPECT_EQ(got->owner, "ann");
  EXPECT_EQ(got->name, "sweep 0");
  EXPECT_EQ(got->request, made[0].request);
  EXPECT_EQ(got->seeds, "[1,2]");
  EXPECT_EQ(got->kinds, made[0].kinds);
  EXPECT_FALSE(got->canceled_at);
  EXPECT_FALSE(s.get_campaign(new_run_id()));

  const auto runs = s.campaign_runs(made[0].id);
  ASSERT_EQ(runs.size(), 2u);
  for (std::size_t m = 0; m < runs.size(); ++m) {
    EXPECT_EQ(runs[m].campaign, made[0].id);
    EXPECT_EQ(runs[m].campaign_member, R"({"stage":"base","index":)" + std::to_string(m) + "}");
    EXPECT_EQ(runs[m].state, "queued");
  }

  const auto all = s.list_campaigns(std::nullopt, 10, std::nullopt);
  ASSERT_EQ(all.size(), 3u);
  EXPECT_EQ(all[0].id, made[2].id);
  EXPECT_EQ(all[2].id, made[0].id);
  // One more than the limit: there is a next page.
  const auto first = s.list_campaigns(std::string("ann"), 1, std::nullopt);
  ASSERT_EQ(first.size(), 2u);
  EXPECT_EQ(first[0].id, made[2].id);
  const auto next = s.list_campaigns(std::string("ann"), 1, first[0].seq);
  ASSERT_EQ(next.size(), 1u);
  EXPECT_EQ(next[0].id, made[0].id);

  s.mark_campaign_canceled(made[0].id, "2026-01-01T00:00:00Z");
  EXPECT_EQ(s.get_campaign(made[0].id)->canceled_at, "2026-01-01T00:00:00Z");
}
