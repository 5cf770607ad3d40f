// The run kinds (DESIGN.md sections 3-4) in one table: each kind's name, what it
// shares with the other kinds (a sample made or taken) and the history columns its
// driver writes. The engine (spec parsing, scene/build_run.cpp, the drivers) and
// the server (submit checks, estimates, history routes, GET /run-kinds) read the
// kinds from here instead of comparing strings of their own; a kind is added here
// first, and every `switch (RunKind)` the compiler then flags (-Wswitch) is a place
// that must learn it. The units and meanings of the columns are in
// schemas/quantities.json (quantities.hpp), the parameters in the kind's schema.
#pragma once

#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace tube {

enum class RunKind { deposition, oedometer, radial, scene };

struct RunKindInfo {
  RunKind id;
  // The spec's "kind"; also the kind's schema (schemas/<name>.schema.json, served
  // at GET /schemas/<name>) and, but for a scene, the spec key of its parameters
  // ({"kind": "radial", "radial": {...}}).
  std::string name;
  // False for a kind of the contract that this engine version cannot run yet: a
  // spec of it is refused with a message saying so.
  bool available;
  bool makes_sample;  // its result.h5 is a sample an oedometer starts from
  bool takes_sample;  // starts from a sample (a run, a file or an inline deposition)
  // The history columns after the common ones, in the order the driver writes them
  // (DESIGN.md section 7 names the contract's; the engine writes a few more).
  std::vector<std::string> columns;
  // Columns whose names depend on the spec, as patterns of schemas/quantities.json
  // ("wall_<name>_fx"): a scene's walls and driven bodies.
  std::vector<std::string> column_patterns;
};

// Every kind, in alphabetical order of name.
std::span<const RunKindInfo> run_kind_table();
// The entry of a kind.
const RunKindInfo& run_kind(RunKind kind);
// The entry named `name`, or nullptr.
const RunKindInfo* find_run_kind(std::string_view name);
// run_kind(kind).name.
const std::string& kind_name(RunKind kind);
// True when `name` is the name of `kind` (a run record's or a result file's kind).
bool is_kind(std::string_view name, RunKind kind);
// True when the kind named `name` makes samples (false for an unknown name).
bool makes_sample(std::string_view name);
// True when the kind named `name` takes a sample (false for an unknown name).
bool takes_sample(std::string_view name);

// The columns every run writes first: step, time, kinetic_energy, contacts,
// bonds_broken_fraction, clusters_broken_fraction, fragments.
std::span<const std::string> common_history_columns();
// The common columns, then the kind's own: every column of the kind but those of
// its patterns.
std::vector<std::string> history_columns(RunKind kind);

}  // namespace tube
