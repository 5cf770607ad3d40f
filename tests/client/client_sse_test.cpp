// The Server-Sent Events parser: events split anywhere, every line ending, comments.
#include <gtest/gtest.h>

#include <vector>

#include "sse.hpp"

namespace tube::client {
namespace {

std::vector<SseEvent> parse_in_pieces(const std::string& text, size_t piece) {
  SseParser p;
  std::vector<SseEvent> all;
  for (size_t i = 0; i < text.size(); i += piece) {
    auto got = p.feed(std::string_view(text).substr(i, piece));
    all.insert(all.end(), got.begin(), got.end());
  }
  return all;
}

TEST(ClientSse, EventsWithTypesDataAndIds) {
  const std::string text =
      ": keep-alive\n"
      "event: progress\n"
      "id: 7\n"
      "data: {\"progress\": 0.5}\n"
      "\n"
      "data: line one\n"
      "data:line two\n"
      "\n";
  SseParser p;
  const auto events = p.feed(text);
  ASSERT_EQ(events.size(), 2u);
  EXPECT_EQ(events[0].type, "progress");
  EXPECT_EQ(events[0].data, "{\"progress\": 0.5}");
  EXPECT_EQ(events[0].id, "7");
  EXPECT_EQ(events[1].type, "message");
  EXPECT_EQ(events[1].data, "line one\nline two");
  EXPECT_EQ(events[1].id, "7");  // the last event id persists
}

TEST(ClientSse, SameEventsWhateverTheChunkingAndLineEnds) {
  const std::string lf = "event: state\ndata: {\"state\":\"running\"}\n\nevent: state\ndata: {\"state\":\"succeeded\"}\n\n";
  std::string crlf, cr;
  for (char c : lf) {
    crlf += c == '\n' ? std::string("\r\n") : std::string(1, c);
    cr += c == '\n' ? '\r' : c;
  }
  for (const std::string* text : std::vector<const std::string*>{&lf, &crlf, &cr})
    for (size_t piece : {1u, 2u, 3u, 7u, 1000u}) {
      const auto events = parse_in_pieces(*text, piece);
      ASSERT_EQ(events.size(), 2u) << "piece " << piece;
      EXPECT_EQ(events[0].type, "state");
      EXPECT_EQ(events[1].data, "{\"state\":\"succeeded\"}");
    }
}

TEST(ClientSse, NoDispatchWithoutDataOrBeforeTheBlankLine) {
  SseParser p;
  EXPECT_TRUE(p.feed("event: ping\n\n").empty());   // no data: nothing
  EXPECT_TRUE(p.feed("data: x\n").empty());          // not finished yet
  const auto e = p.feed("\n");
  ASSERT_EQ(e.size(), 1u);
  EXPECT_EQ(e[0].type, "message");  // the type does not leak from the dropped event
  EXPECT_EQ(e[0].data, "x");
  const auto f = p.feed("data\n\n");  // a field without a colon: empty value
  ASSERT_EQ(f.size(), 1u);
  EXPECT_EQ(f[0].data, "");
}

}  // namespace
}  // namespace tube::client
