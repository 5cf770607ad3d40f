// Stability estimate of the explicit scheme: the contacts' part (the bonds' part
// and the sum are in bonds.cpp).
//
// Velocity Verlet is stable for dt < 2 / omega_max, omega_max the highest natural
// frequency of the linearised system. For a body with contact springs k_c at
// points p_c, Gershgorin's theorem bounds the eigenvalues of M^-1 K of that body's
// block by sum_c k_c (1/m + lambda_c), lambda_c = the rotational mobility at p_c
// (largest eigenvalue of P^T I^-1 P, P = [p_c]_x, computed per shape at
// add_shape). Coupling to an equally mobile neighbour at most doubles it. The
// contacts a body may have at once are taken as one per vertex, at least 6, each
// with the stiffest of k_n and k_t: a conservative bound that holds before any
// contact exists, so a scene can be checked before it runs.
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>

#include <omp.h>

#include "world/world.hpp"

namespace tube {

double World::contact_omega2(bool single) const {
  const double k = std::max(settings_.kn, settings_.kt);
  double w2max = 0;
  for (int b = 0; b < body_count(); ++b) {
    if (model_.driven[b] || group_of_[b] >= 0) continue;  // groups: below
    const Shape& s = model_.shapes[model_.shape[b]];
    const double density = model_.mass[b] / s.volume;
    const double mobility =
        1.0 / model_.mass[b] + model_.shape_rot_mobility[model_.shape[b]] / density;
    const double contacts = single ? 1.0 : std::max<double>(static_cast<double>(s.vertices.size()), 6.0);
    w2max = std::max(w2max, 2.0 * k * contacts * mobility);
  }
  // A rigid group: the same bound with the group's mass and inertia, its lever
  // arms from the group's centre of mass, and every member vertex in contact.
  for (size_t g = 0; g < gmass_.size(); ++g) {
    const Vec3 inv_i = ginertia_[g].cwiseInverse();
    double worst = 0;
    int contacts = 0;
    for (int k = gstart_[g]; k < gstart_[g + 1]; ++k) {
      const int b = gbody_[k];
      const Shape& s = model_.shapes[model_.shape[b]];
      contacts += static_cast<int>(s.vertices.size());
      const Mat3 Rrel = grel_q_[b].toRotationMatrix();
      for (const Vec3& v : s.vertices) {
        const Vec3 p = grel_x_[b] + Rrel * v;  // group frame
        const double len = p.norm();
        const Vec3 dir = len > 0 ? Vec3(p / len) : Vec3::UnitX();
        for (const Vec3& arm : {Vec3(dir * (len + s.radius)), Vec3(dir.unitOrthogonal() * (len + s.radius))}) {
          Mat3 P;
          P << 0, -arm.z(), arm.y(), arm.z(), 0, -arm.x(), -arm.y(), arm.x(), 0;
          Eigen::SelfAdjointEigenSolver<Mat3> es(P.transpose() * inv_i.asDiagonal() * P,
                                                 Eigen::EigenvaluesOnly);
          worst = std::max(worst, es.eigenvalues().maxCoeff());
        }
      }
    }
    w2max = std::max(w2max, 2.0 * k * (single ? 1 : std::max(contacts, 6)) * (1.0 / gmass_[g] + worst));
  }
  return w2max;
}

// --- adaptive time step --------------------------------------------------------
//
// The bound above must hold for any contacts a body may ever have: one per
// vertex, each at its worst lever arm. The springs that act at a given step are
// far fewer: those of the contacts that overlap. For a set of contacts,
//
//   K_c = sum_c k_c (G_a,c - G_b,c)^T (G_a,c - G_b,c),  G = [I, -[p_c - x]x]
//       <= 2 sum_c k_c (G_a,c^T G_a,c + G_b,c^T G_b,c)          ((a-b)(a-b)^T <= 2aa^T + 2bb^T)
//        = 2 blockdiag(D_b),  D_b = sum over b's contacts of k_c G^T G,
//
// with k_c = max(k_n, k_t) (k_n nn^T + k_t (I - nn^T) <= k_c I). So omega_c^2 =
// lambda_max(M^-1 K_c) <= 2 max_b lambda_max(M_b^-1/2 D_b M_b^-1/2): one exact
// 6 x 6 eigenvalue per body (per rigid group) instead of Gershgorin's sum. A
// wall does not move, so its contacts count once.
//
// The contact point is not kept, only near what it is: that of a vertex contact
// lies on the segment from the vertex to the other core, within rho = r_a + r_b
// of the vertex (within r of it against a wall); that of an edge-edge contact
// within rho of a point of each edge. G is affine in p, so with p = p0 + delta,
// |delta| <= rho, and any t > 0,
//   G(p)^T G(p) <= (1 + t) G(p0)^T G(p0) + (1 + 1/t) rho^2 [0 0; 0 I],
// and a point of an edge [p0, p1] adds G(p0)^T G(p0) + G(p1)^T G(p1) (both end
// points). Summed over a body's contacts and minimised over t:
//   lambda <= (sqrt(lambda_main) + sqrt(sum k rho^2 / I_min))^2.
// Bonds: omega_b from the exact cluster modes (bonds.cpp), and omega^2 <=
// omega_b^2 + omega_c^2 (Weyl).
//
// With every contact in the neighbour list (contact_omega2_of(false)) the bound
// holds until the next rebuild, but the list holds many more feature pairs than
// ever touch at once (a sector of a dense sample lists ~40, of which a few
// overlap), which gives a step barely above the fixed one. The adaptive step
// (choose_adaptive_dt, after every step) uses the contacts active now: the
// stiffest mode that really exists. Contacts that start during the next step are
// not in it; one step of them costs no stability (instability needs omega dt > 2
// over many steps, and dt_fraction = 0.4 keeps omega dt <= 0.8 for the modes
// counted), and the step after counts them. The step grows by at most 5 % per
// step, so a contact that comes and goes cannot pump it up, and drops at once.
// One contact that is not there yet is always counted: the bound of a single
// contact at the worst lever arm of the most mobile body (contact_omega2(true)),
// so that a body in free flight does not take steps far too long for the contact
// it is about to make (without it, falling shells bounce off the floor).
// Whether results depend on it is measured, not assumed: bench/ runs with
// dt_fraction halved.
namespace {

// SpringSums (world/state.hpp): the sums of one body's springs.

// Largest eigenvalue of a symmetric 6 x 6 matrix by cyclic Jacobi rotations
// (quadratic convergence; sweeps until the off-diagonal part is negligible).
// Plain arrays: GCC 12 reports a false maybe-uninitialized inside Eigen's
// AVX-512 tridiagonalisation for this size.
double max_eigen6(double a[6][6]) {
  for (int sweep = 0; sweep < 50; ++sweep) {
    double off = 0, diag = 0;
    for (int p = 0; p < 6; ++p) {
      diag += a[p][p] * a[p][p];
      for (int q = p + 1; q < 6; ++q) off += a[p][q] * a[p][q];
    }
    if (off <= 1e-30 * diag) break;
    for (int p = 0; p < 5; ++p)
      for (int q = p + 1; q < 6; ++q) {
        if (a[p][q] == 0) continue;
        const double theta = (a[q][q] - a[p][p]) / (2 * a[p][q]);
        const double t = (theta >= 0 ? 1.0 : -1.0) / (std::abs(theta) + std::sqrt(theta * theta + 1));
        const double c = 1 / std::sqrt(t * t + 1), s = t * c;
        for (int k = 0; k < 6; ++k) {  // columns p, q
          const double akp = a[k][p], akq = a[k][q];
          a[k][p] = c * akp - s * akq;
          a[k][q] = s * akp + c * akq;
        }
        for (int k = 0; k < 6; ++k) {  // rows p, q
          const double apk = a[p][k], aqk = a[q][k];
          a[p][k] = c * apk - s * aqk;
          a[q][k] = s * apk + c * aqk;
        }
      }
  }
  double best = a[0][0];
  for (int p = 1; p < 6; ++p) best = std::max(best, a[p][p]);
  return best;
}

// lambda_max(M^-1/2 D M^-1/2) in the principal frame (R: principal -> world) of
// a body of mass m and principal moments I, D = sum k G^T G from SpringSums.
// With scaled coordinates v' = sqrt(m) v, w' = I^1/2 w, the displacement at p is
// u = v'/sqrt(m) - [p]x S w', S = diag(I^-1/2); D' = sum k A^T A, A = [I/sqrt(m), -[p]x S].
double scaled_max_eigen(const SpringSums& s, double m, const Vec3& inertia, const Mat3& R) {
  const Vec3 p1 = R.transpose() * s.p1;
  const Mat3 j = R.transpose() * s.j * R;
  double sd[3];
  for (int a = 0; a < 3; ++a) sd[a] = 1.0 / std::sqrt(inertia[a]);
  const double sm = 1.0 / std::sqrt(m);
  const double px[3][3] = {{0, -p1.z(), p1.y()}, {p1.z(), 0, -p1.x()}, {-p1.y(), p1.x(), 0}};
  double d[6][6] = {};
  for (int a = 0; a < 3; ++a) {
    d[a][a] = s.k0 * sm * sm;
    for (int b = 0; b < 3; ++b) {
      d[a][3 + b] = d[3 + b][a] = -sm * px[a][b] * sd[b];
      d[3 + a][3 + b] = sd[a] * j(a, b) * sd[b];
    }
  }
  return max_eigen6(d);
}

// An upper bound on the largest eigenvalue of a symmetric positive semidefinite
// 3 x 3 matrix A without the cubic's trigonometry. The closed form (the
// trigonometric solution of the characteristic cubic; Smith 1961) is
// lambda_max = q + 2 p cos(acos(r) / 3), q = tr A / 3, p = |A - q I|_F / sqrt 6,
// r = det((A - q I) / p) / 2; since the cosine is at most 1, lambda_max <=
// q + 2 p, exact for a multiple of the identity and within p of lambda_max
// otherwise (the cosine is at least 1/2). q, p >= 0: no cancellation.
double max_eigen3_bound(const Mat3& a) {
  const double p1 = a(0, 1) * a(0, 1) + a(0, 2) * a(0, 2) + a(1, 2) * a(1, 2);
  const double q = a.trace() / 3;
  const double p2 = (a(0, 0) - q) * (a(0, 0) - q) + (a(1, 1) - q) * (a(1, 1) - q) +
                    (a(2, 2) - q) * (a(2, 2) - q) + 2 * p1;
  return q + 2 * std::sqrt(p2 / 6);
}

// An upper bound on lambda_max of the scaled 6 x 6 of scaled_max_eigen, for
// pruning: for a PSD [a I, B; B^T, C], lambda_max <= the largest eigenvalue of
// [[a, |B|], [|B|, c]], c >= lambda_max(C) (max_eigen3_bound), |B| <= its
// Frobenius norm. A relative margin of 1e-9 covers the round-off of the closed
// forms, so no owner whose exact value could be the largest is skipped. On a
// half-crushed sample 6 (1,650 bodies touched) it leaves about 3 bodies to
// solve exactly, as the bound with the exact lambda_max(C) did (about 2).
double block_bound(const SpringSums& s, double m, const Vec3& inertia, const Mat3& R) {
  const Vec3 p1 = R.transpose() * s.p1;
  const Mat3 j = R.transpose() * s.j * R;
  const Vec3 sd = inertia.cwiseSqrt().cwiseInverse();
  const Mat3 c = sd.asDiagonal() * j * sd.asDiagonal();
  const double a = s.k0 / m;
  const double cmax = max_eigen3_bound(c);
  // B = -(1/sqrt(m)) [p1]x S: |B|_F^2 = (1/m) sum_ab ([p1]x)_ab^2 s_b^2.
  const double b2 = (p1.y() * p1.y() + p1.z() * p1.z()) * sd.x() * sd.x() +
                    (p1.x() * p1.x() + p1.z() * p1.z()) * sd.y() * sd.y() +
                    (p1.x() * p1.x() + p1.y() * p1.y()) * sd.z() * sd.z();
  const double half = 0.5 * (a - cmax);
  return (0.5 * (a + cmax) + std::sqrt(half * half + b2 / m)) * (1 + 1e-9);
}

}  // namespace

// The same bound, each body's springs summed by the body itself: its pairs in
// pair order (cache_.body_pentries), in each the vertex contacts then the edge
// contacts in list order, then its wall contacts. That is the order in which the
// pair loop of contact_omega2_of adds them to the body, so every sum has the
// same bits; only the order in which the bodies are visited changes, and the
// largest bound does not depend on it (the exact solve runs for every body the
// cheap tiers cannot rule out against the first exact value, a superset of the
// pair loop's). Bodies in parallel; no rigid groups (their owners gather
// several bodies' pairs).
double World::contact_omega2_by_body(bool prune) {
  const int n = body_count();
  const double k = std::max(settings_.kn, settings_.kt);
  // The World's scratch, shared with the parallel loops below (each body's
  // slot is written by one thread).
  std::vector<SpringSums>& sums = bound_.body_sums;
  std::vector<double>& cheap = bound_.cheap;
  sums.assign(n, SpringSums{});
  cheap.assign(n, -1.0);  // < 0: untouched
  auto bound_with = [&](int b,
                        double (*block)(const SpringSums&, double, const Vec3&, const Mat3&)) {
    const double main =
        block(sums[b], model_.mass[b], model_.inertia[b], state_.q[b].toRotationMatrix());
    return std::pow(std::sqrt(main) + std::sqrt(sums[b].e / model_.inertia[b].minCoeff()), 2);
  };
  // Each thread one contiguous range of bodies sized to its measured rate
  // (RateSplit): the bodies carry very different numbers of contacts, and each
  // writes only its own slots, so the split changes no result.
  const int nthreads = n >= settings_.parallel_min ? omp_get_max_threads() : 1;
  parallel_ranges(bound_.split, n, nthreads, [&](int b) {
    if (model_.driven[b]) return;
    SpringSums& s = sums[b];
    bool touched = false;
    auto add = [&](double weight, const Vec3& p, double rho) {
      s.add(weight * k, p - state_.x[b]);
      s.e += weight * k * rho * rho;
      touched = true;
    };
    for (int e = cache_.body_pstart[b]; e < cache_.body_pstart[b + 1]; ++e) {
      const BodyPair& bp = cache_.pairs[cache_.body_pentries[e] / 2];
      if (!bp.live) continue;
      for (int q = bp.v0; q < bp.v1; ++q) {
        const VertexContact& c = cache_.vcon[q];
        if (c.active && (c.i == b || c.j == b))
          add(2.0, scratch_.wv[c.vertex], model_.radius[c.i] + model_.radius[c.j]);
      }
      for (int q = bp.e0; q < bp.e1; ++q) {
        const EdgeContact& c = cache_.econ[q];
        if (!c.active) continue;
        const int edge = c.i == b ? c.ea : c.eb;
        add(2.0, scratch_.wv[model_.edge[edge][0]], model_.radius[c.i] + model_.radius[c.j]);
        add(2.0, scratch_.wv[model_.edge[edge][1]], 0.0);
      }
    }
    for (int w = cache_.body_wstart[b]; w < cache_.body_wstart[b + 1]; ++w) {
      const WallContact& c = cache_.wall_contacts[w];
      if (c.active) add(1.0, scratch_.wv[c.vertex], model_.radius[b]);
    }
    // The cheap tier, here in the parallel loop: block_bound leaves a few of
    // the touched bodies to solve exactly (the trace bound of the grouped path
    // below rules out almost none of a dense packing's).
    if (touched) cheap[b] = bound_with(b, block_bound);
  });
  int top = -1;
  for (int b = 0; b < n; ++b)
    if (cheap[b] >= 0 && (top < 0 || cheap[b] > cheap[top])) top = b;
  if (top < 0) return 0;
  const double first = bound_with(top, scaled_max_eigen);
  double best = first;
  for (int b = 0; b < n; ++b)
    if (b != top && cheap[b] >= 0 && (!prune || cheap[b] > first))
      best = std::max(best, bound_with(b, scaled_max_eigen));
  return best;
}

double World::contact_omega2_of(bool active_only, bool prune) {
  const int n = body_count();
  const int ng = static_cast<int>(gmass_.size());
  if (active_only && ng == 0 && static_cast<int>(cache_.body_pstart.size()) == n + 1 &&
      static_cast<int>(cache_.body_wstart.size()) == n + 1)
    return contact_omega2_by_body(prune);
  // Degrees of freedom: a free body, or a rigid group (index n + g); -1 = driven.
  auto owner = [&](int b) {
    return model_.driven[b] ? -1 : (group_of_[b] >= 0 ? n + group_of_[b] : b);
  };
  auto centre = [&](int o) -> const Vec3& { return o < n ? state_.x[o] : gx_[o - n]; };
  // Scratch reused from call to call (this runs after every step): only the
  // owners touched are reset and visited, and only the pairs with an active
  // contact (BodyPair::live) are scanned when active_only.
  std::vector<SpringSums>& sums = bound_.sums;
  std::vector<int>& touched = bound_.touched;
  if (sums.size() != static_cast<size_t>(n + ng)) sums.assign(n + ng, SpringSums{});
  touched.clear();
  const double k = std::max(settings_.kn, settings_.kt);
  auto slot = [&](int b) -> SpringSums* {
    const int o = owner(b);
    if (o < 0) return nullptr;
    if (sums[o].k0 == 0 && sums[o].e == 0) touched.push_back(o);
    return &sums[o];
  };
  auto add = [&](int b, double weight, const Vec3& p, double rho) {
    if (SpringSums* t = slot(b)) {
      const int o = owner(b);
      t->add(weight * k, p - centre(o));
      t->e += weight * k * rho * rho;
    }
  };
  auto vertex_contact = [&](const VertexContact& c) {
    if (active_only && !c.active) return;
    const Vec3& p = scratch_.wv[c.vertex];
    const double rho = model_.radius[c.i] + model_.radius[c.j];
    for (int b : {c.i, c.j}) add(b, 2.0, p, rho);
  };
  // An edge contact: both end points of each edge (the spread once per edge).
  auto edge_contact = [&](const EdgeContact& c) {
    if (active_only && !c.active) return;
    const double rho = model_.radius[c.i] + model_.radius[c.j];
    for (int e : {c.ea, c.eb}) {
      const int b = e == c.ea ? c.i : c.j;
      add(b, 2.0, scratch_.wv[model_.edge[e][0]], rho);
      add(b, 2.0, scratch_.wv[model_.edge[e][1]], 0.0);
    }
  };
  if (active_only) {
    for (const BodyPair& bp : cache_.pairs) {
      if (!bp.live) continue;
      for (int q = bp.v0; q < bp.v1; ++q) vertex_contact(cache_.vcon[q]);
      for (int q = bp.e0; q < bp.e1; ++q) edge_contact(cache_.econ[q]);
    }
  } else {
    for (const VertexContact& c : cache_.vcon) vertex_contact(c);
    for (const EdgeContact& c : cache_.econ) edge_contact(c);
  }
  for (const WallContact& c : cache_.wall_contacts) {
    if (active_only && !c.active) continue;
    add(c.body, 1.0, scratch_.wv[c.vertex], model_.radius[c.body]);
  }

  // Largest bound over the owners. The exact eigenproblem is solved only for
  // owners whose cheap bound (block_bound) exceeds the best exact value found so
  // far, starting from the owner of the largest cheap bound: a few per call, not
  // one per body. The result is the same maximum whatever is pruned.
  std::vector<double>& cheap = bound_.cheap;
  cheap.resize(touched.size());
  auto props = [&](int o, double* m, Vec3* inertia, Mat3* R) {
    if (o < n) {
      *m = model_.mass[o], *inertia = model_.inertia[o], *R = state_.q[o].toRotationMatrix();
    } else {
      *m = gmass_[o - n], *inertia = ginertia_[o - n], *R = gq_[o - n].toRotationMatrix();
    }
  };
  // Tier 0, without the body's rotation: lambda_max(C) <= tr(J) / I_min and
  // |B|_F^2 <= 2 |p1|^2 / (m I_min) in the same 2 x 2 bound as block_bound.
  auto tier0 = [&](int o) {
    const double m = o < n ? model_.mass[o] : gmass_[o - n];
    const double imin = (o < n ? model_.inertia[o] : ginertia_[o - n]).minCoeff();
    const SpringSums& q = sums[o];
    const double a = q.k0 / m, c = q.j.trace() / imin;
    const double half = 0.5 * (a - c);
    const double main = 0.5 * (a + c) + std::sqrt(half * half + 2 * q.p1.squaredNorm() / (m * imin));
    return std::pow(std::sqrt(main) + std::sqrt(q.e / imin), 2) * (1 + 1e-9);
  };
  int top = -1;
  for (size_t t = 0; t < touched.size(); ++t) {
    cheap[t] = tier0(touched[t]);
    if (top < 0 || cheap[t] > cheap[top]) top = static_cast<int>(t);
  }
  // An owner's bound from a bound (or the exact value) of its 6 x 6: tier 1
  // (block_bound) for those tier 0 cannot rule out, then the exact solve.
  auto bound_with = [&](int o, double (*block)(const SpringSums&, double, const Vec3&, const Mat3&)) {
    double m;
    Vec3 inertia;
    Mat3 R;
    props(o, &m, &inertia, &R);
    const double main = block(sums[o], m, inertia, R);
    return std::pow(std::sqrt(main) + std::sqrt(sums[o].e / inertia.minCoeff()), 2);
  };
  auto tier1 = [&](int o) { return bound_with(o, block_bound); };
  double best = 0;
  auto exact = [&](int o) { best = std::max(best, bound_with(o, scaled_max_eigen)); };
  if (top >= 0) {
    exact(touched[top]);
    for (size_t t = 0; t < touched.size(); ++t)
      if (static_cast<int>(t) != top && (!prune || (cheap[t] > best && tier1(touched[t]) > best)))
        exact(touched[t]);
  }
  for (int o : touched) sums[o] = SpringSums{};  // clean for the next call
  return best;
}

void World::choose_adaptive_dt() {
  const double f = params_.adaptive_dt_fraction;
  if (!(f > 0)) return;
  if (omega_b2_ < 0) {
    omega_b2_ = std::pow(time_step_estimate().omega_bonds, 2);
    adaptive_.omega_new = std::sqrt(contact_omega2(true));
  }
  const double w2c = contact_omega2_of(true);
  adaptive_.omega_bonds = std::sqrt(omega_b2_);
  adaptive_.omega_contacts = std::sqrt(w2c);
  const double w2 = omega_b2_ + w2c + adaptive_.omega_new * adaptive_.omega_new;
  adaptive_.dt_stability = w2 > 0 ? f * 2.0 / std::sqrt(w2) : std::numeric_limits<double>::infinity();
  // With no spring acting (free flight) stability sets no limit; the motion
  // does: no point moves more than f x skin per step, so a contact begins with
  // a small overlap, and a step never carries a body across the list's margin.
  double vmax = 0;
  const int n = body_count();
  for (int b = 0; b < n; ++b)
    vmax = std::max(vmax, state_.v[b].norm() + state_.omega[b].norm() * model_.bound[b]);
  for (const Wall& wl : walls_) vmax = std::max(vmax, wl.velocity.norm());
  adaptive_.dt_motion = vmax > 0 && cache_.skin > 0 ? f * cache_.skin / vmax
                                                    : std::numeric_limits<double>::infinity();
  double dt = std::min(adaptive_.dt_stability, adaptive_.dt_motion);
  // Grow slowly (from the builder's fixed bound at the start; with none chosen
  // yet, 0, the first choice is not capped).
  if (params_.dt > 0) dt = std::min(dt, 1.05 * params_.dt);
  if (!std::isfinite(dt)) return;  // nothing moves and nothing touches: keep dt
  params_.dt = dt;
  stats_.dt_min = stats_.dt_min > 0 ? std::min(stats_.dt_min, dt) : dt;
  stats_.dt_max = std::max(stats_.dt_max, dt);
}

}  // namespace tube
