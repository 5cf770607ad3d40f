#include "scene/radial.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <map>
#include <sstream>

#include "observe/fit.hpp"
#include "observe/history.hpp"
#include "scene/shells.hpp"

namespace tube {

namespace {

constexpr int kLower = 0, kUpper = 1;  // wall indices

class RadialDriver : public RunDriver {
 public:
  RadialDriver(const RunSpec& spec, const World& w, std::vector<int> shell)
      : spec_(spec), shell_(std::move(shell)), z0_(w.walls()[kUpper].point.z()) {
    add_columns(RunKind::radial, names_, units_);
    // Without max_displacement: the run ends once the shell has broken, the
    // upper plate has carried no force and no interface has broken over this
    // much further travel (m); and in any case at the shell's inner diameter.
    quiet_travel_ = 0.1 * spec.shell.rounding_radius;
    limit_ = spec.radial.max_displacement.value_or(2 * spec.shell.inner_radius);
  }

  const std::vector<std::string>& names() const override { return names_; }
  const std::vector<std::string>& units() const override { return units_; }

  double travel(const World& w) const { return z0_ - w.walls()[kUpper].point.z(); }
  // Displacement of the upper plate since it first touched the shell (m).
  double displacement(const World& w) const {
    return first_contact_ ? travel(w) - contact_travel_ : 0.0;
  }
  double plate_force(const World& w) const { return w.walls()[kUpper].force.z(); }

  std::vector<double> row(const World& w) const override {
    std::vector<double> r;
    add_common_values(w, r);
    r.push_back(displacement(w));
    r.push_back(plate_force(w));
    r.push_back(-w.walls()[kLower].force.z());
    return r;
  }

  void observe(const World& w) override {
    const double f = plate_force(w);
    if (!first_contact_ && f > 0) {
      first_contact_ = true;
      contact_travel_ = travel(w);
    }
    const double d = displacement(w);
    // The peak is the rupture force: the largest force up to the step whose
    // forces broke the first interface. What follows is the fragments' rattle
    // (max_force_after_rupture).
    const bool intact = w.broken_interfaces() == 0 ||
                        w.breaks().front().step == w.step_count();
    if (first_contact_ && intact && f > peak_) {
      peak_ = f;
      peak_displacement_ = d;
      peak_step_ = w.step_count();
    }
    if (!intact) after_peak_ = std::max(after_peak_, f);
    if (first_contact_ && w.broken_interfaces() == 0) curve_.push_back({d, f});
    if (w.broken_interfaces() > 0 && breaks_seen_ == 0) first_break_displacement_ = d;
    if (f > 0 || w.broken_interfaces() != breaks_seen_) last_event_travel_ = travel(w);
    breaks_seen_ = w.broken_interfaces();
  }

  bool finished(const World& w) const override {
    if (displacement(w) >= limit_) return true;
    if (spec_.radial.max_displacement) return false;
    return w.broken_interfaces() > 0 && fragments(w).size() > 1 && plate_force(w) <= 0 &&
           travel(w) - last_event_travel_ >= quiet_travel_;
  }

  double fraction(const World& w) const override {
    return std::clamp(displacement(w) / limit_, 0.0, 1.0);
  }

  // Sizes of the shell's fragments (sectors each), largest first.
  std::vector<int> fragments(const World& w) const {
    const std::vector<int> frag = w.fragment_of();
    std::map<int, int> size;
    for (int b : shell_) ++size[frag[b]];
    std::vector<int> out;
    for (const auto& [id, n] : size) out.push_back(n);
    std::sort(out.rbegin(), out.rend());
    return out;
  }

  // Initial stiffness: least-squares slope of force against displacement over
  // the loading branch between 10 % and 50 % of the peak force, before any break
  // (N/m). NaN when there are fewer than 3 such points.
  double initial_stiffness() const {
    const double lo = 0.1 * peak_, hi = 0.5 * peak_;
    return least_squares_slope(curve_, [&](double, double f) { return f >= lo && f <= hi; });
  }

  void summarize(const World& w, nlohmann::json& s) const override {
    const std::vector<int> sizes = fragments(w);
    s["peak_force"] = peak_;
    s["displacement_at_peak"] = peak_displacement_;
    s["step_at_peak"] = peak_step_;
    s["max_force_after_rupture"] = after_peak_;
    if (!w.breaks().empty()) s["first_break_displacement"] = first_break_displacement_;
    s["initial_stiffness"] = initial_stiffness();
    s["fragments"] = sizes.size();
    s["fragment_sizes"] = sizes;
    s["broken_interfaces"] = w.broken_interfaces();
    s["final_plate_force"] = plate_force(w);
    s["final_displacement"] = displacement(w);
    s["orientation"] = spec_.radial.orientation;
    s["stopped_by"] = displacement(w) >= limit_
                          ? (spec_.radial.max_displacement ? "max_displacement" : "safety_limit")
                          : "unloaded";
  }

  void save(BlobWriter& o) const override {
    o.put(first_contact_);
    o.put(contact_travel_);
    o.put(peak_);
    o.put(peak_displacement_);
    o.put(after_peak_);
    o.put(peak_step_);
    o.put(first_break_displacement_);
    o.put(last_event_travel_);
    o.put(breaks_seen_);
    o.put_vector(curve_);
  }
  void load(BlobReader& in) override {
    first_contact_ = in.get<bool>();
    contact_travel_ = in.get<double>();
    peak_ = in.get<double>();
    peak_displacement_ = in.get<double>();
    after_peak_ = in.get<double>();
    peak_step_ = in.get<std::int64_t>();
    first_break_displacement_ = in.get<double>();
    last_event_travel_ = in.get<double>();
    breaks_seen_ = in.get<std::int64_t>();
    curve_ = in.get_vector<std::array<double, 2>>();
  }

  std::string describe(const World& w) const override {
    std::ostringstream os;
    os << "radial compression of one " << shell_.size() << "-sector shell, plate at "
       << spec_.radial.plate_velocity << " m/s, orientation " << spec_.radial.orientation
       << ", " << w.bonds().size() << " bonds";
    return os.str();
  }

 private:
  const RunSpec& spec_;
  std::vector<int> shell_;
  double z0_;
  std::vector<std::string> names_, units_;
  double quiet_travel_ = 0, limit_ = 0;
  bool first_contact_ = false;
  double contact_travel_ = 0;
  double peak_ = 0, peak_displacement_ = 0, after_peak_ = 0;
  std::int64_t peak_step_ = 0;
  double first_break_displacement_ = 0;
  double last_event_travel_ = 0;
  std::int64_t breaks_seen_ = 0;
  std::vector<std::array<double, 2>> curve_;  // (displacement, force) before breaking
};

}  // namespace

RadialScene build_radial(const RunSpec& spec) {
  RadialScene out;
  std::vector<SpecIssue> issues;
  WorldSettings ws = world_settings(spec);
  out.scene.world = std::make_unique<World>(ws);
  World& w = *out.scene.world;
  int sector = -1;
  try {
    sector = w.add_shape(make_shell_sector(spec.shell));
  } catch (const std::invalid_argument& e) {
    throw SpecError(std::vector<SpecIssue>{{"/shell", e.what()}});
  }
  // Cut planes sit at the angles pi/N + 2 pi k/N + psi about the shell's axis
  // (shells.hpp); the axis turned from z to y maps the angle 3 pi/2 to straight
  // up, so psi0 puts a cut plane there.
  const int n = spec.shell.sectors;
  const double psi0 = std::fmod(1.5 * M_PI - M_PI / n, 2 * M_PI / n);
  const Quat q = Quat(Eigen::AngleAxisd(-M_PI / 2, Vec3::UnitX())) *
                 Quat(Eigen::AngleAxisd(psi0 + spec.radial.orientation_angle, Vec3::UnitZ()));
  StrengthSampler strengths(spec.bond, spec.seed);
  const std::vector<int> shell = add_shell(w, sector, n, spec.shell_density, Vec3::Zero(),
                                           q.normalized(), Vec3::Zero(), Vec3::Zero(), 0, strengths);
  // Plates touching the skin: the extreme vertex spheres along z.
  double zmin = std::numeric_limits<double>::infinity(), zmax = -zmin;
  for (int b : shell) {
    const Mat3 R = w.body_orientation(b).toRotationMatrix();
    for (const Vec3& v : w.shape(w.body_shape(b)).vertices) {
      const double z = (w.position(b) + R * v).z();
      zmin = std::min(zmin, z - spec.shell.rounding_radius);
      zmax = std::max(zmax, z + spec.shell.rounding_radius);
    }
  }
  Wall lower;
  lower.name = "lower";
  lower.point = Vec3(0, 0, zmin);
  lower.normal = Vec3::UnitZ();
  Wall upper;
  upper.name = "upper";
  upper.point = Vec3(0, 0, zmax);
  upper.normal = -Vec3::UnitZ();
  upper.velocity = Vec3(0, 0, -spec.radial.plate_velocity);
  w.add_wall(lower);
  w.add_wall(upper);
  check_initial_overlaps(spec, w, issues);
  choose_time_step(spec, out.scene, issues);
  if (!issues.empty()) throw SpecError(issues);
  out.driver = std::make_unique<RadialDriver>(spec, w, shell);
  return out;
}

}  // namespace tube
