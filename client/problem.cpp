#include "problem.hpp"

#include <nlohmann/json.hpp>

namespace tube::client {

int exit_code_for_status(int status) {
  switch (status) {
    case 400:
    case 413:
    case 415:
    case 422:
      return kExitInvalidSpec;
    case 404:
      return kExitNotFound;
    case 401:
    case 403:
      return kExitAuth;
    case 409:
    case 429:
    case 507:  // the user's disk quota (--max-disk-per-user)
      return kExitConflict;
    default:
      return kExitServer;
  }
}

namespace {

std::string text_of(const nlohmann::json& j) { return j.is_string() ? j.get<std::string>() : j.dump(); }

}  // namespace

std::string describe_problem(int status, const std::string& body) {
  const std::string code = "HTTP " + std::to_string(status);
  const nlohmann::json p = nlohmann::json::parse(body, nullptr, /*allow_exceptions=*/false);
  if (!p.is_object() || (!p.contains("title") && !p.contains("detail"))) {
    std::string first = body.substr(0, body.find('\n'));
    if (first.size() > 300) first = first.substr(0, 300) + "...";
    return first.empty() ? code + "\n" : code + ": " + first + "\n";
  }
  std::string out = p.contains("title") ? text_of(p["title"]) + " (" + code + ")" : code;
  if (p.contains("detail") && !p["detail"].is_null()) out += ": " + text_of(p["detail"]);
  out += "\n";
  if (p.contains("errors") && p["errors"].is_array()) {
    for (const auto& e : p["errors"]) {
      if (!e.is_object()) {
        out += "  " + text_of(e) + "\n";
        continue;
      }
      const std::string pointer = e.contains("pointer") ? text_of(e["pointer"]) : "";
      const std::string message = e.contains("message") ? text_of(e["message"]) : e.dump();
      out += "  " + (pointer.empty() ? std::string("(root)") : pointer) + ": " + message + "\n";
    }
  }
  return out;
}

}  // namespace tube::client
