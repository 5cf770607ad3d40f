#include "scene/cli.hpp"

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include <omp.h>

#include "io/ndjson.hpp"
#include "scene/build.hpp"
#include "scene/build_run.hpp"
#include "scene/run.hpp"
#include "spec/parse.hpp"
#include "spec/spec_error.hpp"

namespace tube {

namespace {

constexpr int kExitFailed = 1;
constexpr int kExitUsage = 2;
constexpr int kExitInvalid = 3;

const char* kUsage =
    "usage:\n"
    "  dem run SPEC.json --out DIR [--threads N] [--run-id ID] [--parallel-min N] [--profile]\n"
    "          [--checkpoint-every SECONDS (default 600, 0 = none)] [--resume [--resume-any-engine]]\n"
    "          [--runs-dir DIR (an oedometer's sample {\"run\": ID} is DIR/ID/result.h5)]\n"
    "  dem inspect SPEC.json --out DIR   (what carries the load of DIR/checkpoint: one NDJSON\n"
    "          record of its active contacts, overlaps, sub-element contacts per pair, walls and\n"
    "          bonds; reads the checkpoint, writes nothing)\n"
    "  dem validate SPEC.json\n"
    "  dem version\n"
    "SPEC.json may be '-' for standard input.\n";

int usage(const std::string& why) {
  std::cerr << "dem: " << why << "\n" << kUsage;
  return kExitUsage;
}

bool read_text(const std::string& path, std::string* text) {
  if (path != "-" && std::filesystem::is_directory(path)) return false;
  if (path == "-") {
    std::ostringstream os;
    os << std::cin.rdbuf();
    *text = os.str();
    return true;
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) return false;
  std::ostringstream os;
  os << in.rdbuf();
  *text = os.str();
  return static_cast<bool>(in) || in.eof();
}

int report_invalid(const SpecError& e, const std::string& path) {
  std::cerr << "dem: " << path << " is not a valid run spec"
            << (e.syntax() ? " (not JSON)" : "") << ":\n";
  for (const SpecIssue& i : e.issues())
    std::cerr << "  " << (i.pointer.empty() ? "(document)" : i.pointer) << ": " << i.message << "\n";
  nlohmann::json errors = nlohmann::json::array();
  for (const SpecIssue& i : e.issues()) errors.push_back({{"pointer", i.pointer}, {"message", i.message}});
  std::cout << nlohmann::json{{"valid", false}, {"syntax_error", e.syntax()}, {"errors", errors}}.dump()
            << "\n";
  return kExitInvalid;
}

}  // namespace

int dem_main(int argc, char** argv) {
  std::vector<std::string> args(argv + 1, argv + argc);
  if (args.empty()) return usage("missing command");
  const std::string cmd = args[0];
  if (cmd == "version" || cmd == "--version") {
    std::cout << engine_version() << "\n";
    return 0;
  }
  if (cmd == "help" || cmd == "--help" || cmd == "-h") {
    std::cout << kUsage;
    return 0;
  }
  if (cmd != "run" && cmd != "validate" && cmd != "inspect") return usage("unknown command '" + cmd + "'");

  // run and inspect work in a run folder (--out); inspect reads its checkpoint.
  const bool in_run_folder = cmd == "run" || cmd == "inspect";
  std::string spec_path, out_dir, run_id = "local", runs_dir;
  int threads = 0, parallel_min = 0;
  bool resume = false, resume_any_engine = false, profile = false;
  double checkpoint_every = 600;
  for (size_t k = 1; k < args.size(); ++k) {
    const std::string& a = args[k];
    auto value = [&](const char* name) -> const std::string* {
      if (k + 1 >= args.size()) return nullptr;
      (void)name;
      return &args[++k];
    };
    if (a == "--out" && in_run_folder) {
      const std::string* v = value("--out");
      if (!v) return usage("--out needs a directory");
      out_dir = *v;
    } else if (a == "--threads" && cmd == "run") {
      const std::string* v = value("--threads");
      if (!v) return usage("--threads needs a number");
      char* end = nullptr;
      const long t = std::strtol(v->c_str(), &end, 10);
      if (v->empty() || *end != '\0' || t < 1 || t > 256)
        return usage("--threads must be a whole number from 1 to 256");
      threads = static_cast<int>(t);
    } else if (a == "--parallel-min" && cmd == "run") {
      const std::string* v = value("--parallel-min");
      if (!v) return usage("--parallel-min needs a number");
      char* end = nullptr;
      const long t = std::strtol(v->c_str(), &end, 10);
      if (v->empty() || *end != '\0' || t < 1 || t > 1000000000)
        return usage("--parallel-min must be a whole number from 1 to 1000000000");
      parallel_min = static_cast<int>(t);
    } else if (a == "--resume" && cmd == "run") {
      resume = true;
    } else if (a == "--profile" && cmd == "run") {
      profile = true;
    } else if (a == "--resume-any-engine" && cmd == "run") {
      resume_any_engine = true;
    } else if (a == "--checkpoint-every" && cmd == "run") {
      const std::string* v = value("--checkpoint-every");
      if (!v) return usage("--checkpoint-every needs a number of seconds");
      char* end = nullptr;
      const double t = std::strtod(v->c_str(), &end);
      if (v->empty() || *end != '\0' || !(t >= 0) || !std::isfinite(t))
        return usage("--checkpoint-every must be a number of seconds >= 0 (0 = no checkpoints)");
      checkpoint_every = t;
    } else if (a == "--runs-dir" && in_run_folder) {
      const std::string* v = value("--runs-dir");
      if (!v) return usage("--runs-dir needs a directory");
      runs_dir = *v;
    } else if (a == "--run-id" && cmd == "run") {
      const std::string* v = value("--run-id");
      if (!v) return usage("--run-id needs a value");
      run_id = *v;
    } else if (!a.empty() && a[0] == '-' && a != "-") {
      return usage("unknown option '" + a + "' for '" + cmd + "'");
    } else if (spec_path.empty()) {
      spec_path = a;
    } else {
      return usage("unexpected argument '" + a + "'");
    }
  }
  if (spec_path.empty()) return usage("missing SPEC.json");
  if (resume_any_engine && !resume) return usage("--resume-any-engine goes with --resume");
  if (in_run_folder && out_dir.empty()) return usage("missing --out DIR");

  std::string text;
  if (!read_text(spec_path, &text)) {
    std::cerr << "dem: cannot read " << spec_path << "\n";
    return kExitUsage;
  }
  RunSpec spec;
  try {
    spec = parse_spec(text);
  } catch (const SpecError& e) {
    return report_invalid(e, spec_path);
  }

  // The job service names a deposition by its run id (it is what the user wrote, and
  // what result.h5 keeps as the spec); the file is found in its run folders.
  if (spec.kind == RunKind::oedometer && spec.oedometer.source == OedometerSpec::Source::run && !runs_dir.empty()) {
    const std::string& id = spec.oedometer.sample_run;
    const bool plain = !id.empty() && id.size() <= 128 && id.find_first_not_of(
        "0123456789abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ_-") == std::string::npos;
    if (!plain)
      return report_invalid(SpecError(std::vector<SpecIssue>{
                                {"/oedometer/sample/run", "'" + id + "' is not a run id (letters, digits, _ and -)"}}),
                            spec_path);
    spec.oedometer.sample_file = (std::filesystem::path(runs_dir) / id / "result.h5").string();
  }

  if (cmd == "validate") {
    try {
      // Build what is cheap to build (not an inline deposition: that is a run).
      if (cheap_to_build(spec)) {
        std::ostringstream quiet;
        const BuiltScene scene = std::move(build_run(spec, quiet).scene);
        std::cerr << "dem: valid; " << scene.world->body_count() << " bodies, time step "
                  << (spec.time.adaptive ? "adaptive (the fixed bound for any contacts: " : "")
                  << scene.world->params().dt << " s"
                  << (spec.time.adaptive ? ")" : scene.dt_from_estimate ? " (default)" : "")
                  << ", stability estimate " << scene.dt_critical << " s\n";
      }
    } catch (const SpecError& e) {
      return report_invalid(e, spec_path);
    }
    std::cout << spec.resolved.dump(2) << "\n";
    return 0;
  }

  if (threads == 0 && spec.threads > 0) threads = spec.threads;
  if (threads > 0) omp_set_num_threads(threads);
  RunOptions opt;
  opt.out_dir = out_dir;
  opt.run_id = run_id;
  opt.parallel_min = parallel_min;
  opt.profile = profile;
  opt.resume = resume || cmd == "inspect";
  opt.resume_any_engine = resume_any_engine;
  opt.inspect = cmd == "inspect";
  opt.checkpoint_every_s = checkpoint_every;
  try {
    run_spec(spec, opt);
  } catch (const SpecError& e) {
    return report_invalid(e, spec_path);
  } catch (const RunInterrupted& e) {
    // Already on stdout as an error line; the exit status of a process the
    // signal killed, so a supervisor sees the same either way.
    std::cerr << "dem: " << e.what() << "\n";
    return 128 + e.signal();
  } catch (const RunFailed& e) {
    // The run driver has already written its {"type":"error"} line.
    std::cerr << "dem: run failed: " << e.what() << "\n";
    return kExitFailed;
  } catch (const std::exception& e) {
    // Anything else (I/O, ...): the reader of stdout must learn why too.
    NdjsonSink(std::cout).error(e.what());
    std::cerr << "dem: run failed: " << e.what() << "\n";
    return kExitFailed;
  }
  return 0;
}

}  // namespace tube
