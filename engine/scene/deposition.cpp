// The deposition run (sample.hpp): shells placed on a grid in the mould fall
// under gravity with unbreakable bonds and rest, optionally seated under a plate.
#include "scene/deposition.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <ostream>
#include <random>
#include <sstream>

#include "observe/history.hpp"
#include "observe/void_ratios.hpp"
#include "scene/mould.hpp"
#include "scene/sample.hpp"
#include "scene/shells.hpp"

namespace tube {

namespace {

// Uniform double in [0, 1) from the top 53 bits: the same on every platform
// (std::uniform_real_distribution is not specified bit for bit).
double uniform(std::mt19937_64& rng) { return static_cast<double>(rng() >> 11) * 0x1.0p-53; }

// Uniformly random rotation (Shoemake 1992).
Quat random_rotation(std::mt19937_64& rng) {
  const double u1 = uniform(rng), u2 = 2 * M_PI * uniform(rng), u3 = 2 * M_PI * uniform(rng);
  const double a = std::sqrt(1 - u1), b = std::sqrt(u1);
  return Quat(a * std::sin(u2), a * std::cos(u2), b * std::sin(u3), b * std::cos(u3)).normalized();
}

// Uniformly random unit vector.
Vec3 random_direction(std::mt19937_64& rng) {
  const double z = 2 * uniform(rng) - 1, phi = 2 * M_PI * uniform(rng);
  const double s = std::sqrt(std::max(0.0, 1 - z * z));
  return Vec3(s * std::cos(phi), s * std::sin(phi), z);
}

// The seating plate's stress must be within this fraction of seating_stress
// for the sample to count as seated.
constexpr double kSeatingTolerance = 0.05;
// With a seating plate, the kinetic energy need only fall below this multiple
// of the rest threshold: first for the plate to come down (the shells have
// landed; the plate's settling does the rest), then, with the plate held, for
// the sample to count as seated. A packing under a plate creeps (its shells
// keep sliding by micrometres), so stillness there is the plate's: it must
// also move slower than the rest criterion's speed.
constexpr double kSeatedEnergyFactor = 10;

class DepositionDriver : public RunDriver {
 public:
  DepositionDriver(const RunSpec& spec, const DepositionSpec& d, const World& w)
      : spec_(spec), d_(d), vol_(w, d.mould_diameter, spec.shell) {
    add_columns(RunKind::deposition, names_, units_);
    double cluster_mass = 0;
    for (int b = 0; b < w.body_count(); ++b) cluster_mass += w.mass(b);
    cluster_mass /= std::max(1, w.cluster_count());
    top0_ = packing_top(w);
    threshold_ = d.rest_kinetic_energy * w.cluster_count() * cluster_mass *
                 std::max(1e-12, d.gravity.norm()) * spec.shell.outer_radius;
    // The speed a shell has at the rest criterion's energy per shell (m/s).
    rest_speed_ = std::sqrt(2 * d.rest_kinetic_energy * std::max(1e-12, d.gravity.norm()) *
                            spec.shell.outer_radius);
  }
  const std::vector<std::string>& names() const override { return names_; }
  const std::vector<std::string>& units() const override { return units_; }

  bool seating() const { return d_.seating_stress > 0; }
  bool seated_phase() const { return phase_ == kSeating; }
  double plate_height(const World& w) const {
    return w.walls()[kTop].point.z() - w.walls()[kBottom].point.z();
  }
  // Axial stress the seating plate carries: its force over the mould's
  // cross-section (Pa, > 0 in compression).
  double plate_stress(const World& w) const { return w.walls()[kTop].force.z() / vol_.area(); }
  // h0 of the sample as it stands (m): the seating plate's height once it is
  // down, else the highest skin point.
  double height(const World& w) const { return seated_phase() ? plate_height(w) : packing_top(w); }

  std::vector<double> row(const World& w) const override {
    max_overlap_ = std::max(max_overlap_, w.max_overlap());
    std::vector<double> r;
    add_common_values(w, r);
    const double h = height(w);
    r.push_back(packing_top(w));
    r.push_back(w.cluster_count() / (vol_.area() * h));
    r.push_back(vol_.e(h));
    r.push_back(vol_.e_star(w, h));
    r.push_back(seated_phase() ? plate_height(w) : std::numeric_limits<double>::quiet_NaN());
    r.push_back(seated_phase() ? plate_stress(w) : 0.0);
    return r;
  }
  // Rest, checked after every step. Falling: the kinetic energy below the
  // threshold. Seated: below 10 x the threshold, the plate slower than
  // rest_speed_, and the plate stress within kSeatingTolerance of its target
  // at every step (seating_test "every_step") or on average over the window
  // ("window_mean": the window restarts when a full one averages outside).
  void observe(const World& w) override {
    bool quiet = w.kinetic_energy() < (seating() ? kSeatedEnergyFactor : 1.0) * threshold_;
    const double ratio = seated_phase() ? plate_stress(w) / d_.seating_stress : 1.0;
    const bool mean_test = seated_phase() && d_.seating_window_mean;
    if (seated_phase())
      quiet = quiet && (mean_test || std::abs(ratio - 1) <= kSeatingTolerance) &&
              std::abs(w.walls()[kTop].velocity.z()) <= rest_speed_;
    if (!quiet) {
      rest_since_ = -1;
      return;
    }
    if (rest_since_ < 0 || (mean_test && window_full(w) && !window_mean_ok())) {
      rest_since_ = w.time();
      window_sum_ = 0;
      window_n_ = 0;
    }
    if (mean_test) {
      window_sum_ += ratio;
      ++window_n_;
    }
  }
  bool window_full(const World& w) const { return w.time() - rest_since_ >= d_.rest_time; }
  bool window_mean_ok() const {
    return window_n_ > 0 && std::abs(window_sum_ / static_cast<double>(window_n_) - 1) <= kSeatingTolerance;
  }
  // The seating plate (h0 as an oedometer measures it, deposition.seating_stress):
  // once the fallen sample is at rest the plate is put down on its highest skin
  // point and servo-controlled towards the target stress sigma_0,
  //   v_z = -clamp(G (sigma_0 - sigma), -v_max, v_max)   (m/s),
  // with the gain G = min(v_max / sigma_0, A / (2 k dt)): k = k_n x the plate's
  // active contacts bounds the stiffness the plate pushes against, so that one
  // step closes at most half of the stress error, sigma_{n+1} - sigma_0 =
  // (1 - k G dt / A)(sigma_n - sigma_0) with 0 < k G dt / A <= 1/2: no overshoot,
  // whatever the step. A: the mould's cross-section (m^2).
  void control(World& w) override {
    if (!seating()) return;
    if (phase_ == kFalling) {
      if (!at_rest(w)) return;
      phase_ = kSeating;
      seat_start_ = w.time();
      rest_since_ = -1;
      w.wall(kTop).point.z() = packing_top(w);  // touching the highest skin point
    }
    int active = 0;
    for (const WallContact& c : w.wall_contacts()) active += c.wall == kTop && c.active;
    const double area = vol_.area(), target = d_.seating_stress, vmax = d_.seating_velocity;
    const double k = w.settings().kn * std::max(1, active);
    const double gain = std::min(vmax / target, 0.5 * area / (k * w.params().dt));
    const double v = std::clamp(gain * (target - plate_stress(w)), -vmax, vmax);
    w.wall(kTop).velocity = Vec3(0, 0, -v);
  }
  bool at_rest(const World& w) const {
    return rest_since_ >= 0 && window_full(w) &&
           (!(seated_phase() && d_.seating_window_mean) || window_mean_ok());
  }
  // The sample is ready: at rest, and seated when a seating stress is asked for.
  bool settled(const World& w) const { return at_rest(w) && (!seating() || seated_phase()); }
  bool finished(const World& w) const override { return settled(w) || w.time() >= d_.max_time; }
  // Progress estimate: the top layer's free fall, sqrt(2 h / g), plus half a
  // second of settling and, with a seating plate, 0.3 s of seating (capped by
  // max_time; the rest criterion may end it earlier or later, so this is only
  // what the ETA is made of).
  double fraction(const World& w) const override {
    const double g = std::max(1e-12, d_.gravity.norm());
    const double expected =
        std::min(d_.max_time, std::sqrt(2 * top0_ / g) + 0.5 + (seating() ? 0.3 : 0.0));
    return std::min(settled(w) ? 1.0 : 0.99, w.time() / expected);
  }
  void summarize(const World& w, nlohmann::json& s) const override {
    const double h = height(w);
    s["shells"] = w.cluster_count();
    s["sectors"] = w.body_count();
    s["mould_diameter"] = d_.mould_diameter;
    if (d_.preset) s["preset"] = *d_.preset;
    s["packing_height"] = packing_top(w);  // m, highest skin point
    s["initial_height"] = h;               // m, h0
    s["height_definition"] = seated_phase() ? "seated plate" : "highest skin point";
    if (seating()) {
      s["seating_stress"] = d_.seating_stress;  // Pa, the target
      s["plate_stress"] = seated_phase() ? plate_stress(w) : 0.0;  // Pa, at the end
      s["seating_time"] = seated_phase() ? w.time() - seat_start_ : 0.0;  // s, simulated
      s["seating_test"] = d_.seating_window_mean ? "window_mean" : "every_step";
      if (d_.seating_window_mean && window_n_ > 0)  // Pa, over the last window
        s["plate_stress_window_mean"] = d_.seating_stress * window_sum_ / static_cast<double>(window_n_);
    }
    s["number_density"] = w.cluster_count() / (vol_.area() * h);
    s["void_ratio"] = vol_.e(h);
    s["void_ratio_star"] = vol_.e_star(w, h);
    s["at_rest"] = settled(w);
    s["rest_threshold_J"] = threshold_;
    s["max_overlap_at_rows"] = std::max(max_overlap_, w.max_overlap());  // m
    s["broken_interfaces"] = w.broken_interfaces();
  }
  // The window's sums only with seating_test "window_mean", so that the
  // checkpoints of "every_step" runs keep the layout they had before it.
  void save(BlobWriter& o) const override {
    o.put(rest_since_);
    o.put(max_overlap_);
    o.put(phase_);
    o.put(seat_start_);
    if (d_.seating_window_mean) {
      o.put(window_sum_);
      o.put(window_n_);
    }
  }
  void load(BlobReader& in) override {
    rest_since_ = in.get<double>();
    max_overlap_ = in.get<double>();
    phase_ = in.get<std::int32_t>();
    seat_start_ = in.get<double>();
    if (d_.seating_window_mean) {
      window_sum_ = in.get<double>();
      window_n_ = in.get<std::int64_t>();
    }
  }
  std::string describe(const World& w) const override {
    std::ostringstream os;
    os << "deposition of " << w.cluster_count() << " shells (" << w.body_count()
       << " sectors) into a mould of diameter " << d_.mould_diameter << " m, friction "
       << d_.friction;
    if (seating()) os << ", then seated under a plate at " << d_.seating_stress << " Pa";
    return os.str();
  }

 private:
  static constexpr std::int32_t kFalling = 0, kSeating = 1;
  const RunSpec& spec_;
  DepositionSpec d_;
  SampleVolumes vol_;
  std::vector<std::string> names_, units_;
  double threshold_ = 0;
  double rest_speed_ = 0;
  double top0_ = 0;  // initial top of the shells (m)
  double rest_since_ = -1;
  std::int32_t phase_ = kFalling;
  double seat_start_ = 0;  // simulated time the seating plate was put down (s)
  // seating_test "window_mean": the sum of plate stress / target over the
  // steps of the current rest window, and their number.
  double window_sum_ = 0;
  std::int64_t window_n_ = 0;
  mutable double max_overlap_ = 0;  // deepest contact overlap seen at history rows (m)
};

// Places the shells of a deposition into `w` (which holds no bodies yet).
void place_shells(const RunSpec& spec, const DepositionSpec& d, World& w, const std::string& at) {
  int sector = -1;
  try {
    sector = w.add_shape(make_shell_sector(spec.shell));
  } catch (const std::invalid_argument& e) {
    throw SpecError(std::vector<SpecIssue>{{"/shell", e.what()}});
  }
  const ShellGeometry& g = spec.shell;
  const double rb = std::hypot(g.outer_radius, 0.5 * g.length);  // bounding sphere of a shell
  const double a = 2 * rb + d.grid_gap;
  const double reach = 0.5 * d.mould_diameter - rb - d.grid_gap;  // centres within this radius
  std::vector<Vec3> layer;
  const int m = reach > 0 ? static_cast<int>(std::floor(reach / a)) : -1;
  for (int i = -m; i <= m; ++i)
    for (int j = -m; j <= m; ++j)
      if (std::hypot(i * a, j * a) <= reach) layer.emplace_back(i * a, j * a, 0);
  if (layer.empty()) {
    std::ostringstream os;
    os << "no shell fits in the mould: a shell's bounding sphere has radius " << rb
       << " m, so the mould needs a diameter of at least " << 2 * (rb + d.grid_gap) << " m";
    throw SpecError(std::vector<SpecIssue>{{at + "/mould_diameter", os.str()}});
  }
  std::mt19937_64 rng(spec.seed);
  StrengthSampler strengths(spec.bond, spec.seed ^ 0x5bd1e995ull);
  for (int k = 0; k < d.clusters; ++k) {
    const int level = k / static_cast<int>(layer.size());
    const Vec3 c = layer[k % layer.size()] + Vec3(0, 0, d.grid_gap + rb + level * a);
    Quat q;
    if (d.horizontal) {  // axis (local z) in the horizontal plane
      const double azimuth = 2 * M_PI * uniform(rng), spin = 2 * M_PI * uniform(rng);
      q = Quat(Eigen::AngleAxisd(azimuth, Vec3::UnitZ())) *
          Quat(Eigen::AngleAxisd(M_PI / 2, Vec3::UnitY())) *
          Quat(Eigen::AngleAxisd(spin, Vec3::UnitZ()));
    } else {
      q = random_rotation(rng);
    }
    const Vec3 v = d.initial_speed * random_direction(rng);
    const std::vector<int> bodies =
        add_shell(w, sector, g.sectors, spec.shell_density, c, q, v, Vec3::Zero(), k, strengths);
    if (d.rigid_shells) w.add_rigid_group(bodies);
  }
}

// Where a deposition parks its upper plate while the shells fall: 1 m above
// their top plus the height initial_speed can throw a shell (m).
double parking_height(const World& w, const DepositionSpec& d) {
  const double g = std::max(1e-12, d.gravity.norm());
  return packing_top(w) + 1.0 + d.initial_speed * d.initial_speed / g;
}

WorldSettings deposition_settings(const RunSpec& spec, const DepositionSpec& d) {
  WorldSettings ws = world_settings(spec);
  ws.gravity = d.gravity;
  ws.friction = d.friction;
  ws.wall_friction = d.wall_friction;
  // Falling shells: list rebuilds dominate the cost; a wider skin makes them
  // rarer (measured on sample 6: 4.4x fewer, 1.6x faster overall at r).
  if (!spec.contact.neighbor_skin) ws.neighbor_skin = spec.shell.rounding_radius;
  ws.bonds_breakable = false;  // the paper raises f* so that nothing breaks (section 3.1)
  return ws;
}

// The world of a deposition in scene.world: shells, mould, parked plate, time step.
// at: the pointer of the deposition group, for messages.
void build_deposition_world(const RunSpec& spec, const DepositionSpec& d, const std::string& at,
                            BuiltScene& scene) {
  scene.world = std::make_unique<World>(deposition_settings(spec, d));
  World& w = *scene.world;
  place_shells(spec, d, w, at);
  add_mould(w, d.mould_diameter);
  add_top_plate(w, parking_height(w, d));
  std::vector<SpecIssue> issues;
  check_initial_overlaps(spec, w, issues);
  choose_time_step(spec, scene, issues);
  if (!issues.empty()) throw SpecError(issues);
}

}  // namespace

SampleScene build_deposition(const RunSpec& spec) {
  SampleScene out;
  build_deposition_world(spec, spec.deposition, "/deposition", out.scene);
  out.driver = std::make_unique<DepositionDriver>(spec, spec.deposition, *out.scene.world);
  return out;
}

nlohmann::json deposit_inline(const RunSpec& spec, const DepositionSpec& d, BuiltScene& scene,
                              std::ostream& log) {
  build_deposition_world(spec, d, "/oedometer/sample/deposition", scene);
  World& w = *scene.world;
  DepositionDriver dep(spec, d, w);
  log << "inline " << dep.describe(w) << "\n";
  w.prepare();
  dep.observe(w);
  while (!dep.finished(w)) {
    dep.control(w);
    w.step();
    dep.observe(w);
    if (w.diagnostics().any()) break;  // the run loop reports it
  }
  nlohmann::json summary;
  dep.summarize(w, summary);
  log << "inline deposition done at t = " << w.time() << " s: " << summary.dump() << "\n";
  // The seating plate stays where it measured h0; without seating it is still
  // parked: put it on the highest skin point.
  if (!dep.seated_phase()) w.wall(kTop).point.z() = packing_top(w);
  return summary;
}

}  // namespace tube
