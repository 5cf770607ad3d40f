// The child's NDJSON stdout read into the run store (DESIGN.md section 5's
// records): history rows as JSON arrays in the run's column order, events,
// progress, the checkpoint marks that commit what precedes them, the summary and
// the error message. Factored out of the executor so that it can be fuzzed
// (tests/fuzz/fuzz_ingest.cpp): whatever the bytes, it never throws, crashes or
// lets its memory grow without bound:
//   - a line longer than kMaxLine bytes is dropped whole (counted);
//   - a record nesting deeper than kMaxDepth is dropped (its dumps recurse);
//   - at most kMaxColumns history columns are kept (later new keys are dropped,
//     counted): each stored row holds one value per column, so an unbounded
//     column list would make every later row unboundedly long;
//   - a member of the wrong type (a "message" that is an object, a "fraction"
//     that is text, a "step" of 1e300) is read as absent. Before, it threw out of
//     the executor's loop: the run was failed while its child went on unattended
//     (found by fuzz_ingest: {"type":"error","message":{...}}).
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "store.hpp"

namespace tube::server {

class NdjsonIngest {
 public:
  static constexpr std::size_t kMaxLine = 8u << 20;  // bytes
  static constexpr std::size_t kMaxColumns = 4096;
  static constexpr int kMaxDepth = 32;

  // event ("progress", "engine_event") and its JSON data, for the live streams.
  using Publish = std::function<void(const std::string& event, const std::string& data)>;

  // `columns`: the run's stored columns (a resumed run's), `resume`: the first
  // record's step replaces what is stored from that step on.
  NdjsonIngest(std::vector<std::string> columns, bool resume, Publish publish);

  // Bytes of the child's stdout as they come: complete lines go to line();
  // flush(batch) is called whenever the batch must be committed now (a
  // checkpoint record, or batch_rows records).
  void feed(std::string_view bytes, RunBatch& batch, const std::function<void()>& flush);
  // The last, unterminated line at EOF.
  void finish(RunBatch& batch, const std::function<void()>& flush);

  // One record. Returns true when the batch must be committed now.
  bool line(std::string_view text, RunBatch& batch);

  std::size_t batch_rows = 1000;  // records per batch before a commit
  const std::optional<std::string>& summary() const { return summary_; }
  const std::optional<std::string>& error_message() const { return error_; }
  const std::vector<std::string>& columns() const { return cols_; }
  std::uint64_t dropped_lines() const { return dropped_lines_; }
  std::uint64_t dropped_columns() const { return dropped_columns_; }

 private:
  std::vector<std::string> cols_;
  bool resume_;
  Publish publish_;
  bool first_record_ = true;
  std::optional<std::string> summary_, error_;
  std::string buf_;
  bool skipping_ = false;  // inside a line longer than kMaxLine
  std::uint64_t dropped_lines_ = 0, dropped_columns_ = 0;
};

}  // namespace tube::server
