// SHA-256 (FIPS 180-4), only to store API tokens as hashes: a leaked database does
// not leak usable tokens. Small and dependency-free; tested against the NIST vectors
// (tests/server/server_sha256_test.cpp).
#pragma once

#include <string>

namespace tube::server {

// The digest of `data` as 64 lower-case hex digits.
std::string sha256_hex(const std::string& data);

}  // namespace tube::server
