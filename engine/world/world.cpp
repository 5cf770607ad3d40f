#include "world/world.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <sstream>
#include <stdexcept>

#include <omp.h>

#include "collision/distance.hpp"
#include "law/contact_law.hpp"
#include "world/rotation.hpp"

namespace tube {

World::World(const WorldSettings& settings) : settings_(settings) {
  set_params(StepParams::from(settings_));
}

void World::set_params(const StepParams& p) {
  auto check = [](bool ok, const char* what) {
    if (!ok) throw std::invalid_argument(what);
  };
  check(p.dt >= 0 && std::isfinite(p.dt), "time step must be >= 0 (0: chosen before the first step)");
  check(p.adaptive_dt_fraction >= 0 && p.adaptive_dt_fraction < 1,
        "adaptive time-step fraction must be in [0, 1)");
  check(p.friction >= 0 && std::isfinite(p.friction), "friction must be >= 0");
  check(p.wall_friction >= 0 && std::isfinite(p.wall_friction), "wall friction must be >= 0");
  params_ = p;
}

void World::set_dt(double dt) {
  if (!(dt > 0) || !std::isfinite(dt)) throw std::invalid_argument("time step must be > 0");
  params_.dt = dt;
}

// Seconds per phase of a step, added into a StepProfile: lap(phase) charges
// the time since the previous lap (or the start) to that phase. With no
// profile it reads no clock.
class World::PhaseClock {
 public:
  explicit PhaseClock(StepProfile* profile)
      : profile_(profile), t_(profile ? omp_get_wtime() : 0) {}
  void lap(double StepProfile::*phase) {
    if (!profile_) return;
    const double now = omp_get_wtime();
    profile_->*phase += now - t_;
    t_ = now;
  }
  bool on() const { return profile_ != nullptr; }

 private:
  StepProfile* profile_;
  double t_;
};

namespace {

// The capsule of a core (CoreCapsule): its segment runs along the body axis
// of the largest vertex extent, between the extreme vertex projections, through
// the centre of the vertices' bounding box in the two other axes; its radius is
// the largest vertex distance from the segment, so the convex core lies inside.
// Grown by 1e-9 of the shape's size, so that round-off in the culling tests
// can never reject a feature that the exact tests would keep.
CoreCapsule core_capsule(const Shape& shape) {
  CoreCapsule c;
  if (shape.vertices.empty()) return c;
  Vec3 lo = shape.vertices.front(), hi = lo;
  for (const Vec3& v : shape.vertices) {
    lo = lo.cwiseMin(v);
    hi = hi.cwiseMax(v);
  }
  int axis = 0;
  const Vec3 ext = hi - lo;
  for (int k = 1; k < 3; ++k)
    if (ext[k] > ext[axis]) axis = k;
  c.centre = 0.5 * (lo + hi);
  c.half = Vec3::Zero();
  c.half[axis] = 0.5 * ext[axis];
  const Vec3 p0 = c.centre - c.half, p1 = c.centre + c.half;
  double r2 = 0;
  for (const Vec3& v : shape.vertices) r2 = std::max(r2, point_segment_dist2(v, p0, p1));
  const double size = ext.norm() + shape.radius;
  c.core_radius = std::sqrt(r2) + 1e-9 * size;
  return c;
}

}  // namespace

int World::add_shape(Shape shape) {
  // Rotational mobility at the contact points, for the time-step estimate: for a
  // unit force at lever arm p (body frame, principal axes), the angular
  // acceleration per unit force is I^-1 (p x d); its largest projection back on
  // the contact point velocity is lambda_max(P^T I^-1 P), P = [p]_x. Per unit
  // density here; divided by the density at add_body.
  double worst = 0;
  const Vec3 inv_i = shape.principal_inertia.cwiseInverse();
  auto lever = [&](const Vec3& p) {
    Mat3 P;
    P << 0, -p.z(), p.y(), p.z(), 0, -p.x(), -p.y(), p.x(), 0;
    const Mat3 m = P.transpose() * inv_i.asDiagonal() * P;
    Eigen::SelfAdjointEigenSolver<Mat3> es(m, Eigen::EigenvaluesOnly);
    worst = std::max(worst, es.eigenvalues().maxCoeff());
  };
  for (const Vec3& v : shape.vertices) {
    const double len = v.norm();
    // Contact points sit on the vertex sphere: lever arm up to |v| + r.
    const Vec3 dir = len > 0 ? Vec3(v / len) : Vec3::UnitX();
    lever(dir * (len + shape.radius));
    if (len > 0) {
      // Tangential forces at a sphere's surface act at r from its centre in any
      // direction orthogonal to the normal: cover the two other axes too.
      lever(dir.unitOrthogonal() * (len + shape.radius));
    }
  }
  model_.shape_capsule.push_back(core_capsule(shape));
  model_.shapes.push_back(std::move(shape));
  model_.shape_rot_mobility.push_back(worst);
  return static_cast<int>(model_.shapes.size()) - 1;
}

int World::add_body(int s, double density, const Vec3& position, const Quat& orientation,
                    const Vec3& velocity, const Vec3& angular_velocity, bool driven) {
  if (s < 0 || s >= shape_count()) throw std::out_of_range("unknown shape index");
  if (!(density > 0)) throw std::invalid_argument("density must be > 0");
  const Shape& sh = model_.shapes[s];
  const int b = body_count();
  model_.shape.push_back(s);
  const double m = density * sh.volume;
  model_.mass.push_back(m);
  model_.inv_mass.push_back(driven ? 0.0 : 1.0 / m);
  const Vec3 inertia = density * sh.principal_inertia;
  model_.inertia.push_back(inertia);
  model_.inv_inertia.push_back(driven ? Vec3::Zero() : Vec3(inertia.cwiseInverse()));
  model_.driven.push_back(driven ? 1 : 0);
  model_.radius.push_back(sh.radius);
  model_.bound.push_back(sh.bounding_radius);

  model_.voff.push_back(static_cast<int>(scratch_.wv.size()));
  model_.eoff.push_back(static_cast<int>(model_.edge.size()));
  model_.foff.push_back(static_cast<int>(model_.fstart.size()));
  const int v0 = model_.voff.back();
  for (size_t k = 0; k < sh.vertices.size(); ++k) {
    scratch_.wv.push_back(Vec3::Zero());
    model_.vbody.push_back(b);
    // Neighbours of the vertex along the core's edges (global indices).
    for (const auto& e : sh.edges) {
      if (e[0] == static_cast<int>(k)) model_.vnbr.push_back(v0 + e[1]);
      if (e[1] == static_cast<int>(k)) model_.vnbr.push_back(v0 + e[0]);
    }
    model_.vnbr_start.push_back(static_cast<int>(model_.vnbr.size()));
  }
  const int f0 = static_cast<int>(model_.fstart.size());
  for (const auto& e : sh.edges) {
    model_.edge.push_back({v0 + e[0], v0 + e[1]});
    scratch_.ew.push_back({Vec3::Zero(), Vec3::Zero()});
    model_.ewl2.push_back((sh.vertices[e[1]] - sh.vertices[e[0]]).squaredNorm());
    // The two faces that hold this edge (one in each direction on a closed core).
    std::array<int, 2> ef{-1, -1};
    int found = 0;
    for (size_t f = 0; f < sh.faces.size() && found < 2; ++f) {
      const auto& fv = sh.faces[f];
      for (size_t k = 0; k < fv.size(); ++k) {
        const int u = fv[k], w = fv[(k + 1) % fv.size()];
        if ((u == e[0] && w == e[1]) || (u == e[1] && w == e[0])) {
          ef[found++] = f0 + static_cast<int>(f);
          break;
        }
      }
    }
    model_.eface.push_back(ef);
  }
  for (const auto& f : sh.faces) {
    model_.fstart.push_back(static_cast<int>(model_.fidx.size()));
    model_.fcount.push_back(static_cast<int>(f.size()));
    for (int k : f) model_.fidx.push_back(v0 + k);
    scratch_.fw.push_back({Vec3::Zero(), 0.0});
  }

  state_.x.push_back(position);
  const Quat qb = (orientation * sh.local_to_body.conjugate()).normalized();
  state_.q.push_back(qb);
  state_.v.push_back(velocity);
  // L = R I R^T omega (world frame).
  const Mat3 R = qb.toRotationMatrix();
  state_.L.push_back(R * inertia.asDiagonal() * (R.transpose() * angular_velocity));
  state_.omega.push_back(angular_velocity);
  scratch_.force.push_back(Vec3::Zero());
  scratch_.torque.push_back(Vec3::Zero());
  scratch_.fc.push_back(Vec3::Zero());
  scratch_.tc.push_back(Vec3::Zero());
  model_.cluster.push_back(-1);  // no cluster until set_cluster
  model_.member.push_back(-1);
  group_of_.push_back(-1);
  grel_x_.push_back(Vec3::Zero());
  grel_q_.push_back(Quat::Identity());
  // Adding a body invalidates the neighbour list, the bond index and the forces.
  cache_.x_ref.clear();
  bond_set_.indexed = false;
  scratch_.forces_ready = false;
  return b;
}

int World::add_wall(const Wall& wall) {
  walls_.push_back(wall);
  Wall& w = walls_.back();
  w.normal.normalize();
  w.axis.normalize();
  cache_.x_ref.clear();
  scratch_.forces_ready = false;
  return static_cast<int>(walls_.size()) - 1;
}

Vec3 World::angular_momentum(int b) const {
  if (model_.driven[b]) {
    const Mat3 R = state_.q[b].toRotationMatrix();
    return R * model_.inertia[b].asDiagonal() * (R.transpose() * state_.omega[b]);
  }
  return state_.L[b];
}

Quat World::orientation(int b) const {
  return state_.q[b] * model_.shapes[model_.shape[b]].local_to_body;
}

void World::refresh_omega(int b) {
  if (model_.driven[b]) return;  // imposed
  refresh_omega(b, state_.q[b].toRotationMatrix());
}

void World::refresh_omega(int b, const Mat3& R) {
  if (model_.driven[b]) return;  // imposed
  state_.omega[b] = R * model_.inv_inertia[b].asDiagonal() * (R.transpose() * state_.L[b]);
}

double World::kinetic_energy() const {
  double e = 0;
  for (int b = 0; b < body_count(); ++b) {
    const Vec3 Lb = angular_momentum(b);
    e += 0.5 * model_.mass[b] * state_.v[b].squaredNorm() + 0.5 * state_.omega[b].dot(Lb);
  }
  return e;
}

double World::potential_energy() const {
  double e = 0;
  for (int b = 0; b < body_count(); ++b) e -= model_.mass[b] * settings_.gravity.dot(state_.x[b]);
  return e;
}

double World::elastic_energy() const {
  // 1/2 k_n delta^2 per normal spring and |f_t|^2 / (2 k_t) per tangential spring.
  double e = 0;
  auto spring = [&](double rsum, double dist2, const Vec3& ft) {
    const double ov = rsum - std::sqrt(dist2);
    if (ov > 0) e += 0.5 * settings_.kn * ov * ov;
    e += 0.5 * ft.squaredNorm() / settings_.kt;
  };
  const CoreFeatures core = core_features();
  for (const VertexContact& c : cache_.vcon) {
    if (!c.active) continue;
    if (CorePoint cp; core_point(c, core, &cp))
      spring(model_.radius[c.i] + model_.radius[c.j], cp.dist2, c.ft);
  }
  for (const EdgeContact& c : cache_.econ) {
    if (!c.active) continue;
    Vec3 pa, pb;
    double d2;
    if (edge_closest(c, &pa, &pb, &d2)) spring(model_.radius[c.i] + model_.radius[c.j], d2, c.ft);
  }
  for (const Bond& bd : bond_set_.bonds) {  // Eq. 2.1 springs of the intact bonds
    const BondInterface& f = bond_set_.ifaces[bd.iface];
    if (!f.intact) continue;
    const double delta =
        model_.radius[f.a] + model_.radius[f.b] - (scratch_.wv[bd.vb] - scratch_.wv[bd.va]).norm();
    e += 0.5 * settings_.kI * delta * delta + 0.5 * bd.fII.squaredNorm() / settings_.kII;
  }
  for (const WallContact& c : cache_.wall_contacts) {
    if (!c.active) continue;
    Vec3 nrm;
    const double ov = wall_overlap(c, &nrm);
    if (ov > 0) e += 0.5 * settings_.kn * ov * ov;
    e += 0.5 * c.ft.squaredNorm() / settings_.kt;
  }
  return e;
}

double World::max_overlap() const {
  double worst = 0;
  const CoreFeatures core = core_features();
  for (const VertexContact& c : cache_.vcon) {
    if (!c.active) continue;
    if (CorePoint cp; core_point(c, core, &cp))
      worst = std::max(worst, model_.radius[c.i] + model_.radius[c.j] - std::sqrt(cp.dist2));
  }
  for (const EdgeContact& c : cache_.econ) {
    if (!c.active) continue;
    Vec3 pa, pb;
    double d2;
    if (edge_closest(c, &pa, &pb, &d2))
      worst = std::max(worst, model_.radius[c.i] + model_.radius[c.j] - std::sqrt(d2));
  }
  for (const WallContact& c : cache_.wall_contacts) {
    if (!c.active) continue;
    Vec3 nrm;
    worst = std::max(worst, wall_overlap(c, &nrm));
  }
  return worst;
}

std::uint64_t World::state_hash() const {
  // FNV-1a over the raw bits of the state.
  std::uint64_t h = 1469598103934665603ull;
  auto mix = [&](double d) {
    std::uint64_t u;
    std::memcpy(&u, &d, sizeof u);
    for (int k = 0; k < 8; ++k) {
      h ^= (u >> (8 * k)) & 0xff;
      h *= 1099511628211ull;
    }
  };
  for (int b = 0; b < body_count(); ++b) {
    for (int k = 0; k < 3; ++k) mix(state_.x[b][k]);
    for (int k = 0; k < 3; ++k) mix(state_.v[b][k]);
    for (int k = 0; k < 3; ++k) mix(state_.L[b][k]);
    mix(state_.q[b].w());
    mix(state_.q[b].x());
    mix(state_.q[b].y());
    mix(state_.q[b].z());
  }
  return h;
}

// ---------------------------------------------------------------------------
// The time step: velocity Verlet (kick-drift-kick) for translation and a
// splitting of the free rigid-body rotation for orientation.
//
//   kick(dt/2):  v += dt/2 F/m,  L += dt/2 T
//   drift(dt):   x += dt v;  q <- free rotation with L fixed (exact sub-flows)
//   forces at the new positions, with the half-step velocities
//   kick(dt/2)
//
// The stages below are numbered as in world.hpp, which lists what each writes.
// ---------------------------------------------------------------------------
void World::prepare() {
  if (scratch_.forces_ready) return;
  if (!bond_set_.indexed) index_bonds();
  update_features();
  if (cache_.x_ref.empty() || cache_.relist || neighbor_list_stale()) rebuild_neighbor_list();
  // Nothing has moved since the springs were last advanced: they advance by 0.
  PhaseClock unprofiled(nullptr);
  force_stages(0.0, unprofiled);
  apply_bond_breaks();
  scratch_.forces_ready = true;
  choose_adaptive_dt();  // when on: the first step's dt, from the contacts of the start
}

// Stages 3-5, for step() and prepare(): contact, wall and bond forces at the
// current positions and velocities, and their sums per body, each stage's
// seconds on the clock.
void World::force_stages(double spring_dt, PhaseClock& clock) {
  compute_contact_forces(spring_dt);
  clock.lap(&StepProfile::contacts);
  compute_wall_forces(spring_dt);
  clock.lap(&StepProfile::walls);
  compute_bond_forces(spring_dt);
  clock.lap(&StepProfile::bonds);
  sum_body_forces();
  if (!gmass_.empty()) sum_group_forces();
  clock.lap(&StepProfile::sums);
}

void World::step() {
  const double dt = params_.dt;
  if (!(dt > 0)) throw std::logic_error("World::step: no time step chosen (World::set_dt)");
  prepare();  // the first half kick needs the forces of the current state
  // Phase clock (settings_.profile): seconds per phase, summed over steps.
  PhaseClock clock(settings_.profile ? &profile_ : nullptr);
  const int n = body_count();
  const bool listed = !cache_.x_ref.empty();
  if (cache_.motion.size() != static_cast<size_t>(n)) cache_.motion.assign(n, 0.0);
  if (scratch_.drift_R.size() != static_cast<size_t>(n)) scratch_.drift_R.resize(n);
  // Stage 1, kick + drift, in one pass over the bodies (one parallel region):
  // half kick, drift, world features, motion since the last list rebuild.
  const bool grouped = !gmass_.empty();
  if (!sleep_consistent()) reset_sleep();
  // Bodies four at a time: the free rotations of a block's free bodies run as the
  // lanes of one free_rotation4 (world/rotation.hpp, the same bits as one at a time).
  // Each thread one contiguous range of blocks, sized to its measured rate
  // (RateSplit; the bodies are independent here, so the split changes no result).
  const int blocks = (n + 3) / 4;
  const int nthreads = n >= settings_.parallel_min ? omp_get_max_threads() : 1;
  parallel_ranges(scratch_.drift_split, blocks, nthreads, [&](int blk) {
    const int b0 = 4 * blk, b1 = std::min(n, b0 + 4);
    Vec3 x0[4];
    Quat q0[4];
    Quat* lane_q[4];
    const Vec3* lane_L[4];
    const Vec3* lane_I[4];
    int lanes = 0;
    for (int b = b0; b < b1; ++b) {
      if (grouped && group_of_[b] >= 0) continue;  // moved with its group below
      if (!model_.driven[b]) {
        state_.v[b] += (0.5 * dt * model_.inv_mass[b]) * scratch_.force[b];
        state_.L[b] += (0.5 * dt) * scratch_.torque[b];
      }
      x0[b - b0] = state_.x[b];
      q0[b - b0] = state_.q[b];
      state_.x[b] += dt * state_.v[b];
      if (model_.driven[b]) {
        state_.q[b] = rotate_world(state_.q[b], state_.omega[b], dt);
      } else {
        lane_q[lanes] = &state_.q[b];
        lane_L[lanes] = &state_.L[b];
        lane_I[lanes] = &model_.inertia[b];
        ++lanes;
      }
    }
    if (lanes == 4) {
      free_rotation4(lane_q, lane_L, lane_I, dt);
    } else {
      for (int j = 0; j < lanes; ++j) *lane_q[j] = free_rotation(*lane_q[j], *lane_L[j], *lane_I[j], dt);
    }
    for (int b = b0; b < b1; ++b) {
      if (grouped && group_of_[b] >= 0) continue;
      // One rotation matrix per body for omega, the features and the second kick.
      const Mat3& R = scratch_.drift_R[b] = state_.q[b].toRotationMatrix();
      refresh_omega(b, R);  // driven: imposed, left as it is
      cache_.path[b] += step_motion(b, x0[b - b0], q0[b - b0]);
      update_body_features(b, R);
      if (listed) cache_.motion[b] = motion_bound(b);
    }
  });
  if (grouped) drift_groups(dt, listed);
  for (Wall& w : walls_) w.point += dt * w.velocity;
  clock.lap(&StepProfile::drift);
  // Stage 2: the neighbour list.
  if (!listed || cache_.relist || neighbor_list_stale()) rebuild_neighbor_list();
  clock.lap(&StepProfile::neighbor);
  // Stages 3-5 at the new positions with the half-step velocities; the springs
  // advance by the drift just made.
  force_stages(dt, clock);
  // Stage 6: second half kick, and the check for non-finite states.
  if (grouped) kick_groups(dt);
  std::int64_t bad = 0;
  int first = std::numeric_limits<int>::max();
#pragma omp parallel for schedule(static) reduction(+ : bad) reduction(min : first) if (n >= settings_.parallel_min)
  for (int b = 0; b < n; ++b) {
    if (!model_.driven[b] && !(grouped && group_of_[b] >= 0)) {
      state_.v[b] += (0.5 * dt * model_.inv_mass[b]) * scratch_.force[b];
      state_.L[b] += (0.5 * dt) * scratch_.torque[b];
      refresh_omega(b, scratch_.drift_R[b]);
    }
    const bool ok = state_.x[b].allFinite() && state_.v[b].allFinite() && state_.L[b].allFinite() &&
                    state_.q[b].coeffs().allFinite();
    if (!ok) {
      ++bad;
      first = std::min(first, b);
    }
  }
  clock.lap(&StepProfile::kick);
  ++state_.step;
  state_.time += dt;
  // Stage 7: interfaces whose yield function reached 0 under this step's forces
  // break now: the forces of the step were computed with every bond in place.
  apply_bond_breaks();
  // Stage 8: the next step's dt (when adaptive) from the contacts of the new state.
  choose_adaptive_dt();
  clock.lap(&StepProfile::breaks);
  if (clock.on()) ++profile_.steps;
  if (bad > 0) {
    std::ostringstream os;
    os << "non-finite state of body " << first << " (" << bad << " bodies)";
    note_problem(&diag_.non_finite, bad, os.str());
  }
}

void World::update_body_features(int b) { update_body_features(b, state_.q[b].toRotationMatrix()); }

void World::update_body_features(int b, const Mat3& R) {
  const Shape& sh = model_.shapes[model_.shape[b]];
  const int v0 = model_.voff[b];
  for (size_t k = 0; k < sh.vertices.size(); ++k)
    scratch_.wv[v0 + k] = state_.x[b] + R * sh.vertices[k];
  const int e0 = model_.eoff[b];
  for (size_t k = 0; k < sh.edges.size(); ++k)
    scratch_.ew[e0 + k] = {
        scratch_.wv[model_.edge[e0 + k][0]],
        scratch_.wv[model_.edge[e0 + k][1]] - scratch_.wv[model_.edge[e0 + k][0]]};
  const int f0 = model_.foff[b];
  for (size_t k = 0; k < sh.face_normals.size(); ++k) {
    scratch_.fw[f0 + k].n = R * sh.face_normals[k];
    scratch_.fw[f0 + k].d = scratch_.fw[f0 + k].n.dot(scratch_.wv[v0 + sh.faces[k][0]]);
  }
}

void World::reset_sleep() {
  cache_.path.assign(state_.x.size(), 0.0);
  cache_.vwake.assign(cache_.vcon.size(), 0.0);
  cache_.ewake.assign(cache_.econ.size(), 0.0);
  cache_.pwake.assign(cache_.pairs.size(), 0.0);
}

void World::update_features() {
  const int n = body_count();
#pragma omp parallel for schedule(static) if (n >= settings_.parallel_min)
  for (int b = 0; b < n; ++b) update_body_features(b);
}

void World::note_problem(std::int64_t* counter, std::int64_t n, const std::string& what) {
  if (n <= 0) return;
  *counter += n;
  if (diag_.first_step < 0) {
    diag_.first_step = state_.step;
    diag_.first_time = state_.time;
    diag_.first_what = what;
  }
}

}  // namespace tube
