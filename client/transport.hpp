#pragma once
// The HTTP seam of demctl: the commands talk to a Transport, the real one is
// cpp-httplib (http_transport.cpp), the unit tests script a fake.

#include <functional>
#include <memory>
#include <stdexcept>
#include <string>
#include <string_view>

#include "url.hpp"

namespace tube::client {

// The server could not be reached or the exchange broke off (exit code 7).
struct TransportError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct HttpRequest {
  std::string method = "GET";  // GET, POST, DELETE
  std::string path;            // the API path with its query, e.g. "/runs?state=running"
  std::string body;
  std::string content_type;    // of the body, when there is one
};

struct HttpResponse {
  int status = 0;
  std::string body;          // the whole body (for stream(): only when the status is not 2xx)
  std::string content_type;
  std::string location;      // the Location header, "" when absent
};

class Transport {
 public:
  virtual ~Transport() = default;
  // One exchange, the body read whole. Throws TransportError.
  virtual HttpResponse send(const HttpRequest& req) = 0;
  // A GET whose body is handed over as it arrives when the status is 2xx (on_data
  // returns false to stop reading: that is not an error); otherwise the body is collected
  // into the response for the error message. `read_timeout_s` bounds each wait for data.
  // Throws TransportError when the connection fails or drops before the end.
  virtual HttpResponse stream(const HttpRequest& req, const std::function<bool(std::string_view)>& on_data,
                              int read_timeout_s) = 0;
};

// cpp-httplib against `server`, every request carrying "Authorization: Bearer <token>"
// when the token is not empty, and the URL's base path prefixed to every path. An
// https server's certificate is checked against `ca_file` (PEM) when given, else
// against the system's certificate authorities.
std::unique_ptr<Transport> make_http_transport(const ServerUrl& server, const std::string& token,
                                               const std::string& ca_file = "");

}  // namespace tube::client
