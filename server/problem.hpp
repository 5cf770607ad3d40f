// RFC 9457 problem details: every error the API answers is application/problem+json
// with `title`, `status`, `detail` and, for invalid specs, `errors: [{pointer,
// message}]` (DESIGN.md section 6). Handlers throw HttpError; the router turns it
// into the response, so an error path can never forget the content type.
#pragma once

#include <map>
#include <stdexcept>
#include <string>

#include <nlohmann/json.hpp>

namespace httplib {
struct Response;
}

namespace tube::server {

class HttpError : public std::runtime_error {
 public:
  HttpError(int status, std::string detail, nlohmann::json errors = nullptr)
      : std::runtime_error(detail), status_(status), detail_(std::move(detail)),
        errors_(std::move(errors)) {}
  HttpError& header(const std::string& name, const std::string& value) {
    headers_[name] = value;
    return *this;
  }
  int status() const { return status_; }
  const std::string& detail() const { return detail_; }
  const nlohmann::json& errors() const { return errors_; }
  const std::map<std::string, std::string>& headers() const { return headers_; }

 private:
  int status_;
  std::string detail_;
  nlohmann::json errors_;
  std::map<std::string, std::string> headers_;
};

// The standard reason phrase of an HTTP status ("Not Found"), used as `title`.
const char* status_title(int status);

// The problem document of `e`.
nlohmann::json problem_json(const HttpError& e);

// Fills `res` with the problem response of `e` (status, headers, body).
void write_problem(httplib::Response& res, const HttpError& e);

}  // namespace tube::server
