#include "quantities.hpp"

#include <cctype>
#include <stdexcept>

namespace tube {

namespace {

// `text` against a pattern with "<name>" (one or more characters) and "<i>" (one
// or more digits) placeholders; literal parts must match exactly.
bool matches(std::string_view pattern, std::string_view text) {
  if (pattern.empty()) return text.empty();
  if (pattern.front() == '<') {
    const std::size_t close = pattern.find('>');
    if (close == std::string_view::npos) return false;
    const bool digits = pattern.substr(0, close + 1) == "<i>";
    const std::string_view rest = pattern.substr(close + 1);
    for (std::size_t n = 1; n <= text.size(); ++n) {
      if (digits && !std::isdigit(static_cast<unsigned char>(text[n - 1]))) return false;
      if (matches(rest, text.substr(n))) return true;
    }
    return false;
  }
  return !text.empty() && pattern.front() == text.front() && matches(pattern.substr(1), text.substr(1));
}

const Quantity* find(const std::vector<Quantity>& table, std::string_view name) {
  for (const Quantity& q : table)
    if (name == q.name) return &q;
  return nullptr;
}

}  // namespace

const Quantity* history_quantity(std::string_view column) {
  if (const Quantity* q = find(quantities_history(), column)) return q;
  for (const Quantity& q : quantities_history_patterns())
    if (matches(q.name, column)) return &q;
  return nullptr;
}

const Quantity* summary_quantity(std::string_view field) { return find(quantities_summary(), field); }

std::string history_unit(std::string_view column) {
  const Quantity* q = history_quantity(column);
  if (q == nullptr || q->unit == nullptr)
    throw std::logic_error("history column '" + std::string(column) +
                           "' has no unit in schemas/quantities.json: add it there");
  return q->unit;
}

}  // namespace tube
