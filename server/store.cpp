#include "store.hpp"

#include <algorithm>

#include "embedded.hpp"

namespace tube::server {

namespace {

constexpr const char* kRunColumns =
    "id, seq, owner, kind, name, state, spec, engine_spec, sample_run, threads, created_at, "
    "started_at, finished_at, progress, progress_detail, history_columns, summary, error, "
    "exit_status, resume, attempts";

}  // namespace

bool is_state(const std::string& s) {
  return std::any_of(std::begin(kStates), std::end(kStates), [&](const char* k) { return s == k; });
}
bool is_final_state(const std::string& s) {
  return s == "succeeded" || s == "failed" || s == "canceled";
}

Store::Store(const std::string& path, std::size_t readers)
    : path_(path), db_(path), max_readers_(std::max<std::size_t>(1, readers)) {
  // WAL: readers never block the writer; synchronous=FULL: a committed transaction
  // survives a power cut, not only a process kill (runs are hours of work).
  db_.exec("PRAGMA journal_mode=WAL");
  db_.exec("PRAGMA synchronous=FULL");
  db_.exec("PRAGMA foreign_keys=ON");
  migrate();
}

Store::Reader::~Reader() {
  {
    std::lock_guard lock(store_.pool_mutex_);
    store_.idle_.push_back(std::move(db_));
  }
  store_.pool_cv_.notify_one();
}

Store::Reader Store::reader() {
  std::unique_lock lock(pool_mutex_);
  pool_cv_.wait(lock, [&] { return !idle_.empty() || readers_open_ < max_readers_; });
  if (!idle_.empty()) {
    std::unique_ptr<Db> db = std::move(idle_.back());
    idle_.pop_back();
    return Reader(*this, std::move(db));
  }
  ++readers_open_;
  lock.unlock();
  try {
    return Reader(*this, std::make_unique<Db>(path_, /*read_only=*/true));
  } catch (...) {
    lock.lock();
    --readers_open_;
    pool_cv_.notify_one();
    throw;
  }
}

int Store::latest_schema_version() { return static_cast<int>(embedded_migrations().size()); }

int Store::schema_version() {
  auto rd = reader();
  Stmt s(rd.db(), "PRAGMA user_version");
  s.step();
  return static_cast<int>(s.i64(0));
}

void Store::migrate() {
  const auto& migrations = embedded_migrations();
  int version = 0;
  {
    Stmt s(db_, "PRAGMA user_version");
    s.step();
    version = static_cast<int>(s.i64(0));
  }
  if (version > static_cast<int>(migrations.size()))
    throw DbError("the database has schema version " + std::to_string(version) + ", newer than this dem-server (" +
                  std::to_string(migrations.size()) + "): use a newer dem-server");
  for (int k = version; k < static_cast<int>(migrations.size()); ++k) {
    // The version bump is inside the migration's transaction: a migration is applied
    // whole, with its number, or not at all.
    Transaction tx(db_);
    try {
      db_.exec(migrations[static_cast<std::size_t>(k)].second);
    } catch (const DbError& e) {
      throw DbError("migration " + migrations[static_cast<std::size_t>(k)].first + " failed: " + e.what());
    }
    db_.exec("PRAGMA user_version = " + std::to_string(k + 1));
    tx.commit();
  }
}

RunRecord Store::read_run(Stmt& s) {
  RunRecord r;
  r.id = s.text(0);
  r.seq = s.i64(1);
  r.owner = s.text(2);
  r.kind = s.text(3);
  r.name = s.text(4);
  r.state = s.text(5);
  r.spec = s.text(6);
  r.engine_spec = s.text(7);
  r.sample_run = s.opt_text(8);
  r.threads = static_cast<int>(s.i64(9));
  r.created_at = s.text(10);
  r.started_at = s.opt_text(11);
  r.finished_at = s.opt_text(12);
  r.progress = s.real(13);
  r.progress_detail = s.opt_text(14);
  r.history_columns = s.text(15);
  r.summary = s.opt_text(16);
  r.error = s.opt_text(17);
  if (!s.is_null(18)) r.exit_status = s.i64(18);
  r.resume = s.i64(19) != 0;
  r.attempts = static_cast<int>(s.i64(20));
  return r;
}

void Store::insert_run(RunRecord& rec) {
  std::lock_guard lock(mutex_);
  Transaction tx(db_);
  {
    Stmt s(db_, "SELECT COALESCE(MAX(seq), 0) + 1 FROM runs");
    s.step();
    rec.seq = s.i64(0);
  }
  if (rec.sample_run) {
    Stmt q(db_, "SELECT state FROM runs WHERE id = ?");
    q.bind(1, *rec.sample_run);
    if (!q.step()) throw SampleGone("run " + *rec.sample_run + " is gone (deleted)");
    if (q.text(0) != "succeeded") throw SampleGone("run " + *rec.sample_run + " has not succeeded (" + q.text(0) + ")");
  }
  Stmt s(db_,
         "INSERT INTO runs (id, seq, owner, kind, name, state, spec, engine_spec, sample_run, threads, created_at) "
         "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)");
  s.bind(1, rec.id).bind(2, rec.seq).bind(3, rec.owner).bind(4, rec.kind).bind(5, rec.name);
  s.bind(6, rec.state).bind(7, rec.spec).bind(8, rec.engine_spec).bind(9, rec.sample_run);
  s.bind(10, rec.threads).bind(11, rec.created_at);
  s.run();
  tx.commit();
}

std::optional<RunRecord> Store::get_run(const std::string& id) {
  auto rd = reader();
  Stmt s(rd.db(), (std::string("SELECT ") + kRunColumns + " FROM runs WHERE id = ?").c_str());
  s.bind(1, id);
  if (!s.step()) return std::nullopt;
  return read_run(s);
}

std::vector<RunRecord> Store::list_runs(const ListQuery& q) {
  auto rd = reader();
  // The filters are fixed SQL with NULL meaning "any": no SQL is built from input.
  Stmt s(rd.db(), (std::string("SELECT ") + kRunColumns +
               " FROM runs WHERE (?1 IS NULL OR owner = ?1) AND (?2 IS NULL OR state = ?2) "
               "AND (?3 IS NULL OR kind = ?3) AND (?4 IS NULL OR seq < ?4) ORDER BY seq DESC LIMIT ?5")
                  .c_str());
  s.bind(1, q.owner).bind(2, q.state).bind(3, q.kind);
  if (q.before_seq) s.bind(4, *q.before_seq); else s.bind_null(4);
  s.bind(5, static_cast<std::int64_t>(q.limit) + 1);
  std::vector<RunRecord> out;
  while (s.step()) out.push_back(read_run(s));
  return out;
}

std::map<std::string, std::int64_t> Store::count_by_state() {
  auto rd = reader();
  std::map<std::string, std::int64_t> m;
  for (const char* k : kStates) m[k] = 0;
  Stmt s(rd.db(), "SELECT state, COUNT(*) FROM runs GROUP BY state");
  while (s.step()) m[s.text(0)] = s.i64(1);
  return m;
}

std::int64_t Store::count_unfinished(const std::string& owner) {
  auto rd = reader();
  Stmt s(rd.db(), "SELECT COUNT(*) FROM runs WHERE owner = ? AND state IN ('queued', 'running')");
  s.bind(1, owner);
  s.step();
  return s.i64(0);
}

bool Store::sample_in_use(const std::string& run_id) {
  auto rd = reader();
  Stmt s(rd.db(), "SELECT COUNT(*) FROM runs WHERE sample_run = ? AND state IN ('queued', 'running')");
  s.bind(1, run_id);
  s.step();
  return s.i64(0) > 0;
}

std::vector<std::pair<std::string, std::string>> Store::dependants(const std::string& run_id) {
  auto rd = reader();
  Stmt s(rd.db(), "SELECT id, owner FROM runs WHERE sample_run = ? ORDER BY seq");
  s.bind(1, run_id);
  std::vector<std::pair<std::string, std::string>> out;
  while (s.step()) out.emplace_back(s.text(0), s.text(1));
  return out;
}

std::vector<std::string> Store::ids_in_state(const std::string& state) {
  auto rd = reader();
  Stmt s(rd.db(), "SELECT id FROM runs WHERE state = ? ORDER BY seq");
  s.bind(1, state);
  std::vector<std::string> out;
  while (s.step()) out.push_back(s.text(0));
  return out;
}

std::vector<std::string> Store::ids_of_owner(const std::string& owner) {
  auto rd = reader();
  Stmt s(rd.db(), "SELECT id FROM runs WHERE owner = ? ORDER BY seq");
  s.bind(1, owner);
  std::vector<std::string> out;
  while (s.step()) out.push_back(s.text(0));
  return out;
}

std::optional<RunRecord> Store::claim_next_queued(const std::string& now) {
  std::lock_guard lock(mutex_);
  Transaction tx(db_);
  std::optional<RunRecord> rec;
  {
    Stmt s(db_, (std::string("SELECT ") + kRunColumns + " FROM runs WHERE state = 'queued' ORDER BY seq LIMIT 1")
                    .c_str());
    if (!s.step()) return std::nullopt;
    rec = read_run(s);
  }
  Stmt u(db_,
         "UPDATE runs SET state = 'running', started_at = COALESCE(started_at, ?), attempts = attempts + 1 "
         "WHERE id = ?");
  u.bind(1, now).bind(2, rec->id);
  u.run();
  tx.commit();
  rec->state = "running";
  if (!rec->started_at) rec->started_at = now;
  rec->attempts += 1;
  return rec;
}

bool Store::cancel_if_queued(const std::string& id, const std::string& now, const std::string& why) {
  std::lock_guard lock(mutex_);
  Stmt s(db_, "UPDATE runs SET state = 'canceled', finished_at = ?, error = ? WHERE id = ? AND state = 'queued'");
  s.bind(1, now).bind(2, why).bind(3, id);
  s.run();
  return s.changes() > 0;
}

void Store::apply_batch(const std::string& id, const RunBatch& b) {
  if (b.empty()) return;
  std::lock_guard lock(mutex_);
  Transaction tx(db_);
  if (b.truncate_from_step) {
    for (const char* sql : {"DELETE FROM history WHERE run_id = ? AND step >= ?",
                            "DELETE FROM events WHERE run_id = ? AND step >= ?"}) {
      Stmt d(db_, sql);
      d.bind(1, id).bind(2, *b.truncate_from_step);
      d.run();
    }
  }
  auto append = [&](const char* table, const std::vector<std::pair<std::int64_t, std::string>>& rows) {
    if (rows.empty()) return;
    std::int64_t n = 0;
    {
      Stmt s(db_, (std::string("SELECT COALESCE(MAX(n), -1) + 1 FROM ") + table + " WHERE run_id = ?").c_str());
      s.bind(1, id);
      s.step();
      n = s.i64(0);
    }
    Stmt ins(db_, (std::string("INSERT INTO ") + table + " (run_id, n, step, data) VALUES (?, ?, ?, ?)").c_str());
    for (const auto& [step, data] : rows) {
      ins.bind(1, id).bind(2, n++).bind(3, step).bind(4, data);
      ins.run();
      ins.reset();
    }
  };
  append("history", b.history);
  append("events", b.events);
  if (b.history_columns) {
    Stmt s(db_, "UPDATE runs SET history_columns = ? WHERE id = ?");
    s.bind(1, *b.history_columns).bind(2, id);
    s.run();
  }
  if (b.progress) {
    Stmt s(db_, "UPDATE runs SET progress = ?, progress_detail = ? WHERE id = ?");
    s.bind(1, *b.progress).bind(2, b.progress_detail).bind(3, id);
    s.run();
  }
  tx.commit();
}

void Store::finish(const std::string& id, const std::string& state, const std::optional<std::string>& summary,
                   const std::optional<std::string>& error, std::optional<std::int64_t> exit_status,
                   const std::string& now) {
  std::lock_guard lock(mutex_);
  Stmt s(db_,
         "UPDATE runs SET state = ?, summary = ?, error = ?, exit_status = ?, finished_at = ?, resume = 0, "
         "progress = CASE WHEN ? = 'succeeded' THEN 1 ELSE progress END WHERE id = ?");
  s.bind(1, state).bind(2, summary).bind(3, error);
  if (exit_status) s.bind(4, *exit_status); else s.bind_null(4);
  s.bind(5, now).bind(6, state).bind(7, id);
  s.run();
}

void Store::requeue(const std::string& id, bool resume, const std::optional<std::string>& note) {
  std::lock_guard lock(mutex_);
  Transaction tx(db_);
  if (!resume) {
    for (const char* sql : {"DELETE FROM history WHERE run_id = ?", "DELETE FROM events WHERE run_id = ?"}) {
      Stmt d(db_, sql);
      d.bind(1, id);
      d.run();
    }
  }
  Stmt s(db_,
         "UPDATE runs SET state = 'queued', resume = ?, error = ?, "
         "progress = CASE WHEN ? THEN progress ELSE 0 END, "
         "history_columns = CASE WHEN ? THEN history_columns ELSE '[]' END WHERE id = ?");
  s.bind(1, resume ? 1 : 0).bind(2, note).bind(3, resume ? 1 : 0).bind(4, resume ? 1 : 0).bind(5, id);
  s.run();
  tx.commit();
}

void Store::reset_outputs(const std::string& id) {
  std::lock_guard lock(mutex_);
  Transaction tx(db_);
  for (const char* sql : {"DELETE FROM history WHERE run_id = ?", "DELETE FROM events WHERE run_id = ?",
                          "UPDATE runs SET history_columns = '[]', progress = 0, progress_detail = NULL WHERE id = ?"}) {
    Stmt d(db_, sql);
    d.bind(1, id);
    d.run();
  }
  tx.commit();
}

void Store::uncount_attempt(const std::string& id) {
  std::lock_guard lock(mutex_);
  Stmt s(db_, "UPDATE runs SET attempts = MAX(attempts - 1, 0) WHERE id = ?");
  s.bind(1, id);
  s.run();
}

bool Store::delete_run(const std::string& id) {
  std::lock_guard lock(mutex_);
  Transaction tx(db_);
  Stmt s(db_, "DELETE FROM runs WHERE id = ?1 AND NOT EXISTS (SELECT 1 FROM runs WHERE sample_run = ?1)");
  s.bind(1, id);
  s.run();
  const bool gone = s.changes() > 0;
  tx.commit();
  return gone;
}

void Store::for_each_history_row(const std::string& id, const std::function<void(const std::string&)>& fn) {
  auto rd = reader();
  Stmt s(rd.db(), "SELECT data FROM history WHERE run_id = ? ORDER BY n");
  s.bind(1, id);
  while (s.step()) fn(s.text(0));
}

std::int64_t Store::history_count(const std::string& id) {
  auto rd = reader();
  Stmt s(rd.db(), "SELECT COUNT(*) FROM history WHERE run_id = ?");
  s.bind(1, id);
  s.step();
  return s.i64(0);
}

std::vector<std::string> Store::event_rows(const std::string& id) {
  auto rd = reader();
  Stmt s(rd.db(), "SELECT data FROM events WHERE run_id = ? ORDER BY n");
  s.bind(1, id);
  std::vector<std::string> out;
  while (s.step()) out.push_back(s.text(0));
  return out;
}

void Store::add_token(const std::string& name, const std::string& hash, bool admin, const std::string& now) {
  std::lock_guard lock(mutex_);
  Stmt s(db_, "INSERT INTO tokens (name, hash, admin, created_at) VALUES (?, ?, ?, ?)");
  s.bind(1, name).bind(2, hash).bind(3, admin ? 1 : 0).bind(4, now);
  try {
    s.run();
  } catch (const DbError&) {
    throw DbError("a token named '" + name + "' exists already (remove it first)");
  }
}

bool Store::remove_token(const std::string& name) {
  std::lock_guard lock(mutex_);
  Stmt s(db_, "DELETE FROM tokens WHERE name = ?");
  s.bind(1, name);
  s.run();
  return s.changes() > 0;
}

std::optional<TokenInfo> Store::find_token(const std::string& hash) {
  auto rd = reader();
  Stmt s(rd.db(), "SELECT name, admin, created_at FROM tokens WHERE hash = ?");
  s.bind(1, hash);
  if (!s.step()) return std::nullopt;
  return TokenInfo{s.text(0), s.i64(1) != 0, s.text(2)};
}

std::vector<TokenInfo> Store::list_tokens() {
  auto rd = reader();
  Stmt s(rd.db(), "SELECT name, admin, created_at FROM tokens ORDER BY name");
  std::vector<TokenInfo> out;
  while (s.step()) out.push_back({s.text(0), s.i64(1) != 0, s.text(2)});
  return out;
}

std::int64_t Store::token_count() {
  auto rd = reader();
  Stmt s(rd.db(), "SELECT COUNT(*) FROM tokens");
  s.step();
  return s.i64(0);
}

}  // namespace tube::server
