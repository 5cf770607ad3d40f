#include "spec/run_kinds.hpp"

#include <stdexcept>

namespace tube {

namespace {

const std::vector<RunKindInfo>& table() {
  static const std::vector<RunKindInfo> t = {
      {RunKind::deposition, "deposition", true, true, false,
       {"packing_height", "number_density", "void_ratio", "void_ratio_star", "plate_height", "plate_stress"},
       {}},
      {RunKind::oedometer, "oedometer", true, false, true,
       {"axial_strain", "axial_stress", "bottom_stress", "sample_height", "void_ratio", "void_ratio_star",
        "inertial_number", "void_ratio_star_eq33", "void_ratio_star_eq33_paper_d"},
       {}},
      {RunKind::radial, "radial", true, false, false, {"plate_displacement", "plate_force", "bottom_plate_force"}, {}},
      {RunKind::scene, "scene", true, false, false, {},
       {"wall_<name>_fx", "wall_<name>_fy", "wall_<name>_fz", "body_<i>_fx", "body_<i>_fy", "body_<i>_fz"}},
  };
  return t;
}

}  // namespace

std::span<const RunKindInfo> run_kind_table() { return table(); }

const RunKindInfo& run_kind(RunKind kind) {
  for (const RunKindInfo& k : table())
    if (k.id == kind) return k;
  throw std::logic_error("run kind " + std::to_string(static_cast<int>(kind)) + " has no entry in run_kinds.cpp");
}

const RunKindInfo* find_run_kind(std::string_view name) {
  for (const RunKindInfo& k : table())
    if (k.name == name) return &k;
  return nullptr;
}

const std::string& kind_name(RunKind kind) { return run_kind(kind).name; }

bool is_kind(std::string_view name, RunKind kind) { return run_kind(kind).name == name; }

bool makes_sample(std::string_view name) {
  const RunKindInfo* k = find_run_kind(name);
  return k != nullptr && k->makes_sample;
}

bool takes_sample(std::string_view name) {
  const RunKindInfo* k = find_run_kind(name);
  return k != nullptr && k->takes_sample;
}

std::span<const std::string> common_history_columns() {
  static const std::vector<std::string> c = {"step",     "time", "kinetic_energy", "contacts", "bonds_broken_fraction",
                                             "clusters_broken_fraction", "fragments"};
  return c;
}

std::vector<std::string> history_columns(RunKind kind) {
  const std::span<const std::string> common = common_history_columns();
  std::vector<std::string> out(common.begin(), common.end());
  const RunKindInfo& k = run_kind(kind);
  out.insert(out.end(), k.columns.begin(), k.columns.end());
  return out;
}

}  // namespace tube
