// World checkpoints: World::save_state / World::load_state, bit-exact.
//
// A run killed and resumed from a checkpoint must give the same bits as one
// that never stopped, so the blob holds every member that can change after
// setup and can influence a later step or output; what the setup code (the
// scene builder) recreates identically is structure and is not saved, only
// verified. The World's data is split by writer (world.hpp); each part is saved
// and read by its own field list below (a `fields` function serves both
// directions, world/archive.hpp, so the writer and the reader cannot drift
// apart), and each part's size is pinned next to its list, so a new member
// fails to compile until it is classified there.
//
// Saved, by part:
//   WorldSettings       except parallel_min, relist_fraction, contact_sleep and
//                       profile (machine tuning, which never changes results:
//                       kept as the loading world has them), and in its part
//   StepParams          all (dt, the adaptive fraction, friction, wall friction,
//                       bonds_breakable: what builders, drivers and the adaptive
//                       step change during a run), in the slots the settings
//                       held them in before they moved out, so the layout of
//                       version 5 is unchanged
//   BodyState           all: step, time, x, q, v, L, omega
//   StepScratch         wv, ew, fw (recomputed before every use today, but
//                       restored so nothing depends on that), force, torque
//                       (the next step's first half kick uses them:
//                       forces_ready), fc, tc; not drift_R (within one step only)
//                       nor the per-thread edge_geom and group_before (within
//                       one stage only) nor pair_cost and the RateSplits (how
//                       the contact stage and the drift split their items among
//                       the threads: performance only, remade after a restore)
//   walls               point, velocity (drivers move walls), force, and
//                       normal/axis/radius (writable through World::wall());
//                       kind and name are saved and must match
//   ContactCache        skin, the lists with their contact history (ft, active,
//                       the last_face and sep_face/live hints), the per-contact
//                       results, the CSR indices, the references x_ref, q_ref,
//                       wall_ref, motion, and relist/relist_bodies: a rebuild at
//                       another moment would list other candidates and
//                       stale-test against other references, so the list is
//                       restored as it was. Not the derived parts: the contact
//                       sleep (path, wakes: cleared by load_state, so a resumed
//                       run starts with every contact awake) and the broad
//                       phase's pair cache (built again; any cache that holds
//                       the pairs in reach gives the same list)
//   BondSet             all (bonds' va/vb/iface and interfaces' a/b/bond0/bond1
//                       must match this world)
//   the step's own      omega_b2_, adaptive_ (spring_dt is an argument of the
//                       force stages, set by each evaluation: not state)
//   rigid groups        all (dissolve_rigid_groups changes them during a run)
//   stats_, diag_       (first_what included)
// Not saved:
//   WorldModel          read-only after setup, recreated identically by the
//                       same builder code: covered by the counts and the
//                       structure hash below
//   profile_            wall-clock phase timings of this process
//   bound_               the adaptive bound's sums (refilled at every call)
//
// Blob layout (version kWorldStateVersion; the encoding of world/archive.hpp):
//   "TUBEWRLD", u32 version,
//   u64 counts: bodies, shapes, vertices, edges, faces, walls, bonds, interfaces,
//   u64 structure hash,
//   tagged parts "settings", "state", "scratch", "walls", "contacts", "bonds",
//   "step", "groups", "counters", "end" (each tag a string, checked when read).
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "world/archive.hpp"
#include "world/world.hpp"

namespace tube {

// The sizes pinned next to each field list are those of GCC/libstdc++ on
// x86-64, the platform CI builds on.
#if defined(__GLIBCXX__) && defined(__x86_64__)
#define TUBE_PIN_SIZE(T, n) \
  static_assert(sizeof(T) == (n), #T " changed: update its field list in checkpoint.cpp")
#else
#define TUBE_PIN_SIZE(T, n) static_assert(true)
#endif

namespace {
constexpr char kWorldStateMagic[8] = {'T', 'U', 'B', 'E', 'W', 'R', 'L', 'D'};
// 2: rigid groups; 3: adaptive time step; 4: partial rebuilds; 5: saved by part.
constexpr std::uint32_t kWorldStateVersion = 5;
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

// The element types' sizes, pinned as their field lists above are.
TUBE_PIN_SIZE(VertexContact, 56);
TUBE_PIN_SIZE(EdgeContact, 48);
TUBE_PIN_SIZE(BodyPair, 32);
TUBE_PIN_SIZE(WallContact, 40);
TUBE_PIN_SIZE(Wall, 168);
TUBE_PIN_SIZE(Bond, 56);
TUBE_PIN_SIZE(BondInterface, 40);
TUBE_PIN_SIZE(InterfaceBreak, 40);
template <class Ar, Is<EdgeWorld> S>
void fields(Ar& ar, S& e) {
  ar.io(e.a0), ar.io(e.d);
}
template <class Ar, Is<FaceWorld> S>
void fields(Ar& ar, S& f) {
  ar.io(f.n), ar.io(f.d);
}
static_assert(sizeof(EdgeWorld) == 6 * sizeof(double) && sizeof(FaceWorld) == 4 * sizeof(double));

// --- the parts of the World, one serialiser each -----------------------------

// The "settings" part: the settings and the StepParams, interleaved as the
// settings alone were until the params moved out of them. The settings'
// friction, wall_friction, bonds_breakable, dt and adaptive_dt_fraction are
// only the params' values at construction, and are not saved.
TUBE_PIN_SIZE(WorldSettings, 160);
TUBE_PIN_SIZE(StepParams, 40);
template <class Ar, Is<WorldSettings> S, Is<StepParams> P>
void settings_fields(Ar& ar, S& s, P& p) {
  ar.io(s.kn), ar.io(s.kt), ar.io(p.friction), ar.io(p.wall_friction), ar.io(s.normal_damping);
  ar.io(s.kI), ar.io(s.kII), ar.io(s.q), ar.io(p.bonds_breakable);
  ar.io(p.dt), ar.io(p.adaptive_dt_fraction), ar.io(s.numerical_damping), ar.io(s.gravity);
  ar.io(s.neighbor_skin), ar.io(s.max_overlap_fraction);
  // s.parallel_min, s.relist_fraction, s.contact_sleep, s.profile: machine tuning, not saved.
  // s.bond_tangential_damping, s.bond_yield_on_total_force: the bond law's form,
  // set by the builder from the spec and never changed: not saved (blobs of
  // version 5 from before they existed still load); in the structure hash
  // when either is on.
}

TUBE_PIN_SIZE(BodyState, 136);
template <class Ar, Is<BodyState> S>
void fields(Ar& ar, S& s) {
  ar.io(s.step), ar.io(s.time);
  ar.io(s.x), ar.io(s.q), ar.io(s.v), ar.io(s.L), ar.io(s.omega);
}

TUBE_PIN_SIZE(StepScratch, 472);
template <class Ar, Is<StepScratch> S>
void fields(Ar& ar, S& s) {
  ar.io(s.wv), ar.io(s.ew), ar.io(s.fw);
  ar.io(s.force), ar.io(s.torque), ar.io(s.fc), ar.io(s.tc), ar.io(s.forces_ready);
  // s.drift_R: within one step() only; s.edge_geom, s.group_before: within one
  // stage only; s.pair_cost, pair_split, drift_split: how the contact stage and
  // the drift split their items among the threads, which changes no result.
  // Not saved.
}

TUBE_PIN_SIZE(ContactCache, 600);
template <class Ar, Is<ContactCache> S>
void fields(Ar& ar, S& c) {
  ar.io(c.skin);
  ar.io(c.pairs), ar.io(c.vcon), ar.io(c.econ), ar.io(c.cand), ar.io(c.wall_contacts);
  ar.io(c.pf), ar.io(c.pta), ar.io(c.ptb), ar.io(c.wf), ar.io(c.wt);
  ar.io(c.body_pstart), ar.io(c.body_pentries), ar.io(c.body_wstart);
  ar.io(c.x_ref), ar.io(c.q_ref), ar.io(c.wall_ref), ar.io(c.motion);
  ar.io(c.relist), ar.io(c.relist_bodies);
  // Derived, not saved: c.path, c.vwake, c.ewake, c.pwake (contact sleep) and
  // c.pair_cache, c.x_pairs, c.pair_skin (the broad phase's pair cache).
}

TUBE_PIN_SIZE(BondSet, 256);
template <class Ar, Is<BondSet> S>
void fields(Ar& ar, S& b) {
  ar.io(b.bonds), ar.io(b.ifaces), ar.io(b.breaks), ar.io(b.broken_bonds), ar.io(b.indexed);
  ar.io(b.bf), ar.io(b.bta), ar.io(b.btb);
  ar.io(b.body_bstart), ar.io(b.body_bentries), ar.io(b.partner_start), ar.io(b.partner_iface);
}

TUBE_PIN_SIZE(AdaptiveStep, 40);
template <class Ar, Is<AdaptiveStep> S>
void fields(Ar& ar, S& a) {
  ar.io(a.omega_bonds), ar.io(a.omega_contacts), ar.io(a.omega_new), ar.io(a.dt_stability),
      ar.io(a.dt_motion);
}

TUBE_PIN_SIZE(StepStats, 48);
template <class Ar, Is<StepStats> S>
void fields(Ar& ar, S& st) {
  ar.io(st.listed_pairs), ar.io(st.listed_contacts), ar.io(st.active_contacts), ar.io(st.rebuilds),
      ar.io(st.dt_min), ar.io(st.dt_max);
}

TUBE_PIN_SIZE(Diagnostics, 72);
template <class Ar, Is<Diagnostics> S>
void fields(Ar& ar, S& d) {
  ar.io(d.non_finite), ar.io(d.excessive_overlaps), ar.io(d.lost_contacts);
  ar.io(d.first_step), ar.io(d.first_time), ar.io(d.first_what);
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
            static_cast<std::uint64_t>(w.model_.shapes.size()),
            w.scratch_.wv.size(),
            w.scratch_.ew.size(),
            w.scratch_.fw.size(),
            w.walls_.size(),
            w.bond_set_.bonds.size(),
            w.bond_set_.ifaces.size()};
  }

  static std::uint64_t structure_hash(const World& w) {
    StructureHash h;
    for (const Shape& s : w.model_.shapes) {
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
      h.add(w.model_.shape[b]);
      h.add(w.model_.mass[b]);
      h.add(w.model_.driven[b]);
      h.add(w.model_.cluster[b]);
      h.add(w.model_.member[b]);
    }
    for (const Wall& wl : w.walls_) {
      h.add(static_cast<int>(wl.kind));
      h.add(wl.name);
    }
    for (const Bond& b : w.bond_set_.bonds) h.add(b.va), h.add(b.vb), h.add(b.iface);
    for (const BondInterface& f : w.bond_set_.ifaces)
      h.add(f.a), h.add(f.b), h.add(f.bond0), h.add(f.bond1);
    // The bond law's form is not saved (settings_fields) but must be the
    // saver's: a blob made with another form is refused by name of the hash.
    // Hashed only when a non-default form is on, so that blobs from before the
    // options existed (both off) keep their hash.
    if (w.settings_.bond_tangential_damping || w.settings_.bond_yield_on_total_force) {
      h.add(std::string("bond form"));
      h.add(w.settings_.bond_tangential_damping);
      h.add(w.settings_.bond_yield_on_total_force);
    }
    return h.value();
  }

  // Every saved part, in blob order. W = const World when saving.
  template <class Ar, class W>
  static void state(Ar& ar, W& w) {
    ar.tag("settings");
    world_archive::settings_fields(ar, w.settings_, w.params_);
    ar.tag("state");
    ar.io(w.state_);
    ar.tag("scratch");
    ar.io(w.scratch_);
    ar.tag("walls");
    ar.io(w.walls_);
    ar.tag("contacts");
    ar.io(w.cache_);
    ar.tag("bonds");
    ar.io(w.bond_set_);
    ar.tag("step");
    ar.io(w.omega_b2_), ar.io(w.adaptive_);
    ar.tag("groups");
    ar.io(w.group_of_), ar.io(w.grel_x_), ar.io(w.grel_q_), ar.io(w.gstart_), ar.io(w.gbody_);
    ar.io(w.gmass_), ar.io(w.ginertia_), ar.io(w.gx_), ar.io(w.gv_), ar.io(w.gL_);
    ar.io(w.gomega_), ar.io(w.gforce_), ar.io(w.gtorque_), ar.io(w.gq_);
    ar.tag("counters");
    ar.io(w.stats_), ar.io(w.diag_);
    ar.tag("end");
  }

  // The loaded state `n` against the world it replaces (`w`: same structure).
  // Indices are checked because the step trusts them; a failure means a corrupt
  // blob or one from another build.
  static void check(const World& n, const World& w) {
    const std::size_t nb = static_cast<std::size_t>(w.body_count()), nv = w.scratch_.wv.size();
    const std::size_t ne = w.scratch_.ew.size(), nf = w.scratch_.fw.size(), nw = w.walls_.size();
    const std::size_t nbond = w.bond_set_.bonds.size(), nif = w.bond_set_.ifaces.size();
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

    require(n.params_.dt > 0 && std::isfinite(n.params_.dt), "time step not > 0");
    require(n.params_.friction >= 0 && n.params_.wall_friction >= 0 &&
                n.params_.adaptive_dt_fraction >= 0 && n.params_.adaptive_dt_fraction < 1,
            "step parameters out of range");
    for (auto* v : {&n.state_.x, &n.state_.v, &n.state_.L, &n.state_.omega, &n.scratch_.force,
                    &n.scratch_.torque, &n.scratch_.fc, &n.scratch_.tc})
      sized(v->size(), nb, "a per-body vector");
    sized(n.state_.q.size(), nb, "orientations");
    sized(n.scratch_.wv.size(), nv, "vertex positions");
    sized(n.scratch_.ew.size(), ne, "edge features");
    sized(n.scratch_.fw.size(), nf, "face features");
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
    const std::size_t np = n.cache_.pairs.size(), nvc = n.cache_.vcon.size(),
                      nec = n.cache_.econ.size();
    const std::size_t nwc = n.cache_.wall_contacts.size(), ncand = n.cache_.cand.size();
    for (const BodyPair& p : n.cache_.pairs)
      require(in(p.a, nb) && in(p.b, nb) && p.a < p.b && 0 <= p.v0 && p.v0 <= p.v1 &&
                  static_cast<std::size_t>(p.v1) <= nvc && 0 <= p.e0 && p.e0 <= p.e1 &&
                  static_cast<std::size_t>(p.e1) <= nec && (p.sep_face == -1 || in(p.sep_face, nf)),
              "body pair out of range");
    for (const VertexContact& c : n.cache_.vcon) {
      require(in(c.vertex, nv) && in(c.i, nb) && in(c.j, nb) && c.cand >= 0 &&
                  static_cast<std::size_t>(c.cand) + c.nface + c.nedge + c.nvert <= ncand &&
                  static_cast<int>(c.kind) <= 2,
              "vertex contact out of range");
      const std::int32_t* f = n.cache_.cand.data() + c.cand;
      for (int k = 0; k < c.nface; ++k) require(in(f[k], nf), "candidate face out of range");
      for (int k = c.nface; k < c.nface + c.nedge; ++k)
        require(in(f[k], ne), "candidate edge out of range");
      for (int k = c.nface + c.nedge; k < c.nface + c.nedge + c.nvert; ++k)
        require(in(f[k], nv), "candidate vertex out of range");
    }
    for (const EdgeContact& c : n.cache_.econ)
      require(in(c.ea, ne) && in(c.eb, ne) && in(c.i, nb) && in(c.j, nb),
              "edge contact out of range");
    for (const WallContact& c : n.cache_.wall_contacts)
      require(in(c.body, nb) && in(c.vertex, nv) && in(c.wall, nw), "wall contact out of range");
    for (auto* v : {&n.cache_.pf, &n.cache_.pta, &n.cache_.ptb})
      sized(v->size(), np, "a per-pair result");
    sized(n.cache_.wf.size(), nwc, "wall contact forces");
    sized(n.cache_.wt.size(), nwc, "wall contact torques");
    csr(n.cache_.body_pstart, n.cache_.body_pentries.size(), "body -> pairs");
    for (int e : n.cache_.body_pentries)
      require(e >= 0 && static_cast<std::size_t>(e >> 1) < np, "pair entry out of range");
    csr(n.cache_.body_wstart, nwc, "body -> wall contacts");
    empty_or(n.cache_.x_ref.size(), nb, "reference positions");
    empty_or(n.cache_.q_ref.size(), nb, "reference orientations");
    empty_or(n.cache_.motion.size(), nb, "motions");
    if (!n.cache_.x_ref.empty()) {  // a list is in place: the step uses all of it
      sized(n.cache_.q_ref.size(), nb, "reference orientations");
      sized(n.cache_.wall_ref.size(), nw, "reference wall points");
      sized(n.cache_.body_pstart.size(), nb + 1, "body -> pairs");
      sized(n.cache_.body_wstart.size(), nb + 1, "body -> wall contacts");
    }

    // Bonds: the structural fields must be this world's.
    sized(n.bond_set_.bonds.size(), nbond, "bonds");
    sized(n.bond_set_.ifaces.size(), nif, "interfaces");
    for (std::size_t k = 0; k < nbond; ++k)
      require(n.bond_set_.bonds[k].va == w.bond_set_.bonds[k].va &&
                  n.bond_set_.bonds[k].vb == w.bond_set_.bonds[k].vb &&
                  n.bond_set_.bonds[k].iface == w.bond_set_.bonds[k].iface,
              "bond " + std::to_string(k) + " joins other vertices");
    for (std::size_t k = 0; k < nif; ++k) {
      const BondInterface &a = n.bond_set_.ifaces[k], &b = w.bond_set_.ifaces[k];
      require(a.a == b.a && a.b == b.b && a.bond0 == b.bond0 && a.bond1 == b.bond1 && a.intact <= 1,
              "interface " + std::to_string(k) + " joins other bodies");
    }
    for (const InterfaceBreak& b : n.bond_set_.breaks)
      require(in(b.iface, nif) && in(b.bond, nbond), "interface break out of range");
    for (int b : n.cache_.relist_bodies) require(in(b, nb), "body to list anew out of range");
    for (auto* v : {&n.bond_set_.bf, &n.bond_set_.bta, &n.bond_set_.btb})
      empty_or(v->size(), nbond, "a per-bond result");
    csr(n.bond_set_.body_bstart, n.bond_set_.body_bentries.size(), "body -> bonds");
    for (int e : n.bond_set_.body_bentries)
      require(e >= 0 && static_cast<std::size_t>(e >> 1) < nbond, "bond entry out of range");
    csr(n.bond_set_.partner_start, n.bond_set_.partner_iface.size(), "body -> interfaces");
    for (int k : n.bond_set_.partner_iface) require(in(k, nif), "interface entry out of range");
    if (n.bond_set_.indexed) {
      for (auto* v : {&n.bond_set_.bf, &n.bond_set_.bta, &n.bond_set_.btb})
        sized(v->size(), nbond, "a per-bond result");
      sized(n.bond_set_.body_bstart.size(), nb + 1, "body -> bonds");
      sized(n.bond_set_.partner_start.size(), nb + 1, "body -> interfaces");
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
  if (version != kWorldStateVersion)
    bad_blob("version " + std::to_string(version) + " not supported (this build reads " +
             std::to_string(kWorldStateVersion) + ")");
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
        "bodies, clusters, wall names or bonds");
  // Read into a copy, so that a failure leaves this world as it was.
  World next = *this;
  WorldCheckpoint::state(in, next);
  if (!in.at_end()) bad_blob("unexpected bytes after the end");
  WorldCheckpoint::check(next, *this);
  next.cache_.path.clear();  // contact sleep: derived, and meaningless against another path
  next.cache_.vwake.clear();
  next.cache_.ewake.clear();
  next.cache_.pwake.clear();
  *this = std::move(next);
}

}  // namespace tube
