// The engine's NDJSON stdout (DESIGN.md section 5) into the run store: one object
// per line, fed in any pieces (a pipe's reads, a growing file's new bytes), turned
// into RunBatch transactions. Whichever launcher started the engine, its output
// goes through here; the tests feed it bytes directly (tests/server/server_ingest_test.cpp).
//
// - history rows become JSON arrays in the run's column order (new columns appended);
//   events and progress are stored and published; the summary and an error record
//   are kept for the executor's verdict.
// - A batch is committed every batch_rows records, when tick() finds batch_seconds
//   passed, at a checkpoint line (everything before it precedes the checkpoint, so
//   a crash can only lose records the resumed engine repeats) and at finish().
// - A resumed engine repeats every record after its checkpoint: the first history
//   or event record of a resumed attempt drops what is stored from its step on.
// - offset() counts the bytes of whole lines consumed; each batch carries it (with
//   the records it holds), so that a restarted server goes on reading a file exactly
//   where the stored rows end.
//
// Whatever the bytes, it never throws, crashes or lets its memory grow without
// bound (tests/fuzz/fuzz_ingest.cpp):
//   - a line longer than kMaxLine bytes is dropped whole (counted);
//   - a record nesting deeper than kMaxDepth is dropped (its dumps recurse);
//   - at most kMaxColumns history columns are kept (later new keys are dropped,
//     counted): each stored row holds one value per column, so an unbounded
//     column list would make every later row unboundedly long;
//   - a member of the wrong type (a "message" that is an object, a "fraction"
//     that is text, a "step" of 1e300) is read as absent. Before, it threw out of
//     the executor's loop (found by fuzz_ingest: {"type":"error","message":{...}}).
#pragma once

#include <chrono>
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
  using Clock = std::chrono::steady_clock;
  struct Options {
    std::vector<std::string> columns;  // the history columns stored so far (a resumed run's)
    // Drop the stored rows and events from the first record's step on (a resumed
    // attempt whose first record has not been stored yet).
    bool truncate_at_first_record = false;
    std::int64_t start_offset = 0;  // bytes of this output consumed before (a re-attached file)
    bool track_offset = false;      // put the offset into every batch (a file that is followed)
    std::size_t batch_rows = 500;
    double batch_seconds = 0.5;
    // Called after a checkpoint line's commit: the records before it are stored
    // (the executor marks that checkpoint as one to resume from).
    std::function<void()> on_checkpoint;
  };
  using Commit = std::function<void(const RunBatch&)>;
  // (event name, JSON text): "progress" and "engine_event", for the EventHub.
  using Publish = std::function<void(const std::string&, const std::string&)>;

  NdjsonIngest(Options opt, Commit commit, Publish publish);

  // Any piece of the stream: whole lines are handled, a partial one waits for its end.
  void feed(std::string_view bytes);
  // Commits when batch_seconds have passed since the last commit.
  void tick(Clock::time_point now = Clock::now());
  // Commits what is pending.
  void flush();
  // The end of the stream: a last line without its newline is taken too, then flush().
  void finish();

  const std::optional<std::string>& summary() const { return summary_; }
  const std::optional<std::string>& error_message() const { return error_; }
  std::int64_t offset() const { return offset_; }
  // History and event records taken since construction.
  std::int64_t records() const { return records_; }
  const std::vector<std::string>& columns() const { return cols_; }
  std::uint64_t dropped_lines() const { return dropped_lines_; }
  std::uint64_t dropped_columns() const { return dropped_columns_; }

 private:
  void line(std::string_view text);

  Options opt_;
  Commit commit_;
  Publish publish_;
  std::vector<std::string> cols_;
  RunBatch batch_;
  std::int64_t batch_records_ = 0;  // in batch_ (for the store's count)
  std::string partial_;
  bool skipping_ = false;  // inside a line longer than kMaxLine (its bytes are counted, not kept)
  std::uint64_t dropped_lines_ = 0, dropped_columns_ = 0;
  std::int64_t offset_ = 0;
  std::int64_t records_ = 0;
  bool truncate_pending_;
  Clock::time_point last_flush_ = Clock::now();
  std::optional<std::string> summary_, error_;
};

}  // namespace tube::server
