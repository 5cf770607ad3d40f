// Run drivers: step a built scene to the end, feed the observers, write the
// sinks (NDJSON live on a stream, result.h5 complete at the end).
#pragma once

#include <iostream>
#include <stdexcept>
#include <string>

#include <nlohmann/json.hpp>

#include "spec/spec.hpp"

namespace tube {

struct RunOptions {
  std::string out_dir;          // result.h5 goes here (created if missing)
  std::string run_id = "local";
  std::ostream* ndjson = &std::cout;  // one JSON object per line
  std::ostream* log = &std::cerr;     // human messages
  double progress_interval_s = 1.0;   // wall-clock seconds between progress lines
  // Loops over fewer items run on one thread (WorldSettings::parallel_min);
  // 0 = the engine's default. Results never depend on it.
  int parallel_min = 0;
  // Checkpoints: every this many wall-clock seconds the run writes
  // out_dir/checkpoint (atomically); 0 = never. resume: continue from it.
  double checkpoint_every_s = 600;
  bool resume = false;
  // resume_any_engine: resume a checkpoint written by another engine build (an
  // upgrade in the middle of a long run). The state format and the scene must
  // still match; the results are then not the bits of an uninterrupted run of
  // either build (round-off differs between builds, and a granular sample
  // amplifies it), which the log says.
  bool resume_any_engine = false;
  // inspect (`dem inspect`): load out_dir/checkpoint (as resume, accepting another
  // engine's checkpoint and resolved spec), print one "contact_load" record of
  // what carries the saved state's load (scene/contact_load.hpp), and return it:
  // no step is taken and nothing in out_dir is written.
  bool inspect = false;
  // profile (--profile): time the step's phases (World::profile) and print, on
  // the log when the run ends or is stopped, the microseconds per step of each
  // (this process's steps only). Results never depend on it.
  bool profile = false;
};

// A run that could not finish: the physics went wrong (non-finite values,
// excessive overlaps, lost contacts) or a file could not be written. The
// message says where and when.
class RunFailed : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// A run stopped by SIGTERM or SIGINT: it wrote a checkpoint at the top of its
// next iteration (when checkpoints are on) and stopped; `--resume` continues it
// bit-identically. signal() is the signal's number.
class RunInterrupted : public std::runtime_error {
 public:
  RunInterrupted(const std::string& what, int signal) : std::runtime_error(what), signal_(signal) {}
  int signal() const { return signal_; }

 private:
  int signal_;
};

// Runs a validated spec to completion and returns its summary. Throws SpecError
// for semantic errors found while building, RunFailed when the run fails,
// RunInterrupted when SIGTERM or SIGINT stopped it.
nlohmann::json run_spec(const RunSpec& spec, const RunOptions& options);

// Engine version string ("0.1.0 (git abc1234)").
std::string engine_version();

}  // namespace tube
