#include "commands.hpp"
#include "summary.hpp"

#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "campaign_commands.hpp"
#include "command_util.hpp"
#include "format.hpp"
#include "problem.hpp"
#include "progress.hpp"
#include "sse.hpp"

namespace tube::client {

namespace {

using nlohmann::json;

constexpr int kEventReadTimeoutS = 30;  // silence on the event stream before re-checking the run
constexpr double kRetryDelayS = 1.0;     // between polls and event-stream reconnects
constexpr double kMaxBackoffS = 10.0;    // the longest wait between tries while the server is away

HttpRequest get(std::string path) { return {"GET", std::move(path), "", ""}; }

std::string run_path(const std::string& id) { return "/runs/" + url_encode(id); }

void print_body(const std::string& body, std::ostream& out) {
  out << body;
  if (!body.empty() && body.back() != '\n') out << '\n';
}

// JSON answers pretty-printed (two spaces), anything else as it came.
void print_json_or_raw(const std::string& body, std::ostream& out) {
  const json j = json::parse(body, nullptr, false);
  if (j.is_discarded()) {
    print_body(body, out);
  } else {
    out << j.dump(2) << '\n';
  }
}

// ---- following a run: submit --wait and watch ----

enum class Display { kProgressBar, kLines };

class Follower {
 public:
  Follower(const std::string& id, Display display, double retry_for, Transport& t, Io& io)
      : id_(id), display_(display), retry_for_(retry_for), t_(t), io_(io), bar_(io.err, io.err_is_terminal, id) {}

  int run() {
    int rc = kExitOk;
    try {
      rc = follow();
    } catch (const TransportError&) {
      done();
      throw;
    }
    done();
    if (rc != kExitOk) return rc;
    if (status_.state == "succeeded") return kExitOk;
    io_.err << "demctl: run " << id_ << " " << (status_.state == "failed" ? "failed" : "was canceled")
            << (status_.error.empty() ? "" : ": " + status_.error) << "\n";
    return kExitRunFailed;
  }

 private:
  // Follows the run to a final state: the event stream while it lasts, the run itself
  // after the stream ends (server restart, a proxy's timeout) or when there is none.
  // Returns an exit code other than kExitOk only for an error answer.
  //
  // Once the server has answered, an outage (a restart, a proxy without its backend)
  // is waited out: tries with a growing pause (1, 2, 4, ... up to 10 s) for up to
  // retry_for seconds in a row, said on stderr; only then TransportError (exit 7).
  // The first contact is not retried: a wrong --server fails at once.
  int follow() {
    if (const int rc = refresh(); rc != kExitOk) return rc;
    bool polling = false;  // the server offers no event stream: poll the run instead
    while (!is_final_state(status_.state)) {
      try {
        if (!polling) {
          const HttpResponse r = stream_events();
          back();
          if (is_final_state(status_.state)) break;
          if (!ok(r.status)) {
            if (r.status == 401 || r.status == 403 || r.status == 404) return report(r, io_, "watch " + id_);
            polling = true;
          }
        }
        if (polling) pause(kRetryDelayS);
        if (const int rc = refresh(/*transient_throws=*/true); rc != kExitOk) return rc;
        back();
        if (!polling && !is_final_state(status_.state)) pause(kRetryDelayS);  // no busy reconnects
      } catch (const TransportError& e) {
        away(e.what());
      }
    }
    // A final state from an event may come without the error message: fetch the run.
    if (status_.state == "failed" && status_.error.empty()) return refresh();
    return kExitOk;
  }

  // The server is away: the first time, say so; then wait the next pause, or give up
  // (rethrow) once retry_for_ seconds have passed since it went.
  void away(const std::string& why) {
    if (!outage_) {
      outage_ = true;
      outage_start_ = clock();
      backoff_ = kRetryDelayS;
      if (display_ == Display::kProgressBar) bar_.finish();
      io_.err << "demctl: lost the server (" << why << "); retrying for up to " << format_seconds(retry_for_)
              << " (--retry-for, TUBE_RETRY_FOR)\n";
    }
    const double gone = clock() - outage_start_;
    if (gone >= retry_for_)
      throw TransportError(why + "; gave up after " + format_seconds(gone) + " of retrying (--retry-for)");
    pause(std::min(backoff_, retry_for_ - gone));
    backoff_ = std::min(2 * backoff_, kMaxBackoffS);
  }

  void back() {
    if (!outage_) return;
    outage_ = false;
    io_.err << "demctl: the server is back after " << format_seconds(clock() - outage_start_) << "\n";
  }

  void pause(double s) {
    io_.sleep(s);
    slept_ += s;
  }
  double clock() const { return io_.now ? io_.now() : slept_; }

  static std::string format_seconds(double s) {
    std::ostringstream o;
    o << static_cast<long>(s + 0.5) << " s";
    return o.str();
  }

  // transient_throws: a 502, 503 or 504 (a proxy whose backend is restarting) counts
  // as the server being away, not as an answer.
  int refresh(bool transient_throws = false) {
    const HttpResponse r = t_.send(get(run_path(id_)));
    if (transient_throws && (r.status == 502 || r.status == 503 || r.status == 504))
      throw TransportError("the server answered HTTP " + std::to_string(r.status));
    if (!ok(r.status)) return report(r, io_, "run " + id_);
    const json j = json::parse(r.body, nullptr, false);
    if (!j.is_object()) return unexpected(r, io_, "run " + id_);
    apply(status_of(j));
    return kExitOk;
  }

  HttpResponse stream_events() {
    SseParser parser;
    return t_.stream(
        get(run_path(id_) + "/events"),
        [&](std::string_view chunk) {
          for (const SseEvent& e : parser.feed(chunk)) {
            const json data = json::parse(e.data, nullptr, false);
            if (!data.is_object()) continue;
            // "state" events carry state (and progress, error); "progress" events the
            // engine's fraction and eta_seconds; engine events neither.
            apply(status_of(data), data);
            if (is_final_state(status_.state)) return false;
          }
          return true;
        },
        kEventReadTimeoutS);
  }

  void apply(const RunStatus& s, const json& event = json()) {
    const bool state_changed = !s.state.empty() && s.state != status_.state;
    if (!s.state.empty()) status_.state = s.state;
    if (!s.error.empty()) status_.error = s.error;
    const bool progress_changed = s.progress >= 0 && s.progress != status_.progress;
    if (s.progress >= 0) status_.progress = s.progress;
    if (status_.state == "succeeded") status_.progress = 1;
    if (display_ == Display::kProgressBar) {
      if (state_changed || progress_changed) bar_.update(std::max(status_.progress, 0.0), status_.state);
      return;
    }
    if (progress_changed) {
      const std::string pct = format_percent(status_.progress);
      if (pct != last_percent_) {
        std::string line = "progress " + pct;
        for (const char* key : {"eta_seconds", "eta_s", "eta"})
          if (event.is_object() && event.contains(key) && event[key].is_number()) {
            line += " eta " + std::to_string(static_cast<long>(event[key].get<double>() + 0.5)) + " s";
            break;
          }
        io_.out << line << "\n";
        last_percent_ = pct;
      }
    }
    if (state_changed) io_.out << "state " << status_.state << (s.error.empty() ? "" : ": " + s.error) << "\n";
    io_.out.flush();
  }

  void done() {
    if (display_ == Display::kProgressBar) bar_.finish();
  }

  std::string id_;
  Display display_;
  double retry_for_;
  bool outage_ = false;
  double outage_start_ = 0, backoff_ = kRetryDelayS, slept_ = 0;
  Transport& t_;
  Io& io_;
  ProgressReporter bar_;
  RunStatus status_;
  std::string last_percent_;
};

// ---- the commands ----

int submit(const Args& a, Transport& t, Io& io) {
  const std::string& file = a.positional[0];
  std::string text;
  if (const int rc = read_json_file(file, io, text); rc != kExitOk) return rc;
  const HttpResponse r = t.send({"POST", "/runs", text, "application/json"});
  if (!ok(r.status)) return report(r, io, "submit " + file);
  const json j = json::parse(r.body, nullptr, false);
  std::string id;
  if (j.is_object() && j.contains("id") && j["id"].is_string()) {
    id = j["id"].get<std::string>();
  } else if (const auto slash = r.location.rfind('/'); slash != std::string::npos && slash + 1 < r.location.size()) {
    id = r.location.substr(slash + 1);
  } else {
    return unexpected(r, io, "submit " + file);
  }
  io.out << id << "\n";
  io.out.flush();
  if (!a.flag("--wait")) return kExitOk;
  return Follower(id, Display::kProgressBar, a.retry_for, t, io).run();
}

int list(const Args& a, Transport& t, Io& io) {
  const std::string query =
      query_of(a, {{"--state", "state"}, {"--kind", "kind"}, {"--limit", "limit"}, {"--page-token", "page_token"}});
  const HttpResponse r = t.send(get("/runs" + query));
  if (!ok(r.status)) return report(r, io, "list");
  const json j = json::parse(r.body, nullptr, false);
  if (a.flag("--json")) {
    if (j.is_discarded()) return unexpected(r, io, "list");
    io.out << j.dump(2) << "\n";
    return kExitOk;
  }
  std::vector<json> runs;
  try {
    runs = runs_of_list(j);
  } catch (const std::runtime_error&) {
    return unexpected(r, io, "list");
  }
  io.out << runs_table(runs);
  if (const std::string next = next_page_token(j); !next.empty())
    io.err << "more runs: demctl list --page-token " << next << "\n";
  return kExitOk;
}

// GET a path and print the answer (pretty JSON, or raw with `raw`).
int show_path(const std::string& path, const std::string& what, bool raw, Transport& t, Io& io) {
  const HttpResponse r = t.send(get(path));
  if (!ok(r.status)) return report(r, io, what);
  if (raw) {
    print_body(r.body, io.out);
  } else {
    print_json_or_raw(r.body, io.out);
  }
  return kExitOk;
}

int cancel(const Args& a, Transport& t, Io& io) {
  const std::string& id = a.positional[0];
  const HttpResponse r = t.send({"POST", run_path(id) + "/cancel", "", "application/json"});
  if (!ok(r.status)) return report(r, io, "cancel " + id);
  // 200: canceled (it was queued); 202: the running child was signalled, the state
  // becomes canceled when it is gone (`demctl watch` shows it).
  const json j = json::parse(r.body, nullptr, false);
  const RunStatus s = status_of(j);
  const bool requested = r.status == 202 || (j.is_object() && j.value("cancel_requested", false));
  io.out << id << " " << (s.state.empty() || requested ? "cancel requested" : s.state) << "\n";
  return kExitOk;
}

int history(const Args& a, Transport& t, Io& io) {
  const std::string& id = a.positional[0];
  std::string query = a.flag("--csv") ? "?format=csv" : "?format=json";
  if (a.flag("--no-units")) query += "&units=none";
  if (const auto cols = a.value("--columns")) {
    std::string joined;
    for (const auto& c : parse_columns(*cols)) joined += (joined.empty() ? "" : ",") + c;
    query += "&columns=" + joined;  // names are [A-Za-z0-9_]: nothing to encode
  }
  return show_path(run_path(id) + "/history" + query, "history " + id, /*raw=*/true, t, io);
}

// A file that is complete or absent (DESIGN.md section 7): written under a temporary
// name beside the target, renamed into place on success, removed otherwise.
class AtomicFile {
 public:
  explicit AtomicFile(std::filesystem::path target)
      : target_(std::move(target)),
        temp_(target_.string() + ".part-" + std::to_string(::getpid())),
        f_(temp_, std::ios::binary | std::ios::trunc) {}
  ~AtomicFile() {
    if (!committed_) {
      f_.close();
      std::error_code ec;
      std::filesystem::remove(temp_, ec);
    }
  }
  bool is_open() const { return f_.is_open(); }
  bool write(std::string_view d) {
    f_.write(d.data(), static_cast<std::streamsize>(d.size()));
    bytes_ += d.size();
    return static_cast<bool>(f_);
  }
  // Flushes, closes and renames; false (with errno's reason in `why`) on failure.
  bool commit(std::string& why) {
    f_.close();
    if (f_.fail()) {
      why = "write failed";
      return false;
    }
    std::error_code ec;
    std::filesystem::rename(temp_, target_, ec);
    if (ec) {
      why = ec.message();
      return false;
    }
    committed_ = true;
    return true;
  }
  const std::filesystem::path& temp() const { return temp_; }
  size_t bytes() const { return bytes_; }

 private:
  std::filesystem::path target_, temp_;
  std::ofstream f_;
  size_t bytes_ = 0;
  bool committed_ = false;
};

// `download --xdmf`: result.xdmf beside the downloaded result.h5, as FILE with the
// extension .xdmf. The server names the HDF5 file `<id>.h5` in its references; they
// are renamed to FILE's own name so that the pair opens in ParaView wherever it is.
int download_xdmf(const std::string& id, const std::string& h5, Transport& t, Io& io) {
  const HttpResponse r = t.send(get(run_path(id) + "/result.xdmf"));
  if (!ok(r.status)) return report(r, io, "download " + id + " (result.xdmf)");
  std::string text = r.body;
  const std::string from = ">" + id + ".h5:/";
  const std::string to = ">" + std::filesystem::path(h5).filename().string() + ":/";
  if (from != to) {
    for (size_t at = text.find(from); at != std::string::npos; at = text.find(from, at + to.size())) {
      text.replace(at, from.size(), to);
    }
  }
  const std::string out = std::filesystem::path(h5).replace_extension(".xdmf").string();
  AtomicFile file(out);
  std::string why;
  if (!file.is_open() || !file.write(text) || !file.commit(why)) {
    io.err << "demctl: cannot write " << out << (why.empty() ? "" : ": " + why) << "\n";
    return kExitUsage;
  }
  io.err << "demctl: wrote " << out << " (" << file.bytes() << " bytes; open it in ParaView beside "
         << std::filesystem::path(h5).filename().string() << ")\n";
  return kExitOk;
}

int download(const Args& a, Transport& t, Io& io) {
  const std::string& id = a.positional[0];
  const std::string out = a.value("--output").value_or(id + ".h5");
  AtomicFile file(out);
  if (!file.is_open()) {
    io.err << "demctl: cannot write " << file.temp().string() << ": " << std::strerror(errno) << "\n";
    return kExitUsage;
  }
  bool write_failed = false;
  const HttpResponse r = t.stream(
      get(run_path(id) + "/result.h5"),
      [&](std::string_view d) {
        write_failed = !file.write(d);
        return !write_failed;
      },
      60);
  if (write_failed) {
    io.err << "demctl: cannot write " << file.temp().string() << ": " << std::strerror(errno) << "\n";
    return kExitUsage;
  }
  if (!ok(r.status)) return report(r, io, "download " + id);
  std::string why;
  if (!file.commit(why)) {
    io.err << "demctl: cannot write " << out << ": " << why << "\n";
    return kExitUsage;
  }
  io.err << "demctl: wrote " << out << " (" << file.bytes() << " bytes)\n";
  if (a.flag("--xdmf")) return download_xdmf(id, out, t, io);
  return kExitOk;
}

int remove_run(const Args& a, Transport& t, Io& io) {
  const std::string& id = a.positional[0];
  const HttpResponse r = t.send({"DELETE", run_path(id), "", ""});
  if (!ok(r.status)) return report(r, io, "delete " + id);
  io.err << "demctl: deleted " << id << "\n";
  return kExitOk;
}

}  // namespace

int run_command(const Args& a, Transport& t, Io& io) {
  const std::string& c = a.command;
  const std::string arg = a.positional.empty() ? "" : a.positional[0];
  if (c == "submit") return submit(a, t, io);
  if (c == "list") return list(a, t, io);
  if (c == "show") return show_path(run_path(arg), "show " + arg, false, t, io);
  if (c == "watch") return Follower(arg, Display::kLines, a.retry_for, t, io).run();
  if (c == "cancel") return cancel(a, t, io);
  if (c == "history") return history(a, t, io);
  if (c == "summary") return summary_command(a, t, io);
  if (c == "download") return download(a, t, io);
  if (c == "log") return show_path(run_path(arg) + "/log", "log " + arg, true, t, io);
  if (c == "delete") return remove_run(a, t, io);
  if (c == "health") return show_path("/health", "health", true, t, io);
  if (c == "info") return show_path("/service-info", "info", false, t, io);
  if (c == "schema") return show_path("/schemas/" + url_encode(arg), "schema " + arg, false, t, io);
  if (c.rfind("campaign ", 0) == 0) return run_campaign_command(a, t, io);
  throw UsageError("unknown command '" + c + "'");  // parse_args lets none through
}

int demctl_main(int argc, char** argv) {
  try {
    const Args a = parse_args(std::vector<std::string>(argv + 1, argv + argc), [](const char* n) { return std::getenv(n); });
    if (a.help) {
      std::cout << kHelp;
      return kExitOk;
    }
    if (a.version) {
      std::cout << "demctl " << TUBE_VERSION << "\n";
      return kExitOk;
    }
    const ServerUrl url = parse_server_url(a.server);
    const auto transport = make_http_transport(url, a.token, a.cacert);
    Io io{std::cin, std::cout, std::cerr, static_cast<bool>(::isatty(STDERR_FILENO)),
          [](double s) { std::this_thread::sleep_for(std::chrono::duration<double>(s)); },
          [] { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }};
    return run_command(a, *transport, io);
  } catch (const UsageError& e) {
    std::cerr << "demctl: " << e.what() << "\n(demctl --help lists the commands and options)\n";
    return kExitUsage;
  } catch (const TransportError& e) {
    std::cerr << "demctl: " << e.what() << "\n";
    return kExitServer;
  }
}

}  // namespace tube::client
