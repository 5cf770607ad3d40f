// NDJSON sink: one compact, parseable JSON object per line, "type" first, flushed.
#include "io/ndjson.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <sstream>

namespace tube {
namespace {

using nlohmann::json;

std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

// A stream buffer that counts flushes, to check every record is flushed.
class CountingBuf : public std::stringbuf {
 public:
  int syncs = 0;

 protected:
  int sync() override {
    ++syncs;
    return std::stringbuf::sync();
  }
};

TEST(NdjsonSink, EachRecordIsOneParseableLineWithType) {
  std::ostringstream out;
  NdjsonSink sink(out);
  sink.progress(0.25, 1000, 0.01, 30.5, 3300.0, 12.5);
  sink.history({"step", "time", "kinetic_energy"}, {1000, 0.01, 1.5e-7});
  sink.event({{"event", "bond_break"}, {"cluster", 3}, {"fI_ratio", 1.02}});
  sink.summary({{"bonds_broken_fraction", 0.1}, {"fragments", 4}});
  sink.error("spec invalid", {{"pointer", "/dt"}});

  const std::vector<std::string> lines = lines_of(out.str());
  ASSERT_EQ(lines.size(), 5u);
  const char* types[] = {"progress", "history", "event", "summary", "error"};
  for (std::size_t i = 0; i < lines.size(); ++i) {
    const json j = json::parse(lines[i]);
    EXPECT_EQ(j.at("type"), types[i]) << lines[i];
    // Compact, and "type" first so a human scanning the log sees the kind.
    EXPECT_EQ(lines[i].rfind("{\"type\":", 0), 0u) << lines[i];
    EXPECT_EQ(lines[i].find(": "), std::string::npos) << lines[i];
  }

  const json p = json::parse(lines[0]);
  EXPECT_EQ(p.at("fraction"), 0.25);
  EXPECT_EQ(p.at("step"), 1000);
  EXPECT_TRUE(p.at("step").is_number_integer());
  EXPECT_EQ(p.at("time"), 0.01);
  EXPECT_EQ(p.at("eta_seconds"), 30.5);
  EXPECT_EQ(p.at("steps_per_second"), 3300.0);
  EXPECT_EQ(p.at("wall_time_s"), 12.5);

  const json h = json::parse(lines[1]);
  EXPECT_TRUE(h.at("step").is_number_integer());
  EXPECT_EQ(h.at("step"), 1000);
  EXPECT_EQ(h.at("time"), 0.01);
  EXPECT_EQ(h.at("kinetic_energy"), 1.5e-7);
  // Columns keep their order.
  EXPECT_LT(lines[1].find("\"step\""), lines[1].find("\"time\""));
  EXPECT_LT(lines[1].find("\"time\""), lines[1].find("\"kinetic_energy\""));

  const json e = json::parse(lines[2]);
  EXPECT_EQ(e.at("event"), "bond_break");
  EXPECT_EQ(e.at("cluster"), 3);

  EXPECT_EQ(json::parse(lines[3]).at("fragments"), 4);

  const json err = json::parse(lines[4]);
  EXPECT_EQ(err.at("message"), "spec invalid");
  EXPECT_EQ(err.at("where").at("pointer"), "/dt");
}

TEST(NdjsonSink, DoublesRoundTripExactly) {
  std::ostringstream out;
  NdjsonSink sink(out);
  const double x = 0.1 + 0.2, y = 6.02214076e23, z = 5e-324;
  sink.history({"a", "b", "c"}, {x, y, z});
  const json h = json::parse(out.str());
  EXPECT_EQ(h.at("a").get<double>(), x);
  EXPECT_EQ(h.at("b").get<double>(), y);
  EXPECT_EQ(h.at("c").get<double>(), z);
}

TEST(NdjsonSink, NonFiniteNumbersAreNull) {
  std::ostringstream out;
  NdjsonSink sink(out);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  sink.progress(0.0, 0, 0.0, nan, inf, 0.0);
  sink.history({"step", "kinetic_energy"}, {nan, -inf});
  sink.event({{"event", "x"}, {"value", nan}});
  const std::vector<std::string> lines = lines_of(out.str());
  ASSERT_EQ(lines.size(), 3u);
  const json p = json::parse(lines[0]);
  EXPECT_TRUE(p.at("eta_seconds").is_null());
  EXPECT_TRUE(p.at("steps_per_second").is_null());
  const json h = json::parse(lines[1]);
  EXPECT_TRUE(h.at("step").is_null());
  EXPECT_TRUE(h.at("kinetic_energy").is_null());
  EXPECT_TRUE(json::parse(lines[2]).at("value").is_null());
}

TEST(NdjsonSink, ErrorWithoutWhereOmitsIt) {
  std::ostringstream out;
  NdjsonSink sink(out);
  sink.error("out of memory");
  const json j = json::parse(out.str());
  EXPECT_EQ(j.at("type"), "error");
  EXPECT_EQ(j.at("message"), "out of memory");
  EXPECT_FALSE(j.contains("where"));
}

TEST(NdjsonSink, InvalidUtf8IsReplacedNotThrown) {
  std::ostringstream out;
  NdjsonSink sink(out);
  EXPECT_NO_THROW(sink.error("bad byte \xff here"));
  EXPECT_EQ(json::parse(out.str()).at("message"), "bad byte \xef\xbf\xbd here");
}

TEST(NdjsonSink, EveryRecordIsFlushed) {
  CountingBuf buf;
  std::ostream out(&buf);
  NdjsonSink sink(out);
  sink.progress(0.5, 1, 0.0, 1.0, 1.0, 1.0);
  EXPECT_GE(buf.syncs, 1);
  const int after_one = buf.syncs;
  sink.summary({{"ok", true}});
  EXPECT_GT(buf.syncs, after_one);
  EXPECT_EQ(lines_of(buf.str()).size(), 2u);
}

TEST(NdjsonSink, RejectsMalformedRecords) {
  std::ostringstream out;
  NdjsonSink sink(out);
  EXPECT_THROW(sink.history({"step"}, {1.0, 2.0}), std::invalid_argument);
  EXPECT_THROW(sink.history({"a", "a"}, {1.0, 2.0}), std::invalid_argument);
  EXPECT_THROW(sink.history({"type"}, {1.0}), std::invalid_argument);
  EXPECT_THROW(sink.event({{"type", "x"}}), std::invalid_argument);
  EXPECT_THROW(sink.event(json::array({1, 2})), std::invalid_argument);
  EXPECT_THROW(sink.summary(42), std::invalid_argument);
  EXPECT_TRUE(out.str().empty());  // nothing half-written
}

TEST(NdjsonSink, FailedStreamThrows) {
  std::ostringstream out;
  out.setstate(std::ios::badbit);
  NdjsonSink sink(out);
  EXPECT_THROW(sink.summary({{"ok", true}}), std::runtime_error);
}

}  // namespace
}  // namespace tube
