#include "http_request.hpp"

#include <httplib.h>

#include <algorithm>
#include <cctype>
#include <cstdlib>
#include <set>

#include "problem.hpp"

namespace tube::server {

using nlohmann::json;

void check_params(const httplib::Request& req, const std::vector<std::string>& known) {
  std::set<std::string> seen;
  for (const auto& [name, value] : req.params) {
    if (std::find(known.begin(), known.end(), name) == known.end())
      throw HttpError(400, "unknown query parameter '" + name + "'; " + req.path + " takes " +
                               (known.empty() ? std::string("none") : json(known).dump()));
    if (!seen.insert(name).second) throw HttpError(400, "the query parameter '" + name + "' is given twice");
  }
}

std::vector<std::string> list_param(const httplib::Request& req, const char* name) {
  std::vector<std::string> out;
  if (!req.has_param(name)) return out;
  const std::string s = req.get_param_value(name);
  if (s.empty()) return out;
  for (std::size_t at = 0;;) {
    const std::size_t comma = s.find(',', at);
    std::string item = s.substr(at, comma == std::string::npos ? std::string::npos : comma - at);
    item.erase(0, item.find_first_not_of(" \t"));
    item.erase(item.find_last_not_of(" \t") + 1);
    if (item.empty())
      throw HttpError(400, std::string(name) + "='" + s + "' has an empty name at position " +
                               std::to_string(out.size() + 1) +
                               ": separate the names by single commas, with none before the first or after the "
                               "last (or leave " + name + " out for all)");
    out.push_back(std::move(item));
    if (comma == std::string::npos) return out;
    at = comma + 1;
  }
}

int int_param(const httplib::Request& req, const char* name, int def, int lo, int hi) {
  if (!req.has_param(name)) return def;
  const std::string v = req.get_param_value(name);
  char* end = nullptr;
  const long x = std::strtol(v.c_str(), &end, 10);
  if (v.empty() || *end || x < lo || x > hi)
    throw HttpError(400, std::string(name) + " must be a whole number from " + std::to_string(lo) + " to " +
                             std::to_string(hi) + " (got '" + v + "')");
  return static_cast<int>(x);
}

std::optional<std::int64_t> page_token_param(const httplib::Request& req) {
  if (!req.has_param("page_token")) return std::nullopt;
  const std::string t = req.get_param_value("page_token");
  char* end = nullptr;
  const long long v = std::strtoll(t.c_str(), &end, 10);
  if (t.empty() || *end || v < 1) throw HttpError(400, "page_token '" + t + "' is not one this server gave");
  return v;
}

namespace {

bool is_json_media_type(const std::string& ct) {
  std::string t = ct.substr(0, ct.find(';'));
  t.erase(t.find_last_not_of(" \t") + 1);
  std::transform(t.begin(), t.end(), t.begin(), [](unsigned char c) { return std::tolower(c); });
  return t == "application/json" || (t.rfind("application/", 0) == 0 && t.size() > 5 &&
                                      t.compare(t.size() - 5, 5, "+json") == 0);
}

}  // namespace

json json_body(const std::string& body, const std::string& content_type, const std::string& what) {
  if (!is_json_media_type(content_type))
    throw HttpError(415, what + " must be sent as application/json (got " +
                             (content_type.empty() ? std::string("no Content-Type") : "'" + content_type + "'") +
                             ")");
  try {
    return json::parse(body);
  } catch (const json::parse_error& e) {
    throw HttpError(400, std::string("the body is not JSON: ") + e.what());
  }
}

void send_json(httplib::Response& res, int status, const json& j) {
  res.status = status;
  res.set_content(j.dump(), "application/json");
}

void send_json(httplib::Response& res, int status, const nlohmann::ordered_json& j) {
  res.status = status;
  res.set_content(j.dump(), "application/json");
}

}  // namespace tube::server
