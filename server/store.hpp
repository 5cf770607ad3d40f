// The run store: one SQLite database (<data>/server.db, WAL) holding runs, their
// history rows and events, and API token hashes. Schema changes are the numbered
// files of schemas/migrations/, applied at open in one transaction each and counted
// in PRAGMA user_version, so an old database is brought forward and a database newer
// than this binary is refused.
//
// Thread safety: writes go through one connection under one mutex; every writing
// method is one short critical section and one transaction, so a crash or kill -9 at
// any moment leaves either the whole change or none of it. Reads go through a pool
// of read-only connections (up to `readers`, opened as needed): in WAL mode each
// reads the last committed state without waiting for the writer or for each other,
// so a long history read (100k rows) holds up neither the executor's batches nor
// the run lists. A read that follows a write (on any thread) sees it.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "sqlite.hpp"

namespace tube::server {

// Run states (DESIGN.md section 6).
inline constexpr const char* kStates[] = {"queued", "running", "succeeded", "failed", "canceled"};
bool is_state(const std::string& s);
bool is_final_state(const std::string& s);

struct RunRecord {
  std::string id;
  std::int64_t seq = 0;
  std::string owner;
  std::string kind;
  std::string name;
  std::string state = "queued";
  std::string spec;         // JSON, defaults applied (as the user sees it)
  std::string engine_spec;  // JSON given to `dem run`
  std::optional<std::string> sample_run;
  int threads = 1;
  std::string created_at;
  std::optional<std::string> started_at, finished_at;
  double progress = 0;
  std::optional<std::string> progress_detail;  // JSON
  std::string history_columns = "[]";          // JSON array
  std::optional<std::string> summary;          // JSON
  std::optional<std::string> error;
  std::optional<std::int64_t> exit_status;
  bool resume = false;
  int attempts = 0;
};

struct ListQuery {
  std::optional<std::string> owner;  // nullopt = every owner (admins, or no tokens)
  std::optional<std::string> state;
  std::optional<std::string> kind;
  int limit = 50;
  std::optional<std::int64_t> before_seq;  // page token: runs older than this
};

// What the executor writes for a run in one transaction.
struct RunBatch {
  std::vector<std::pair<std::int64_t, std::string>> history;  // (step, JSON array)
  std::vector<std::pair<std::int64_t, std::string>> events;   // (step, JSON object)
  std::optional<double> progress;
  std::optional<std::string> progress_detail;
  std::optional<std::string> history_columns;  // new column list (JSON array)
  // A resumed child repeats the records after its checkpoint: drop the stored rows
  // and events from this step on before appending.
  std::optional<std::int64_t> truncate_from_step;
  bool empty() const {
    return history.empty() && events.empty() && !progress && !history_columns && !truncate_from_step;
  }
};

struct TokenInfo {
  std::string name;
  bool admin = false;
  std::string created_at;
};

struct SampleGone : std::runtime_error {
  using std::runtime_error::runtime_error;
};

class Store {
 public:
  // Opens (creating) the database and applies the pending migrations. Throws
  // DbError, e.g. for a database written by a newer dem-server.
  explicit Store(const std::string& path, std::size_t readers = 8);

  int schema_version();
  static int latest_schema_version();

  // Runs. insert_run assigns rec.seq. A run with a sample_run is only inserted while
  // that run exists and has succeeded (checked in the same transaction, so a delete
  // cannot slip in between); else it throws SampleGone.
  void insert_run(RunRecord& rec);
  std::optional<RunRecord> get_run(const std::string& id);
  // Newest first; at most q.limit + 1 rows (the extra one tells that a next page exists).
  std::vector<RunRecord> list_runs(const ListQuery& q);
  std::map<std::string, std::int64_t> count_by_state();
  std::int64_t count_unfinished(const std::string& owner);
  // Any queued or running oedometer reading this deposition run's result?
  bool sample_in_use(const std::string& run_id);
  // The runs (id, owner) whose sample is this deposition run, in any state.
  std::vector<std::pair<std::string, std::string>> dependants(const std::string& run_id);
  std::vector<std::string> ids_in_state(const std::string& state);
  std::vector<std::string> ids_of_owner(const std::string& owner);

  // Oldest queued run, switched to running (started_at set on its first start,
  // attempts counted), or nullopt.
  std::optional<RunRecord> claim_next_queued(const std::string& now);
  // queued -> canceled; false when the run was not queued.
  bool cancel_if_queued(const std::string& id, const std::string& now, const std::string& why);
  void apply_batch(const std::string& id, const RunBatch& b);
  // running -> a final state.
  void finish(const std::string& id, const std::string& state, const std::optional<std::string>& summary,
              const std::optional<std::string>& error, std::optional<std::int64_t> exit_status,
              const std::string& now);
  // running -> queued (server stopped, or found interrupted at start). With
  // resume = false the stored history and events are cleared: the run starts over.
  void requeue(const std::string& id, bool resume, const std::optional<std::string>& note);
  // Clears a run's history and events (it starts over).
  void reset_outputs(const std::string& id);
  // A start that the server's own stop interrupted does not count (max_attempts).
  void uncount_attempt(const std::string& id);
  // Deletes a run and its rows; false if it was not there or another run names it
  // as its sample (dependants()).
  bool delete_run(const std::string& id);

  // History: one call per row, in order, with the stored JSON array text.
  void for_each_history_row(const std::string& id, const std::function<void(const std::string&)>& fn);
  std::int64_t history_count(const std::string& id);
  std::vector<std::string> event_rows(const std::string& id);

  // Tokens (only their SHA-256 is stored).
  void add_token(const std::string& name, const std::string& hash, bool admin, const std::string& now);
  bool remove_token(const std::string& name);
  std::optional<TokenInfo> find_token(const std::string& hash);
  std::vector<TokenInfo> list_tokens();
  std::int64_t token_count();

 private:
  // A read-only connection of the pool while the lease lives.
  class Reader {
   public:
    Reader(Store& store, std::unique_ptr<Db> db) : store_(store), db_(std::move(db)) {}
    Reader(const Reader&) = delete;
    Reader& operator=(const Reader&) = delete;
    ~Reader();
    Db& db() { return *db_; }

   private:
    Store& store_;
    std::unique_ptr<Db> db_;
  };
  Reader reader();

  void migrate();
  RunRecord read_run(Stmt& s);
  std::string path_;
  std::mutex mutex_;  // the writer connection
  Db db_;
  std::size_t max_readers_;
  std::mutex pool_mutex_;
  std::condition_variable pool_cv_;
  std::vector<std::unique_ptr<Db>> idle_;
  std::size_t readers_open_ = 0;
};

}  // namespace tube::server
