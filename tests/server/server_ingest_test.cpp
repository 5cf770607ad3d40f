// The executor's reading of a child's NDJSON (server/ingest.hpp): records as the
// engine writes them land in the batch, and what fuzz_ingest found (issue 17) or
// what the bounds are for does not throw, crash or grow without bound. Before the
// fix, a record with a member of the wrong type threw out of the executor's loop
// (the run was failed while its child went on unattended).
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "ingest.hpp"

namespace tube::server {
namespace {

struct Fixture {
  std::vector<std::pair<std::string, std::string>> published;
  NdjsonIngest ingest{{}, false, [this](const std::string& e, const std::string& d) { published.emplace_back(e, d); }};
  RunBatch batch;
  int flushes = 0;
  void feed(const std::string& bytes) {
    ingest.feed(bytes, batch, [this] { ++flushes; });
  }
};

TEST(server_ingest, RecordsOfARunLandInTheBatch) {
  Fixture f;
  f.feed("{\"type\":\"progress\",\"fraction\":0.5,\"step\":10,\"constants\":{\"E0\":1.168}}\n"
         "{\"type\":\"history\",\"step\":10,\"time\":1e-6,\"kinetic_energy\":2}\n"
         "{\"type\":\"history\",\"step\":20,\"ti");  // a line cut between two reads
  f.feed("me\":2e-6,\"kinetic_energy\":1,\"plate_force\":3}\n{\"type\":\"checkpoint\",\"step\":20}\n");
  EXPECT_EQ(f.flushes, 1);  // the checkpoint commits what came before it
  ASSERT_EQ(f.batch.history.size(), 2u);
  EXPECT_EQ(f.batch.history[0].second, "[10,1e-06,2]");
  EXPECT_EQ(f.batch.history[1].second, "[20,2e-06,1,3]");
  EXPECT_EQ(*f.batch.history_columns, R"(["step","time","kinetic_energy","plate_force"])");
  EXPECT_EQ(*f.batch.progress, 0.5);
  ASSERT_EQ(f.published.size(), 1u);
  EXPECT_NE(f.published[0].second.find("\"constants\":{\"E0\":1.168}"), std::string::npos);
  f.feed("{\"type\":\"summary\",\"peak_force\":1}\n{\"type\":\"error\",\"message\":\"boom\",\"where\":{\"step\":3}}\n");
  EXPECT_EQ(*f.ingest.summary(), "{\"peak_force\":1}");
  EXPECT_EQ(*f.ingest.error_message(), "boom (at {\"step\":3})");
}

// fuzz_ingest's crash (tests/fuzz/corpus/ingest/regression-error-message-object) and
// its kin: members of the wrong type are read as absent.
TEST(server_ingest, MembersOfTheWrongTypeDoNotThrow) {
  Fixture f;
  EXPECT_NO_THROW(f.feed("{\"type\":\"error\",\"message\":{\"step\":12,\"time\":1.2e-6}}\n"));
  EXPECT_EQ(*f.ingest.error_message(), "the engine reported an error");
  EXPECT_NO_THROW(f.feed("{\"type\":\"progress\",\"fraction\":\"half\"}\n"));
  EXPECT_EQ(*f.batch.progress, 0.0);
  EXPECT_NO_THROW(f.feed("{\"type\":\"history\",\"step\":1e300,\"time\":\"x\"}\n"));
  EXPECT_EQ(f.batch.history.back().first, 0);
  EXPECT_EQ(f.batch.history.back().second, "[1e+300,null]");
  EXPECT_NO_THROW(f.feed("{\"type\":\"event\",\"step\":-1.5}\n{\"type\":7}\n[1,2]\nnot json\n\n"));
}

TEST(server_ingest, ItsMemoryIsBounded) {
  Fixture f;
  // A line over kMaxLine is dropped whole; the next one is read.
  f.feed(std::string(NdjsonIngest::kMaxLine + 10, 'x'));
  f.feed("yz\n{\"type\":\"summary\",\"ok\":true}\n");
  EXPECT_EQ(f.ingest.dropped_lines(), 1u);
  EXPECT_EQ(*f.ingest.summary(), "{\"ok\":true}");
  // Nesting past kMaxDepth: the record is dropped (its dumps would recurse).
  const std::string deep = "{\"type\":\"summary\",\"x\":" + std::string(100000, '[') + std::string(100000, ']') + "}\n";
  EXPECT_NO_THROW(f.feed(deep));
  EXPECT_EQ(*f.ingest.summary(), "{\"ok\":true}");
  // At most kMaxColumns columns: every later row would carry them all.
  std::string wide = "{\"type\":\"history\",\"step\":1";
  for (std::size_t k = 0; k < NdjsonIngest::kMaxColumns + 100; ++k) wide += ",\"c" + std::to_string(k) + "\":1";
  f.feed(wide + "}\n");
  EXPECT_EQ(f.ingest.columns().size(), NdjsonIngest::kMaxColumns);
  EXPECT_EQ(f.ingest.dropped_columns(), 101u);  // c4095 .. c4195 (step is a column too)
}

}  // namespace
}  // namespace tube::server
