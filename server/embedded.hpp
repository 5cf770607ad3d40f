// Files compiled into dem-server (server/embed_sql.cmake): the SQLite migrations of
// schemas/migrations/ and the OpenAPI document schemas/openapi.json.
#pragma once

#include <string>
#include <utility>
#include <vector>

namespace tube::server {

// (file name, SQL text), sorted by file name: migration k (from 1) is entry k - 1.
const std::vector<std::pair<std::string, std::string>>& embedded_migrations();

// The OpenAPI 3 document served at /openapi.json.
const std::string& embedded_openapi();

}  // namespace tube::server
