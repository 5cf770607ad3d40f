// The World's neighbour list: when it is stale, which bodies a rebuild lists
// anew, the broad phase (body pairs, from a cached grid search), and the
// rebuild as a pipeline of named stages (rebuild_neighbor_list). The narrow
// phase is in world/narrow_phase.cpp, the carrying of contact history over a
// rebuild in world/contact_history.cpp, the forces in world/contacts.cpp.
//
// Two-level Verlet list, as in Rockable: body pairs whose bounding spheres are
// closer than the skin, then, for each pair, the sub-element pairs (vertex-vertex,
// vertex-edge, vertex-face, edge-edge) whose core features are closer than
// r_i + r_j + skin. The list is rebuilt only when some pair of bodies may have
// closed the skin since it was listed (a conservative bound on the motion of
// every feature), so no contact can appear unseen between rebuilds, and a
// rebuild lists anew only the bodies that have moved (select_relisted).
// Tangential spring history is keyed by the feature pair and carried across
// rebuilds.
#include <algorithm>
#include <cmath>
#include <limits>

#include "collision/distance.hpp"
#include "world/listing.hpp"
#include "world/world.hpp"

namespace tube {

using listing::collect_in_order;
using listing::two_largest;

double World::motion_bound(int b) const {
  // |dx| + the largest displacement a rotation by theta gives a point at most
  // `bound` from the centre: the chord 2 bound sin(theta / 2) = 2 bound |dq.vec|
  // (dq the rotation since the rebuild, a unit quaternion): no trigonometry.
  const Quat dq = state_.q[b] * cache_.q_ref[b].conjugate();
  return (state_.x[b] - cache_.x_ref[b]).norm() + 2 * model_.bound[b] * dq.vec().norm();
}

bool World::neighbor_list_stale() const {
  // Any two bodies approach each other by at most the sum of their motions, and
  // a body and a wall by the sum of theirs: the list holds while the two largest
  // body motions (or the largest body and wall motions) add up to less than the
  // skin. cache_.motion is filled by the drift stage of step().
  const auto [d1, d2] =
      two_largest(static_cast<int>(cache_.motion.size()), [&](int b) { return cache_.motion[b]; });
  double dw = 0;
  for (size_t w = 0; w < walls_.size(); ++w)
    dw = std::max(dw, (walls_[w].point - cache_.wall_ref[w]).norm());
  return d1 + std::max(d2, dw) >= cache_.skin;
}

void World::build_pair_cache(double skin) {
  // The cache's own skin: wide enough to serve many rebuilds (a tenth of the
  // largest bounding diameter), and always wider than the list's skin.
  const int n = body_count();
  double bmax = 0;
  Vec3 lo = Vec3::Constant(std::numeric_limits<double>::infinity());
  Vec3 hi = -lo;
  for (int b = 0; b < n; ++b) {
    bmax = std::max(bmax, model_.bound[b]);
    lo = lo.cwiseMin(state_.x[b]);
    hi = hi.cwiseMax(state_.x[b]);
  }
  const double pskin = skin + std::max(skin, 0.2 * bmax);
  double cell = 2 * bmax + pskin;
  std::array<long long, 3> dims{1, 1, 1};
  if (n > 0) {
    // Grow the cell until the grid has at most ~4 cells per body.
    for (;;) {
      for (int k = 0; k < 3; ++k) dims[k] = static_cast<long long>((hi[k] - lo[k]) / cell) + 1;
      if (dims[0] * dims[1] * dims[2] <= 4LL * n + 64) break;
      cell *= 1.5;
    }
  }
  const long long ncell = dims[0] * dims[1] * dims[2];
  std::vector<std::array<int, 3>> bc(n);
  std::vector<int> cstart(ncell + 1, 0), cbody(n);
  auto cell_of = [&](const std::array<int, 3>& c) {
    return (static_cast<long long>(c[2]) * dims[1] + c[1]) * dims[0] + c[0];
  };
  for (int b = 0; b < n; ++b) {
    for (int k = 0; k < 3; ++k) {
      bc[b][k] = std::min(static_cast<int>((state_.x[b][k] - lo[k]) / cell),
                          static_cast<int>(dims[k] - 1));
    }
    ++cstart[cell_of(bc[b]) + 1];
  }
  for (long long c = 0; c < ncell; ++c) cstart[c + 1] += cstart[c];
  {
    std::vector<int> fill(cstart.begin(), cstart.end() - 1);
    for (int b = 0; b < n; ++b) cbody[fill[cell_of(bc[b])]++] = b;
  }
  cache_.pair_cache = collect_in_order<std::array<int, 2>>(
      n, settings_.parallel_min, [&](int b0, int b1, auto& out) {
        std::vector<int> js;
        for (int i = b0; i < b1; ++i) {
          js.clear();
          for (int dz = -1; dz <= 1; ++dz)
            for (int dy = -1; dy <= 1; ++dy)
              for (int dx = -1; dx <= 1; ++dx) {
                const std::array<int, 3> c{bc[i][0] + dx, bc[i][1] + dy, bc[i][2] + dz};
                if (c[0] < 0 || c[1] < 0 || c[2] < 0 || c[0] >= dims[0] || c[1] >= dims[1] ||
                    c[2] >= dims[2])
                  continue;
                const long long id = cell_of(c);
                for (int s = cstart[id]; s < cstart[id + 1]; ++s) {
                  const int j = cbody[s];
                  if (j <= i) continue;
                  if (model_.driven[i] && model_.driven[j])
                    continue;  // imposed motions: no forces needed
                  const double reach = model_.bound[i] + model_.bound[j] + pskin;
                  if ((state_.x[i] - state_.x[j]).squaredNorm() < reach * reach) js.push_back(j);
                }
              }
          std::sort(js.begin(), js.end());
          for (int j : js) out.push_back({i, j});
        }
      });
  cache_.x_pairs = state_.x;
  cache_.pair_skin = pskin;
  ++profile_.pair_cache_builds;
}

void World::rebuild_neighbor_list() {
  if (!bond_set_.indexed) index_bonds();
  const double skin = list_skin();
  Relisting relisted = select_relisted(skin);
  const Capsules caps = world_capsules();
  const std::vector<std::array<int, 2>> pairs = broad_phase(relisted, caps, skin);
  const Listing fresh = narrow_phase(pairs, relisted, caps, skin);
  // Active contacts of the old list (expected) and those the new one carries
  // on (found): the difference was lost.
  std::int64_t expected = 0, found = 0;
  const bool sleep_ok = sleep_consistent();
  Listing merged = merge_listing(fresh, relisted, sleep_ok, &expected, &found);
  std::vector<WallContact> walls = list_wall_contacts(relisted, skin);
  carry_wall_history(&walls, &expected, &found);
  if (expected > found)
    note_problem(&diag_.lost_contacts, expected - found,
                 "active contacts dropped by a neighbour-list rebuild");
  install_listing(std::move(merged), std::move(walls), sleep_ok);
  index_pair_lists();
  commit_references(std::move(relisted));
}

double World::list_skin() {
  if (cache_.skin <= 0) {
    const int n = body_count();
    if (settings_.neighbor_skin > 0) {
      cache_.skin = settings_.neighbor_skin;
    } else {
      double rmin = std::numeric_limits<double>::infinity();
      for (int b = 0; b < n; ++b) rmin = std::min(rmin, model_.radius[b]);
      cache_.skin = n > 0 ? 0.2 * rmin : 0;
    }
  }
  return cache_.skin;
}

World::Relisting World::select_relisted(double skin) {
  // A rebuild lists anew only the bodies that have moved: those whose motion
  // since their own reference state (motion_bound) exceeds f x the skin s
  // (f = WorldSettings::relist_fraction), and both bodies of every interface
  // that broke (their pair joins the contact search). The other bodies keep
  // their references, and every pair of two of them keeps its contacts as they
  // were listed. That is safe because a pair (a, b) is listed at time T with the
  // skin s + m_a(T) + m_b(T), m the motion from each body's own reference (0 for
  // a body listed anew). Since T, any two of their features have come closer by
  // at most m_a(T -> t) + m_b(T -> t) <= m_a(t) + m_a(T) + m_b(t) + m_b(T) (the
  // triangle inequality; the rotation chord 2 sin(theta / 2) is subadditive
  // too), so no feature pair left out at T can touch while m_a(t) + m_b(t) < s,
  // which the staleness test (neighbor_list_stale) checks for all pairs at once.
  // The same holds for the pairs the broad phase left out at T, and for the
  // walls (listed anew at every rebuild, with the skin s + m_b against walls
  // that have not moved since). After a rebuild every kept body has m <= f s, so
  // the next rebuild is at least (1 - 2 f) s of motion away. The lists differ
  // from those of a full rebuild only by contacts that cannot touch, in the same
  // order, so results are the same bits (Neighbor.PartialRebuildsAndContactSleepGiveTheSameBits).
  const int n = body_count();
  const double relist = std::min(settings_.relist_fraction, 0.45);
  Relisting r;
  r.full = relist < 0 || cache_.x_ref.size() != static_cast<size_t>(n) ||
           cache_.q_ref.size() != static_cast<size_t>(n) ||
           (cache_.relist && cache_.relist_bodies.empty());
  r.anew.assign(n, 1);
  r.moved.assign(n, 0.0);
  if (!r.full) {
    for (int b = 0; b < n; ++b) {
      const double m = motion_bound(b);
      if (m <= relist * skin) {
        r.anew[b] = 0;
        r.moved[b] = m;
      }
    }
    for (int b : cache_.relist_bodies) {
      r.anew[b] = 1;
      r.moved[b] = 0;
    }
  }
  cache_.relist_bodies.clear();
  r.mmax = n > 0 ? *std::max_element(r.moved.begin(), r.moved.end()) : 0.0;
  profile_.relisted_bodies += std::count(r.anew.begin(), r.anew.end(), std::uint8_t{1});
  return r;
}

World::Capsules World::world_capsules() const {
  // Every test that uses a capsule only drops features that the exact distance
  // tests of the narrow phase would drop too (the core lies in its capsule), so
  // the lists are the same as with the bounding spheres alone, in the same
  // order: only cheaper to build.
  const int n = body_count();
  Capsules caps;
  caps.c0.resize(n);
  caps.c1.resize(n);
  caps.r.resize(n);
  for (int b = 0; b < n; ++b) {
    const CoreCapsule& c = model_.shape_capsule[model_.shape[b]];
    const Vec3 mid = state_.x[b] + state_.q[b] * c.centre, half = state_.q[b] * c.half;
    caps.c0[b] = mid - half;
    caps.c1[b] = mid + half;
    caps.r[b] = c.core_radius * (1 + 1e-9) + model_.radius[b];
  }
  return caps;
}

std::vector<std::array<int, 2>> World::broad_phase(const Relisting& relisted, const Capsules& caps,
                                                   double skin) {
  // The body pairs with a body listed anew, from the body-pair cache
  // (cache_.pair_cache). It holds every pair whose bounding spheres can be within
  // s + mmax now if no two centres have moved more than cache_.pair_skin - s - mmax
  // in total since it was built (rotation moves no centre); otherwise it is
  // built again from a uniform grid of cells.
  const int n = body_count();
  {
    const double reach_skin = skin + relisted.mmax;
    bool fresh = cache_.x_pairs.size() == static_cast<size_t>(n) && cache_.pair_skin > reach_skin;
    if (fresh) {
      const auto [d1, d2] =
          two_largest(n, [&](int b) { return (state_.x[b] - cache_.x_pairs[b]).norm(); });
      fresh = d1 + d2 < cache_.pair_skin - reach_skin;
    }
    if (!fresh) build_pair_cache(reach_skin);
  }
  const std::vector<std::uint8_t>& anew = relisted.anew;
  const std::vector<double>& moved = relisted.moved;
  return collect_in_order<std::array<int, 2>>(
      static_cast<int>(cache_.pair_cache.size()), settings_.parallel_min,
      [&](int k0, int k1, auto& out) {
        for (int k = k0; k < k1; ++k) {
          const int i = cache_.pair_cache[k][0], j = cache_.pair_cache[k][1];
          if (!anew[i] && !anew[j]) continue;  // kept as listed
          if (same_group(i, j)) continue;      // one rigid body
          const double sp = skin + moved[i] + moved[j];
          const double reach = model_.bound[i] + model_.bound[j] + sp;
          if (!((state_.x[i] - state_.x[j]).squaredNorm() < reach * reach)) continue;
          if (bonded(i, j)) continue;  // the bonds carry the pair's interaction
          const double creach = caps.r[i] + caps.r[j] + sp;
          if (segment_segment_dist2(caps.c0[i], caps.c1[i], caps.c0[j], caps.c1[j]) <
              creach * creach)
            out.push_back({i, j});
        }
      });
}

void World::install_listing(Listing&& list, std::vector<WallContact>&& walls, bool sleep_ok) {
  const int n = body_count();
  cache_.pairs = std::move(list.pairs);
  cache_.vcon = std::move(list.vc);
  cache_.econ = std::move(list.ec);
  cache_.cand = std::move(list.cand);
  cache_.vwake = std::move(list.vwake);
  cache_.ewake = std::move(list.ewake);
  cache_.pwake = std::move(list.pwake);
  if (!sleep_ok) cache_.path.assign(n, 0.0);  // every wake is 0: a fresh start
  cache_.wall_contacts = std::move(walls);
  cache_.pf.assign(cache_.pairs.size(), Vec3::Zero());
  cache_.pta.assign(cache_.pairs.size(), Vec3::Zero());
  cache_.ptb.assign(cache_.pairs.size(), Vec3::Zero());
  cache_.wf.assign(cache_.wall_contacts.size(), Vec3::Zero());
  cache_.wt.assign(cache_.wall_contacts.size(), Vec3::Zero());
}

void World::index_pair_lists() {
  // Per-body pair lists (CSR), in pair order; wall contacts are in body order.
  const int n = body_count();
  cache_.body_pstart.assign(n + 1, 0);
  for (const BodyPair& p : cache_.pairs) {
    ++cache_.body_pstart[p.a + 1];
    ++cache_.body_pstart[p.b + 1];
  }
  for (int b = 0; b < n; ++b) cache_.body_pstart[b + 1] += cache_.body_pstart[b];
  cache_.body_pentries.resize(cache_.body_pstart[n]);
  {
    std::vector<int> fill(cache_.body_pstart.begin(), cache_.body_pstart.end() - 1);
    for (size_t k = 0; k < cache_.pairs.size(); ++k) {
      cache_.body_pentries[fill[cache_.pairs[k].a]++] = static_cast<int>(2 * k);
      cache_.body_pentries[fill[cache_.pairs[k].b]++] = static_cast<int>(2 * k + 1);
    }
  }
  cache_.body_wstart.assign(n + 1, 0);
  for (const WallContact& c : cache_.wall_contacts) ++cache_.body_wstart[c.body + 1];
  for (int b = 0; b < n; ++b) cache_.body_wstart[b + 1] += cache_.body_wstart[b];
}

void World::commit_references(Relisting&& relisted) {
  // The bodies listed anew take their state now as their reference; the
  // others keep theirs, and cache_.motion their motion since it.
  const int n = body_count();
  cache_.relist = false;
  cache_.x_ref.resize(n);
  cache_.q_ref.resize(n);
  for (int b = 0; b < n; ++b)
    if (relisted.anew[b]) {
      cache_.x_ref[b] = state_.x[b];
      cache_.q_ref[b] = state_.q[b];
    }
  cache_.motion = std::move(relisted.moved);
  cache_.wall_ref.resize(walls_.size());
  for (size_t w = 0; w < walls_.size(); ++w) cache_.wall_ref[w] = walls_[w].point;
  ++stats_.rebuilds;
  stats_.listed_pairs = static_cast<std::int64_t>(cache_.pairs.size());
  stats_.listed_contacts = static_cast<std::int64_t>(cache_.vcon.size() + cache_.econ.size() +
                                                     cache_.wall_contacts.size());
}

}  // namespace tube
