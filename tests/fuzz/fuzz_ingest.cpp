// libFuzzer: a child's stdout (any bytes) through NdjsonIngest (server/ingest.hpp)
// into a real SQLite run store, as the executor does: lines split at any chunk
// boundary, batches committed when the ingest says so and at the end. The first
// byte chooses a resumed or a fresh run and where the stream is cut in two reads.
#include <unistd.h>

#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>
#include <string_view>

#include "ingest.hpp"
#include "store.hpp"

namespace {

using tube::server::NdjsonIngest;
using tube::server::RunBatch;
using tube::server::RunRecord;
using tube::server::Store;

Store* g_store = nullptr;
const std::string kRun = "0123456789abcdef0123456789abcdef";

void init() {
  const char* base = std::getenv("TMPDIR");
  std::filesystem::path dir = std::filesystem::path(base ? base : "/tmp") / ("tube-fuzz-ingest-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  g_store = new Store((dir / "server.db").string());
  RunRecord r;
  r.id = kRun;
  r.owner = "fuzz";
  r.kind = "radial";
  r.spec = "{}";
  r.engine_spec = "{}";
  r.created_at = "2026-01-01T00:00:00Z";
  g_store->insert_run(r);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (!g_store) init();
  if (size == 0) return 0;
  const bool resume = data[0] & 1;
  std::string_view bytes(reinterpret_cast<const char*>(data) + 1, size - 1);
  NdjsonIngest::Options o;
  o.truncate_at_first_record = resume;
  o.track_offset = true;  // as a followed file (Slurm): the offset goes into each batch
  o.batch_rows = 64;
  NdjsonIngest ingest(
      std::move(o), [](const RunBatch& b) { g_store->apply_batch(kRun, b); },
      [](const std::string&, const std::string&) {});
  const std::size_t cut = bytes.empty() ? 0 : (data[0] >> 1) % (bytes.size() + 1);
  ingest.feed(bytes.substr(0, cut));
  ingest.feed(bytes.substr(cut));
  ingest.finish();
  // Every byte is accounted for in the offset (whole lines, dropped ones too, and the
  // last line without its newline).
  if (ingest.offset() != static_cast<std::int64_t>(bytes.size())) std::abort();
  // What GET /runs/{id}/history reads back: every stored row parses as an array.
  g_store->for_each_history_row(kRun, [](const std::string& row) {
    if (row.empty() || row.front() != '[' || row.back() != ']') std::abort();
  });
  g_store->reset_outputs(kRun);
  return 0;
}
