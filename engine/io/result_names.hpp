// Names inside result.h5 that its writer and its reader must agree on (the layout
// itself is documented in result_file.hpp). Internal to io/.
#pragma once

#include <set>
#include <stdexcept>
#include <string>

namespace tube::result_detail {

// Root attributes with a fixed meaning; RootInfo::extra may not reuse them.
inline const std::set<std::string> kReservedRootAttributes = {
    "format", "format_version", "run_id", "kind", "engine_version", "spec", "summary"};

// "/snapshots/<n>": six digits, so that name order is time order in every HDF5 viewer.
inline std::string snapshot_name(int index) {
  if (index < 0 || index > 999999) {
    throw std::invalid_argument("result file: snapshot index " + std::to_string(index) +
                                " outside 0..999999");
  }
  std::string s = std::to_string(index);
  return std::string(6 - s.size(), '0') + s;
}

}  // namespace tube::result_detail
