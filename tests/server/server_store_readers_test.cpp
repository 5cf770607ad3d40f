// The store's readers do not queue behind each other or behind the writer: while one
// thread is in the middle of reading a history (held there by the test), another
// thread's batch of rows, run list and token lookup complete, and a read after a
// write sees it. With one connection under one mutex (the store before its reader
// pool) they all waited for the history read to end, which here is never.
#include <gtest/gtest.h>

#include <condition_variable>
#include <future>
#include <mutex>

#include "ids.hpp"
#include "store.hpp"
#include "store_fixture.hpp"

using namespace tube::server;
using tube::server_test::make_run;
using tube::server_test::StoreDir;
using namespace std::chrono_literals;

namespace {

// "[k]" (appends: GCC 12 warns falsely on "literal" + std::string chains).
std::string row(int k) {
  std::string s = "[";
  s.append(std::to_string(k));
  s.append("]");
  return s;
}

}  // namespace

TEST(server_store_readers, AHistoryReadHoldsUpNeitherWritesNorOtherReads) {
  StoreDir sd;
  Store& s = sd.store;
  RunRecord a = make_run("local", "scene"), b = make_run("local", "scene");
  s.insert_run(a);
  s.insert_run(b);
  RunBatch rows;
  for (int k = 0; k < 100; ++k) rows.history.emplace_back(k, row(k));
  s.apply_batch(a.id, rows);

  // A reader that stops at its first row until it is let go.
  std::mutex m;
  std::condition_variable cv;
  bool inside = false, release = false;
  std::size_t seen = 0;
  auto reading = std::async(std::launch::async, [&] {
    s.for_each_history_row(a.id, [&](const std::string&) {
      std::unique_lock lock(m);
      if (seen++ == 0) {
        inside = true;
        cv.notify_all();
        cv.wait(lock, [&] { return release; });
      }
    });
  });
  {
    std::unique_lock lock(m);
    ASSERT_TRUE(cv.wait_for(lock, 30s, [&] { return inside; }));
  }
  // Meanwhile: the executor's batch for another run, a list, a token check.
  auto others = std::async(std::launch::async, [&] {
    RunBatch more;
    for (int k = 0; k < 50; ++k) more.history.emplace_back(k, row(k));
    more.progress = 0.25;
    s.apply_batch(b.id, more);
    ListQuery q;
    const auto listed = s.list_runs(q);
    const auto tokens = s.token_count();
    const auto got = s.get_run(b.id);  // after the write: sees it
    return listed.size() == 2 && tokens == 0 && got && got->progress == 0.25 && s.history_count(b.id) == 50;
  });
  const bool done = others.wait_for(60s) == std::future_status::ready;
  {
    std::lock_guard lock(m);
    release = true;
  }
  cv.notify_all();
  reading.get();
  ASSERT_TRUE(done) << "writes and reads waited for the history read";
  EXPECT_TRUE(others.get());
  EXPECT_EQ(seen, 100u);  // the held read finishes on its own snapshot, whole
}
