// Bonds between the sectors of a cluster (paper section 2.1, Fig. 2b and 3a-c).
//
// A bond joins the centres pa, pb of two vertex spheres that touched when it was
// made (|pb - pa| = r_a + r_b). With n = (pb - pa) / |pb - pa|:
//
//   mode I  (Eq. 2.1): f_I  = k_I  delta_I,  delta_I = r_a + r_b - |pb - pa|
//                      (m; > 0 in compression, so f_I > 0 in compression);
//   mode II (Eq. 2.1): f_II = k_II delta_II, accumulated incrementally:
//                      f_II <- rotate(f_II) - k_II v_t dt, v_t the sliding
//                      velocity of b relative to a at the contact point (N);
//   yield   (Eq. 2.2): phi = -f_I / f_I* + (|f_II| / f_II*)^q - 1.
//
// The force on body b is (f_I - c_n v_n) n + f_II, with the normal dashpot of the
// contact law (c_n = 2 zeta sqrt(k_I m_eff), zeta = normal_damping); phi uses the
// elastic forces only. When phi >= 0 for one bond of an interface, the whole
// interface breaks, after every force of the step has been computed, so the
// result does not depend on the order of the bonds.
// GCC 12 reports a false "may be used uninitialized" inside Eigen's AVX-512
// kernels for the dynamic-size eigen solver below; nothing of ours is involved.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>
#include <sstream>
#include <stdexcept>

#include "law/bond_law.hpp"
#include "world/world.hpp"

namespace tube {

int World::add_interface(int a, int b, double fI_star, double fII_star, double rel_tol) {
  if (a < 0 || b < 0 || a >= body_count() || b >= body_count())
    throw std::out_of_range("add_interface: unknown body");
  if (a == b) throw std::invalid_argument("add_interface: a body cannot be bonded to itself");
  if (!(fI_star > 0) || !(fII_star > 0) || !std::isfinite(fI_star) || !std::isfinite(fII_star))
    throw std::invalid_argument("add_interface: yield forces f_I* and f_II* must be finite and > 0");
  // The vertex pairs whose spheres touch at the current positions.
  update_body_features(a);
  update_body_features(b);
  const double rsum = model_.radius[a] + model_.radius[b];
  const double tol = rel_tol * rsum;
  const int na = static_cast<int>(model_.shapes[model_.shape[a]].vertices.size());
  const int nb = static_cast<int>(model_.shapes[model_.shape[b]].vertices.size());
  std::vector<std::pair<int, int>> pairs;
  for (int i = 0; i < na; ++i)
    for (int j = 0; j < nb; ++j)
      if (std::abs((scratch_.wv[model_.voff[b] + j] - scratch_.wv[model_.voff[a] + i]).norm() -
                   rsum) <= tol)
        pairs.emplace_back(i, j);
  if (pairs.empty()) return -1;
  return add_interface_at(a, b, pairs, fI_star, fII_star);
}

int World::add_interface_at(int a, int b, const std::vector<std::pair<int, int>>& vertex_pairs,
                            double fI_star, double fII_star) {
  if (a < 0 || b < 0 || a >= body_count() || b >= body_count())
    throw std::out_of_range("add_interface: unknown body");
  if (a == b) throw std::invalid_argument("add_interface: a body cannot be bonded to itself");
  if (!(fI_star > 0) || !(fII_star > 0) || !std::isfinite(fI_star) || !std::isfinite(fII_star))
    throw std::invalid_argument("add_interface: yield forces f_I* and f_II* must be finite and > 0");
  if (vertex_pairs.empty()) throw std::invalid_argument("add_interface: no vertex pairs");
  const bool swap = a > b;
  if (swap) std::swap(a, b);
  for (const BondInterface& f : bond_set_.ifaces)
    if (f.a == a && f.b == b) throw std::invalid_argument("add_interface: bodies already bonded");
  const int na = static_cast<int>(model_.shapes[model_.shape[a]].vertices.size());
  const int nb = static_cast<int>(model_.shapes[model_.shape[b]].vertices.size());
  BondInterface f;
  f.a = a;
  f.b = b;
  f.bond0 = static_cast<int>(bond_set_.bonds.size());
  f.fI_star = fI_star;
  f.fII_star = fII_star;
  const int id = static_cast<int>(bond_set_.ifaces.size());
  for (auto [i, j] : vertex_pairs) {
    if (swap) std::swap(i, j);
    if (i < 0 || i >= na || j < 0 || j >= nb) {
      bond_set_.bonds.resize(f.bond0);  // nothing half-made stays
      throw std::invalid_argument("add_interface: vertex index out of range");
    }
    Bond bond;
    bond.va = model_.voff[a] + i;
    bond.vb = model_.voff[b] + j;
    bond.iface = id;
    bond_set_.bonds.push_back(bond);
  }
  f.bond1 = static_cast<int>(bond_set_.bonds.size());
  bond_set_.ifaces.push_back(f);
  bond_set_.indexed = false;
  cache_.x_ref.clear();  // the pair leaves the contact search
  scratch_.forces_ready = false;
  return id;
}

void World::set_cluster(int body, int cluster, int member) {
  model_.cluster.at(body) = cluster;
  model_.member.at(body) = member;
  model_.nclusters = std::max(model_.nclusters, cluster + 1);
}

void World::index_bonds() {
  const int n = body_count();
  const int nb = static_cast<int>(bond_set_.bonds.size());
  bond_set_.bf.assign(nb, Vec3::Zero());
  bond_set_.bta.assign(nb, Vec3::Zero());
  bond_set_.btb.assign(nb, Vec3::Zero());
  bond_set_.body_bstart.assign(n + 1, 0);
  for (const Bond& bd : bond_set_.bonds) {
    ++bond_set_.body_bstart[bond_set_.ifaces[bd.iface].a + 1];
    ++bond_set_.body_bstart[bond_set_.ifaces[bd.iface].b + 1];
  }
  for (int b = 0; b < n; ++b) bond_set_.body_bstart[b + 1] += bond_set_.body_bstart[b];
  bond_set_.body_bentries.resize(bond_set_.body_bstart[n]);
  {
    std::vector<int> fill(bond_set_.body_bstart.begin(), bond_set_.body_bstart.end() - 1);
    for (int k = 0; k < nb; ++k) {
      const BondInterface& f = bond_set_.ifaces[bond_set_.bonds[k].iface];
      bond_set_.body_bentries[fill[f.a]++] = 2 * k;
      bond_set_.body_bentries[fill[f.b]++] = 2 * k + 1;
    }
  }
  bond_set_.partner_start.assign(n + 1, 0);
  for (const BondInterface& f : bond_set_.ifaces) ++bond_set_.partner_start[f.a + 1];
  for (int b = 0; b < n; ++b) bond_set_.partner_start[b + 1] += bond_set_.partner_start[b];
  bond_set_.partner_iface.resize(bond_set_.partner_start[n]);
  {
    std::vector<int> fill(bond_set_.partner_start.begin(), bond_set_.partner_start.end() - 1);
    for (size_t k = 0; k < bond_set_.ifaces.size(); ++k)
      bond_set_.partner_iface[fill[bond_set_.ifaces[k].a]++] = static_cast<int>(k);
  }
  bond_set_.indexed = true;
}

bool World::bonded(int i, int j) const {
  for (int k = bond_set_.partner_start[i]; k < bond_set_.partner_start[i + 1]; ++k) {
    const BondInterface& f = bond_set_.ifaces[bond_set_.partner_iface[k]];
    if (f.b == j) return f.intact != 0;
  }
  return false;
}

void World::compute_bond_forces(double spring_dt) {
  const int ni = static_cast<int>(bond_set_.ifaces.size());
  if (ni == 0) return;
  const double kI = settings_.kI, kII = settings_.kII, q = settings_.q, dt = spring_dt;
  const double two_zeta = 2 * settings_.normal_damping;
  const bool damp_t = settings_.bond_tangential_damping, yield_total = settings_.bond_yield_on_total_force;
  const BondLawParams law{kI, kII, q, dt, damp_t, yield_total};
  // One task per interface: its bodies' state is read once for its bonds.
#pragma omp parallel for schedule(static) if (4 * ni >= settings_.parallel_min)
  for (int i = 0; i < ni; ++i) {
    const BondInterface& f = bond_set_.ifaces[i];
    if (!f.intact || same_group(f.a, f.b)) {  // broken, or inside one rigid body
      for (int k = f.bond0; k < f.bond1; ++k) {
        bond_set_.bf[k].setZero();
        bond_set_.bta[k].setZero();
        bond_set_.btb[k].setZero();
      }
      continue;
    }
    const int a = f.a, b = f.b;
    BondPairState st;
    st.ra = model_.radius[a];
    st.rsum = model_.radius[a] + model_.radius[b];
    st.xa = state_.x[a];
    st.xb = state_.x[b];
    st.va = state_.v[a];
    st.vb = state_.v[b];
    st.wa = state_.omega[a];
    st.wb = state_.omega[b];
    // Dashpots (N s/m): c = 2 zeta sqrt(k m_eff), on the opening velocity (k_I)
    // and, with bond_tangential_damping, on the sliding velocity (k_II).
    st.cn = 0;
    st.ct = 0;
    if (two_zeta > 0) {
      const double imass = model_.inv_mass[a] + model_.inv_mass[b];
      const double m_eff = imass > 0 ? 1.0 / imass : std::min(model_.mass[a], model_.mass[b]);
      st.cn = two_zeta * std::sqrt(kI * m_eff);
      if (damp_t) st.ct = two_zeta * std::sqrt(kII * m_eff);
    }
    st.inv_fI = 1.0 / f.fI_star;
    st.inv_fII = 1.0 / f.fII_star;
    if (f.bond1 - f.bond0 == 4) {  // the paper's interfaces: four bonds, one per lane
      const Vec3 *pa[4], *pb[4];
      Vec3 *fII[4], *force[4], *ta[4], *tb[4];
      double *fI[4], *phi[4];
      for (int j = 0; j < 4; ++j) {
        Bond& bd = bond_set_.bonds[f.bond0 + j];
        pa[j] = &scratch_.wv[bd.va];
        pb[j] = &scratch_.wv[bd.vb];
        fII[j] = &bd.fII;
        fI[j] = &bd.fI;
        phi[j] = &bd.phi;
        force[j] = &bond_set_.bf[f.bond0 + j];
        ta[j] = &bond_set_.bta[f.bond0 + j];
        tb[j] = &bond_set_.btb[f.bond0 + j];
      }
      bond_force4(law, st, pa, pb, fII, fI, phi, force, ta, tb);
      continue;
    }
    for (int k = f.bond0; k < f.bond1; ++k) {
      Bond& bd = bond_set_.bonds[k];
      bond_force(law, st, scratch_.wv[bd.va], scratch_.wv[bd.vb], bd.fII, bd.fI, bd.phi, bond_set_.bf[k],
                 bond_set_.bta[k], bond_set_.btb[k]);
    }
  }
}

void World::apply_bond_breaks() {
  if (!params_.bonds_breakable) return;
  for (size_t i = 0; i < bond_set_.ifaces.size(); ++i) {
    BondInterface& f = bond_set_.ifaces[i];
    if (!f.intact) continue;
    int worst = -1;
    double phi_max = -std::numeric_limits<double>::infinity();
    for (int k = f.bond0; k < f.bond1; ++k) {
      const double phi = bond_set_.bonds[k].phi;
      if (!(phi < 0) && (worst < 0 || !(phi <= phi_max))) {  // NaN: failed
        worst = k;
        phi_max = phi;
      }
    }
    if (worst < 0) continue;
    f.intact = 0;
    const Bond& bd = bond_set_.bonds[worst];
    bond_set_.breaks.push_back({state_.step, state_.time, static_cast<std::int32_t>(i), worst,
                                bd.fI / f.fI_star, bd.fII.norm() / f.fII_star});
    for (int k = f.bond0; k < f.bond1; ++k) bond_set_.bonds[k].fII.setZero();
    bond_set_.broken_bonds += f.bond1 - f.bond0;
    cache_.relist = true;  // the pair becomes an ordinary frictional contact
    cache_.relist_bodies.push_back(f.a);
    cache_.relist_bodies.push_back(f.b);
  }
}

std::vector<int> World::bonded_roots(bool rigid_too) const {
  const int n = body_count();
  std::vector<int> parent(n);
  std::iota(parent.begin(), parent.end(), 0);
  auto find = [&](int x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  for (const BondInterface& f : bond_set_.ifaces) {
    if (!f.intact || (!rigid_too && same_group(f.a, f.b))) continue;
    const int ra = find(f.a), rb = find(f.b);
    if (ra != rb) parent[std::max(ra, rb)] = std::min(ra, rb);  // root = lowest body
  }
  for (int b = 0; b < n; ++b) parent[b] = find(b);
  return parent;
}

std::vector<int> World::fragment_of() const {
  const int n = body_count();
  const std::vector<int> root = bonded_roots(true);
  std::vector<int> label(n, -1), out(n);
  int next = 0;
  for (int b = 0; b < n; ++b) {
    const int r = root[b];
    if (label[r] < 0) label[r] = next++;
    out[b] = label[r];
  }
  return out;
}

int World::fragment_count() const {
  const std::vector<int> f = fragment_of();
  return f.empty() ? 0 : *std::max_element(f.begin(), f.end()) + 1;
}

// ---------------------------------------------------------------------------
// Stability estimate. Velocity Verlet is stable for dt < 2 / omega_max. The
// stiffness matrix is the sum of the bonds' and the contacts' parts, so
// omega_max^2 <= omega_b^2 + omega_c^2 (Weyl). omega_b is computed exactly: the
// largest generalized eigenvalue of (K, M) of each bonded cluster, K from the
// linearised bonds (k_I along the bond, k_II across it, at the contact point),
// M the bodies' masses and world inertia tensors; driven bodies are fixed.
// omega_c is the Gershgorin bound of timestep.cpp (contact_omega2).
// ---------------------------------------------------------------------------
namespace {

Mat3 cross_matrix(const Vec3& p) {
  Mat3 m;
  m << 0, -p.z(), p.y(), p.z(), 0, -p.x(), -p.y(), p.x(), 0;
  return m;
}

}  // namespace

TimeStepEstimate World::time_step_estimate() const {
  TimeStepEstimate est;
  const double w2c = contact_omega2();
  est.omega_contacts = std::sqrt(w2c);

  // Components of the bond graph (all interfaces, intact or not: the estimate is
  // made at the start).
  const int n = body_count();
  // Bonds inside a rigid group are not springs: leave them out.
  const std::vector<int> root = bonded_roots(false);
  auto find = [&](int x) { return root[x]; };
  std::map<int, std::vector<int>> members;  // root -> bodies, ascending
  for (int b = 0; b < n; ++b)
    if (!model_.driven[b]) members[find(b)].push_back(b);
  std::vector<std::vector<int>> iface_of(n);
  for (size_t k = 0; k < bond_set_.ifaces.size(); ++k)
    if (bond_set_.ifaces[k].intact && !same_group(bond_set_.ifaces[k].a, bond_set_.ifaces[k].b))
      iface_of[find(bond_set_.ifaces[k].a)].push_back(static_cast<int>(k));

  // Identical clusters (the shells of a sample) have the same spectrum: cache by
  // a key of their shapes, bonds and relative orientations.
  std::map<std::string, double> cache;
  double w2b = 0;
  for (const auto& [root, bodies] : members) {
    if (iface_of[root].empty()) continue;
    const int m = static_cast<int>(bodies.size());
    std::map<int, int> local;
    for (int k = 0; k < m; ++k) local[bodies[k]] = k;
    std::ostringstream key;
    key.precision(9);
    const Quat q0 = state_.q[bodies[0]];
    for (int b : bodies) {
      const Quat rel = q0.conjugate() * state_.q[b];
      key << model_.shape[b] << ':' << model_.mass[b] << ':' << rel.w() << ',' << rel.x() << ','
          << rel.y() << ',' << rel.z() << ';';
    }
    for (int fi : iface_of[root]) {
      for (int k = bond_set_.ifaces[fi].bond0; k < bond_set_.ifaces[fi].bond1; ++k)
        key << bond_set_.bonds[k].va - model_.voff[model_.vbody[bond_set_.bonds[k].va]] << '/'
            << local[model_.vbody[bond_set_.bonds[k].va]] << '-'
            << bond_set_.bonds[k].vb - model_.voff[model_.vbody[bond_set_.bonds[k].vb]] << '/'
            << local[model_.vbody[bond_set_.bonds[k].vb]] << ' ';
    }
    const auto hit = cache.find(key.str());
    if (hit != cache.end()) {
      w2b = std::max(w2b, hit->second);
      continue;
    }
    const int nd = 6 * m;
    Eigen::MatrixXd K = Eigen::MatrixXd::Zero(nd, nd), M = Eigen::MatrixXd::Zero(nd, nd);
    for (int k = 0; k < m; ++k) {
      const int b = bodies[k];
      M.block<3, 3>(6 * k, 6 * k) = model_.mass[b] * Mat3::Identity();
      const Mat3 R = state_.q[b].toRotationMatrix();
      M.block<3, 3>(6 * k + 3, 6 * k + 3) = R * model_.inertia[b].asDiagonal() * R.transpose();
    }
    // World vertex positions from the state itself (the feature arrays may not
    // be up to date before the first step).
    auto vertex = [&](int g) {
      const int b = model_.vbody[g];
      return Vec3(state_.x[b] +
                  state_.q[b] * model_.shapes[model_.shape[b]].vertices[g - model_.voff[b]]);
    };
    for (int fi : iface_of[root]) {
      const BondInterface& f = bond_set_.ifaces[fi];
      for (int k = f.bond0; k < f.bond1; ++k) {
        const Bond& bd = bond_set_.bonds[k];
        const Vec3 pa = vertex(bd.va);
        Vec3 d = vertex(bd.vb) - pa;
        const double dist = d.norm();
        if (!(dist > 0) || !std::isfinite(dist))
          throw std::logic_error("time-step estimate: bond " + std::to_string(k) +
                                 " joins two coincident vertices");
        const Vec3 nrm = d / dist;
        const Vec3 pc = pa + 0.5 * d;
        const Mat3 Kc = settings_.kI * nrm * nrm.transpose() +
                        settings_.kII * (Mat3::Identity() - nrm * nrm.transpose());
        // Relative displacement of the contact point u = J_b q_b - J_a q_a,
        // J = [I, -[p - x]x]; a driven body has no degrees of freedom.
        const int bodies_of[2] = {f.a, f.b};
        Eigen::Matrix<double, 3, 6> J[2];
        for (int s = 0; s < 2; ++s) {
          J[s].leftCols<3>() = (s == 0 ? -1.0 : 1.0) * Mat3::Identity();
          J[s].rightCols<3>() = (s == 0 ? 1.0 : -1.0) * cross_matrix(pc - state_.x[bodies_of[s]]);
        }
        for (int s = 0; s < 2; ++s) {
          if (model_.driven[bodies_of[s]]) continue;
          for (int t = 0; t < 2; ++t) {
            if (model_.driven[bodies_of[t]]) continue;
            const int rs = 6 * local[bodies_of[s]], rt = 6 * local[bodies_of[t]];
            K.block<6, 6>(rs, rt) += J[s].transpose() * Kc * J[t];
          }
        }
      }
    }
    Eigen::GeneralizedSelfAdjointEigenSolver<Eigen::MatrixXd> es(K, M, Eigen::EigenvaluesOnly);
    const double w2 = es.eigenvalues().maxCoeff();
    if (es.info() != Eigen::Success || !std::isfinite(w2))
      throw std::logic_error("time-step estimate: the bonded-cluster eigenvalue problem failed");
    cache.emplace(key.str(), std::max(0.0, w2));
    w2b = std::max(w2b, w2);
  }
  est.omega_bonds = std::sqrt(w2b);
  const double w2 = w2b + w2c;
  est.dt = w2 > 0 ? 2.0 / std::sqrt(w2) : std::numeric_limits<double>::infinity();
  return est;
}

}  // namespace tube
