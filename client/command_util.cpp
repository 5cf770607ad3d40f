#include "command_util.hpp"

#include <cerrno>
#include <cstring>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>

#include "problem.hpp"
#include "url.hpp"

namespace tube::client {

bool ok(int status) { return status >= 200 && status < 300; }

int report(const HttpResponse& r, Io& io, const std::string& what) {
  io.err << "demctl: " << what << ": " << describe_problem(r.status, r.body);
  return exit_code_for_status(r.status);
}

int unexpected(const HttpResponse& r, Io& io, const std::string& what) {
  io.err << "demctl: " << what << ": the server's answer (HTTP " << r.status << ") is not the expected JSON\n";
  return kExitServer;
}

std::string query_of(const Args& a, const std::vector<std::pair<std::string, std::string>>& options) {
  std::string query;  // appends: GCC 12 warns falsely (-Wrestrict) on "literal" + std::string chains
  for (const auto& [option, param] : options)
    if (const auto v = a.value(option))
      query.append(query.empty() ? "?" : "&").append(param).append("=").append(url_encode(*v));
  return query;
}

int read_json_file(const std::string& file, Io& io, std::string& text) {
  if (file == "-") {
    text.assign(std::istreambuf_iterator<char>(io.in), {});
  } else {
    std::ifstream f(file, std::ios::binary);
    if (!f) {
      io.err << "demctl: cannot read " << file << ": " << std::strerror(errno) << "\n";
      return kExitUsage;
    }
    text.assign(std::istreambuf_iterator<char>(f), {});
  }
  try {
    [[maybe_unused]] const nlohmann::json parsed = nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    std::string what = e.what();
    if (const auto p = what.find("] "); p != std::string::npos) what = what.substr(p + 2);
    io.err << "demctl: " << (file == "-" ? "stdin" : file) << " is not JSON: " << what << "\n";
    return kExitInvalidSpec;
  }
  return kExitOk;
}

}  // namespace tube::client
