#include "sse.hpp"

namespace tube::client {

std::vector<SseEvent> SseParser::feed(std::string_view chunk) {
  std::vector<SseEvent> out;
  size_t i = 0;
  if (skip_lf_ && !chunk.empty() && chunk.front() == '\n') i = 1;
  skip_lf_ = false;
  while (i < chunk.size()) {
    const size_t end = chunk.find_first_of("\r\n", i);
    if (end == std::string_view::npos) {
      partial_.append(chunk.substr(i));
      break;
    }
    partial_.append(chunk.substr(i, end - i));
    line(partial_, out);
    partial_.clear();
    i = end + 1;
    if (chunk[end] == '\r') {
      if (i == chunk.size()) {
        skip_lf_ = true;
      } else if (chunk[i] == '\n') {
        ++i;
      }
    }
  }
  return out;
}

void SseParser::line(std::string_view l, std::vector<SseEvent>& out) {
  if (l.empty()) {  // dispatch
    if (has_data_) {
      SseEvent e;
      if (!type_.empty()) e.type = type_;
      e.data = data_;
      e.id = last_id_;
      out.push_back(std::move(e));
    }
    type_.clear();
    data_.clear();
    has_data_ = false;
    return;
  }
  if (l.front() == ':') return;  // comment
  std::string_view field = l, value;
  if (const auto colon = l.find(':'); colon != std::string_view::npos) {
    field = l.substr(0, colon);
    value = l.substr(colon + 1);
    if (!value.empty() && value.front() == ' ') value.remove_prefix(1);
  }
  if (field == "event") {
    type_ = value;
  } else if (field == "data") {
    if (has_data_) data_ += '\n';
    data_.append(value);
    has_data_ = true;
  } else if (field == "id") {
    if (value.find('\0') == std::string_view::npos) last_id_ = value;
  }
  // "retry" and unknown fields: ignored (demctl reconnects on its own schedule).
}

}  // namespace tube::client
