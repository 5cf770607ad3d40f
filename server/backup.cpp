#include "backup.hpp"

#include <fcntl.h>
#include <sqlite3.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <set>
#include <stdexcept>
#include <thread>

#include "data_lock.hpp"
#include "ids.hpp"
#include "retention.hpp"
#include "sqlite.hpp"
#include "store.hpp"

namespace tube::server {

namespace fs = std::filesystem;

namespace {

constexpr const char* kManifest = "BACKUP";

// What a copied file was when it was copied: a later look tells whether it changed.
struct Seen {
  std::uintmax_t size = 0;
  fs::file_time_type mtime;
  bool operator==(const Seen& o) const { return size == o.size && mtime == o.mtime; }
};
using Listing = std::map<std::string, Seen>;  // file name -> as copied

bool skipped(const std::string& name) {
  return name == "child.pid" || (name.size() > 4 && name.compare(name.size() - 4, 4, ".tmp") == 0);
}

// The run folder's files as they are now.
Listing listing(const fs::path& dir) {
  Listing out;
  std::error_code ec;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    std::error_code fe;
    const std::string name = it->path().filename().string();
    if (!it->is_regular_file(fe) || skipped(name)) continue;
    Seen s{it->file_size(fe), it->last_write_time(fe)};
    if (!fe) out[name] = s;
  }
  return out;
}

// Copies the run folder `from` into `to` (made anew); returns what it copied. A file
// that vanishes meanwhile (a checkpoint replaced, a run deleted) is left out.
Listing copy_run(const fs::path& from, const fs::path& to) {
  std::error_code ec;
  fs::remove_all(to, ec);
  fs::create_directories(to);
  Listing copied;
  for (const auto& [name, seen] : listing(from)) {
    // Opened once by copy_file: a rename over the name while it is read leaves this
    // copy whole (the old file's); the listing records what was there before.
    std::error_code fe;
    fs::copy_file(from / name, to / name, fs::copy_options::overwrite_existing, fe);
    if (fe == std::errc::no_such_file_or_directory) continue;  // gone meanwhile
    if (fe) throw std::runtime_error("cannot copy " + (from / name).string() + ": " + fe.message());
    copied[name] = seen;
  }
  return copied;
}

void sqlite_check(int rc, sqlite3* db, const std::string& what) {
  if (rc != SQLITE_OK && rc != SQLITE_DONE)
    throw std::runtime_error(what + ": " + (db ? sqlite3_errmsg(db) : sqlite3_errstr(rc)));
}

// The database at `src` into the new file `dst` with the online backup API: all
// pages in one step, inside one read transaction of the source.
void snapshot_database(const fs::path& src, const fs::path& dst) {
  sqlite3 *from = nullptr, *to = nullptr;
  struct Close {
    sqlite3*& a;
    sqlite3*& b;
    ~Close() {
      sqlite3_close(a);
      sqlite3_close(b);
    }
  } close{from, to};
  sqlite_check(sqlite3_open_v2(src.c_str(), &from, SQLITE_OPEN_READWRITE, nullptr), from, "cannot open " + src.string());
  sqlite3_busy_timeout(from, 10000);
  sqlite_check(sqlite3_open_v2(dst.c_str(), &to, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE, nullptr), to,
               "cannot create " + dst.string());
  sqlite3_backup* b = sqlite3_backup_init(to, "main", from, "main");
  if (!b) sqlite_check(sqlite3_errcode(to), to, "cannot start the backup");
  int rc = SQLITE_OK;
  for (int tries = 0; tries < 600; ++tries) {
    rc = sqlite3_backup_step(b, -1);
    if (rc != SQLITE_BUSY && rc != SQLITE_LOCKED) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  sqlite3_backup_finish(b);
  if (rc != SQLITE_DONE) sqlite_check(rc == SQLITE_OK ? SQLITE_ERROR : rc, to, "the database backup failed");
  // One self-contained file (no -wal beside it); a server opening it goes back to WAL.
  sqlite_check(sqlite3_exec(to, "PRAGMA journal_mode=DELETE", nullptr, nullptr, nullptr), to, "journal mode");
}

int usage(const std::string& cmd, const std::string& why) {
  std::cerr << "dem-server " << cmd << ": " << why << "\nusage: dem-server backup --data DIR OUT\n"
            << "       dem-server restore BACKUP --data DIR\n";
  return 2;
}

bool empty_or_absent(const fs::path& p) {
  std::error_code ec;
  return !fs::exists(p, ec) || (fs::is_directory(p, ec) && fs::is_empty(p, ec));
}

void sync_folder(const fs::path& dir) {
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return;
  ::syncfs(fd);
  ::close(fd);
}

// Parses `[--data DIR] X` in any order.
bool parse(const std::vector<std::string>& args, std::string& data, std::string& other, std::string& why) {
  for (std::size_t k = 0; k < args.size(); ++k) {
    if (args[k] == "--data" && k + 1 < args.size()) data = args[++k];
    else if (!args[k].empty() && args[k][0] != '-' && other.empty()) other = args[k];
    else return why = "unexpected argument '" + args[k] + "'", false;
  }
  if (data.empty()) return why = "--data DIR is needed", false;
  if (other.empty()) return why = "the backup folder is missing", false;
  return true;
}

}  // namespace

int backup_command(const std::vector<std::string>& args) {
  std::string data, out, why;
  if (!parse(args, data, out, why)) return usage("backup", why);
  const fs::path src = data, dst = out;
  if (!fs::exists(src / "server.db")) {
    std::cerr << "dem-server backup: " << data << " has no server.db: not a dem-server data folder\n";
    return 1;
  }
  if (!empty_or_absent(dst)) {
    std::cerr << "dem-server backup: " << out << " exists and is not empty: give a new folder\n";
    return 1;
  }
  const fs::path tmp = dst.string() + ".partial-" + std::to_string(::getpid());
  try {
    std::error_code ec;
    fs::remove_all(tmp, ec);
    fs::create_directories(tmp / "runs");
    // 1. The run folders, before the snapshot.
    std::map<std::string, Listing> copied;
    for (fs::directory_iterator it(src / "runs", ec), end; !ec && it != end; it.increment(ec)) {
      const std::string id = it->path().filename().string();
      if (it->is_directory() && looks_like_run_id(id)) copied[id] = copy_run(it->path(), tmp / "runs" / id);
    }
    // 2. The database, one moment of it.
    snapshot_database(src / "server.db", tmp / "server.db");
    // 3. Reconciled with that moment.
    std::size_t runs = 0, recopied = 0, dropped = 0;
    {
      Db db((tmp / "server.db").string());
      std::set<std::string> in_snapshot;
      std::vector<std::pair<std::string, std::string>> rows;  // id, state
      {
        Stmt s(db, "SELECT id, state FROM runs");
        while (s.step()) rows.emplace_back(s.text(0), s.text(1));
      }
      for (const auto& [id, state] : rows) {
        in_snapshot.insert(id);
        if (!is_final_state(state)) continue;  // step 1's files: older than the snapshot
        const fs::path live = src / "runs" / id;
        const auto had = copied.find(id);
        const bool changed = fs::exists(live) && (had == copied.end() || listing(live) != had->second);
        if (changed) {
          copied[id] = copy_run(live, tmp / "runs" / id);
          ++recopied;
        }
        // Deleted on the server since (its folder gone, and what step 1 saw of it was
        // from before it finished): the backup keeps no run without its files.
        const bool whole = state != "succeeded" || fs::exists(tmp / "runs" / id / "result.h5");
        if (!whole) {
          Stmt d(db, "DELETE FROM runs WHERE id = ?");
          d.bind(1, id);
          d.run();
          fs::remove_all(tmp / "runs" / id, ec);
          in_snapshot.erase(id);
          ++dropped;
        }
      }
      for (const auto& [id, files] : copied)
        if (!in_snapshot.count(id)) fs::remove_all(tmp / "runs" / id, ec);  // deleted before the snapshot
      runs = in_snapshot.size();
      Stmt check(db, "PRAGMA quick_check");
      if (!check.step() || check.text(0) != "ok")
        throw std::runtime_error("the copied database fails SQLite's quick_check: " + check.text(0));
    }
    const std::uint64_t bytes = folder_bytes(tmp);
    std::ofstream(tmp / kManifest) << "tube-dem data folder backup\ncreated " << now_rfc3339() << "\nsource "
                                   << fs::absolute(src).string() << "\nruns " << runs << "\nbytes " << bytes << "\n";
    sync_folder(tmp);
    if (fs::exists(dst)) fs::remove(dst);  // empty, checked above
    fs::rename(tmp, dst);
    std::cout << "backed up " << runs << " run(s), " << human_bytes(bytes) << ", into " << out
              << (recopied ? " (" + std::to_string(recopied) + " finished while it ran)" : "")
              << (dropped ? " (" + std::to_string(dropped) + " deleted while it ran, left out)" : "") << "\n";
  } catch (const std::exception& e) {
    std::error_code ec;
    fs::remove_all(tmp, ec);
    std::cerr << "dem-server backup: " << e.what() << "\n";
    return 1;
  }
  return 0;
}

int restore_command(const std::vector<std::string>& args) {
  std::string data, backup, why;
  if (!parse(args, data, backup, why)) return usage("restore", why);
  const fs::path from = backup, to = data;
  if (!fs::exists(from / kManifest) || !fs::exists(from / "server.db")) {
    std::cerr << "dem-server restore: " << backup << " is not a backup of dem-server backup (no " << kManifest
              << " and server.db)\n";
    return 1;
  }
  std::error_code ec;
  // Empty but for a lock file a stopped server left.
  bool empty = true;
  for (fs::directory_iterator it(to, ec), end; !ec && it != end; it.increment(ec))
    if (it->path().filename() != "server.lock") empty = false;
  if (!empty) {
    std::cerr << "dem-server restore: " << data
              << " is not empty: restore into a new folder (and start the server with --data there)\n";
    return 1;
  }
  try {
    fs::create_directories(to);
    const DataLock lock(data, "restore");
    fs::copy(from / "runs", to / "runs", fs::copy_options::recursive);
    fs::copy_file(from / "server.db", to / "server.db.tmp", fs::copy_options::overwrite_existing);
    fs::rename(to / "server.db.tmp", to / "server.db");
    std::size_t runs = 0;
    {
      Store store((to / "server.db").string());  // migrates a backup of an older server
      for (const auto& [state, n] : store.count_by_state()) runs += static_cast<std::size_t>(n);
    }
    sync_folder(to);
    std::cout << "restored " << runs << " run(s) into " << data << ": start the server with --data " << data
              << " (runs that were running resume from their checkpoints)\n";
  } catch (const DataLockError& e) {
    std::cerr << "dem-server restore: " << e.what() << "\n";
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "dem-server restore: " << e.what() << "\n";
    return 1;
  }
  return 0;
}

}  // namespace tube::server
