#include "args.hpp"

#include <algorithm>
#include <array>
#include <cctype>
#include <string>

namespace tube::client {

const char* const kHelp =
    "usage: demctl [--server URL] [--token T] [--cacert FILE] [--retry-for S] COMMAND [ARGS]\n"
    "\n"
    "The client of the tube-dem job service (dem-server).\n"
    "\n"
    "commands:\n"
    "  submit FILE [--wait]      submit a run spec (FILE or - for stdin); prints the run id.\n"
    "                            --wait: follow the run (progress bar on stderr) to its end\n"
    "  list [--state S] [--kind K] [--limit N] [--page-token T] [--json]\n"
    "                            runs, newest first: id, kind, state, progress, created\n"
    "  show ID                   the run as JSON (state, progress, timestamps, spec, summary, error)\n"
    "  watch ID                  follow a run's events (progress and state lines) to its end\n"
    "  cancel ID                 cancel a queued or running run\n"
    "  history ID [--csv] [--columns a,b,...]\n"
    "                            the run's history rows (JSON, or CSV with --csv)\n"
    "  download ID [-o FILE] [--xdmf]\n"
    "                            the run's result.h5 (default FILE: ID.h5; written atomically);\n"
    "                            --xdmf: also its result.xdmf beside it (FILE with .xdmf, for ParaView)\n"
    "  log ID                    the run's log (the engine's stderr)\n"
    "  delete ID                 delete a finished run and its files\n"
    "  health                    is the server up\n"
    "  info                      the server's /service-info (version, kinds, limits, counts)\n"
    "  schema KIND               the JSON Schema of a run kind\n"
    "\n"
    "options:\n"
    "  --server URL   the server (default: $TUBE_SERVER, else http://127.0.0.1:8080)\n"
    "  --token T      sent as 'Authorization: Bearer T' (default: $TUBE_TOKEN)\n"
    "  --cacert FILE  an https server's certificate or its CA, PEM (default: $TUBE_CACERT,\n"
    "                 else the system's certificate authorities)\n"
    "  --retry-for S  watch, submit --wait: how long to keep trying while the server is away\n"
    "                 (a restart), with growing pauses up to 10 s, before exit 7\n"
    "                 (default: $TUBE_RETRY_FOR, else 300 seconds)\n"
    "  -h, --help     this text;  --version  demctl's version\n"
    "\n"
    "A FILE that is not valid JSON is reported here, with its name and position, and not sent\n"
    "(exit 3); a JSON spec the server refuses comes back with each error's JSON pointer.\n"
    "\n"
    "exit codes:\n"
    "  0  success (submit --wait, watch: the run succeeded)\n"
    "  1  the run failed or was canceled (submit --wait, watch)\n"
    "  2  usage error (bad command line, unreadable FILE)\n"
    "  3  invalid spec or request: FILE not JSON (checked here), or refused by the server\n"
    "     (400, 413, 415, 422; e.g. an unknown --kind or history column)\n"
    "  4  not found (404: no such run, or no result file yet)\n"
    "  5  not authorised (401, 403: missing or wrong token)\n"
    "  6  conflict or limit (409: e.g. cancel of a finished run; 429: too many runs;\n"
    "     507: your runs' files fill your disk quota)\n"
    "  7  server unreachable, or any other HTTP error (5xx, unexpected answer)\n";

namespace {

struct CommandSpec {
  const char* name;
  int positional;                        // exactly this many
  std::vector<std::string> with_value;   // options that take a value
  std::vector<std::string> without;      // flags
};

const std::array<CommandSpec, 13>& commands() {
  static const std::array<CommandSpec, 13> table{{
      {"submit", 1, {}, {"--wait"}},
      {"list", 0, {"--state", "--kind", "--limit", "--page-token"}, {"--json"}},
      {"show", 1, {}, {}},
      {"watch", 1, {}, {}},
      {"cancel", 1, {}, {}},
      {"history", 1, {"--columns"}, {"--csv"}},
      {"download", 1, {"--output"}, {"--xdmf"}},
      {"log", 1, {}, {}},
      {"delete", 1, {}, {}},
      {"health", 0, {}, {}},
      {"info", 0, {}, {}},
      {"schema", 1, {}, {}},
      {"help", 0, {}, {}},
  }};
  return table;
}

const char* positional_name(const std::string& command) {
  if (command == "submit") return "FILE";
  if (command == "schema") return "KIND";
  return "ID";
}

bool contains(const std::vector<std::string>& v, const std::string& s) {
  return std::find(v.begin(), v.end(), s) != v.end();
}

}  // namespace

std::optional<std::string> Args::value(const std::string& name) const {
  const auto it = values.find(name);
  if (it == values.end()) return std::nullopt;
  return it->second;
}

bool is_run_state(const std::string& s) {
  return s == "queued" || s == "running" || is_final_state(s);
}

bool is_final_state(const std::string& s) { return s == "succeeded" || s == "failed" || s == "canceled"; }

Args parse_args(const std::vector<std::string>& argv, const Getenv& getenv) {
  Args a;
  // Global options may come anywhere, so collect them first and the rest in order.
  std::vector<std::pair<std::string, std::optional<std::string>>> options;  // name, value if given with '='
  std::vector<std::string> words;
  std::optional<std::string> server, token, retry_for, cacert;
  bool only_positional = false;
  for (size_t i = 0; i < argv.size(); ++i) {
    const std::string& w = argv[i];
    if (only_positional || w == "-" || w.size() < 2 || w[0] != '-') {
      words.push_back(w);
      continue;
    }
    if (w == "--") {
      only_positional = true;
      continue;
    }
    std::string name = w;
    std::optional<std::string> inline_value;
    if (const auto eq = w.find('='); eq != std::string::npos && w.rfind("--", 0) == 0) {
      name = w.substr(0, eq);
      inline_value = w.substr(eq + 1);
    }
    if (name == "-o") name = "--output";
    if (name == "-h") name = "--help";
    auto take_value = [&]() -> std::string {
      if (inline_value) return *inline_value;
      if (i + 1 >= argv.size()) throw UsageError(name + " needs a value");
      return argv[++i];
    };
    if (name == "--server") {
      server = take_value();
    } else if (name == "--token") {
      token = take_value();
    } else if (name == "--cacert") {
      cacert = take_value();
    } else if (name == "--retry-for") {
      retry_for = take_value();
    } else if (name == "--help") {
      a.help = true;
    } else if (name == "--version") {
      a.version = true;
    } else {
      // A command option: whether it takes a value depends on the command, known once
      // all words are read; every command option that takes a value is listed here.
      static const std::vector<std::string> valued = {"--state", "--kind", "--limit", "--page-token", "--columns",
                                                      "--output"};
      if (contains(valued, name)) {
        options.emplace_back(name, take_value());
      } else {
        if (inline_value) throw UsageError(name + " takes no value");
        options.emplace_back(name, std::nullopt);
      }
    }
  }

  const char* env_server = getenv("TUBE_SERVER");
  const char* env_token = getenv("TUBE_TOKEN");
  a.server = server ? *server : (env_server && *env_server ? env_server : "http://127.0.0.1:8080");
  a.token = token ? *token : (env_token ? env_token : "");
  const char* env_cacert = getenv("TUBE_CACERT");
  a.cacert = cacert ? *cacert : (env_cacert ? env_cacert : "");
  const char* env_retry = getenv("TUBE_RETRY_FOR");
  if (retry_for || (env_retry && *env_retry)) {
    const std::string v = retry_for ? *retry_for : env_retry;
    const std::string from = retry_for ? "--retry-for" : "TUBE_RETRY_FOR";
    std::size_t used = 0;
    double s = -1;
    try {
      s = std::stod(v, &used);
    } catch (...) {
      used = 0;
    }
    if (used != v.size() || !(s >= 0) || s > 1e7)
      throw UsageError(from + " must be a number of seconds >= 0 (got '" + v + "')");
    a.retry_for = s;
  }

  if (words.empty()) {
    if (a.help || a.version) return a;
    throw UsageError("missing command");
  }
  a.command = words.front();
  if (a.command == "help") {
    a.help = true;
    a.command.clear();
    return a;
  }
  const auto& table = commands();
  const auto spec = std::find_if(table.begin(), table.end(), [&](const CommandSpec& c) { return a.command == c.name; });
  if (spec == table.end()) throw UsageError("unknown command '" + a.command + "'");
  a.positional.assign(words.begin() + 1, words.end());

  for (const auto& [name, val] : options) {
    if (contains(spec->with_value, name)) {
      a.values[name] = *val;
    } else if (contains(spec->without, name)) {
      a.flags.insert(name);
    } else {
      throw UsageError("'" + a.command + "' takes no option " + name);
    }
  }
  if (a.help) return a;  // `demctl submit --help`: the help, whatever else is missing

  const auto n = static_cast<int>(a.positional.size());
  if (n < spec->positional) throw UsageError("'" + a.command + "' needs " + positional_name(a.command));
  if (n > spec->positional) throw UsageError("unexpected argument '" + a.positional[spec->positional] + "'");
  for (const auto& p : a.positional)
    if (p.empty()) throw UsageError(std::string("empty ") + positional_name(a.command));

  if (const auto s = a.value("--state"); s && !is_run_state(*s))
    throw UsageError("--state must be queued, running, succeeded, failed or canceled (got '" + *s + "')");
  if (const auto l = a.value("--limit")) {
    const bool digits = !l->empty() && l->size() <= 6 &&
                        std::all_of(l->begin(), l->end(), [](char c) { return std::isdigit(static_cast<unsigned char>(c)); });
    if (!digits || std::stoi(*l) < 1) throw UsageError("--limit must be a positive integer (got '" + *l + "')");
  }
  if (const auto o = a.value("--output"); o && o->empty()) throw UsageError("--output needs a file name");
  return a;
}

}  // namespace tube::client
