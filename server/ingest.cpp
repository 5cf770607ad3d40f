#include "ingest.hpp"

#include <algorithm>
#include <stdexcept>

#include <nlohmann/json.hpp>

namespace tube::server {

NdjsonIngest::NdjsonIngest(Options opt, Commit commit, Publish publish)
    : opt_(std::move(opt)), commit_(std::move(commit)), publish_(std::move(publish)), cols_(opt_.columns),
      offset_(opt_.start_offset), truncate_pending_(opt_.truncate_at_first_record) {}

void NdjsonIngest::feed(std::string_view bytes) {
  std::size_t start = 0;
  for (;;) {
    const std::size_t nl = bytes.find('\n', start);
    const std::string_view piece = bytes.substr(start, nl == std::string_view::npos ? std::string_view::npos : nl - start);
    if (!skipping_ && partial_.size() + piece.size() > kMaxLine) {
      // Too long to be a record of ours: dropped to its end (its bytes still count
      // in the offset, which partial_ no longer holds).
      offset_ += static_cast<std::int64_t>(partial_.size());
      partial_.clear();
      partial_.shrink_to_fit();
      skipping_ = true;
      ++dropped_lines_;
    }
    if (nl == std::string_view::npos) {
      if (skipping_) offset_ += static_cast<std::int64_t>(piece.size());
      else partial_.append(piece);
      return;
    }
    // Counted before it is handled: a batch holds the records of every line up to
    // and including this one when it is committed with this offset.
    if (skipping_) {
      offset_ += static_cast<std::int64_t>(piece.size() + 1);
      skipping_ = false;
    } else {
      offset_ += static_cast<std::int64_t>(partial_.size() + piece.size() + 1);
      if (partial_.empty()) {
        line(piece);
      } else {
        partial_.append(piece);
        line(partial_);
        partial_.clear();
      }
    }
    start = nl + 1;
    if (batch_.history.size() + batch_.events.size() >= opt_.batch_rows) flush();
  }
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
  skipping_ = false;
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
    // Bounded nesting: the dumps below recurse (a record of ours nests 3 deep).
    j = nlohmann::ordered_json::parse(text, [](int depth, nlohmann::ordered_json::parse_event_t, nlohmann::ordered_json&) {
      if (depth > kMaxDepth) throw std::length_error("nested too deep");
      return true;
    });
  } catch (const std::exception&) {
    return;  // not a record (the engine writes only JSON lines; a killed one may leave half of one)
  }
  if (!j.is_object() || !j.contains("type")) return;
  const std::string type = j["type"].is_string() ? j["type"].get<std::string>() : "";
  j.erase("type");
  const std::int64_t step =
      j.contains("step") && j["step"].is_number_integer() ? j["step"].get<std::int64_t>() : 0;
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
  // Text that is not valid UTF-8 is replaced, not thrown at.
  auto dump = [](const nlohmann::ordered_json& v) { return v.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace); };
  if (type == "progress") {
    const auto f = j.find("fraction");
    batch_.progress = f != j.end() && f->is_number() ? f->get<double>() : 0.0;
    batch_.progress_detail = dump(j);
    publish_("progress", *batch_.progress_detail);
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
    batch_.history.emplace_back(step, std::move(data));
    if (changed) batch_.history_columns = nlohmann::json(cols_).dump();
  } else if (type == "event") {
    const std::string data = dump(j);
    batch_.events.emplace_back(step, data);
    publish_("engine_event", data);
  } else if (type == "checkpoint") {
    // Everything before this line precedes the checkpoint: commit it now, so a
    // kill -9 of the server can only lose records the resumed engine repeats (no
    // gap in the stored history).
    flush();
    if (opt_.on_checkpoint) opt_.on_checkpoint();
  } else if (type == "summary") {
    summary_ = dump(j);
  } else if (type == "error") {
    const auto m = j.find("message");
    error_ = m != j.end() && m->is_string() ? m->get<std::string>() : std::string("the engine reported an error");
    if (j.contains("where") && !j["where"].is_null()) *error_ += " (at " + dump(j["where"]) + ")";
  }
}

}  // namespace tube::server
