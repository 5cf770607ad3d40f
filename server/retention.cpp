#include "retention.hpp"

#include <sys/stat.h>

#include <chrono>
#include <climits>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <iostream>
#include <map>
#include <set>

#include "data_lock.hpp"
#include "ids.hpp"

namespace tube::server {

namespace fs = std::filesystem;

std::uint64_t folder_bytes(const fs::path& dir) {
  std::uint64_t total = 0;
  std::set<std::pair<dev_t, ino_t>> seen;  // a file under two names (checkpoint.committed) counts once
  std::error_code ec;
  for (fs::recursive_directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    struct stat st {};
    if (::lstat(it->path().c_str(), &st) == 0 && S_ISREG(st.st_mode) && seen.emplace(st.st_dev, st.st_ino).second)
      total += static_cast<std::uint64_t>(st.st_size);
  }
  return total;
}

std::uint64_t owner_disk_bytes(Store& store, const fs::path& runs_dir, const std::string& owner) {
  std::uint64_t total = 0;
  for (const std::string& id : store.ids_of_owner(owner)) total += folder_bytes(runs_dir / id);
  return total;
}

std::string human_bytes(std::uint64_t n) {
  const char* units[] = {"B", "KiB", "MiB", "GiB", "TiB"};
  double v = static_cast<double>(n);
  int u = 0;
  while (v >= 1024 && u < 4) v /= 1024, ++u;
  char buf[32];
  std::snprintf(buf, sizeof buf, u == 0 ? "%.0f %s" : "%.1f %s", v, units[u]);
  return buf;
}

namespace {

// The RFC 3339 text (as the store keeps times) of now minus `days`: finished_at
// texts compare as the times they are.
std::string cutoff_text(double days) {
  using namespace std::chrono;
  const auto t = system_clock::now() - duration_cast<system_clock::duration>(duration<double>(days * 86400.0));
  const std::time_t s = system_clock::to_time_t(t);
  const auto ms = duration_cast<milliseconds>(t.time_since_epoch()).count() % 1000;
  std::tm tm{};
  gmtime_r(&s, &tm);
  char buf[64];
  std::snprintf(buf, sizeof buf, "%04d-%02d-%02dT%02d:%02d:%02d.%03dZ", tm.tm_year + 1900, tm.tm_mon + 1, tm.tm_mday,
                tm.tm_hour, tm.tm_min, tm.tm_sec, static_cast<int>(ms));
  return buf;
}

int usage(const std::string& why) {
  std::cerr << "dem-server prune: " << why
            << "\nusage: dem-server prune --data DIR --older-than DAYS [--dry-run]\n"
               "  deletes the finished runs (succeeded, failed, canceled) that finished more than DAYS\n"
               "  days ago (a decimal number), with their history and files; --dry-run lists them only.\n"
               "  The server must be stopped (its runs resume from their checkpoints at the next start).\n";
  return 2;
}

}  // namespace

int prune_command(const std::vector<std::string>& args) {
  std::string data;
  double days = -1;
  bool dry = false;
  for (std::size_t k = 0; k < args.size(); ++k) {
    const std::string& a = args[k];
    if (a == "--dry-run") {
      dry = true;
    } else if ((a == "--data" || a == "--older-than") && k + 1 < args.size()) {
      const std::string& v = args[++k];
      if (a == "--data") {
        data = v;
        continue;
      }
      std::size_t used = 0;
      try {
        days = std::stod(v, &used);
      } catch (...) {
        used = 0;
      }
      if (used != v.size() || !std::isfinite(days) || days < 0)
        return usage("--older-than must be a number of days >= 0 (got '" + v + "')");
    } else {
      return usage("unexpected argument '" + a + "'");
    }
  }
  if (data.empty()) return usage("--data DIR is needed (the server's data folder)");
  if (days < 0) return usage("--older-than DAYS is needed");
  if (!fs::exists(fs::path(data) / "server.db")) {
    std::cerr << "dem-server prune: " << data << " has no server.db: not a dem-server data folder\n";
    return 1;
  }
  try {
    const DataLock lock(data, dry ? "prune --dry-run" : "prune");
    Store store((fs::path(data) / "server.db").string());
    const fs::path runs_dir = fs::path(data) / "runs";
    const std::string cutoff = cutoff_text(days);
    ListQuery everything;
    everything.limit = INT_MAX - 1;
    const std::vector<RunRecord> runs = store.list_runs(everything);
    std::set<std::string> doomed, known;
    for (const RunRecord& r : runs) {
      known.insert(r.id);
      if (is_final_state(r.state) && r.finished_at && *r.finished_at < cutoff) doomed.insert(r.id);
    }
    // A deposition stays while a run that is not pruned names it as its sample.
    std::map<std::string, std::vector<std::string>> kept;
    for (const RunRecord& r : runs)
      if (r.sample_run && doomed.count(*r.sample_run) && !doomed.count(r.id)) kept[*r.sample_run].push_back(r.id);
    for (const auto& [id, users] : kept) doomed.erase(id);

    std::uint64_t freed = 0;
    std::size_t deleted = 0;
    const char* verb = dry ? "would delete" : "deleted";
    // Oedometers before their depositions: the store refuses a sample's delete first.
    for (const RunRecord& r : runs) {  // newest first
      if (!doomed.count(r.id)) continue;
      const std::uint64_t bytes = folder_bytes(runs_dir / r.id);
      if (!dry) {
        if (!store.delete_run(r.id)) {
          std::cerr << "dem-server prune: run " << r.id << " could not be deleted (a run names it as its sample)\n";
          continue;
        }
        std::error_code ec;
        fs::remove_all(runs_dir / r.id, ec);
      }
      freed += bytes;
      ++deleted;
      std::cout << verb << " " << r.id << " " << r.kind << " " << r.state << " owner " << r.owner << " finished "
                << *r.finished_at << " " << human_bytes(bytes) << "\n";
    }
    for (const auto& [id, users] : kept) {
      std::cout << "kept " << id << ": the sample of " << users.size() << " run(s) not pruned (";
      for (std::size_t k = 0; k < users.size(); ++k) std::cout << (k ? ", " : "") << users[k];
      std::cout << ")\n";
    }
    // Folders no run owns (the rest of a delete that a crash cut short), by the same
    // rule of age: untouched for DAYS.
    std::error_code ec;
    const auto max_age = std::chrono::duration<double>(days * 86400.0);
    for (fs::directory_iterator it(runs_dir, ec), end; !ec && it != end; it.increment(ec)) {
      const std::string name = it->path().filename().string();
      if (!it->is_directory() || known.count(name) || !looks_like_run_id(name)) continue;
      std::error_code te;
      const auto age = fs::file_time_type::clock::now() - fs::last_write_time(it->path(), te);
      if (te || age < max_age) continue;
      const std::uint64_t bytes = folder_bytes(it->path());
      if (!dry) {
        std::error_code rm;
        fs::remove_all(it->path(), rm);
      }
      freed += bytes;
      std::cout << verb << " the folder " << name << " (no run owns it) " << human_bytes(bytes) << "\n";
    }
    std::cout << (dry ? "would delete " : "deleted ") << deleted << " run(s) that finished before " << cutoff
              << ", " << human_bytes(freed) << (dry ? " would be freed" : " freed") << "\n";
  } catch (const DataLockError& e) {
    std::cerr << "dem-server prune: " << e.what()
              << ". Stop the server first (its running runs resume at the next start), or delete runs "
                 "through the API (DELETE /runs/{id}).\n";
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "dem-server prune: " << e.what() << "\n";
    return 1;
  }
  return 0;
}

}  // namespace tube::server
