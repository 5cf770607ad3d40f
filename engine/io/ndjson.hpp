// NDJSON sink: the live record of a run on stdout (DESIGN.md section 5). Each call
// writes exactly one compact JSON object on one line and flushes, so the server
// reading the child's stdout sees every record as soon as it is made:
//
//   {"type":"progress","fraction":0.25,"step":1000,"time":0.01,"eta_seconds":30.0,
//    "steps_per_second":3300.0,"wall_time_s":12.5[,"constants":{"E0":1.168,...}]}
//   {"type":"history","step":1000,"time":0.01,"kinetic_energy":...,...}
//   {"type":"event",...}        {"type":"summary",...}
//   {"type":"error","message":"...","where":{...}}
//
// "type" comes first and the other keys keep the order given (history columns in
// column order). Non-finite numbers (NaN, +-inf) are written as null, since JSON has
// no spelling for them: an unknown ETA or a diverged energy arrives as null, never as
// a line the reader cannot parse. Invalid UTF-8 in strings is replaced by U+FFFD.
//
// Observers compute the values; this class only formats and writes them. Calls are
// serialised by a mutex, so lines from different threads never interleave.
#pragma once

#include <mutex>
#include <nlohmann/json.hpp>
#include <ostream>
#include <string>
#include <vector>

namespace tube {

class NdjsonSink {
 public:
  explicit NdjsonSink(std::ostream& out);

  // fraction in [0, 1]; eta_seconds NaN when not yet known (written as null);
  // wall_time_s: the run's wall time so far, earlier segments of a resumed run
  // included (the same sum as the summary's wall_time_s). `constants`, when a
  // non-empty object, is written as "constants": what the run fixed at its start
  // and a reader needs while it runs (an oedometer's h0, e0, E0).
  void progress(double fraction, long step, double time, double eta_seconds,
                double steps_per_second, double wall_time_s,
                const nlohmann::json& constants = nullptr);
  // One history row: names[i] -> row[i]. The column "step" is written as an integer
  // (it is a counter; 1000 rather than 1000.0); the others as numbers. Throws
  // std::invalid_argument if the lengths differ, a name repeats or is "type".
  void history(const std::vector<std::string>& names, const std::vector<double>& row);
  // `body` must be a JSON object without a "type" key (name the event kind with
  // another key, e.g. {"event":"bond_break",...}); throws std::invalid_argument.
  void event(const nlohmann::json& body);
  void summary(const nlohmann::json& body);
  // {"type":"checkpoint","step":...,"time":...}: a checkpoint holding the state at
  // this step is on disk; a resumed run repeats every record from this step on,
  // so a reader can commit what came before (the job service does).
  void checkpoint(long step, double time);
  // {"type":"error","message":...} plus "where" when it is not null.
  void error(const std::string& message, const nlohmann::json& where = nullptr);

 private:
  // Writes {"type": type, ...body}, one line, flushed. Throws std::runtime_error when
  // the stream fails (e.g. the reader has gone away).
  // ordered_json keeps "type" first and the caller's key order after it (history
  // columns); nlohmann::json objects would sort the keys.
  void write(const char* type, const nlohmann::ordered_json& body);

  std::ostream& out_;
  std::mutex mutex_;
};

}  // namespace tube
