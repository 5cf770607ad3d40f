#include "ingest.hpp"

#include <algorithm>
#include <stdexcept>

#include <nlohmann/json.hpp>

namespace tube::server {

NdjsonIngest::NdjsonIngest(std::vector<std::string> columns, bool resume, Publish publish)
    : cols_(std::move(columns)), resume_(resume), publish_(std::move(publish)) {}

bool NdjsonIngest::line(std::string_view text, RunBatch& batch) {
  if (text.empty()) return false;
  nlohmann::ordered_json j;
  try {
    // Bounded nesting: the dumps below recurse (a record of ours nests 3 deep).
    j = nlohmann::ordered_json::parse(text, [](int depth, nlohmann::ordered_json::parse_event_t, nlohmann::ordered_json&) {
      if (depth > kMaxDepth) throw std::length_error("nested too deep");
      return true;
    });
  } catch (const std::exception&) {
    return false;  // not a record (the engine writes only JSON lines; be lenient)
  }
  if (!j.is_object() || !j.contains("type")) return false;
  const std::string type = j["type"].is_string() ? j["type"].get<std::string>() : "";
  j.erase("type");
  const std::int64_t step =
      j.contains("step") && j["step"].is_number_integer() ? j["step"].get<std::int64_t>() : 0;
  if ((type == "history" || type == "event") && first_record_) {
    first_record_ = false;
    // A resumed child repeats every record after its checkpoint, in the same order
    // and bits: what is stored from its first record's step on is replaced.
    if (resume_) batch.truncate_from_step = step;
  }
  if (type == "progress") {
    const auto f = j.find("fraction");
    batch.progress = f != j.end() && f->is_number() ? f->get<double>() : 0.0;
    batch.progress_detail = j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
    publish_("progress", *batch.progress_detail);
  } else if (type == "history") {
    bool changed = false;
    for (auto it = j.begin(); it != j.end(); ++it) {
      if (std::find(cols_.begin(), cols_.end(), it.key()) != cols_.end()) continue;
      if (cols_.size() >= kMaxColumns) {
        ++dropped_columns_;
        continue;
      }
      cols_.push_back(it.key());
      changed = true;
    }
    std::string data = "[";
    for (std::size_t k = 0; k < cols_.size(); ++k) {
      if (k) data += ',';
      auto it = j.find(cols_[k]);
      data += (it == j.end() || !it->is_number()) ? "null" : it->dump();
    }
    data += ']';
    batch.history.emplace_back(step, std::move(data));
    if (changed) batch.history_columns = nlohmann::json(cols_).dump();
  } else if (type == "event") {
    const std::string data = j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
    batch.events.emplace_back(step, data);
    publish_("engine_event", data);
  } else if (type == "checkpoint") {
    // Everything before this line precedes the checkpoint: commit it now, so a
    // kill -9 of the server can only lose records the resumed child repeats (no
    // gap in the stored history).
    return true;
  } else if (type == "summary") {
    summary_ = j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  } else if (type == "error") {
    const auto m = j.find("message");
    error_ = m != j.end() && m->is_string() ? m->get<std::string>() : std::string("the engine reported an error");
    if (j.contains("where") && !j["where"].is_null())
      *error_ += " (at " + j["where"].dump(-1, ' ', false, nlohmann::json::error_handler_t::replace) + ")";
  }
  return batch.history.size() + batch.events.size() >= batch_rows;
}

void NdjsonIngest::feed(std::string_view bytes, RunBatch& batch, const std::function<void()>& flush) {
  while (!bytes.empty()) {
    const std::size_t nl = bytes.find('\n');
    const std::string_view part = bytes.substr(0, nl);
    if (!skipping_) {
      if (buf_.size() + part.size() > kMaxLine) {
        // Too long to be a record of ours: drop it to its end.
        buf_.clear();
        buf_.shrink_to_fit();
        skipping_ = true;
        ++dropped_lines_;
      } else {
        buf_.append(part);
      }
    }
    if (nl == std::string_view::npos) return;
    if (!skipping_ && line(buf_, batch)) flush();
    buf_.clear();
    skipping_ = false;
    bytes.remove_prefix(nl + 1);
  }
}

void NdjsonIngest::finish(RunBatch& batch, const std::function<void()>& flush) {
  if (!skipping_ && !buf_.empty() && line(buf_, batch)) flush();
  buf_.clear();
  skipping_ = false;
}

}  // namespace tube::server
