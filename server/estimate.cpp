#include "estimate.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace tube::server {

using nlohmann::json;

namespace {

// Wall seconds per body and simulated second when this server has no finished run
// of a phase: the project's 2-core machine, 2 threads, nothing else running
// (bench/RESULTS.md, 2026-12-18): the sample-6 deposition (2,436 sectors, 596 s for
// the ~1.1 s of the estimate below) and oedometer (4,676 s for 1.22 s), the
// default radial run (12 sectors, ~4 s for its 0.055 s; README).
struct Fallback {
  const char* phase;
  double rate;
};
constexpr Fallback kFallback[] = {
    {"deposition", 0.2}, {"compression", 1.6}, {"radial", 6.0}, {"scene", 1.6}};

double fallback_rate(const std::string& phase) {
  for (const Fallback& f : kFallback)
    if (phase == f.phase) return f.rate;
  return 1.6;
}

// The phase a finished run measured, or "" when it mixes phases (an inline
// oedometer deposits and compresses in one clock).
std::string phase_of(const RunRecord& r) {
  if (is_kind(r.kind, RunKind::oedometer)) return r.sample_run ? "compression" : "";
  return r.kind;
}

// Simulated time of a deposition (s): the top grid layer's free fall plus half a
// second of settling and, with a seating plate, 0.3 s of seating (the engine's
// own progress estimate, scene/deposition.cpp), capped by max_time. The grid is the
// engine's: bounding spheres of radius rb on a square grid of pitch 2 rb + gap
// inside the mould.
double deposition_time(const RunSpec& spec, const DepositionSpec& d) {
  const ShellGeometry& g = spec.shell;
  const double rb = std::hypot(g.outer_radius, 0.5 * g.length);
  const double a = 2 * rb + d.grid_gap;
  const double reach = 0.5 * d.mould_diameter - rb - d.grid_gap;
  long per_layer = 0;
  if (reach > 0) {
    const long m = static_cast<long>(std::floor(reach / a));
    for (long i = -m; i <= m; ++i)
      for (long j = -m; j <= m; ++j)
        if (std::hypot(i * a, j * a) <= reach) ++per_layer;
  }
  per_layer = std::max<long>(1, per_layer);
  const long layers = (d.clusters + per_layer - 1) / per_layer;
  const double top = d.grid_gap + 2 * rb + static_cast<double>(layers - 1) * a;
  const double grav = std::max(1e-12, d.gravity.norm());
  return std::min(d.max_time, std::sqrt(2 * top / grav) + 0.5 + (d.seating_stress > 0 ? 0.3 : 0.0));
}

// h0 of a sample of `shells` in a mould of `diameter` (m): their envelopes
// (pi R_ext^2 L each) filling the mould at a packing fraction of 0.6 (the
// paper's sample 6 gives 0.61).
double sample_height(const RunSpec& spec, long long shells, double diameter) {
  const ShellGeometry& g = spec.shell;
  const double envelope = std::numbers::pi * g.outer_radius * g.outer_radius * g.length;
  const double area = std::numbers::pi * 0.25 * diameter * diameter;
  return static_cast<double>(shells) * envelope / (area * 0.6);
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

}  // namespace

long long estimated_bodies(const RunSpec& spec, const json& sample_summary) {
  const long long sectors = spec.shell.sectors;
  switch (spec.kind) {
    case RunKind::scene:
      return static_cast<long long>(spec.scene.bodies.size()) +
             static_cast<long long>(spec.scene.shells.size()) * sectors;
    case RunKind::radial: return sectors;
    case RunKind::deposition: return spec.deposition.clusters * sectors;
    case RunKind::oedometer: break;
  }
  if (spec.oedometer.source == OedometerSpec::Source::deposition) return spec.oedometer.deposition.clusters * sectors;
  if (sample_summary.is_object()) {
    for (const char* k : {"sectors", "bodies"})
      if (sample_summary.contains(k) && sample_summary[k].is_number_integer()) return sample_summary[k].get<long long>();
  }
  return 0;
}

json estimate_cost(const RunSpec& spec, const json& sample_summary, const std::vector<RunRecord>& finished,
                   std::optional<long long> built) {
  const long long bodies = built.value_or(estimated_bodies(spec, sample_summary));
  struct Phase {
    std::string name;
    double time;  // simulated s
  };
  std::vector<Phase> phases;
  if (spec.kind == RunKind::scene) {
    phases.push_back({kind_name(RunKind::scene), spec.scene.duration});
  } else if (spec.kind == RunKind::radial) {
    // The plates touch the skin at the start. Without max_displacement the run ends
    // once the shell is broken and unloaded: the default run travels 0.55 mm
    // (3 x its displacement at the peak), scaled with the shell, 0.065 R_ext.
    const double travel = spec.radial.max_displacement.value_or(0.065 * spec.shell.outer_radius);
    phases.push_back({kind_name(RunKind::radial), travel / spec.radial.plate_velocity});
  } else if (spec.kind == RunKind::deposition) {
    phases.push_back({kind_name(RunKind::deposition), deposition_time(spec, spec.deposition)});
  } else {
    const OedometerSpec& o = spec.oedometer;
    double h0 = 0;
    if (o.source == OedometerSpec::Source::deposition) {
      phases.push_back({kind_name(RunKind::deposition), deposition_time(spec, o.deposition)});
      h0 = sample_height(spec, o.deposition.clusters, o.deposition.mould_diameter);
    } else if (sample_summary.is_object() && sample_summary.contains("initial_height") &&
               sample_summary["initial_height"].is_number()) {
      h0 = sample_summary["initial_height"].get<double>();
    } else if (sample_summary.is_object() && sample_summary.contains("packing_height") &&
               sample_summary["packing_height"].is_number()) {
      h0 = sample_summary["packing_height"].get<double>();
    }
    phases.push_back({"compression", h0 * (1 - std::exp(-o.max_strain)) / o.plate_velocity});
  }

  json out = {{"bodies", bodies}, {"phases", json::array()}};
  double total_wall = 0, total_time = 0;
  for (const Phase& p : phases) {
    std::vector<double> rates;
    for (const RunRecord& r : finished) {
      if (rates.size() >= 20) break;
      if (phase_of(r) != p.name || !r.summary) continue;
      json s;
      try {
        s = json::parse(*r.summary);
      } catch (...) {
        continue;
      }
      const double wall = s.value("wall_time_s", 0.0), t = s.value("time", 0.0);
      const double n = s.contains("bodies") && s["bodies"].is_number() ? s["bodies"].get<double>() : 0.0;
      if (wall > 0 && t > 0 && n > 0 && std::isfinite(wall / (n * t))) rates.push_back(wall / (n * t));
    }
    const bool measured = !rates.empty();
    const double rate = measured ? median(rates) : fallback_rate(p.name);
    const double wall = rate * static_cast<double>(bodies) * p.time;
    total_wall += wall;
    total_time += p.time;
    out["phases"].push_back(
        {{"phase", p.name},
         {"simulated_time_s", p.time},
         {"seconds_per_body_per_simulated_second", rate},
         {"basis", measured ? "median of the last " + std::to_string(rates.size()) + " succeeded " + p.name +
                                  " run(s) on this server"
                            : "no succeeded " + p.name +
                                  " run on this server yet: the project's 2-core reference machine "
                                  "(bench/RESULTS.md)"},
         {"wall_time_s", wall}});
  }
  out["simulated_time_s"] = total_time;
  out["wall_time_s"] = total_wall;
  out["note"] =
      "an order of magnitude: wall s = rate x bodies x simulated s per phase, the rate measured from finished runs; "
      "rest criteria, breakage, threads and the machine's load move it by a factor of 2 or more";
  return out;
}

}  // namespace tube::server
