// Unguessable identifiers: run ids (128 random bits) and API tokens (256 bits),
// from the kernel's CSPRNG (getrandom), as lower-case hex.
#pragma once

#include <cstddef>
#include <string>

namespace tube::server {

// `bytes` random bytes as 2 * bytes hex digits. Throws std::runtime_error if the
// kernel cannot give random bytes.
std::string random_hex(std::size_t bytes);

// A run id: 32 hex digits (128 bits).
inline std::string new_run_id() { return random_hex(16); }

// True for a string that can be a run id (32 lower-case hex digits): anything else
// is a 404 without touching the database.
bool looks_like_run_id(const std::string& s);

// UTC now as RFC 3339 with milliseconds, e.g. 2026-11-01T12:00:00.123Z.
std::string now_rfc3339();

}  // namespace tube::server
