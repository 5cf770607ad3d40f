// Reading the parts of a request the same way on every route (runs, campaigns): query
// parameters and a JSON body, each mistake a 400 (or 415) whose detail names the
// parameter, and the JSON answer. One place, so that two routes cannot disagree on what
// `columns=a,` means.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace httplib {
struct Request;
struct Response;
}  // namespace httplib

namespace tube::server {

// Query parameters a route does not take are a 400, not silently ignored: a typo such
// as `?stat=running` would otherwise list every run. So is a parameter given twice
// (only one value would count).
void check_params(const httplib::Request& req, const std::vector<std::string>& known);

// `name=a,b`: the names, spaces and tabs around each trimmed; empty when the parameter
// is absent or empty (the route's "all"). An empty name ("a,,b", "a,", ",a") is a 400
// naming the parameter and the position: a list with a hole in it is a typo, not a
// request for a column called "".
std::vector<std::string> list_param(const httplib::Request& req, const char* name);

// A whole number from lo to hi (400 otherwise), `def` when the parameter is absent.
int int_param(const httplib::Request& req, const char* name, int def, int lo, int hi);

// `page_token`, a sequence number this server gave as next_page_token (400 for any
// other text); nullopt when absent.
std::optional<std::int64_t> page_token_param(const httplib::Request& req);

// The body as a JSON document: 415 unless the Content-Type is application/json or
// application/...+json, 400 when it does not parse. `what` names the document in the
// 415 ("a run spec", "a campaign").
nlohmann::json json_body(const std::string& body, const std::string& content_type, const std::string& what);

// Answers `status` with `j` as application/json.
void send_json(httplib::Response& res, int status, const nlohmann::json& j);
void send_json(httplib::Response& res, int status, const nlohmann::ordered_json& j);

}  // namespace tube::server
