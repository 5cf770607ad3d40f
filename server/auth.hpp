// API tokens (issue 5, shared lab server). `dem-server token add NAME` makes a random
// 256-bit token, prints it once and stores only its SHA-256. With at least one token
// in the store every request but /health needs `Authorization: Bearer <token>`;
// a user sees and cancels only their own runs, an admin every run. With no token the
// server is single-user: every run belongs to "local" (and it only listens on
// loopback, see app.cpp).
#pragma once

#include <string>

#include "store.hpp"

namespace httplib {
struct Request;
}

namespace tube::server {

struct Caller {
  std::string owner = "local";
  bool admin = true;
  bool may_see(const std::string& run_owner) const { return admin || run_owner == owner; }
};

class Auth {
 public:
  explicit Auth(Store& store) : store_(store) {}
  // The caller of `req`; throws HttpError 401 (with WWW-Authenticate) when tokens
  // are configured and the request has no valid one.
  Caller authenticate(const httplib::Request& req);
  // A new token for NAME (stored as its hash); returns the token text.
  static std::string add_token(Store& store, const std::string& name, bool admin);

 private:
  Store& store_;
};

}  // namespace tube::server
