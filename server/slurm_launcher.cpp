#include "slurm_launcher.hpp"

#include <dirent.h>
#include <signal.h>

#include <fstream>
#include <iostream>
#include <sstream>

namespace tube::server {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {

// A word for the batch script, single-quoted.
std::string sh_quote(const std::string& w) {
  std::string q = "'";
  for (char c : w) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  q += "'";
  return q;
}

std::string trim(std::string s) {
  const auto b = s.find_first_not_of(" \t\r\n");
  if (b == std::string::npos) return "";
  const auto e = s.find_last_not_of(" \t\r\n");
  return s.substr(b, e - b + 1);
}

std::string exit_file(const Attempt& a) { return (a.dir / ("attempt-" + std::to_string(a.number) + ".exit")).string(); }

// The engine's exit status as the batch script wrote it, if it did. The folder is
// opened first: on NFS that revalidates its cached entries (a file another node
// has just created may otherwise stay invisible for a while).
std::optional<std::int64_t> read_exit_file(const Attempt& a) {
  if (DIR* d = ::opendir(a.dir.c_str())) ::closedir(d);
  std::ifstream in(exit_file(a));
  long long v = 0;
  if (in >> v) return v;
  return std::nullopt;
}

// Messages of Slurm's commands that mean "the controller cannot be reached now".
bool looks_transient(const CommandResult& r) {
  if (r.timed_out) return true;
  for (const char* s : {"Unable to contact slurm controller", "Socket timed out", "Connection refused",
                        "Zero Bytes were transmitted", "temporarily unable", "Transport endpoint",
                        "standby mode", "Communication connection failure"})
    if (r.err.find(s) != std::string::npos) return true;
  return false;
}

}  // namespace

std::vector<SqueueRow> parse_squeue(const std::string& out) {
  std::vector<SqueueRow> rows;
  std::istringstream in(out);
  std::string line;
  while (std::getline(in, line)) {
    line = trim(line);
    if (line.empty()) continue;
    SqueueRow r;
    const auto a = line.find('|');
    r.job = trim(line.substr(0, a));
    if (a != std::string::npos) {
      const auto b = line.find('|', a + 1);
      r.state = trim(line.substr(a + 1, b == std::string::npos ? std::string::npos : b - a - 1));
      if (b != std::string::npos) r.reason = trim(line.substr(b + 1));
    }
    // squeue may abbreviate ("CANCELLED by 0"): the first word is the state.
    r.state = r.state.substr(0, r.state.find(' '));
    if (!r.job.empty()) rows.push_back(std::move(r));
  }
  return rows;
}

bool slurm_state_pending(const std::string& s) {
  return s == "PENDING" || s == "CONFIGURING" || s == "REQUEUED" || s == "REQUEUE_HOLD" || s == "REQUEUE_FED" ||
         s == "RESV_DEL_HOLD";
}

bool slurm_state_finished(const std::string& s) {
  return s == "COMPLETED" || s == "FAILED" || s == "CANCELLED" || s == "TIMEOUT" || s == "NODE_FAIL" ||
         s == "PREEMPTED" || s == "BOOT_FAIL" || s == "DEADLINE" || s == "OUT_OF_MEMORY" || s == "REVOKED" ||
         s == "SPECIAL_EXIT";
}

AttemptState slurm_end(const std::string& job, const std::string& state, const std::string& reason,
                       std::optional<std::int64_t> exit_status) {
  AttemptState st;
  st.phase = AttemptState::Phase::ended;
  st.exit_status = exit_status;
  st.reason = "Slurm job " + job + " " + (state.empty() ? "has left the queue" : "ended " + state);
  if (!reason.empty() && reason != "None") st.reason += " (" + reason + ")";
  st.how = exit_status ? describe_exit_code(*exit_status)
                       : "ended with no exit status: the batch script was ended before the engine";
  const bool system_state = state == "NODE_FAIL" || state == "PREEMPTED" || state == "TIMEOUT" ||
                            state == "BOOT_FAIL" || state == "DEADLINE";
  const bool outside_signal =
      exit_status && (*exit_status == 128 + SIGTERM || *exit_status == 128 + SIGKILL || *exit_status == 128 + SIGINT);
  // Out of memory again on a rerun: the engine's failure, not the system's.
  st.interrupted = state != "OUT_OF_MEMORY" && (system_state || !exit_status || outside_signal);
  return st;
}

std::string batch_script(const Attempt& a, const fs::path& exit_path) {
  std::string cmd;
  for (const auto& w : a.argv) {
    if (!cmd.empty()) cmd += ' ';
    cmd += sh_quote(w);
  }
  const std::string ex = sh_quote(exit_path.string()), tmp = sh_quote(exit_path.string() + ".tmp");
  std::ostringstream s;
  s << "#!/bin/bash\n"
    << "# tube-dem run " << a.run_id << ", attempt " << a.number << ": written by dem-server, submitted with sbatch.\n"
    << "# stdout is the engine's NDJSON (sbatch --output), stderr the run's log (--error).\n"
    << "set -u\n"
    << "export OMP_NUM_THREADS=" << a.threads << "\n"
    << "echo \"--- Slurm job ${SLURM_JOB_ID:-?} on $(hostname), ${SLURM_CPUS_PER_TASK:-?} CPU(s): attempt " << a.number
    << (a.resume ? ", resuming from the checkpoint" : "") << "\" >&2\n"
    << "pid=\n"
    << "# SIGTERM (scancel, the time limit, a preemption) and SIGINT go on to the engine,\n"
    << "# which writes its checkpoint and exits; the script waits for it.\n"
    << "trap '[ -n \"$pid\" ] && kill -TERM \"$pid\" 2>/dev/null' TERM INT\n"
    << "# The engine gets SIGTERM when this script dies (killed alone, its child would run on).\n"
    << "pdeath=()\n"
    << "if command -v setpriv >/dev/null 2>&1; then pdeath=(setpriv --pdeathsig TERM --); fi\n"
    << "${pdeath[@]+\"${pdeath[@]}\"} " << cmd << " </dev/null &\n"
    << "pid=$!\n"
    << "# A trapped signal makes wait return (> 128) at once: wait on while the engine lives.\n"
    << "while :; do\n"
    << "  wait \"$pid\"\n"
    << "  status=$?\n"
    << "  kill -0 \"$pid\" 2>/dev/null || break\n"
    << "done\n"
    << "# The engine's own status, in case the last wait was cut short: bash keeps it (an\n"
    << "# older bash that has handed it out already answers 127).\n"
    << "wait \"$pid\"\n"
    << "again=$?\n"
    << "[ \"$again\" -ne 127 ] && status=$again\n"
    << "echo \"$status\" >" << tmp << " && mv -f " << tmp << " " << ex << "\n"
    << "exit \"$status\"\n";
  return s.str();
}

SlurmLauncher::SlurmLauncher(const ServerConfig& cfg) : cfg_(cfg), poll_s_(cfg.slurm_poll) {
  const CommandResult v = slurm({"sbatch", "--version"});
  if (!v.ok())
    throw std::runtime_error("--launcher slurm: cannot run sbatch (" + v.describe() +
                             "): install Slurm's client commands (Debian: slurm-client) and put them on the PATH");
  if (!cfg_.slurm_partition.empty()) {
    const CommandResult p = slurm({"sinfo", "-h", "-p", cfg_.slurm_partition, "-o", "%P"});
    if (p.ok() && trim(p.out).empty())
      throw std::runtime_error("--slurm-partition " + cfg_.slurm_partition + ": Slurm has no such partition");
    if (!p.ok()) std::cerr << "dem-server: warning: sinfo failed (" << p.describe() << "); the partition is not checked\n";
  }
}

CommandResult SlurmLauncher::slurm(const std::vector<std::string>& args) const { return run_command(args, 60); }

std::vector<std::string> SlurmLauncher::sbatch_args(const Attempt& a, const fs::path& script) const {
  std::vector<std::string> args = {"sbatch",
                                   "--parsable",
                                   "--job-name=tube-" + a.run_id,
                                   "--chdir=" + a.dir.string(),
                                   "--output=" + output_file(a).string(),
                                   "--error=" + (a.dir / "log").string(),
                                   "--open-mode=append",
                                   "--nodes=1",
                                   "--ntasks=1",
                                   "--cpus-per-task=" + std::to_string(a.threads),
                                   "--no-requeue"};
  if (!cfg_.slurm_partition.empty()) args.push_back("--partition=" + cfg_.slurm_partition);
  if (!cfg_.slurm_account.empty()) args.push_back("--account=" + cfg_.slurm_account);
  args.insert(args.end(), cfg_.slurm_extra.begin(), cfg_.slurm_extra.end());
  args.push_back(script.string());
  return args;
}

fs::path SlurmLauncher::output_file(const Attempt& a) const {
  return a.dir / ("attempt-" + std::to_string(a.number) + ".ndjson");
}

std::string SlurmLauncher::start(const Attempt& a) {
  const fs::path script = a.dir / ("attempt-" + std::to_string(a.number) + ".sh");
  std::error_code ec;
  fs::remove(exit_file(a), ec);
  fs::remove(output_file(a), ec);
  write_file_atomic(script, batch_script(a, exit_file(a)));
  fs::permissions(script, fs::perms::owner_all | fs::perms::group_read | fs::perms::others_read, ec);
  const CommandResult r = slurm(sbatch_args(a, script));
  if (!r.ok()) throw LaunchError("sbatch failed: " + r.describe(), looks_transient(r));
  // --parsable: "<job id>" or "<job id>;<cluster>".
  const std::string out = trim(r.out);
  const std::string job = trim(out.substr(0, out.find(';')));
  if (job.empty() || job.find_first_not_of("0123456789_") != std::string::npos)
    throw LaunchError("sbatch gave no job id (stdout '" + out + "', stderr '" + trim(r.err) + "')", false);
  jobs_[job] = Job{a, AttemptState::Phase::queued, std::nullopt};
  return job;
}

void SlurmLauncher::adopt(const std::string& handle, const Attempt& a) {
  jobs_[handle] = Job{a, AttemptState::Phase::queued, std::nullopt};
}

AttemptState SlurmLauncher::ended_state(const std::string& handle, Job& job, const std::string& state,
                                        const std::string& reason) {
  const auto code = read_exit_file(job.attempt);
  const bool wrote_output = fs::exists(output_file(job.attempt));
  if (!job.gone_since) job.gone_since = Clock::now();
  // The exit file is written just before the job ends; on a shared filesystem it
  // may show a moment later. A job that never started (no output) has none to wait for.
  const bool waited = Clock::now() - *job.gone_since > std::chrono::duration<double>(cfg_.slurm_settle);
  if (!code && wrote_output && !waited) {
    AttemptState st;
    st.phase = job.last;
    return st;
  }
  AttemptState st = slurm_end(handle, state, reason, code);
  if (!wrote_output && state == "CANCELLED" && job.last == AttemptState::Phase::queued) {
    st.how = "";  // canceled in the queue: it never started
  } else if (!wrote_output) {
    st.how += "; the job wrote no output (is the run folder on a filesystem the nodes share, with dem at " +
              (job.attempt.argv.empty() ? std::string("?") : job.attempt.argv[0]) + " on every node?)";
  }
  return st;
}

std::vector<AttemptState> SlurmLauncher::poll(const std::vector<std::string>& handles) {
  std::vector<AttemptState> out(handles.size());
  if (handles.empty()) return out;
  std::string ids;
  for (const auto& h : handles) {
    if (!ids.empty()) ids += ',';
    ids += h;
  }
  const CommandResult r = slurm({"squeue", "-h", "-t", "all", "-j", ids, "-o", "%i|%T|%r"});
  std::map<std::string, SqueueRow> rows;
  if (r.ok()) {
    for (auto& row : parse_squeue(r.out)) rows[row.job] = row;
  } else if (r.err.find("Invalid job id") == std::string::npos) {
    // The controller is away (restarting, overloaded): nothing has changed that we
    // know of; the NDJSON files are still followed.
    if (Clock::now() - last_warning_ > std::chrono::seconds(60)) {
      last_warning_ = Clock::now();
      std::cerr << "dem-server: squeue failed (" << r.describe() << "); the jobs' states are unknown until it answers\n";
    }
    for (std::size_t k = 0; k < handles.size(); ++k) {
      auto it = jobs_.find(handles[k]);
      out[k].phase = it == jobs_.end() ? AttemptState::Phase::running : it->second.last;
    }
    return out;
  }
  for (std::size_t k = 0; k < handles.size(); ++k) {
    const std::string& h = handles[k];
    auto it = jobs_.find(h);
    if (it == jobs_.end()) {
      out[k] = slurm_end(h, "", "not followed by this server", std::nullopt);
      continue;
    }
    Job& job = it->second;
    const auto row = rows.find(h);
    if (row != rows.end() && slurm_state_pending(row->second.state)) {
      out[k].phase = job.last = AttemptState::Phase::queued;
      out[k].reason = row->second.reason == "None" ? "" : row->second.reason;
      job.gone_since.reset();
    } else if (row != rows.end() && !slurm_state_finished(row->second.state)) {
      // RUNNING, COMPLETING, SUSPENDED, ...: the engine has started (COMPLETING: the
      // job's processes are ending; its final state follows).
      out[k].phase = job.last = AttemptState::Phase::running;
      job.gone_since.reset();
    } else if (row != rows.end()) {
      out[k] = ended_state(h, job, row->second.state, row->second.reason);
    } else {
      // No longer in squeue (MinJobAge has passed): sacct, with accounting.
      std::string state, reason;
      if (sacct_usable_) {
        const CommandResult a = slurm({"sacct", "-n", "-X", "-P", "-j", h, "-o", "JobID,State,Reason"});
        if (a.ok()) {
          for (const auto& s : parse_squeue(a.out))
            if (s.job == h) state = s.state, reason = s.reason;
        } else if (a.err.find("disabled") != std::string::npos || a.exit_code == 127 || a.exit_code < 0) {
          sacct_usable_ = false;  // no accounting on this cluster: the exit files tell
        }
      }
      out[k] = ended_state(h, job, state, reason);
    }
  }
  return out;
}

void SlurmLauncher::stop(const std::string& handle, bool hard) {
  auto it = jobs_.find(handle);
  const bool pending = it != jobs_.end() && it->second.last == AttemptState::Phase::queued;
  // A pending job has no process to signal: it is removed from the queue. A running
  // one gets SIGTERM in every process (--full: the batch script too, which passes it
  // on); `hard` is Slurm's own cancel, SIGKILL after the cluster's KillWait.
  std::vector<std::string> args = {"scancel"};
  if (!hard && !pending) args.insert(args.end(), {"--full", "--signal=TERM"});
  args.push_back(handle);
  const CommandResult r = slurm(args);
  if (!r.ok() && r.err.find("already completing or completed") == std::string::npos &&
      r.err.find("Invalid job id") == std::string::npos)
    std::cerr << "dem-server: scancel " << handle << " failed: " << r.describe() << "\n";
}

std::vector<std::pair<std::string, std::string>> SlurmLauncher::live_attempts() {
  const CommandResult r =
      slurm({"squeue", "-h", "--me", "-t", "PENDING,RUNNING,CONFIGURING,COMPLETING,SUSPENDED", "-o", "%i|%T|%j"});
  std::vector<std::pair<std::string, std::string>> out;
  if (!r.ok()) return out;
  for (const auto& row : parse_squeue(r.out)) {
    // The third field is the job name here: tube-<run id>.
    if (row.reason.rfind("tube-", 0) == 0) out.emplace_back(row.reason.substr(5), row.job);
  }
  return out;
}

}  // namespace tube::server
