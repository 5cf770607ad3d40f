#include "auth.hpp"

#include <httplib.h>

#include <stdexcept>

#include "ids.hpp"
#include "problem.hpp"
#include "sha256.hpp"

namespace tube::server {

Caller Auth::authenticate(const httplib::Request& req) {
  if (store_.token_count() == 0) return Caller{};
  const std::string h = req.get_header_value("Authorization");
  const std::string scheme = "Bearer ";
  if (h.empty())
    throw HttpError(401, "this server needs an API token: send 'Authorization: Bearer <token>'")
        .header("WWW-Authenticate", "Bearer realm=\"tube-dem\"");
  if (h.size() <= scheme.size() || h.compare(0, scheme.size(), scheme) != 0)
    throw HttpError(401, "the Authorization header must be 'Bearer <token>'")
        .header("WWW-Authenticate", "Bearer realm=\"tube-dem\", error=\"invalid_request\"");
  const auto tok = store_.find_token(sha256_hex(h.substr(scheme.size())));
  if (!tok)
    throw HttpError(401, "the API token is not valid (unknown or removed)")
        .header("WWW-Authenticate", "Bearer realm=\"tube-dem\", error=\"invalid_token\"");
  return Caller{tok->name, tok->admin};
}

std::string Auth::add_token(Store& store, const std::string& name, bool admin) {
  if (name.empty() || name.size() > 64 || name == "local")
    throw std::invalid_argument("a token name must be 1 to 64 characters and not 'local'");
  for (char c : name)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_' || c == '.' || c == '@'))
      throw std::invalid_argument("a token name may hold letters, digits and - _ . @ only (got '" + name + "')");
  const std::string token = "tdm_" + random_hex(32);
  store.add_token(name, sha256_hex(token), admin, now_rfc3339());
  return token;
}

}  // namespace tube::server
