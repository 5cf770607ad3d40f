#pragma once
#include <map>
#include <string>

namespace tube {
// Every schemas/*.schema.json, keyed by file name ("scene.schema.json", ...).
const std::map<std::string, std::string>& embedded_schemas();
}  // namespace tube
