#include "io/ndjson.hpp"

#include <cmath>
#include <stdexcept>

namespace tube {

NdjsonSink::NdjsonSink(std::ostream& out) : out_(out) {}

void NdjsonSink::write(const char* type, const nlohmann::ordered_json& body) {
  if (!body.is_object()) {
    throw std::invalid_argument(std::string("NDJSON ") + type + ": body must be a JSON object");
  }
  if (body.contains("type")) {
    throw std::invalid_argument(std::string("NDJSON ") + type +
                                ": body may not set \"type\" (it is the record's kind)");
  }
  nlohmann::ordered_json line;
  line["type"] = type;
  for (const auto& [key, value] : body.items()) line[key] = value;
  const std::string text =
      line.dump(-1, ' ', false, nlohmann::ordered_json::error_handler_t::replace);

  const std::lock_guard<std::mutex> lock(mutex_);
  out_ << text << '\n';
  out_.flush();
  if (!out_) throw std::runtime_error("NDJSON: cannot write to the output stream");
}

void NdjsonSink::progress(double fraction, long step, double time, double eta_seconds,
                          double steps_per_second, double wall_time_s, const nlohmann::json& constants) {
  nlohmann::ordered_json body;
  body["fraction"] = fraction;
  body["step"] = step;
  body["time"] = time;
  body["eta_seconds"] = eta_seconds;
  body["steps_per_second"] = steps_per_second;
  body["wall_time_s"] = wall_time_s;
  if (constants.is_object() && !constants.empty()) body["constants"] = constants;
  write("progress", body);
}

void NdjsonSink::history(const std::vector<std::string>& names, const std::vector<double>& row) {
  if (names.size() != row.size()) {
    throw std::invalid_argument("NDJSON history: " + std::to_string(names.size()) + " names for " +
                                std::to_string(row.size()) + " values");
  }
  nlohmann::ordered_json body = nlohmann::ordered_json::object();
  for (std::size_t i = 0; i < names.size(); ++i) {
    if (body.contains(names[i])) {
      throw std::invalid_argument("NDJSON history: column '" + names[i] + "' given twice");
    }
    const double v = row[i];
    // Steps are counters and travel as integers; a non-finite step (a bug upstream)
    // still goes out as null like every other non-finite value.
    if (names[i] == "step" && std::isfinite(v)) {
      body[names[i]] = static_cast<long long>(v);
    } else {
      body[names[i]] = v;
    }
  }
  write("history", body);
}

void NdjsonSink::event(const nlohmann::json& body) { write("event", nlohmann::ordered_json(body)); }

void NdjsonSink::checkpoint(long step, double time) {
  write("checkpoint", nlohmann::ordered_json{{"step", step}, {"time", time}});
}

void NdjsonSink::summary(const nlohmann::json& body) {
  write("summary", nlohmann::ordered_json(body));
}

void NdjsonSink::error(const std::string& message, const nlohmann::json& where) {
  nlohmann::ordered_json body;
  body["message"] = message;
  if (!where.is_null()) body["where"] = where;
  write("error", body);
}

}  // namespace tube
