#include "problem.hpp"

#include <httplib.h>

namespace tube::server {

const char* status_title(int status) {
  switch (status) {
    case 400: return "Bad Request";
    case 401: return "Unauthorized";
    case 403: return "Forbidden";
    case 404: return "Not Found";
    case 405: return "Method Not Allowed";
    case 406: return "Not Acceptable";
    case 408: return "Request Timeout";
    case 409: return "Conflict";
    case 411: return "Length Required";
    case 413: return "Content Too Large";
    case 414: return "URI Too Long";
    case 415: return "Unsupported Media Type";
    case 416: return "Range Not Satisfiable";
    case 422: return "Unprocessable Content";
    case 429: return "Too Many Requests";
    case 431: return "Request Header Fields Too Large";
    case 500: return "Internal Server Error";
    case 503: return "Service Unavailable";
    case 507: return "Insufficient Storage";
    default: return status >= 500 ? "Server Error" : "Client Error";
  }
}

nlohmann::json problem_json(const HttpError& e) {
  nlohmann::json j = {{"type", "about:blank"},
                      {"title", status_title(e.status())},
                      {"status", e.status()},
                      {"detail", e.detail()}};
  if (!e.errors().is_null()) j["errors"] = e.errors();
  return j;
}

void write_problem(httplib::Response& res, const HttpError& e) {
  res.status = e.status();
  for (const auto& [k, v] : e.headers()) res.set_header(k, v);
  res.set_content(problem_json(e).dump(), "application/problem+json");
}

}  // namespace tube::server
