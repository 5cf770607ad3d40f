#include "url.hpp"

#include <cctype>

#include "args.hpp"

namespace tube::client {

std::string ServerUrl::origin() const {
  const bool ipv6 = host.find(':') != std::string::npos;
  return scheme + "://" + (ipv6 ? "[" + host + "]" : host) + ":" + std::to_string(port);
}

ServerUrl parse_server_url(std::string_view url) {
  const std::string original(url);
  auto fail = [&](const std::string& why) -> UsageError {
    return UsageError("bad --server URL '" + original + "': " + why);
  };
  ServerUrl out;
  if (const auto p = url.find("://"); p != std::string_view::npos) {
    std::string scheme(url.substr(0, p));
    for (char& c : scheme) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    if (scheme != "http" && scheme != "https") throw fail("the scheme must be http or https");
    out.scheme = scheme;
    url.remove_prefix(p + 3);
  } else {
    out.scheme = "http";
  }
  if (url.find_first_of("?#") != std::string_view::npos) throw fail("no query or fragment allowed");
  const auto slash = url.find('/');
  std::string_view authority = url.substr(0, slash);
  std::string path(slash == std::string_view::npos ? std::string_view{} : url.substr(slash));
  while (!path.empty() && path.back() == '/') path.pop_back();
  out.base_path = path;
  if (authority.find('@') != std::string_view::npos) throw fail("no user info allowed (use --token)");

  std::string_view port_text;
  if (!authority.empty() && authority.front() == '[') {
    const auto close = authority.find(']');
    if (close == std::string_view::npos) throw fail("unclosed '[' in the host");
    out.host = std::string(authority.substr(1, close - 1));
    const std::string_view rest = authority.substr(close + 1);
    if (!rest.empty()) {
      if (rest.front() != ':') throw fail("unexpected text after the IPv6 address");
      port_text = rest.substr(1);
      if (port_text.empty()) throw fail("empty port");
    }
  } else {
    const auto colon = authority.rfind(':');
    if (colon != std::string_view::npos) {
      port_text = authority.substr(colon + 1);
      if (port_text.empty()) throw fail("empty port");
      authority = authority.substr(0, colon);
    }
    out.host = std::string(authority);
  }
  if (out.host.empty()) throw fail("no host");
  if (port_text.empty()) {
    out.port = out.scheme == "https" ? 443 : 80;
  } else {
    if (port_text.size() > 5) throw fail("port out of range");
    int port = 0;
    for (const char c : port_text) {
      if (!std::isdigit(static_cast<unsigned char>(c))) throw fail("the port must be a number");
      port = port * 10 + (c - '0');
    }
    if (port < 1 || port > 65535) throw fail("port out of range");
    out.port = port;
  }
  return out;
}

std::string url_encode(std::string_view s) {
  static const char* hex = "0123456789ABCDEF";
  std::string out;
  for (const char ch : s) {
    const auto c = static_cast<unsigned char>(ch);
    if (std::isalnum(c) || c == '-' || c == '.' || c == '_' || c == '~') {
      out += ch;
    } else {
      out += '%';
      out += hex[c >> 4];
      out += hex[c & 15];
    }
  }
  return out;
}

}  // namespace tube::client
