#include <httplib.h>

#include "transport.hpp"

namespace tube::client {

namespace {

constexpr int kConnectTimeoutS = 5;
constexpr int kReadTimeoutS = 60;  // a history of a long run can take a while to render

class HttplibTransport : public Transport {
 public:
  HttplibTransport(const ServerUrl& server, const std::string& token, const std::string& ca_file)
      : origin_(server.origin()), base_(server.base_path), ca_file_(ca_file), client_(origin_) {
    if (!ca_file_.empty()) client_.set_ca_cert_path(ca_file_.c_str());
    client_.set_connection_timeout(kConnectTimeoutS);
    client_.set_read_timeout(kReadTimeoutS);
    // No keep-alive: a command makes a handful of requests, and a connection the
    // server closed while idle (its keep-alive timeout) would fail the next one.
    if (!token.empty()) headers_.emplace("Authorization", "Bearer " + token);
    headers_.emplace("User-Agent", std::string("demctl/") + TUBE_VERSION);
  }

  HttpResponse send(const HttpRequest& req) override {
    const std::string path = base_ + req.path;
    httplib::Result r = [&] {
      if (req.method == "POST") return client_.Post(path, headers_, req.body, content_type(req));
      if (req.method == "DELETE") return client_.Delete(path, headers_);
      return client_.Get(path, headers_);
    }();
    if (!r) throw error(r.error());
    return response_of(*r, r->body);
  }

  HttpResponse stream(const HttpRequest& req, const std::function<bool(std::string_view)>& on_data,
                      int read_timeout_s) override {
    // A client of its own: the read timeout is per connection, and a stream is long-lived.
    httplib::Client c(origin_);
    if (!ca_file_.empty()) c.set_ca_cert_path(ca_file_.c_str());
    c.set_connection_timeout(kConnectTimeoutS);
    c.set_read_timeout(read_timeout_s);
    int status = 0;
    std::string error_body;
    bool stopped = false;
    httplib::Result r = c.Get(
        base_ + req.path, headers_,
        [&](const httplib::Response& res) {
          status = res.status;
          return true;
        },
        [&](const char* data, size_t n) {
          if (status < 200 || status >= 300) {
            if (error_body.size() < 65536) error_body.append(data, n);
            return true;
          }
          if (!on_data(std::string_view(data, n))) {
            stopped = true;
            return false;
          }
          return true;
        });
    if (stopped) {
      HttpResponse out;
      out.status = status;
      return out;
    }
    if (!r) throw error(r.error());
    return response_of(*r, status >= 200 && status < 300 ? std::string() : error_body);
  }

 private:
  static std::string content_type(const HttpRequest& req) {
    return req.content_type.empty() ? "application/json" : req.content_type;
  }

  TransportError error(httplib::Error e) const {
    std::string why;
    switch (e) {
      case httplib::Error::Connection:
        why = "could not connect (is dem-server running there?)";
        break;
      case httplib::Error::ConnectionTimeout:
        why = "connection timed out";
        break;
      case httplib::Error::Read:
        why = "no answer, or the connection closed (read error or timeout)";
        break;
      case httplib::Error::Write:
        why = "the request could not be sent (write error)";
        break;
      case httplib::Error::SSLConnection:
        why = "the TLS handshake failed (is it an https server? an http:// URL for an http one)";
        break;
      case httplib::Error::SSLServerVerification:
        why = "its TLS certificate is not trusted here (give the certificate or its CA with --cacert FILE)";
        break;
      case httplib::Error::SSLLoadingCerts:
        why = "the --cacert file could not be loaded (a PEM file)";
        break;
      default:
        why = httplib::to_string(e);
    }
    return TransportError("cannot reach the server at " + origin_ + base_ + ": " + why);
  }

  static HttpResponse response_of(const httplib::Response& res, std::string body) {
    HttpResponse out;
    out.status = res.status;
    out.body = std::move(body);
    out.content_type = res.get_header_value("Content-Type");
    out.location = res.get_header_value("Location");
    return out;
  }

  std::string origin_, base_, ca_file_;
  httplib::Client client_;
  httplib::Headers headers_;
};

}  // namespace

std::unique_ptr<Transport> make_http_transport(const ServerUrl& server, const std::string& token,
                                               const std::string& ca_file) {
  return std::make_unique<HttplibTransport>(server, token, ca_file);
}

}  // namespace tube::client
