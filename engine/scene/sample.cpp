#include "scene/sample.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <map>
#include <optional>
#include <random>
#include <sstream>

#include "io/result_file.hpp"
#include "observe/fit.hpp"
#include "observe/history.hpp"
#include "scene/shells.hpp"
#include "spec/parse.hpp"

namespace tube {

namespace {

constexpr int kBottom = 0, kMould = 1, kTop = 2;  // wall indices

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

// Volumes of a sample in the mould (DESIGN.md section 2, paper Eqs. 3.1, 3.2):
//   e  = (V_tot - V_s) / V_s,
//   e* = (V_tot - V_s - V*) / (V_s + V*),  V* = sum over intact clusters of
//        (pi R_ext^2 L - V_s,cluster), the hollow of the tubes still closed.
struct SampleVolumes {
  double mould_radius = 0;    // m
  double envelope = 0;        // pi R_ext^2 L of one shell (m^3)
  double solid = 0;           // V_s: all bodies (m^3)
  std::vector<double> cluster_solid;  // V_s of each cluster (m^3)

  SampleVolumes(const World& w, double mould_diameter, const ShellGeometry& g)
      : mould_radius(0.5 * mould_diameter),
        envelope(M_PI * g.outer_radius * g.outer_radius * g.length),
        cluster_solid(w.cluster_count(), 0.0) {
    for (int b = 0; b < w.body_count(); ++b) {
      solid += w.volume(b);
      if (w.cluster(b) >= 0) cluster_solid[w.cluster(b)] += w.volume(b);
    }
  }
  double area() const { return M_PI * mould_radius * mould_radius; }
  // V* of the clusters with no broken interface (m^3).
  double hollow(const World& w) const {
    std::vector<std::uint8_t> broken(cluster_solid.size(), 0);
    for (const BondInterface& f : w.interfaces())
      if (!f.intact && w.cluster(f.a) >= 0) broken[w.cluster(f.a)] = 1;
    double v = 0;
    for (size_t c = 0; c < cluster_solid.size(); ++c)
      if (!broken[c]) v += envelope - cluster_solid[c];
    return v;
  }
  double e(double height) const { return (area() * height - solid) / solid; }
  double e_star(const World& w, double height) const {
    const double vstar = hollow(w);
    return (area() * height - solid - vstar) / (solid + vstar);
  }
};

// Top of the packing: the highest point of any body's skin (m).
double packing_top(const World& w) {
  double top = -std::numeric_limits<double>::infinity();
  for (int b = 0; b < w.body_count(); ++b) {
    const Mat3 R = w.body_orientation(b).toRotationMatrix();
    const Shape& s = w.shape(w.body_shape(b));
    for (const Vec3& v : s.vertices) top = std::max(top, (w.position(b) + R * v).z() + s.radius);
  }
  return top;
}

// The upper plate "top" (normal -z), at height z. A deposition parks it far
// above the falling shells until it seats them (DepositionDriver::control).
void add_top_plate(World& w, double z) {
  Wall top;
  top.name = "top";
  top.point = Vec3(0, 0, z);
  top.normal = -Vec3::UnitZ();
  w.add_wall(top);
}

void add_mould(World& w, double diameter) {
  Wall bottom;
  bottom.name = "bottom";
  bottom.point = Vec3::Zero();
  bottom.normal = Vec3::UnitZ();
  w.add_wall(bottom);
  Wall mould;
  mould.kind = Wall::Kind::cylinder;
  mould.name = "mould";
  mould.point = Vec3::Zero();
  mould.axis = Vec3::UnitZ();
  mould.radius = 0.5 * diameter;
  w.add_wall(mould);
}

// --- deposition -------------------------------------------------------------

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
    add_common_columns(names_, units_);
    for (const auto& [n, u] : std::vector<std::pair<const char*, const char*>>{
             {"packing_height", "m"}, {"number_density", "1/m^3"}, {"void_ratio", ""},
             {"void_ratio_star", ""}, {"plate_height", "m"}, {"plate_stress", "Pa"}}) {
      names_.emplace_back(n);
      units_.emplace_back(u);
    }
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
  void observe(const World& w) override {
    bool quiet = w.kinetic_energy() < (seating() ? kSeatedEnergyFactor : 1.0) * threshold_;
    if (seated_phase())
      quiet = quiet && std::abs(plate_stress(w) / d_.seating_stress - 1) <= kSeatingTolerance &&
              std::abs(w.walls()[kTop].velocity.z()) <= rest_speed_;
    if (quiet) {
      if (rest_since_ < 0) rest_since_ = w.time();
    } else {
      rest_since_ = -1;
    }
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
    const double gain = std::min(vmax / target, 0.5 * area / (k * w.settings().dt));
    const double v = std::clamp(gain * (target - plate_stress(w)), -vmax, vmax);
    w.wall(kTop).velocity = Vec3(0, 0, -v);
  }
  bool at_rest(const World& w) const { return rest_since_ >= 0 && w.time() - rest_since_ >= d_.rest_time; }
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
    }
    s["number_density"] = w.cluster_count() / (vol_.area() * h);
    s["void_ratio"] = vol_.e(h);
    s["void_ratio_star"] = vol_.e_star(w, h);
    s["at_rest"] = settled(w);
    s["rest_threshold_J"] = threshold_;
    s["max_overlap_at_rows"] = std::max(max_overlap_, w.max_overlap());  // m
    s["broken_interfaces"] = w.broken_interfaces();
  }
  void save(BlobWriter& o) const override {
    o.put(rest_since_);
    o.put(max_overlap_);
    o.put(phase_);
    o.put(seat_start_);
  }
  void load(BlobReader& in) override {
    rest_since_ = in.get<double>();
    max_overlap_ = in.get<double>();
    phase_ = in.get<std::int32_t>();
    seat_start_ = in.get<double>();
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
  if (!spec.time.dt) ws.dt = 1.0;
  return ws;
}

// --- oedometer --------------------------------------------------------------

class OedometerDriver : public RunDriver {
 public:
  OedometerDriver(const RunSpec& spec, const World& w, double mould_diameter,
                  nlohmann::json deposition)
      : spec_(spec), vol_(w, mould_diameter, spec.shell), deposition_(std::move(deposition)) {
    add_common_columns(names_, units_);
    for (const auto& [n, u] : std::vector<std::pair<const char*, const char*>>{
             {"axial_strain", ""}, {"axial_stress", "Pa"}, {"bottom_stress", "Pa"},
             {"sample_height", "m"}, {"void_ratio", ""}, {"void_ratio_star", ""},
             {"inertial_number", ""}}) {
      names_.emplace_back(n);
      units_.emplace_back(u);
    }
    h0_ = height(w);
    e0_ = vol_.e(h0_);
    double shell_solid = 0;
    for (double v : vol_.cluster_solid) shell_solid += v;
    shell_solid /= std::max<size_t>(1, vol_.cluster_solid.size());
    E0_ = vol_.envelope / shell_solid - 1;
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
    return r;
  }
  void observe(const World& w) override {
    if (w.step_count() % 50 != 0) return;
    const double eps = strain(w);
    const double d = w.cluster_count() > 0
                         ? static_cast<double>(w.broken_clusters()) / w.cluster_count()
                         : 0.0;
    curve_.push_back({eps, d});
    // Eq. 3.3 of the paper from the measured d, against the simulated e*.
    const double h = height(w);
    const double e = (1 + e0_) / std::exp(eps) - 1;
    const double estar = (e - (1 - d) * E0_) / (1 + (1 - d) * E0_);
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
    s["clusters_broken_fraction"] =
        w.cluster_count() > 0 ? static_cast<double>(w.broken_clusters()) / w.cluster_count() : 0.0;
    s["bonds_broken_fraction"] =
        w.bonds().empty() ? 0.0 : static_cast<double>(w.broken_bonds()) / w.bonds().size();
    s["void_ratio"] = vol_.e(h);
    s["void_ratio_star"] = vol_.e_star(w, h);
    const double d = w.cluster_count() > 0
                         ? static_cast<double>(w.broken_clusters()) / w.cluster_count()
                         : 0.0;
    const double e = (1 + e0_) / std::exp(strain(w)) - 1;
    s["void_ratio_star_eq33"] = (e - (1 - d) * E0_) / (1 + (1 - d) * E0_);
    s["max_deviation_e_star_eq33"] = max_dev_eq33_;
    s["max_deviation_e_hencky"] = max_dev_e_;
    if (!deposition_.is_null()) s["deposition"] = deposition_;
  }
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
  if (root.kind != "deposition") {
    throw SpecError(std::vector<SpecIssue>{
        {at, name + " is the result of a '" + root.kind + "' run, not of a deposition"}});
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

SampleScene build_deposition(const RunSpec& spec) {
  SampleScene out;
  const DepositionSpec& d = spec.deposition;
  out.scene.world = std::make_unique<World>(deposition_settings(spec, d));
  World& w = *out.scene.world;
  place_shells(spec, d, w, "/deposition");
  add_mould(w, d.mould_diameter);
  add_top_plate(w, parking_height(w, d));
  std::vector<SpecIssue> issues;
  check_initial_overlaps(spec, w, issues);
  choose_time_step(spec, out.scene, issues);
  if (!issues.empty()) throw SpecError(issues);
  out.driver = std::make_unique<DepositionDriver>(spec, d, w);
  return out;
}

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
    out.scene.world = std::make_unique<World>(deposition_settings(spec, o.deposition));
    World& w = *out.scene.world;
    place_shells(spec, o.deposition, w, "/oedometer/sample/deposition");
    add_mould(w, o.deposition.mould_diameter);
    add_top_plate(w, parking_height(w, o.deposition));
    check_initial_overlaps(spec, w, issues);
    choose_time_step(spec, out.scene, issues);
    if (!issues.empty()) throw SpecError(issues);
    DepositionDriver dep(spec, o.deposition, w);
    log << "inline " << dep.describe(w) << "\n";
    w.prepare();
    dep.observe(w);
    while (!dep.finished(w)) {
      dep.control(w);
      w.step();
      dep.observe(w);
      if (w.diagnostics().any()) break;  // the run loop reports it
    }
    dep.summarize(w, deposition_summary);
    log << "inline deposition done at t = " << w.time() << " s: " << deposition_summary.dump() << "\n";
    diameter = o.deposition.mould_diameter;
    // The seating plate stays where it measured h0; without seating it is still
    // parked: put it on the highest skin point.
    if (!dep.seated_phase()) w.wall(kTop).point.z() = packing_top(w);
  } else {
    WorldSettings ws = world_settings(spec);
    if (!spec.time.dt) ws.dt = 1.0;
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
  w.settings().friction = o.friction;
  w.settings().wall_friction = spec.contact.wall_friction;  // an inline deposition had its own
  w.settings().bonds_breakable = true;
  w.wall(kTop).velocity = Vec3(0, 0, -o.plate_velocity);
  // The compression's time step: the bonded rings are elastic again. (No
  // overlap check: a packed sample rests on its contacts' overlaps.)
  choose_time_step(spec, out.scene, issues);
  if (!issues.empty()) throw SpecError(issues);
  out.driver = std::make_unique<OedometerDriver>(spec, w, diameter, deposition_summary);
  return out;
}

}  // namespace tube
