#include "ingest.hpp"

#include <algorithm>

#include <nlohmann/json.hpp>

namespace tube::server {

NdjsonIngest::NdjsonIngest(Options opt, Commit commit, Publish publish)
    : opt_(std::move(opt)), commit_(std::move(commit)), publish_(std::move(publish)), cols_(opt_.columns),
      offset_(opt_.start_offset), truncate_pending_(opt_.truncate_at_first_record) {}

void NdjsonIngest::feed(std::string_view bytes) {
  std::size_t start = 0;
  for (;;) {
    const std::size_t nl = bytes.find('\n', start);
    if (nl == std::string_view::npos) break;
    const std::string_view piece = bytes.substr(start, nl - start);
    // Counted before it is handled: a batch holds the records of every line up to
    // and including this one when it is committed with this offset.
    offset_ += static_cast<std::int64_t>(partial_.size() + piece.size() + 1);
    if (partial_.empty()) {
      line(piece);
    } else {
      partial_.append(piece);
      line(partial_);
      partial_.clear();
    }
    start = nl + 1;
    if (batch_.history.size() + batch_.events.size() >= opt_.batch_rows) flush();
  }
  partial_.append(bytes.substr(start));
}

void NdjsonIngest::tick(Clock::time_point now) {
  if (now - last_flush_ > std::chrono::duration<double>(opt_.batch_seconds)) flush();
}

void NdjsonIngest::flush() {
  if (!batch_.empty()) {
    if (opt_.track_offset) {
      batch_.output_offset = offset_;
      batch_.output_records = batch_records_;
    }
    commit_(batch_);
  }
  batch_ = RunBatch{};
  batch_records_ = 0;
  last_flush_ = Clock::now();
}

void NdjsonIngest::finish() {
  if (!partial_.empty()) {
    offset_ += static_cast<std::int64_t>(partial_.size());
    line(partial_);
    partial_.clear();
  }
  flush();
}

void NdjsonIngest::line(std::string_view text) {
  if (text.empty()) return;
  nlohmann::ordered_json j;
  try {
    j = nlohmann::ordered_json::parse(text);
  } catch (const std::exception&) {
    return;  // not a record (the engine writes only JSON lines; a killed one may leave half of one)
  }
  if (!j.is_object() || !j.contains("type")) return;
  const std::string type = j["type"].is_string() ? j["type"].get<std::string>() : "";
  j.erase("type");
  const std::int64_t step = j.contains("step") && j["step"].is_number() ? j["step"].get<std::int64_t>() : 0;
  if (type == "history" || type == "event") {
    ++records_;
    ++batch_records_;
    if (truncate_pending_) {
      truncate_pending_ = false;
      // A resumed engine repeats every record after its checkpoint, in the same
      // order and bits: what is stored from its first record's step on is replaced.
      batch_.truncate_from_step = step;
    }
  }
  if (type == "progress") {
    batch_.progress = j.value("fraction", 0.0);
    batch_.progress_detail = j.dump();
    publish_("progress", j.dump());
  } else if (type == "history") {
    bool changed = false;
    for (auto it = j.begin(); it != j.end(); ++it) {
      if (std::find(cols_.begin(), cols_.end(), it.key()) == cols_.end()) {
        cols_.push_back(it.key());
        changed = true;
      }
    }
    std::string data = "[";
    for (std::size_t k = 0; k < cols_.size(); ++k) {
      if (k) data += ',';
      auto it = j.find(cols_[k]);
      data += (it == j.end() || !it->is_number()) ? "null" : it->dump();
    }
    data += ']';
    batch_.history.emplace_back(step, std::move(data));
    if (changed) batch_.history_columns = nlohmann::json(cols_).dump();
  } else if (type == "event") {
    batch_.events.emplace_back(step, j.dump());
    publish_("engine_event", j.dump());
  } else if (type == "checkpoint") {
    // Everything before this line precedes the checkpoint: commit it now, so a
    // kill -9 of the server can only lose records the resumed engine repeats (no
    // gap in the stored history).
    flush();
    if (opt_.on_checkpoint) opt_.on_checkpoint();
  } else if (type == "summary") {
    summary_ = j.dump();
  } else if (type == "error") {
    error_ = j.value("message", std::string("the engine reported an error"));
    if (j.contains("where") && !j["where"].is_null()) *error_ += " (at " + j["where"].dump() + ")";
  }
}

}  // namespace tube::server
