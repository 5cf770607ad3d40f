#include "history_rows.hpp"

#include "spec/run_kinds.hpp"

namespace tube::server {

std::vector<std::string> split_row(const std::string& data) {
  std::vector<std::string> out;
  if (data.size() < 2) return out;
  std::size_t start = 1;
  const std::size_t end = data.size() - 1;  // the ']'
  while (start <= end) {
    std::size_t comma = data.find(',', start);
    if (comma == std::string::npos || comma > end) comma = end;
    out.push_back(data.substr(start, comma - start));
    start = comma + 1;
    if (comma == end) break;
  }
  return out;
}

std::vector<std::string> kind_columns(const std::string& kind) {
  const RunKindInfo* k = find_run_kind(kind);
  if (k != nullptr) return history_columns(k->id);
  const std::span<const std::string> common = common_history_columns();
  return {common.begin(), common.end()};
}

}  // namespace tube::server
