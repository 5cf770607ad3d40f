// World checkpoints: World::save_state / World::load_state, bit-exact.
//
// A run killed and resumed from a checkpoint must give the same bits as one
// that never stopped, so the blob holds every member that can change after
// setup and can influence a later step or output; what the setup code (the
// scene builder) recreates identically is structure and is not saved, only
// verified. One field list (WorldCheckpoint::state) serves both directions, so
// the writer and the reader cannot drift apart.
//
// Saved (mutable):
//   settings_ except parallel_min, relist_fraction, contact_sleep and profile
//                       runs change friction, dt, bonds_breakable... mid-run;
//                       the four are machine tuning and never change results
//                       (kept as the loading world has them)
//   step_, time_, skin_, forces_ready_, spring_dt_, omega_b2_, adaptive_
//   x_, q_, v_, L_, omega_ (refreshed from L_ each step; imposed for driven
//                       bodies), force_, torque_ (the first half kick of the next
//                       step uses them: forces_ready_), fc_, tc_
//   wv_, ew_, fw_       world features: recomputed before every use today, but
//                       restored so nothing depends on that
//   walls_              point, velocity (drivers move walls), force, and
//                       normal/axis/radius (writable through World::wall());
//                       kind and name are saved and must match
//   the neighbour list  pairs_ (incl. sep_face/live coherence hints), vcon_
//                       (incl. the last_face hint), econ_, cand_, wall_contacts_,
//                       pf_, pta_, ptb_, wf_, wt_, body_pstart_, body_pentries_,
//                       body_wstart_, x_ref_, q_ref_, wall_ref_, motion_: a
//                       rebuild at another moment would list other candidates and
//                       stale-test against other references, so the list is
//                       restored as it was, contact history (ft, active) included
//   bonds_ (fII, fI, phi; va/vb/iface must match), ifaces_ (intact, fI_star,
//                       fII_star; a/b/bond0/bond1 must match), breaks_,
//                       broken_bonds_, cluster_, member_, nclusters_,
//                       bonds_indexed_, relist_, relist_bodies_, bf_, bta_, btb_, body_bstart_,
//                       body_bentries_, partner_start_, partner_iface_
//   stats_, diag_ (first_what included)
//
// Rigid groups (group_of_, grel_*, gstart_, gbody_, g*): saved, tag "groups"
// (dissolve_rigid_groups changes them during a run).
// Not saved (structural: read-only after setup, recreated identically by the
// same builder code, covered by the counts and the structure hash below):
//   shapes_, shape_rot_mobility_ and shape_capsule_ (from the shapes), shape_,
//   mass_, inv_mass_,
//   inertia_, inv_inertia_, driven_, radius_, bound_, voff_, eoff_, foff_,
//   vbody_, vnbr_start_, vnbr_, edge_, ewl2_, fstart_, fcount_, fidx_, eface_.
// Not saved (no influence on results):
//   profile_            wall-clock phase timings of this process
//   pair_cache_, x_pairs_, pair_skin_   the broad phase's body-pair cache: a
//                       resumed run builds it again, and any cache that holds
//                       the pairs in reach gives the same list
//   path_, vwake_, ewake_, pwake_   contact sleep: cleared by load_state, so a
//                       resumed run starts with every contact awake
//   drift_R_            each body's rotation matrix within one step() (scratch)
//   the thread_local edge-geometry scratch of compute_contact_forces.
//
// Blob layout (version kWorldStateVersion; the encoding of world/archive.hpp):
//   "TUBEWRLD", u32 version,
//   u64 counts: bodies, shapes, vertices, edges, faces, walls, bonds, interfaces,
//   u64 structure hash,
//   tagged groups "settings", "clock", "bodies", "features", "walls", "list",
//   "bonds", "counters", "end" (each tag a string, checked when read).
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "world/archive.hpp"
#include "world/world.hpp"

namespace tube {

// A new member of these types must be classified above (saved, or structural)
// before this file compiles again: update the field list, then the size. The
// sizes are those of GCC/libstdc++ on x86-64, the platform CI builds on.
#if defined(__GLIBCXX__) && defined(__x86_64__)
static_assert(sizeof(World) == 2584, "World changed: classify its new member in checkpoint.cpp");
static_assert(sizeof(WorldSettings) == 160, "WorldSettings changed: update checkpoint.cpp");
static_assert(sizeof(Wall) == 168, "Wall changed: update checkpoint.cpp");
static_assert(sizeof(VertexContact) == 56, "VertexContact changed: update checkpoint.cpp");
static_assert(sizeof(EdgeContact) == 48, "EdgeContact changed: update checkpoint.cpp");
static_assert(sizeof(BodyPair) == 32, "BodyPair changed: update checkpoint.cpp");
static_assert(sizeof(WallContact) == 40, "WallContact changed: update checkpoint.cpp");
static_assert(sizeof(Bond) == 56, "Bond changed: update checkpoint.cpp");
static_assert(sizeof(BondInterface) == 40, "BondInterface changed: update checkpoint.cpp");
static_assert(sizeof(InterfaceBreak) == 40, "InterfaceBreak changed: update checkpoint.cpp");
static_assert(sizeof(Diagnostics) == 72, "Diagnostics changed: update checkpoint.cpp");
static_assert(sizeof(StepStats) == 48, "StepStats changed: update checkpoint.cpp");
static_assert(sizeof(AdaptiveStep) == 40, "AdaptiveStep changed: update checkpoint.cpp");
#endif

namespace {
constexpr char kWorldStateMagic[8] = {'T', 'U', 'B', 'E', 'W', 'R', 'L', 'D'};
constexpr std::uint32_t kWorldStateVersion = 4;  // 2: rigid groups; 3: adaptive time step; 4: partial rebuilds
}  // namespace

namespace world_archive {  // found by argument-dependent lookup from Saver and Loader

// Field lists of the public structs: S is the struct, const for saving.
template <class Ar, Is<VertexContact> S>
void fields(Ar& ar, S& c) {
  ar.io(c.vertex), ar.io(c.i), ar.io(c.j), ar.io(c.cand);
  ar.io(c.nface), ar.io(c.nedge), ar.io(c.nvert);
  ar.io(c.active), ar.io(c.kind), ar.io(c.last_face), ar.io(c.ft);
}
template <class Ar, Is<EdgeContact> S>
void fields(Ar& ar, S& c) {
  ar.io(c.ea), ar.io(c.eb), ar.io(c.i), ar.io(c.j), ar.io(c.active), ar.io(c.ft);
}
template <class Ar, Is<BodyPair> S>
void fields(Ar& ar, S& p) {
  ar.io(p.a), ar.io(p.b), ar.io(p.v0), ar.io(p.v1), ar.io(p.e0), ar.io(p.e1);
  ar.io(p.sep_face), ar.io(p.live);
}
template <class Ar, Is<WallContact> S>
void fields(Ar& ar, S& c) {
  ar.io(c.body), ar.io(c.vertex), ar.io(c.wall), ar.io(c.active), ar.io(c.ft);
}
template <class Ar, Is<Wall> S>
void fields(Ar& ar, S& w) {
  ar.io(w.kind), ar.io(w.name), ar.io(w.point), ar.io(w.normal), ar.io(w.axis);
  ar.io(w.radius), ar.io(w.velocity), ar.io(w.force);
}
template <class Ar, Is<Bond> S>
void fields(Ar& ar, S& b) {
  ar.io(b.va), ar.io(b.vb), ar.io(b.iface), ar.io(b.fII), ar.io(b.fI), ar.io(b.phi);
}
template <class Ar, Is<BondInterface> S>
void fields(Ar& ar, S& f) {
  ar.io(f.a), ar.io(f.b), ar.io(f.bond0), ar.io(f.bond1), ar.io(f.fI_star), ar.io(f.fII_star);
  ar.io(f.intact);
}
template <class Ar, Is<InterfaceBreak> S>
void fields(Ar& ar, S& b) {
  ar.io(b.step), ar.io(b.time), ar.io(b.iface), ar.io(b.bond), ar.io(b.fI_ratio),
      ar.io(b.fII_ratio);
}

}  // namespace world_archive

using world_archive::bad_blob;
using world_archive::Loader;
using world_archive::Saver;
using world_archive::StructureHash;

// Friend of World (declared in world.hpp): the field list and the checks.
struct WorldCheckpoint {
  // The counts stored in the header, in order.
  static std::vector<std::uint64_t> counts(const World& w) {
    return {static_cast<std::uint64_t>(w.body_count()),
            static_cast<std::uint64_t>(w.shapes_.size()),
            w.wv_.size(),
            w.ew_.size(),
            w.fw_.size(),
            w.walls_.size(),
            w.bonds_.size(),
            w.ifaces_.size()};
  }

  static std::uint64_t structure_hash(const World& w) {
    StructureHash h;
    for (const Shape& s : w.shapes_) {
      h.add(s.kind);
      h.add(s.radius);
      h.add(s.vertices.size());
      for (const Vec3& v : s.vertices) h.add(v);
      h.add(s.edges.size());
      for (const auto& e : s.edges) h.add(e[0]), h.add(e[1]);
      h.add(s.faces.size());
      for (const auto& f : s.faces) {
        h.add(f.size());
        for (int k : f) h.add(k);
      }
      h.add(s.volume);
      h.add(s.principal_inertia);
    }
    for (int b = 0; b < w.body_count(); ++b) {
      h.add(w.shape_[b]);
      h.add(w.mass_[b]);
      h.add(w.driven_[b]);
    }
    for (const Wall& wl : w.walls_) {
      h.add(static_cast<int>(wl.kind));
      h.add(wl.name);
    }
    for (const Bond& b : w.bonds_) h.add(b.va), h.add(b.vb), h.add(b.iface);
    for (const BondInterface& f : w.ifaces_) h.add(f.a), h.add(f.b), h.add(f.bond0), h.add(f.bond1);
    return h.value();
  }

  // Every saved member, in blob order. W = const World when saving.
  template <class Ar, class W>
  static void state(Ar& ar, W& w) {
    ar.tag("settings");
    auto& s = w.settings_;
    ar.io(s.kn), ar.io(s.kt), ar.io(s.friction), ar.io(s.wall_friction), ar.io(s.normal_damping);
    ar.io(s.kI), ar.io(s.kII), ar.io(s.q), ar.io(s.bonds_breakable);
    ar.io(s.dt), ar.io(s.adaptive_dt_fraction), ar.io(s.numerical_damping), ar.io(s.gravity);
    ar.io(s.neighbor_skin), ar.io(s.max_overlap_fraction);
    // s.parallel_min, s.relist_fraction, s.contact_sleep, s.profile: machine tuning, not saved.

    ar.tag("clock");
    ar.io(w.step_), ar.io(w.time_), ar.io(w.skin_), ar.io(w.forces_ready_), ar.io(w.spring_dt_);
    ar.io(w.omega_b2_);
    auto& a = w.adaptive_;
    ar.io(a.omega_bonds), ar.io(a.omega_contacts), ar.io(a.omega_new), ar.io(a.dt_stability),
        ar.io(a.dt_motion);

    ar.tag("bodies");
    ar.io(w.x_), ar.io(w.q_), ar.io(w.v_), ar.io(w.L_), ar.io(w.omega_);
    ar.io(w.force_), ar.io(w.torque_), ar.io(w.fc_), ar.io(w.tc_);

    ar.tag("features");
    ar.io(w.wv_);
    // World's private element types, written here field by field.
    static_assert(sizeof(EdgeWorld) == 6 * sizeof(double) &&
                  sizeof(FaceWorld) == 4 * sizeof(double));
    ar.size(w.ew_);
    for (auto& e : w.ew_) ar.io(e.a0), ar.io(e.d);
    ar.size(w.fw_);
    for (auto& f : w.fw_) ar.io(f.n), ar.io(f.d);

    ar.tag("walls");
    ar.io(w.walls_);

    ar.tag("list");
    ar.io(w.pairs_), ar.io(w.vcon_), ar.io(w.econ_), ar.io(w.cand_), ar.io(w.wall_contacts_);
    ar.io(w.pf_), ar.io(w.pta_), ar.io(w.ptb_), ar.io(w.wf_), ar.io(w.wt_);
    ar.io(w.body_pstart_), ar.io(w.body_pentries_), ar.io(w.body_wstart_);
    ar.io(w.x_ref_), ar.io(w.q_ref_), ar.io(w.wall_ref_), ar.io(w.motion_);

    ar.tag("bonds");
    ar.io(w.bonds_), ar.io(w.ifaces_), ar.io(w.breaks_), ar.io(w.broken_bonds_);
    ar.io(w.cluster_), ar.io(w.member_), ar.io(w.nclusters_);
    ar.io(w.bonds_indexed_), ar.io(w.relist_);
    if (ar.version >= 4) ar.io(w.relist_bodies_);  // version 3: none (a full rebuild)
    ar.io(w.bf_), ar.io(w.bta_), ar.io(w.btb_);
    ar.io(w.body_bstart_), ar.io(w.body_bentries_), ar.io(w.partner_start_),
        ar.io(w.partner_iface_);

    ar.tag("groups");
    ar.io(w.group_of_), ar.io(w.grel_x_), ar.io(w.grel_q_), ar.io(w.gstart_), ar.io(w.gbody_);
    ar.io(w.gmass_), ar.io(w.ginertia_), ar.io(w.gx_), ar.io(w.gv_), ar.io(w.gL_);
    ar.io(w.gomega_), ar.io(w.gforce_), ar.io(w.gtorque_), ar.io(w.gq_);

    ar.tag("counters");
    auto& st = w.stats_;
    ar.io(st.listed_pairs), ar.io(st.listed_contacts), ar.io(st.active_contacts),
        ar.io(st.rebuilds), ar.io(st.dt_min), ar.io(st.dt_max);
    auto& d = w.diag_;
    ar.io(d.non_finite), ar.io(d.excessive_overlaps), ar.io(d.lost_contacts);
    ar.io(d.first_step), ar.io(d.first_time), ar.io(d.first_what);

    ar.tag("end");
  }

  // The loaded state `n` against the world it replaces (`w`: same structure).
  // Indices are checked because the step trusts them; a failure means a corrupt
  // blob or one from another build.
  static void check(const World& n, const World& w) {
    const std::size_t nb = static_cast<std::size_t>(w.body_count()), nv = w.wv_.size();
    const std::size_t ne = w.ew_.size(), nf = w.fw_.size(), nw = w.walls_.size();
    const std::size_t nbond = w.bonds_.size(), nif = w.ifaces_.size();
    auto require = [](bool ok, const std::string& what) {
      if (!ok) bad_blob("inconsistent state: " + what);
    };
    auto in = [](std::int64_t i, std::size_t n) {
      return i >= 0 && static_cast<std::size_t>(i) < n;
    };
    auto sized = [&](std::size_t got, std::size_t want, const char* what) {
      require(got == want, std::string(what) + " has " + std::to_string(got) +
                               " entries, expected " + std::to_string(want));
    };
    auto empty_or = [&](std::size_t got, std::size_t want, const char* what) {
      if (got != 0) sized(got, want, what);
    };
    // CSR offsets: empty, or n + 1 non-decreasing offsets from 0 to `entries`.
    auto csr = [&](const std::vector<int>& start, std::size_t entries, const char* what) {
      if (start.empty()) return;
      sized(start.size(), nb + 1, what);
      require(start.front() == 0 && static_cast<std::size_t>(start.back()) == entries,
              std::string(what) + " does not cover its entries");
      for (std::size_t b = 0; b < nb; ++b)
        require(start[b] <= start[b + 1], std::string(what) + " decreases");
    };

    require(n.settings_.dt > 0 && std::isfinite(n.settings_.dt), "time step not > 0");
    for (auto* v : {&n.x_, &n.v_, &n.L_, &n.omega_, &n.force_, &n.torque_, &n.fc_, &n.tc_})
      sized(v->size(), nb, "a per-body vector");
    sized(n.q_.size(), nb, "orientations");
    sized(n.wv_.size(), nv, "vertex positions");
    sized(n.ew_.size(), ne, "edge features");
    sized(n.fw_.size(), nf, "face features");
    sized(n.walls_.size(), nw, "walls");
    sized(n.group_of_.size(), nb, "group memberships");
    sized(n.grel_x_.size(), nb, "group offsets");
    sized(n.grel_q_.size(), nb, "group orientations");
    require(!n.gstart_.empty() && n.gstart_.front() == 0 &&
                static_cast<std::size_t>(n.gstart_.back()) == n.gbody_.size() &&
                n.gstart_.size() == n.gmass_.size() + 1,
            "rigid groups do not cover their members");
    for (auto* v : {&n.ginertia_, &n.gx_, &n.gv_, &n.gL_, &n.gomega_, &n.gforce_, &n.gtorque_})
      sized(v->size(), n.gmass_.size(), "a per-group vector");
    sized(n.gq_.size(), n.gmass_.size(), "group orientations");
    for (int b : n.gbody_) require(b >= 0 && static_cast<std::size_t>(b) < nb, "group member out of range");
    for (std::size_t k = 0; k < nw; ++k)
      require(n.walls_[k].kind == w.walls_[k].kind && n.walls_[k].name == w.walls_[k].name,
              "wall " + std::to_string(k) + " is '" + n.walls_[k].name + "' in the blob, '" +
                  w.walls_[k].name + "' in this world");

    // Neighbour list.
    const std::size_t np = n.pairs_.size(), nvc = n.vcon_.size(), nec = n.econ_.size();
    const std::size_t nwc = n.wall_contacts_.size(), ncand = n.cand_.size();
    for (const BodyPair& p : n.pairs_)
      require(in(p.a, nb) && in(p.b, nb) && p.a < p.b && 0 <= p.v0 && p.v0 <= p.v1 &&
                  static_cast<std::size_t>(p.v1) <= nvc && 0 <= p.e0 && p.e0 <= p.e1 &&
                  static_cast<std::size_t>(p.e1) <= nec && (p.sep_face == -1 || in(p.sep_face, nf)),
              "body pair out of range");
    for (const VertexContact& c : n.vcon_) {
      require(in(c.vertex, nv) && in(c.i, nb) && in(c.j, nb) && c.cand >= 0 &&
                  static_cast<std::size_t>(c.cand) + c.nface + c.nedge + c.nvert <= ncand &&
                  static_cast<int>(c.kind) <= 2,
              "vertex contact out of range");
      const std::int32_t* f = n.cand_.data() + c.cand;
      for (int k = 0; k < c.nface; ++k) require(in(f[k], nf), "candidate face out of range");
      for (int k = c.nface; k < c.nface + c.nedge; ++k)
        require(in(f[k], ne), "candidate edge out of range");
      for (int k = c.nface + c.nedge; k < c.nface + c.nedge + c.nvert; ++k)
        require(in(f[k], nv), "candidate vertex out of range");
    }
    for (const EdgeContact& c : n.econ_)
      require(in(c.ea, ne) && in(c.eb, ne) && in(c.i, nb) && in(c.j, nb),
              "edge contact out of range");
    for (const WallContact& c : n.wall_contacts_)
      require(in(c.body, nb) && in(c.vertex, nv) && in(c.wall, nw), "wall contact out of range");
    for (auto* v : {&n.pf_, &n.pta_, &n.ptb_}) sized(v->size(), np, "a per-pair result");
    sized(n.wf_.size(), nwc, "wall contact forces");
    sized(n.wt_.size(), nwc, "wall contact torques");
    csr(n.body_pstart_, n.body_pentries_.size(), "body -> pairs");
    for (int e : n.body_pentries_)
      require(e >= 0 && static_cast<std::size_t>(e >> 1) < np, "pair entry out of range");
    csr(n.body_wstart_, nwc, "body -> wall contacts");
    empty_or(n.x_ref_.size(), nb, "reference positions");
    empty_or(n.q_ref_.size(), nb, "reference orientations");
    empty_or(n.motion_.size(), nb, "motions");
    if (!n.x_ref_.empty()) {  // a list is in place: the step uses all of it
      sized(n.q_ref_.size(), nb, "reference orientations");
      sized(n.wall_ref_.size(), nw, "reference wall points");
      sized(n.body_pstart_.size(), nb + 1, "body -> pairs");
      sized(n.body_wstart_.size(), nb + 1, "body -> wall contacts");
    }

    // Bonds: the structural fields must be this world's.
    sized(n.bonds_.size(), nbond, "bonds");
    sized(n.ifaces_.size(), nif, "interfaces");
    for (std::size_t k = 0; k < nbond; ++k)
      require(n.bonds_[k].va == w.bonds_[k].va && n.bonds_[k].vb == w.bonds_[k].vb &&
                  n.bonds_[k].iface == w.bonds_[k].iface,
              "bond " + std::to_string(k) + " joins other vertices");
    for (std::size_t k = 0; k < nif; ++k) {
      const BondInterface &a = n.ifaces_[k], &b = w.ifaces_[k];
      require(a.a == b.a && a.b == b.b && a.bond0 == b.bond0 && a.bond1 == b.bond1 && a.intact <= 1,
              "interface " + std::to_string(k) + " joins other bodies");
    }
    for (const InterfaceBreak& b : n.breaks_)
      require(in(b.iface, nif) && in(b.bond, nbond), "interface break out of range");
    for (int b : n.relist_bodies_) require(in(b, nb), "body to list anew out of range");
    // set_cluster sizes these to the bodies present at its call; index_bonds
    // pads them to every body.
    require(n.cluster_.size() <= nb, "more cluster entries than bodies");
    sized(n.member_.size(), n.cluster_.size(), "cluster members");
    require(n.nclusters_ >= 0, "negative cluster count");
    for (int c : n.cluster_) require(c >= -1 && c < n.nclusters_, "cluster index out of range");
    for (auto* v : {&n.bf_, &n.bta_, &n.btb_}) empty_or(v->size(), nbond, "a per-bond result");
    csr(n.body_bstart_, n.body_bentries_.size(), "body -> bonds");
    for (int e : n.body_bentries_)
      require(e >= 0 && static_cast<std::size_t>(e >> 1) < nbond, "bond entry out of range");
    csr(n.partner_start_, n.partner_iface_.size(), "body -> interfaces");
    for (int k : n.partner_iface_) require(in(k, nif), "interface entry out of range");
    if (n.bonds_indexed_) {
      for (auto* v : {&n.bf_, &n.bta_, &n.btb_}) sized(v->size(), nbond, "a per-bond result");
      sized(n.body_bstart_.size(), nb + 1, "body -> bonds");
      sized(n.partner_start_.size(), nb + 1, "body -> interfaces");
      sized(n.cluster_.size(), nb, "clusters");
    }
  }
};

std::string World::save_state() const {
  Saver out;
  out.version = kWorldStateVersion;
  out.bytes.append(kWorldStateMagic, sizeof kWorldStateMagic);
  out.io(kWorldStateVersion);
  for (std::uint64_t c : WorldCheckpoint::counts(*this)) out.io(c);
  out.io(WorldCheckpoint::structure_hash(*this));
  WorldCheckpoint::state(out, *this);
  return std::move(out.bytes);
}

void World::load_state(const std::string& blob) {
  if (blob.size() < sizeof kWorldStateMagic ||
      blob.compare(0, sizeof kWorldStateMagic, kWorldStateMagic, sizeof kWorldStateMagic) != 0)
    bad_blob("not a tube-dem world state (no TUBEWRLD magic)");
  Loader in(blob, sizeof kWorldStateMagic);
  std::uint32_t version = 0;
  in.io(version);
  if (version != kWorldStateVersion && version != kWorldStateVersion - 1)
    bad_blob("version " + std::to_string(version) + " not supported (this build reads " +
             std::to_string(kWorldStateVersion - 1) + " and " + std::to_string(kWorldStateVersion) + ")");
  in.version = version;
  static const char* const kNames[] = {"bodies", "shapes", "vertices", "edges",
                                       "faces",  "walls",  "bonds",    "interfaces"};
  const std::vector<std::uint64_t> mine = WorldCheckpoint::counts(*this);
  std::string mismatch;
  for (std::size_t k = 0; k < mine.size(); ++k) {
    std::uint64_t theirs = 0;
    in.io(theirs);
    if (theirs != mine[k])
      mismatch += std::string(mismatch.empty() ? "" : ", ") + std::to_string(theirs) + " " +
                  kNames[k] + " (this world: " + std::to_string(mine[k]) + ")";
  }
  if (!mismatch.empty())
    throw std::runtime_error("world state does not match this world: the saved world has " +
                             mismatch);
  std::uint64_t hash = 0;
  in.io(hash);
  if (hash != WorldCheckpoint::structure_hash(*this))
    throw std::runtime_error(
        "world state does not match this world: same counts, but other shapes, masses, driven "
        "bodies, wall names or bonds");
  // Read into a copy, so that a failure leaves this world as it was.
  World next = *this;
  WorldCheckpoint::state(in, next);
  if (!in.at_end()) bad_blob("unexpected bytes after the end");
  WorldCheckpoint::check(next, *this);
  next.path_.clear();  // contact sleep: derived, and meaningless against another path
  next.vwake_.clear();
  next.ewake_.clear();
  next.pwake_.clear();
  *this = std::move(next);
}

}  // namespace tube
