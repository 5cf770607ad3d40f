// The NDJSON ingest (server/ingest.hpp) on its own, without processes: the engine's
// lines fed in any pieces into a real run store, the checkpoint line, a resumed
// attempt's repeated records, and a re-attached reader going on from the stored
// offset. The stored rows must be those of one uninterrupted stream, no row lost
// and none twice.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "ids.hpp"
#include "ingest.hpp"
#include "store.hpp"
#include "store_fixture.hpp"

using namespace tube::server;
using nlohmann::json;
using line = nlohmann::ordered_json;  // the engine writes its keys in its own order

namespace {

std::string history(std::int64_t step, double ke) {
  return line({{"type", "history"}, {"step", step}, {"time", step * 1e-3}, {"kinetic_energy", ke}}).dump() + "\n";
}
std::string event(std::int64_t step) {
  return line({{"type", "event"}, {"event", "bond_break"}, {"step", step}, {"cluster", 0}}).dump() + "\n";
}
std::string checkpoint(std::int64_t step) {
  return line({{"type", "checkpoint"}, {"step", step}, {"time", step * 1e-3}}).dump() + "\n";
}
std::string progress(double f) { return line({{"type", "progress"}, {"fraction", f}}).dump() + "\n"; }

// One run in a fresh store, and ingests that commit into it as the executor's do.
struct Fixture : tube::server_test::StoreDir {
  RunRecord run = tube::server_test::make_run("local", "scene");
  std::vector<std::pair<std::string, std::string>> published;
  int commits = 0;
  Fixture() { store.insert_run(run); }
  std::unique_ptr<NdjsonIngest> ingest(bool truncate = false, std::int64_t offset = 0, std::size_t batch_rows = 500,
                                       double batch_seconds = 3600) {
    NdjsonIngest::Options o;
    o.columns = json::parse(store.get_run(run.id)->history_columns).get<std::vector<std::string>>();
    o.truncate_at_first_record = truncate;
    o.start_offset = offset;
    o.track_offset = true;
    o.batch_rows = batch_rows;
    o.batch_seconds = batch_seconds;
    return std::make_unique<NdjsonIngest>(
        o,
        [this](const RunBatch& b) {
          store.apply_batch(run.id, b);
          ++commits;
        },
        [this](const std::string& e, const std::string& d) { published.emplace_back(e, d); });
  }
  std::vector<std::string> rows() {
    std::vector<std::string> out;
    store.for_each_history_row(run.id, [&](const std::string& r) { out.push_back(r); });
    return out;
  }
};

// What an uninterrupted stream stores: the reference of the tests below.
std::vector<std::string> reference_rows(const std::string& stream, std::vector<std::string>* events = nullptr) {
  Fixture f;
  auto in = f.ingest();
  in->feed(stream);
  in->finish();
  if (events) *events = f.store.event_rows(f.run.id);
  return f.rows();
}

}  // namespace

TEST(server_ingest, LinesInAnyPiecesStoreTheSameRows) {
  const std::string stream = progress(0.1) + history(0, 1.5) + event(3) + history(5, 0.25) +
                             line({{"type", "history"}, {"step", 10}, {"time", 0.01}, {"kinetic_energy", 0.125},
                                   {"contacts", 7}})
                                 .dump() +
                             "\n" + progress(1.0) + json({{"type", "summary"}, {"steps", 10}}).dump() + "\n";
  std::vector<std::string> events;
  const auto whole = reference_rows(stream, &events);
  ASSERT_EQ(whole.size(), 3u);
  // Columns in order of appearance; a row stored before a column appeared is
  // shorter (GET /history reads the missing values as null).
  EXPECT_EQ(whole[0], "[0,0.0,1.5]");
  EXPECT_EQ(whole[2], "[10,0.01,0.125,7]");
  ASSERT_EQ(events.size(), 1u);
  EXPECT_EQ(json::parse(events[0])["step"], 3);

  // Byte by byte, and in uneven pieces: the same rows, events, summary and offset.
  for (std::size_t piece : {std::size_t(1), std::size_t(7), std::size_t(100)}) {
    Fixture f;
    auto in = f.ingest();
    for (std::size_t at = 0; at < stream.size(); at += piece) in->feed(std::string_view(stream).substr(at, piece));
    in->finish();
    EXPECT_EQ(f.rows(), whole) << "pieces of " << piece;
    EXPECT_EQ(f.store.event_rows(f.run.id), events);
    ASSERT_TRUE(in->summary());
    EXPECT_EQ(json::parse(*in->summary())["steps"], 10);
    EXPECT_EQ(in->offset(), static_cast<std::int64_t>(stream.size()));
    EXPECT_EQ(in->records(), 4);
    const auto rec = f.store.get_run(f.run.id);
    EXPECT_EQ(rec->progress, 1.0);
    EXPECT_EQ(rec->output_offset, static_cast<std::int64_t>(stream.size()));
    EXPECT_EQ(rec->output_records, 4);
    EXPECT_EQ(json::parse(rec->history_columns), json({"step", "time", "kinetic_energy", "contacts"}));
    // Progress and engine events go to the listeners as they come.
    ASSERT_EQ(f.published.size(), 3u);
    EXPECT_EQ(f.published[0].first, "progress");
    EXPECT_EQ(f.published[1].first, "engine_event");
  }
}

TEST(server_ingest, APartialLineWaitsForItsEnd) {
  Fixture f;
  auto in = f.ingest(false, 0, 1, 3600);  // batch_rows 1: every whole record is committed at once
  const std::string line = history(0, 2.0);
  in->feed(line.substr(0, 10));
  in->flush();
  EXPECT_TRUE(f.rows().empty());
  EXPECT_EQ(in->offset(), 0);
  in->feed(line.substr(10));
  EXPECT_EQ(f.rows().size(), 1u);
  EXPECT_EQ(in->offset(), static_cast<std::int64_t>(line.size()));
  // At the end of the stream a last line without its newline is taken...
  in->feed(history(1, 3.0).substr(0, history(1, 3.0).size() - 1));
  in->finish();
  EXPECT_EQ(f.rows().size(), 2u);
  // ... and half a record (an engine killed mid-write) is dropped.
  auto again = f.ingest();
  again->feed(history(2, 4.0) + "{\"type\":\"history\",\"st");
  again->finish();
  EXPECT_EQ(f.rows().size(), 3u);
  EXPECT_EQ(again->records(), 1);
}

TEST(server_ingest, TheCheckpointLineCommitsWhatPrecedesIt) {
  Fixture f;
  auto in = f.ingest();  // no batch would be due by rows or time
  const std::string before = history(0, 1) + history(1, 1) + event(1) + history(2, 1);
  in->feed(before);
  EXPECT_EQ(f.commits, 0);
  in->feed(checkpoint(3));
  EXPECT_EQ(f.commits, 1);
  EXPECT_EQ(f.rows().size(), 3u);
  EXPECT_EQ(f.store.event_rows(f.run.id).size(), 1u);
  // The stored offset includes the checkpoint line: a re-attached reader starts after it.
  EXPECT_EQ(f.store.get_run(f.run.id)->output_offset, static_cast<std::int64_t>((before + checkpoint(3)).size()));
  EXPECT_EQ(f.store.get_run(f.run.id)->output_records, 4);
  in->feed(history(3, 1));
  EXPECT_EQ(f.rows().size(), 3u);  // pending until the next commit
  in->tick(NdjsonIngest::Clock::now() + std::chrono::hours(2));
  EXPECT_EQ(f.rows().size(), 4u);
}

TEST(server_ingest, AResumedAttemptReplacesTheRepeatedSegment) {
  // The uninterrupted run: rows 0..6, a bond break at step 4.
  const std::string head = history(0, 6) + history(1, 5) + history(2, 4);
  const std::string tail = history(3, 3) + event(4) + history(4, 2) + history(5, 1);
  const std::string end = history(6, 0.5) + json({{"type", "summary"}}).dump() + "\n";
  std::vector<std::string> ref_events;
  const auto ref = reference_rows(head + checkpoint(3) + tail + end, &ref_events);

  Fixture f;
  {
    // Attempt 1: everything up to step 5 is stored (a batch went out after the
    // checkpoint), then the engine is killed without another checkpoint.
    auto a1 = f.ingest();
    a1->feed(head + checkpoint(3) + tail);
    a1->flush();
    ASSERT_EQ(f.rows().size(), 6u);
  }
  {
    // Attempt 2 resumes at the checkpoint (step 3) and repeats steps 3..5 before
    // going on: they replace the stored ones.
    auto a2 = f.ingest(true);
    a2->feed(tail + end);
    a2->finish();
  }
  EXPECT_EQ(f.rows(), ref);
  EXPECT_EQ(f.store.event_rows(f.run.id), ref_events);
}

TEST(server_ingest, AReattachedReaderGoesOnFromTheStoredOffset) {
  // A resumed attempt's file as the server follows it: the first commit falls
  // between an event and the history row of the same step (the engine writes a
  // step's events before its row). A restarted server reads on from the stored
  // offset and must not drop that event as a "repeated" record.
  Fixture f;
  {
    auto a1 = f.ingest();
    a1->feed(history(0, 3) + history(1, 2) + history(2, 1) + checkpoint(3) + event(3) + history(3, 0.5));
    a1->finish();
  }
  const std::string resumed = event(3) + history(3, 0.5) + history(4, 0.25) + json({{"type", "summary"}}).dump() + "\n";
  const std::size_t first = event(3).size();
  std::int64_t stored = 0;
  f.store.set_slurm_job(f.run.id, "2");  // the resumed attempt's job: a new file, from byte 0
  {
    auto a2 = f.ingest(true);
    a2->feed(resumed.substr(0, first));
    a2->flush();  // the event is stored with its offset; then the server is killed
    stored = f.store.get_run(f.run.id)->output_offset;
    ASSERT_EQ(stored, static_cast<std::int64_t>(first));
    a2->feed(resumed.substr(first, 10));  // read, never committed
  }
  const RunRecord rec = *f.store.get_run(f.run.id);
  ASSERT_EQ(rec.output_records, 1);
  {
    // As Executor::adopt builds it: truncate only while nothing of the attempt is stored.
    auto a3 = f.ingest(rec.output_records == 0, rec.output_offset);
    a3->feed(resumed.substr(static_cast<std::size_t>(rec.output_offset)));
    a3->finish();
    EXPECT_EQ(a3->offset(), static_cast<std::int64_t>(resumed.size()));
  }
  std::vector<std::string> ref_events;
  const auto ref = reference_rows(history(0, 3) + history(1, 2) + history(2, 1) + checkpoint(3) + event(3) +
                                      history(3, 0.5) + history(4, 0.25),
                                  &ref_events);
  EXPECT_EQ(f.rows(), ref);
  EXPECT_EQ(f.store.event_rows(f.run.id), ref_events);
}

TEST(server_ingest, ErrorRecordsAndLinesThatAreNotRecords) {
  Fixture f;
  auto in = f.ingest();
  in->feed("dem: not JSON at all\n[1,2,3]\n{\"no_type\":1}\n");
  in->feed(json({{"type", "error"}, {"message", "overlap deeper than 1 x the rounding radius"},
                 {"where", {{"step", 12}}}})
               .dump() +
           "\n");
  in->finish();
  EXPECT_TRUE(f.rows().empty());
  ASSERT_TRUE(in->error_message());
  EXPECT_EQ(*in->error_message(), "overlap deeper than 1 x the rounding radius (at {\"step\":12})");
  EXPECT_FALSE(in->summary());
}

namespace {

// What fuzz_ingest found (issue 17) and what the bounds are for: the ingest never
// throws, crashes or grows without bound. Its batches, as committed, in memory.
struct Batches {
  std::vector<RunBatch> committed;
  std::vector<std::pair<std::string, std::string>> published;
  NdjsonIngest ingest{NdjsonIngest::Options{}, [this](const RunBatch& b) { committed.push_back(b); },
                      [this](const std::string& e, const std::string& d) { published.emplace_back(e, d); }};
};

}  // namespace

TEST(server_ingest, RecordsOfARunLandInTheBatch) {
  Batches f;
  f.ingest.feed("{\"type\":\"progress\",\"fraction\":0.5,\"step\":10,\"constants\":{\"E0\":1.168}}\n"
                "{\"type\":\"history\",\"step\":10,\"time\":1e-6,\"kinetic_energy\":2}\n"
                "{\"type\":\"history\",\"step\":20,\"ti");  // a line cut between two reads
  f.ingest.feed("me\":2e-6,\"kinetic_energy\":1,\"plate_force\":3}\n{\"type\":\"checkpoint\",\"step\":20}\n");
  ASSERT_EQ(f.committed.size(), 1u);  // the checkpoint commits what came before it
  const RunBatch& b = f.committed[0];
  ASSERT_EQ(b.history.size(), 2u);
  EXPECT_EQ(b.history[0].second, "[10,1e-06,2]");
  EXPECT_EQ(b.history[1].second, "[20,2e-06,1,3]");
  EXPECT_EQ(*b.history_columns, R"(["step","time","kinetic_energy","plate_force"])");
  EXPECT_EQ(*b.progress, 0.5);
  ASSERT_EQ(f.published.size(), 1u);
  EXPECT_NE(f.published[0].second.find("\"constants\":{\"E0\":1.168}"), std::string::npos);
  f.ingest.feed("{\"type\":\"summary\",\"peak_force\":1}\n{\"type\":\"error\",\"message\":\"boom\",\"where\":{\"step\":3}}\n");
  EXPECT_EQ(*f.ingest.summary(), "{\"peak_force\":1}");
  EXPECT_EQ(*f.ingest.error_message(), "boom (at {\"step\":3})");
}

// fuzz_ingest's crash (tests/fuzz/corpus/ingest/regression-error-message-object) and
// its kin: members of the wrong type are read as absent.
TEST(server_ingest, MembersOfTheWrongTypeDoNotThrow) {
  Batches f;
  EXPECT_NO_THROW(f.ingest.feed("{\"type\":\"error\",\"message\":{\"step\":12,\"time\":1.2e-6}}\n"));
  EXPECT_EQ(*f.ingest.error_message(), "the engine reported an error");
  EXPECT_NO_THROW(f.ingest.feed("{\"type\":\"progress\",\"fraction\":\"half\"}\n"));
  EXPECT_NO_THROW(f.ingest.feed("{\"type\":\"history\",\"step\":1e300,\"time\":\"x\"}\n"));
  EXPECT_NO_THROW(f.ingest.feed("{\"type\":\"event\",\"step\":-1.5}\n{\"type\":7}\n[1,2]\nnot json\n\n"));
  f.ingest.flush();
  ASSERT_EQ(f.committed.size(), 1u);
  EXPECT_EQ(*f.committed[0].progress, 0.0);
  ASSERT_EQ(f.committed[0].history.size(), 1u);
  EXPECT_EQ(f.committed[0].history[0].first, 0);
  EXPECT_EQ(f.committed[0].history[0].second, "[1e+300,null]");
}

TEST(server_ingest, ItsMemoryIsBounded) {
  Batches f;
  // A line over kMaxLine is dropped whole; the next one is read; its bytes still
  // count in the offset a followed file is read on from.
  const std::string long_line = std::string(NdjsonIngest::kMaxLine + 10, 'x');
  const std::string rest = "yz\n{\"type\":\"summary\",\"ok\":true}\n";
  f.ingest.feed(long_line);
  f.ingest.feed(rest);
  EXPECT_EQ(f.ingest.dropped_lines(), 1u);
  EXPECT_EQ(*f.ingest.summary(), "{\"ok\":true}");
  EXPECT_EQ(f.ingest.offset(), static_cast<std::int64_t>(long_line.size() + rest.size()));
  // Nesting past kMaxDepth: the record is dropped (its dumps would recurse).
  const std::string deep = "{\"type\":\"summary\",\"x\":" + std::string(100000, '[') + std::string(100000, ']') + "}\n";
  EXPECT_NO_THROW(f.ingest.feed(deep));
  EXPECT_EQ(*f.ingest.summary(), "{\"ok\":true}");
  // At most kMaxColumns columns: every later row would carry them all.
  std::string wide = "{\"type\":\"history\",\"step\":1";
  for (std::size_t k = 0; k < NdjsonIngest::kMaxColumns + 100; ++k) wide += ",\"c" + std::to_string(k) + "\":1";
  f.ingest.feed(wide + "}\n");
  EXPECT_EQ(f.ingest.columns().size(), NdjsonIngest::kMaxColumns);
  EXPECT_EQ(f.ingest.dropped_columns(), 101u);  // c4095 .. c4195 (step is a column too)
}
