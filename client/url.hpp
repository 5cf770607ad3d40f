#pragma once
// The --server URL: http[s]://host[:port][/base/path], as demctl splits it for cpp-httplib.

#include <string>
#include <string_view>

namespace tube::client {

struct ServerUrl {
  std::string scheme;     // "http" or "https"
  std::string host;       // name, IPv4, or IPv6 without the brackets
  int port = 0;           // explicit or the scheme's default (80, 443)
  std::string base_path;  // "" or "/prefix" (no trailing slash): prepended to every API path

  // "http://host:port" (IPv6 bracketed), what httplib::Client takes.
  std::string origin() const;
};

// Parses a server URL. A URL without a scheme is taken as http ("localhost:8080").
// Throws UsageError (args.hpp) with the reason on anything else: another scheme, no host,
// a port outside 1..65535, a query or fragment, user info.
ServerUrl parse_server_url(std::string_view url);

// Percent-encodes a path segment or query value (RFC 3986 unreserved characters pass).
std::string url_encode(std::string_view s);

}  // namespace tube::client
