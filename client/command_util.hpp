#pragma once
// What demctl's command files (commands.cpp, campaign_commands.cpp) share: an answer
// judged and reported with its exit code, a query from options, and a JSON file read
// for sending.

#include <string>
#include <utility>
#include <vector>

#include "args.hpp"
#include "commands.hpp"
#include "transport.hpp"

namespace tube::client {

// A 2xx status.
bool ok(int status);

// Prints the server's error for a failed request ("demctl: WHAT: ...") and returns its
// exit code (problem.hpp).
int report(const HttpResponse& r, Io& io, const std::string& what);

// A 2xx answer that should have been JSON and is not: the server is not what we expect.
int unexpected(const HttpResponse& r, Io& io, const std::string& what);

// "?param=value&..." of the options given on the command line, each (option, param)
// pair in order, the values URL-encoded; "" when none is given.
std::string query_of(const Args& a, const std::vector<std::pair<std::string, std::string>>& options);

// The bytes of `file` ("-": io.in) into `text`, checked to be JSON here, with the file's
// name and where, instead of the server's anonymous 400; the bytes sent are the file's
// own (the server parses them again). kExitOk, or the exit code after a message on
// io.err: kExitUsage (unreadable), kExitInvalidSpec (not JSON).
int read_json_file(const std::string& file, Io& io, std::string& text);

}  // namespace tube::client
