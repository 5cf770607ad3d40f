#pragma once
// An incremental Server-Sent Events parser (the WHATWG "event stream" format): feed it
// the body in chunks as they arrive, split anywhere, and take the complete events.

#include <string>
#include <string_view>
#include <vector>

namespace tube::client {

struct SseEvent {
  std::string type = "message";  // the `event:` field, "message" without one
  std::string data;              // the `data:` lines joined with '\n'
  std::string id;                // the last `id:` seen (it persists across events)
};

class SseParser {
 public:
  // Parses a chunk and returns the events it completed (a blank line ends an event).
  // Lines end in "\n", "\r\n" or "\r", split across chunks or not; ":" lines are
  // comments (keep-alives); an event with no data line is not dispatched.
  std::vector<SseEvent> feed(std::string_view chunk);

 private:
  void line(std::string_view l, std::vector<SseEvent>& out);

  std::string partial_;       // an unfinished line
  bool skip_lf_ = false;      // the last chunk ended in '\r': a leading '\n' belongs to it
  std::string type_, data_, last_id_;
  bool has_data_ = false;
};

}  // namespace tube::client
