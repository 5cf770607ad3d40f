// The breakage of a state read back from result.h5, as viewers show it (the web
// page's 3-D view, GET /runs/{id}/snapshots/{n}): each body's fragment and
// broken-cluster flag as the engine recorded them with the state, or, for files
// written before it recorded them, labelled here by the engine's own rule
// (fragments.hpp) from the recorded bonds; and the clusters counted from them.
#pragma once

#include <cstdint>
#include <vector>

#include "io/result_file.hpp"

namespace tube {

struct RecordedBreakage {
  std::vector<std::int64_t> fragment;  // (N) fragment label per body
  std::vector<std::int8_t> broken;     // (N) 1 when the body's cluster is broken
  int clusters = 0;                    // clusters in the state
  int clusters_broken = 0;             // of which broken
};

// Throws std::invalid_argument as fragment_labels() for inconsistent bond arrays.
RecordedBreakage recorded_breakage(const Snapshot& s, const BondTable& bonds);

}  // namespace tube
