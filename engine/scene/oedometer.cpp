// The oedometer run (sample.hpp): a deposited sample compressed by the upper
// plate, bonds breakable, with e, e* and Eq. 3.3 recorded along the way.
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <map>
#include <optional>
#include <sstream>

#include "io/result_file.hpp"
#include "observe/breakage.hpp"
#include "observe/fit.hpp"
#include "observe/history.hpp"
#include "observe/void_ratios.hpp"
#include "scene/deposition.hpp"
#include "scene/mould.hpp"
#include "scene/sample.hpp"
#include "scene/shells.hpp"
#include "spec/parse.hpp"

namespace tube {

namespace {

class OedometerDriver : public RunDriver {
 public:
  OedometerDriver(const RunSpec& spec, const World& w, double mould_diameter,
                  nlohmann::json deposition)
      : spec_(spec), vol_(w, mould_diameter, spec.shell), deposition_(std::move(deposition)) {
    add_columns(RunKind::oedometer, names_, units_);
    h0_ = height(w);
    e0_ = vol_.e(h0_);
    E0_ = vol_.cluster_void_ratio();
  }
  double height(const World& w) const {
    return w.walls()[kTop].point.z() - w.walls()[kBottom].point.z();
  }
  double strain(const World& w) const { return std::log(h0_ / height(w)); }  // Hencky
  double stress(const World& w) const { return w.walls()[kTop].force.z() / vol_.area(); }
  const std::vector<std::string>& names() const override { return names_; }
  const std::vector<std::string>& units() const override { return units_; }
  std::vector<double> row(const World& w) const override {
    std::vector<double> r;
    add_common_values(w, r);
    const double h = height(w), p = stress(w);
    r.push_back(strain(w));
    r.push_back(p);
    r.push_back(-w.walls()[kBottom].force.z() / vol_.area());
    r.push_back(h);
    r.push_back(vol_.e(h));
    r.push_back(vol_.e_star(w, h));
    // I = eps_dot a sqrt(rho / P), eps_dot = v / h (Hencky rate), a = 0.02 m.
    const double rate = spec_.oedometer.plate_velocity / h;
    r.push_back(p > 0 ? rate * 0.02 * std::sqrt(spec_.shell_density / p)
                      : std::numeric_limits<double>::quiet_NaN());
    r.push_back(eq33_void_ratio_star(vol_.e(h), clusters_broken_fraction(w), E0_));
    r.push_back(eq33_void_ratio_star(vol_.e(h), std::min(1.0, 2 * strain(w)), E0_));  // the paper's d
    return r;
  }
  void observe(const World& w) override {
    if (w.step_count() % 50 != 0) return;
    const double eps = strain(w);
    const double d = clusters_broken_fraction(w);
    curve_.push_back({eps, d});
    // Eq. 3.3 of the paper from the measured d, against the simulated e*.
    const double h = height(w);
    const double e = (1 + e0_) / std::exp(eps) - 1;
    const double estar = eq33_void_ratio_star(e, d, E0_);
    max_dev_eq33_ = std::max(max_dev_eq33_, std::abs(estar - vol_.e_star(w, h)));
    max_dev_e_ = std::max(max_dev_e_, std::abs(e - vol_.e(h)));
  }
  bool finished(const World& w) const override {
    return strain(w) >= spec_.oedometer.max_strain;
  }
  double fraction(const World& w) const override {
    return std::clamp(strain(w) / spec_.oedometer.max_strain, 0.0, 1.0);
  }
  // Least-squares slope of d against eps_a on [0.15, 0.40] (the paper: 2).
  double breakage_rate() const {
    return least_squares_slope(curve_, [](double eps, double) { return eps >= 0.15 && eps <= 0.40; });
  }
  void summarize(const World& w, nlohmann::json& s) const override {
    const double h = height(w);
    s["shells"] = w.cluster_count();
    s["initial_height"] = h0_;
    s["e0"] = e0_;
    s["E0"] = E0_;
    s["final_strain"] = strain(w);
    s["final_stress"] = stress(w);
    s["final_bottom_stress"] = -w.walls()[kBottom].force.z() / vol_.area();
    s["breakage_rate"] = breakage_rate();
    const double d = clusters_broken_fraction(w);
    s["clusters_broken_fraction"] = d;
    s["bonds_broken_fraction"] = bonds_broken_fraction(w);
    s["void_ratio"] = vol_.e(h);
    s["void_ratio_star"] = vol_.e_star(w, h);
    const double e = (1 + e0_) / std::exp(strain(w)) - 1;
    s["void_ratio_star_eq33"] = eq33_void_ratio_star(e, d, E0_);
    s["max_deviation_e_star_eq33"] = max_dev_eq33_;
    s["max_deviation_e_hencky"] = max_dev_e_;
    if (!deposition_.is_null()) s["deposition"] = deposition_;
  }
  nlohmann::json constants() const override { return {{"initial_height", h0_}, {"e0", e0_}, {"E0", E0_}}; }
  void save(BlobWriter& o) const override {
    o.put(h0_);
    o.put(e0_);
    o.put(E0_);
    o.put(max_dev_eq33_);
    o.put(max_dev_e_);
    o.put_vector(curve_);
  }
  void load(BlobReader& in) override {
    h0_ = in.get<double>();
    e0_ = in.get<double>();
    E0_ = in.get<double>();
    max_dev_eq33_ = in.get<double>();
    max_dev_e_ = in.get<double>();
    curve_ = in.get_vector<std::array<double, 2>>();
  }
  std::string describe(const World& w) const override {
    std::ostringstream os;
    os << "oedometer: " << w.cluster_count() << " shells, h0 = " << h0_ << " m, plate at "
       << spec_.oedometer.plate_velocity << " m/s to eps_a = " << spec_.oedometer.max_strain
       << ", friction " << spec_.oedometer.friction;
    return os.str();
  }

 private:
  const RunSpec& spec_;
  SampleVolumes vol_;
  nlohmann::json deposition_;
  std::vector<std::string> names_, units_;
  double h0_ = 0, e0_ = 0, E0_ = 0;
  double max_dev_eq33_ = 0, max_dev_e_ = 0;
  std::vector<std::array<double, 2>> curve_;  // (eps_a, d)
};

// A deposited sample read back: its mould and, when the deposition measured
// it, h0 (the seated plate's height; older results have none).
struct LoadedSample {
  double mould_diameter = 0;           // m
  std::optional<double> initial_height;  // m
};

// Rebuilds a deposited sample from its result.h5 into `w` (no bodies yet).
// A sample named by run id (the job service, dem run --runs-dir) is spoken of by its
// id: the messages reach the user, the server's paths are not theirs to see.
LoadedSample load_sample(const RunSpec& spec, const std::string& path, World& w) {
  const bool by_run = spec.oedometer.source == OedometerSpec::Source::run;
  const std::string at = by_run ? "/oedometer/sample/run" : "/oedometer/sample/file";
  const std::string name = by_run ? "run " + spec.oedometer.sample_run : "'" + path + "'";
  std::unique_ptr<ResultReader> file;
  try {
    file = std::make_unique<ResultReader>(path);
  } catch (const std::exception& e) {
    throw SpecError(std::vector<SpecIssue>{
        {at, by_run ? "the result file of " + name + " cannot be read" : std::string(e.what())}});
  }
  const RootInfo root = file->root();
  if (!is_kind(root.kind, RunKind::deposition)) {
    throw SpecError(std::vector<SpecIssue>{
        {at, name + " is the result of a '" + root.kind + "' run, not of a deposition"}});
  }
  // An unsettled packing is no sample unless the spec says it takes one (the
  // server checks the same at submit).
  if (const auto sum = file->summary();
      sum && sum->contains("at_rest") && sum->at("at_rest") == false && !spec.oedometer.accept_unsettled) {
    throw SpecError(std::vector<SpecIssue>{
        {at, name + " is a deposition that stopped at its max_time without coming to rest "
             "(at_rest: false): its packing is not settled; deposit again with a longer "
             "deposition.max_time, or give \"accept_unsettled\": true in /oedometer/sample to "
             "compress it anyway"}});
  }
  RunSpec dep;
  try {
    dep = parse_spec(root.spec);
  } catch (const SpecError& e) {
    throw SpecError(std::vector<SpecIssue>{
        {at, "the spec stored in " + name + " is not valid for this engine version: " + e.what()}});
  }
  const ShellGeometry& a = dep.shell;
  const ShellGeometry& b = spec.shell;
  if (a.outer_radius != b.outer_radius || a.inner_radius != b.inner_radius ||
      a.length != b.length || a.sectors != b.sectors || a.rounding_radius != b.rounding_radius ||
      dep.shell_density != spec.shell_density) {
    throw SpecError(std::vector<SpecIssue>{
        {"/shell", "the sample in " + name + " was deposited with the shell " +
                       dep.resolved.at("shell").dump() + ": give the same `shell` group"}});
  }
  const Snapshot fin = file->final_state();
  const BondTable bonds = file->bonds();
  const int sector = w.add_shape(make_shell_sector(spec.shell));
  const Quat l2b = w.shape(sector).local_to_body;
  std::map<std::int64_t, int> members;
  for (size_t b = 0; b < fin.position.size(); ++b) {
    const int id = w.add_body(sector, spec.shell_density, fin.position[b], fin.orientation[b] * l2b,
                              fin.velocity[b], fin.angular_velocity[b], false);
    w.set_cluster(id, static_cast<int>(fin.cluster[b]), members[fin.cluster[b]]++);
  }
  // Bonds: the same vertex pairs, the strengths of this spec's bond group.
  StrengthSampler strengths(spec.bond, spec.seed ^ 0x5bd1e995ull);
  for (size_t k = 0; k < bonds.interface.size();) {
    size_t end = k;
    std::vector<std::pair<int, int>> pairs;
    bool intact = true;
    for (; end < bonds.interface.size() && bonds.interface[end] == bonds.interface[k]; ++end) {
      pairs.emplace_back(bonds.vertex_a[end], bonds.vertex_b[end]);
      if (fin.bond_state && (*fin.bond_state)[end] == 0) intact = false;
    }
    const double fI = strengths.next_fI();
    if (intact) w.add_interface_at(bonds.body_a[k], bonds.body_b[k], pairs, fI, strengths.fII());
    k = end;
  }
  LoadedSample out;
  out.mould_diameter = dep.deposition.mould_diameter;
  if (const auto sum = file->summary(); sum && sum->contains("initial_height"))
    out.initial_height = sum->at("initial_height").get<double>();
  return out;
}

}  // namespace

SampleScene build_oedometer(const RunSpec& spec, std::ostream& log) {
  SampleScene out;
  const OedometerSpec& o = spec.oedometer;
  std::vector<SpecIssue> issues;
  double diameter = 0;
  nlohmann::json deposition_summary;
  if (o.source == OedometerSpec::Source::run && o.sample_file.empty()) {
    throw SpecError(std::vector<SpecIssue>{
        {"/oedometer/sample/run",
         "a sample given by run id needs the job service's run folders (dem run --runs-dir "
         "DIR reads DIR/<id>/result.h5); on the command line give {\"file\": \"<path>/result.h5\"}"}});
  }
  if (o.source == OedometerSpec::Source::deposition) {
    // Deposit inline, in the same world, then compress it.
    deposition_summary = deposit_inline(spec, o.deposition, out.scene, log);
    diameter = o.deposition.mould_diameter;
  } else {
    WorldSettings ws = world_settings(spec);
    out.scene.world = std::make_unique<World>(ws);
    const LoadedSample sample = load_sample(spec, o.sample_file, *out.scene.world);
    diameter = sample.mould_diameter;
    add_mould(*out.scene.world, diameter);
    if (sample.initial_height) {
      log << "upper plate at the deposition's h0 = " << *sample.initial_height << " m\n";
    } else {
      log << "the deposition result has no h0 (an older engine): upper plate on the highest skin point\n";
    }
    add_top_plate(*out.scene.world, sample.initial_height.value_or(packing_top(*out.scene.world)));
  }
  World& w = *out.scene.world;
  w.dissolve_rigid_groups();  // the shells are 12 bonded sectors again
  // The compression's skin (an inline deposition ran with its own, wider one).
  w.set_neighbor_skin(spec.contact.neighbor_skin.value_or(0.2 * spec.shell.rounding_radius));
  // The compression's phase parameters (an inline deposition ran with its own).
  StepParams phase = w.params();
  phase.friction = o.friction;
  phase.wall_friction = spec.contact.wall_friction;
  phase.bonds_breakable = true;
  w.set_params(phase);
  w.wall(kTop).velocity = Vec3(0, 0, -o.plate_velocity);
  // The compression's time step: the bonded rings are elastic again. (No
  // overlap check: a packed sample rests on its contacts' overlaps.)
  choose_time_step(spec, out.scene, issues);
  if (!issues.empty()) throw SpecError(issues);
  out.driver = std::make_unique<OedometerDriver>(spec, w, diameter, deposition_summary);
  return out;
}

}  // namespace tube
