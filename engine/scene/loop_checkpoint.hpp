// The run loop's own records in out_dir/checkpoint (io/checkpoint_file.hpp). Its
// sections: "spec" (the resolved spec, which must match on resume), "engine" (the
// version, likewise), "world" (World::save_state), "driver" (RunDriver::save),
// "loop" (history so far, snapshots, breaks, counters; put_snapshot below) and
// "walls" (the snapshots' wall states). Internal to scene/.
#pragma once

#include <string>
#include <vector>

#include "io/blob.hpp"
#include "io/result_file.hpp"

namespace tube {

// A snapshot's bodies and bond states, bit for bit (its walls: save_snapshot_walls).
void put_snapshot(BlobWriter& o, const Snapshot& s);
Snapshot get_snapshot(BlobReader& in);

// The walls' states of the snapshots (section "walls"); load_snapshot_walls throws
// RunFailed (run.hpp) when the section holds another number of snapshots.
std::string save_snapshot_walls(const std::vector<Snapshot>& snaps);
void load_snapshot_walls(const std::string& bytes, const std::string& what, std::vector<Snapshot>& snaps);

}  // namespace tube
