// Thin RAII wrappers over the SQLite C API: a connection, a prepared statement and a
// transaction that rolls back in its destructor unless committed (STYLE.md 15).
// Errors throw DbError with SQLite's message and the statement that failed.
#pragma once

#include <sqlite3.h>

#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>

namespace tube::server {

struct DbError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

class Db {
 public:
  // read_only: a connection that can only read (the store's reader pool).
  explicit Db(const std::string& path, bool read_only = false);
  Db(const Db&) = delete;
  Db& operator=(const Db&) = delete;
  ~Db();
  sqlite3* handle() const { return db_; }
  // Runs one or more statements without results.
  void exec(const std::string& sql);

 private:
  sqlite3* db_ = nullptr;
};

class Stmt {
 public:
  Stmt(Db& db, const char* sql);
  Stmt(const Stmt&) = delete;
  Stmt& operator=(const Stmt&) = delete;
  ~Stmt();
  // Binders take 1-based indices, like SQLite; they return *this for chaining.
  Stmt& bind(int i, const std::string& v);
  Stmt& bind(int i, std::int64_t v);
  Stmt& bind(int i, int v) { return bind(i, static_cast<std::int64_t>(v)); }
  Stmt& bind(int i, double v);
  Stmt& bind_null(int i);
  Stmt& bind(int i, const std::optional<std::string>& v) { return v ? bind(i, *v) : bind_null(i); }
  // Advances: true while there is a row.
  bool step();
  // Runs a statement that returns no rows.
  void run() {
    while (step()) {
    }
  }
  std::string text(int col) const;                  // "" for NULL
  std::optional<std::string> opt_text(int col) const;
  std::int64_t i64(int col) const;
  double real(int col) const;
  bool is_null(int col) const;
  // Ready to bind and run again.
  void reset();
  int changes() const;

 private:
  sqlite3* db_;
  sqlite3_stmt* st_ = nullptr;
  std::string sql_;
};

// BEGIN IMMEDIATE ... COMMIT; rolled back by the destructor unless commit() ran.
class Transaction {
 public:
  explicit Transaction(Db& db);
  Transaction(const Transaction&) = delete;
  Transaction& operator=(const Transaction&) = delete;
  ~Transaction();
  void commit();

 private:
  Db& db_;
  bool done_ = false;
};

}  // namespace tube::server
