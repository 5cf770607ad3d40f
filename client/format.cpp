#include "format.hpp"

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <stdexcept>

#include "args.hpp"

namespace tube::client {

std::vector<nlohmann::json> runs_of_list(const nlohmann::json& answer) {
  const nlohmann::json* arr = nullptr;
  if (answer.is_array()) {
    arr = &answer;
  } else if (answer.is_object()) {
    for (const char* key : {"runs", "items"})
      if (answer.contains(key) && answer[key].is_array()) {
        arr = &answer[key];
        break;
      }
  }
  if (!arr) throw std::runtime_error("the server's run list is neither an array nor an object with \"runs\"");
  return {arr->begin(), arr->end()};
}

std::string next_page_token(const nlohmann::json& answer) {
  if (!answer.is_object()) return "";
  for (const char* key : {"next_page_token", "next"})
    if (answer.contains(key) && answer[key].is_string()) return answer[key].get<std::string>();
  return "";
}

std::string format_time(const nlohmann::json& t) {
  if (t.is_string()) return t.get<std::string>();
  if (!t.is_number()) return "-";
  const auto secs = static_cast<std::time_t>(std::floor(t.get<double>()));
  std::tm tm{};
  if (!gmtime_r(&secs, &tm)) return "-";
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

std::string format_percent(const nlohmann::json& fraction) {
  if (!fraction.is_number()) return "-";
  char buf[16];
  std::snprintf(buf, sizeof buf, "%.1f%%", fraction.get<double>() * 100);
  return buf;
}

namespace {

std::string field(const nlohmann::json& run, const char* key) {
  if (!run.is_object() || !run.contains(key) || run[key].is_null()) return "-";
  const auto& v = run[key];
  return v.is_string() ? v.get<std::string>() : v.dump();
}

// dem-server says "created_at"; "created" is taken too.
nlohmann::json created_of(const nlohmann::json& run) {
  if (run.is_object())
    for (const char* key : {"created_at", "created"})
      if (run.contains(key)) return run[key];
  return nullptr;
}

}  // namespace

std::string runs_table(const std::vector<nlohmann::json>& runs) {
  constexpr size_t kCols = 5;
  std::vector<std::array<std::string, kCols>> rows;
  rows.push_back({"ID", "KIND", "STATE", "PROGRESS", "CREATED"});
  for (const auto& r : runs) {
    const nlohmann::json none;
    rows.push_back({field(r, "id"), field(r, "kind"), field(r, "state"),
                    format_percent(r.is_object() && r.contains("progress") ? r["progress"] : none),
                    format_time(created_of(r))});
  }
  std::array<size_t, kCols> width{};
  for (const auto& row : rows)
    for (size_t c = 0; c < kCols; ++c) width[c] = std::max(width[c], row[c].size());
  std::string out;
  for (const auto& row : rows) {
    std::string line;
    for (size_t c = 0; c < kCols; ++c) {
      line += row[c];
      // The last column is not padded (no trailing blanks).
      if (c + 1 < kCols) line += std::string(width[c] - row[c].size() + 2, ' ');
    }
    out += line + "\n";
  }
  return out;
}

std::vector<std::string> parse_columns(const std::string& list) {
  std::vector<std::string> out;
  size_t start = 0;
  while (true) {
    const size_t comma = list.find(',', start);
    std::string name = list.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
    const auto b = name.find_first_not_of(' ');
    const auto e = name.find_last_not_of(' ');
    name = b == std::string::npos ? "" : name.substr(b, e - b + 1);
    if (name.empty()) throw UsageError("--columns: empty column name in '" + list + "'");
    for (const char c : name)
      if (!std::isalnum(static_cast<unsigned char>(c)) && c != '_')
        throw UsageError("--columns: bad column name '" + name + "' (letters, digits and _ only)");
    if (std::find(out.begin(), out.end(), name) != out.end())
      throw UsageError("--columns: column '" + name + "' given twice");
    out.push_back(name);
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return out;
}

RunStatus status_of(const nlohmann::json& run) {
  RunStatus s;
  if (!run.is_object()) return s;
  if (run.contains("state") && run["state"].is_string()) s.state = run["state"].get<std::string>();
  for (const char* key : {"progress", "fraction"})
    if (run.contains(key) && run[key].is_number()) {
      s.progress = run[key].get<double>();
      break;
    }
  if (run.contains("error")) {
    const auto& e = run["error"];
    if (e.is_string()) {
      s.error = e.get<std::string>();
    } else if (e.is_object()) {
      s.error = e.contains("message") && e["message"].is_string() ? e["message"].get<std::string>() : e.dump();
    }
  }
  return s;
}

}  // namespace tube::client
