#pragma once
// demctl's exit codes and how an HTTP error answer (application/problem+json, RFC 9457)
// becomes a message and one of them.

#include <string>

namespace tube::client {

enum ExitCode : int {
  kExitOk = 0,
  kExitRunFailed = 1,    // the run failed or was canceled (submit --wait, watch)
  kExitUsage = 2,        // bad command line, unreadable file
  kExitInvalidSpec = 3,  // not JSON (checked locally), 400, 413, 415, 422: the request was refused
  kExitNotFound = 4,     // 404
  kExitAuth = 5,         // 401, 403
  kExitConflict = 6,     // 409, 429
  kExitServer = 7,       // unreachable, 5xx, anything else unexpected
};

// The exit code for an HTTP status that is not a success.
int exit_code_for_status(int status);

// The message for a failed request: "title (status): detail" and one indented
// "pointer: message" line per entry of `errors`, each line ending in '\n'. A body that is
// not problem+json is shown as its first line (at most 300 characters) after the status.
std::string describe_problem(int status, const std::string& body);

}  // namespace tube::client
