// Reference values in small reviewed files (STYLE.md 10; LAMMPS keeps a tiny
// scene's reference forces in YAML): a test records a scene's key results and
// compares them with tests/reference/<scene>.json, so that a change that moves a
// result fails here, listing what moved, and shows in the diff of that file when
// it is regenerated on purpose.
//
// Regenerate (after a change that is meant to move results; review the diff):
//   TUBE_UPDATE_REFERENCE=1 ctest --test-dir build -R Reference
// The files are then rewritten in the source tree and the tests pass.
//
// A file: {"scene", "about", "epsilon", "records": {<record>: {<key>: [numbers]}}},
// numbers to 17 significant digits (a double read back is the same double). A
// value matches when |now - reference| <= epsilon x the largest |reference| of its
// key (exactly, when that is 0): the bits of one build are the same run after run,
// and epsilon leaves room only for another compiler's round-off.
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "world/world.hpp"

namespace tube::phys {

// One record of a scene: named values in the order they are written.
struct ReferenceRecord {
  std::string name;
  std::vector<std::pair<std::string, std::vector<double>>> values;

  void add(const std::string& key, std::vector<double> v) { values.emplace_back(key, std::move(v)); }
  void add_vec3(const std::string& key, const Vec3& v) { add(key, std::vector<double>{v.x(), v.y(), v.z()}); }
  void add_quat(const std::string& key, const Quat& q) { add(key, std::vector<double>{q.w(), q.x(), q.y(), q.z()}); }
};

// The state a reference keeps of a World: the clock, the counts, each body's pose,
// velocities and contact force, and each wall's force.
inline ReferenceRecord record_world(const std::string& name, const World& w) {
  ReferenceRecord r{name, {}};
  r.add("step", {static_cast<double>(w.step_count())});
  r.add("time", {w.time()});
  r.add("active_contacts", {static_cast<double>(w.stats().active_contacts)});
  r.add("broken_interfaces", {static_cast<double>(w.broken_interfaces())});
  r.add("kinetic_energy", {w.kinetic_energy()});
  for (int b = 0; b < w.body_count(); ++b) {
    const std::string at = "body_" + std::to_string(b) + "/";
    r.add_vec3(at + "position", w.position(b));
    r.add_quat(at + "orientation", w.body_orientation(b));
    r.add_vec3(at + "velocity", w.velocity(b));
    r.add_vec3(at + "angular_velocity", w.angular_velocity(b));
    r.add_vec3(at + "contact_force", w.contact_force(b));
  }
  for (const Wall& wl : w.walls()) r.add_vec3("wall_" + wl.name + "/force", wl.force);
  return r;
}

inline std::string format17(double x) {
  if (!std::isfinite(x)) return "null";  // JSON has no NaN: a mismatch either way
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", x);
  return buf;
}

// The file's text: one key per line, so that a moved value is a one-line diff.
inline std::string reference_text(const std::string& scene, const std::string& about, double epsilon,
                                  const std::vector<ReferenceRecord>& records) {
  std::ostringstream os;
  os << "{\n  \"scene\": " << nlohmann::json(scene).dump() << ",\n  \"about\": " << nlohmann::json(about).dump()
     << ",\n  \"epsilon\": " << nlohmann::json(epsilon).dump() << ",\n  \"records\": {\n";
  for (std::size_t k = 0; k < records.size(); ++k) {
    os << "    " << nlohmann::json(records[k].name).dump() << ": {\n";
    const auto& values = records[k].values;
    for (std::size_t i = 0; i < values.size(); ++i) {
      os << "      " << nlohmann::json(values[i].first).dump() << ": [";
      for (std::size_t j = 0; j < values[i].second.size(); ++j) os << (j ? ", " : "") << format17(values[i].second[j]);
      os << "]" << (i + 1 < values.size() ? "," : "") << "\n";
    }
    os << "    }" << (k + 1 < records.size() ? "," : "") << "\n";
  }
  os << "  }\n}\n";
  return os.str();
}

inline std::string reference_path(const std::string& scene) {
  return std::string(TUBE_SOURCE_DIR) + "/tests/reference/" + scene + ".json";
}

// What moved between the reference document and the records now, one line each
// ("" when nothing did).
inline std::string moved_values(const nlohmann::json& ref, const std::vector<ReferenceRecord>& records) {
  std::ostringstream os;
  int lines = 0;
  const auto note = [&](const std::string& line) {
    if (++lines <= 40) os << "  " << line << "\n";
  };
  const double eps = ref.value("epsilon", 0.0);
  const nlohmann::json& recs = ref.at("records");
  for (const ReferenceRecord& r : records) {
    if (!recs.contains(r.name)) {
      note(r.name + ": not in the reference");
      continue;
    }
    const nlohmann::json& rr = recs.at(r.name);
    for (const auto& [key, now] : r.values) {
      if (!rr.contains(key)) {
        note(r.name + " " + key + ": not in the reference");
        continue;
      }
      const nlohmann::json& was = rr.at(key);
      if (!was.is_array() || was.size() != now.size()) {
        note(r.name + " " + key + ": reference " + was.dump() + ", now " + std::to_string(now.size()) + " values");
        continue;
      }
      double scale = 0;
      for (const auto& v : was) scale = std::max(scale, v.is_number() ? std::abs(v.get<double>()) : 0.0);
      for (std::size_t j = 0; j < now.size(); ++j) {
        const bool finite_ref = was[j].is_number();
        const double b = finite_ref ? was[j].get<double>() : NAN;
        const bool same = finite_ref ? std::abs(now[j] - b) <= eps * scale : !std::isfinite(now[j]);
        if (!same) {
          note(r.name + " " + key + "[" + std::to_string(j) + "]: reference " + (finite_ref ? format17(b) : "null") +
               ", now " + format17(now[j]) + " (difference " + format17(now[j] - b) + ")");
        }
      }
    }
    for (const auto& [key, v] : rr.items()) {
      const bool kept = std::any_of(r.values.begin(), r.values.end(), [&](const auto& p) { return p.first == key; });
      if (!kept) note(r.name + " " + key + ": in the reference, no longer recorded");
    }
  }
  if (lines > 40) os << "  ... and " << lines - 40 << " more\n";
  return os.str();
}

// Compares the records with tests/reference/<scene>.json, or rewrites that file
// when TUBE_UPDATE_REFERENCE is set (non-empty, not "0").
inline void check_reference(const std::string& scene, const std::string& about,
                            const std::vector<ReferenceRecord>& records, double epsilon = 1e-12) {
  const std::string path = reference_path(scene);
  const char* update = std::getenv("TUBE_UPDATE_REFERENCE");
  if (update != nullptr && *update != '\0' && std::string(update) != "0") {
    std::ofstream(path, std::ios::trunc) << reference_text(scene, about, epsilon, records);
    std::printf("TUBE_UPDATE_REFERENCE: rewrote %s (review its diff)\n", path.c_str());
    return;
  }
  std::ifstream in(path);
  if (!in) {
    ADD_FAILURE() << "no reference file " << path
                  << ": create it with TUBE_UPDATE_REFERENCE=1 (tests/physics/reference_values.hpp)";
    return;
  }
  nlohmann::json ref;
  try {
    ref = nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {
    ADD_FAILURE() << path << " is not JSON: " << e.what();
    return;
  }
  const std::string moved = moved_values(ref, records);
  EXPECT_TRUE(moved.empty()) << "scene '" << scene << "' moved from its reference values in " << path
                             << " (epsilon " << nlohmann::json(ref.value("epsilon", 0.0)).dump() << "):\n"
                             << moved
                             << "If the change is meant to move them, regenerate with TUBE_UPDATE_REFERENCE=1 "
                                "and commit the reviewed diff of the file.";
}

}  // namespace tube::phys
