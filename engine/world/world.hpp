// The DEM world: rigid spheropolyhedral bodies, walls, sub-element contacts, and
// the time step as a pipeline (World::step). SI units everywhere.
//
// Data is split by who writes it (STYLE.md 1): shapes are read-only after setup;
// body state (positions, momenta) is written by the integrator only; contact
// results are written by the contact loop into one slot per contact and summed
// per body in a fixed order afterwards, so the result is the same bits whatever
// the number of OpenMP threads (no atomics, no reductions of doubles).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "collision/contact_kernels.hpp"
#include "core/types.hpp"
#include "geometry/shape.hpp"
#include "world/settings.hpp"

namespace tube {

// Contacts between two bodies come in two families (the sub-element model of
// Rockable, with a closest-feature rule that counts each vertex sphere once):
//
//  - VertexContact: a vertex sphere of body i against the core of body j. Its
//    contact point is the point of j's core closest to the vertex, searched among
//    the candidate faces, edges (and, for a body without edges, vertices) of j
//    that were near it at the last neighbour-list rebuild. For a convex core this
//    closest point is unique, so a vertex has at most one contact per neighbour
//    body, whichever feature (face, edge or vertex of j) carries it; the
//    tangential history follows the vertex, not the feature. When the closest
//    feature is a vertex of j, the pair of vertex spheres is counted once, from
//    the body of lower index.
//  - EdgeContact: two edges whose closest points are strictly inside both, with
//    the connecting direction in the normal cone of each edge (the edges are
//    each other's closest features), and not parallel (parallel edges are
//    carried by the vertex contacts at the ends of their overlap).
//
struct VertexContact {
  std::int32_t vertex;    // global vertex index (owned by body i)
  std::int32_t i, j;
  std::int32_t cand;      // first candidate feature in World::cand_
  std::uint16_t nface, nedge, nvert;  // candidate faces, then edges, then vertices
  std::uint8_t active;    // 1 when the vertex sphere overlaps j's rounded core
  FeatureKind kind;       // closest feature of j at the last evaluation
  // Candidate face that held the vertex last: a search hint of
  // vertex_core_point (the result does not depend on it), kept by the force loop.
  std::uint16_t last_face;
  Vec3 ft;                // tangential spring force on body j, world frame (N)
};

struct EdgeContact {
  std::int32_t ea, eb;    // global edges of body i and body j
  std::int32_t i, j;
  std::uint8_t active;
  Vec3 ft;                // tangential spring force on body j, world frame (N)
};

// The contacts of one body pair (a < b), contiguous in the lists.
// A capsule holding a body's core, for the neighbour list's culling (tighter
// than the bounding sphere for elongated bodies such as shell sectors). Body
// frame: the segment from centre - half to centre + half, and the largest
// distance of a core vertex from it (m; the rounding radius not included). A
// one-vertex core (a sphere) has half = 0.
struct CoreCapsule {
  Vec3 centre = Vec3::Zero();
  Vec3 half = Vec3::Zero();
  double core_radius = 0;
};

struct BodyPair {
  std::int32_t a, b;
  std::int32_t v0, v1;    // range of vertex contacts
  std::int32_t e0, e1;    // range of edge contacts
  // A face of one body with every vertex sphere of the other at least r_a + r_b
  // above its plane separates the pair: while it still does, the pair's
  // contacts need no evaluation (temporal coherence). -1 = none known.
  std::int32_t sep_face = -1;
  std::uint8_t live = 1;  // some contact of the pair may hold state (active/ft)
};

// Counts of listed and active contacts by closest-feature kind.
struct ContactCounts {
  std::int64_t listed_vertex = 0, listed_edge = 0, listed_wall = 0;
  std::int64_t active_vv = 0, active_ve = 0, active_vf = 0, active_ee = 0, active_wall = 0;
};

// One listed vertex-wall pair.
// One active contact at the current state, for observers of what carries a
// load (ContactSample::Kind: the closest features; wall contacts apart).
struct ContactSample {
  enum class Kind : std::uint8_t { vertex_vertex, vertex_edge, vertex_face, edge_edge, wall };
  Kind kind;
  std::int32_t a, b;       // bodies; b = -1 - wall index for a wall contact
  double overlap;          // of the rounded features (m)
  double rounding;         // the smaller rounding radius of the two (m); r of the body against a wall
  double normal_force;     // elastic normal force k_n overlap (N; the dashpot left out)
  double tangential_force; // |tangential spring| (N)
};

struct WallContact {
  std::int32_t body;
  std::int32_t vertex;   // global vertex index
  std::int32_t wall;
  std::uint8_t active;
  Vec3 ft;               // tangential spring force on the body, world frame (N)
};

struct Wall {
  enum class Kind { plane, cylinder } kind = Kind::plane;
  std::string name;
  Vec3 point = Vec3::Zero();     // plane: a point of it; cylinder: a point of the axis (m)
  Vec3 normal = Vec3::UnitZ();   // plane: unit normal, towards the held side
  Vec3 axis = Vec3::UnitZ();     // cylinder: unit axis
  double radius = 0;             // cylinder: radius (m), bodies held inside
  Vec3 velocity = Vec3::Zero();  // imposed translation velocity (m/s)
  Vec3 force = Vec3::Zero();     // reaction: total force the bodies exert on it (N)
};

// Counts of silent problems (STYLE.md 11). A run fails loudly when any is non-zero.
struct Diagnostics {
  std::int64_t non_finite = 0;        // bodies with a non-finite state
  std::int64_t excessive_overlaps = 0;  // contacts deeper than max_overlap_fraction * r
  std::int64_t lost_contacts = 0;     // active contacts dropped by a list rebuild
  // First occurrence, for the error message.
  std::int64_t first_step = -1;
  double first_time = 0;
  std::string first_what;
  bool any() const { return non_finite + excessive_overlaps + lost_contacts > 0; }
};

// Wall-clock seconds spent in each phase of World::step, summed over the steps
// taken while WorldSettings::profile was on (for benchmarks).
struct StepProfile {
  double drift = 0;     // half kick, drift, world features, motion bounds
  double neighbor = 0;  // staleness test and list rebuilds
  double contacts = 0;  // body-body contact forces
  double walls = 0;     // wall contact forces
  double bonds = 0;     // bond forces
  double sums = 0;      // per-body sums, damping
  double kick = 0;      // second half kick, finite check
  double breaks = 0;    // interface failures
  std::int64_t steps = 0;
  std::int64_t pair_cache_builds = 0;  // grid searches for the body-pair cache
  std::int64_t relisted_bodies = 0;    // bodies listed anew, summed over the rebuilds
  // Vertex and edge contacts listed, and evaluated (not asleep, not in a pair
  // separated by a face), summed over the force evaluations.
  std::int64_t contacts_listed = 0, contacts_evaluated = 0;
};

struct StepStats {
  std::int64_t listed_pairs = 0;      // body pairs in the neighbour list
  std::int64_t listed_contacts = 0;   // vertex + edge + wall contacts listed
  std::int64_t active_contacts = 0;   // body-body + wall contacts overlapping
  std::int64_t rebuilds = 0;          // neighbour-list rebuilds so far
  // Adaptive time step (WorldSettings::adaptive_dt_fraction > 0): the smallest
  // and largest dt chosen so far (s; 0 = none chosen yet).
  double dt_min = 0, dt_max = 0;
};

// The adaptive time step's last choice (World::choose_adaptive_dt).
struct AdaptiveStep {
  double omega_bonds = 0;     // fastest bonded mode at the start (rad/s)
  double omega_contacts = 0;  // bound from the contacts active at the last step (rad/s)
  double omega_new = 0;       // bound of one more contact, always counted (rad/s)
  double dt_stability = 0;    // fraction x 2 / sqrt(omega_bonds^2 + omega_contacts^2) (s)
  double dt_motion = 0;       // fraction x skin / fastest point speed (s)
};

// Bonds (paper section 2.1, Fig. 2b, Eqs. 2.1-2.2; DESIGN.md section 2). Two
// bodies of a cluster are glued at the vertex pairs whose spheres touch; the
// bonds of one body pair form its interface, which breaks as a whole. A bond is
// a spring between the two vertex centres: mode I along their line (opening),
// mode II an incremental spring in the plane normal to it (sliding), both
// elastic until the yield function phi (Eq. 2.2) reaches 0. While an interface
// is intact its two bodies are not searched for frictional contacts (the bonds
// carry all of their interaction); once broken they are an ordinary pair.
struct Bond {
  std::int32_t va, vb;     // global vertex indices: of the interface's body a, of body b
  std::int32_t iface;      // its interface
  Vec3 fII = Vec3::Zero(); // mode-II spring: tangential force on body b, world frame (N)
  double fI = 0;           // mode-I force at the last evaluation, > 0 in compression (N)
  double phi = -1;         // yield function, Eq. 2.2, at the last evaluation (-)
};

struct BondInterface {
  std::int32_t a, b;          // bodies, a < b
  std::int32_t bond0, bond1;  // its bonds: [bond0, bond1) in World::bonds()
  double fI_star, fII_star;   // yield forces f_I*, f_II* of each of its bonds (N)
  std::uint8_t intact = 1;
};

// One interface failure: all its bonds broke at the end of step `step`.
struct InterfaceBreak {
  std::int64_t step;  // the step whose forces made phi >= 0 (World::step_count() after it)
  double time;        // s
  std::int32_t iface;
  std::int32_t bond;  // the bond with the largest phi
  double fI_ratio;    // f_I / f_I* of that bond (> 0 compression, -1 = pure tensile failure)
  double fII_ratio;   // |f_II| / f_II* of that bond
};

// Stability estimate (s) and its two parts: omega_max^2 <= omega_bonds^2 +
// omega_contacts^2 (Weyl's inequality for the sum of the two stiffness matrices).
struct TimeStepEstimate {
  double dt = 0;              // 2 / sqrt(omega_bonds^2 + omega_contacts^2) (s)
  double omega_bonds = 0;     // fastest mode of the bonded clusters, exact (rad/s)
  double omega_contacts = 0;  // bound on the fastest contact mode (rad/s)
};

class World {
 public:
  explicit World(const WorldSettings& settings);

  // --- setup ---------------------------------------------------------------
  int add_shape(Shape shape);  // returns the shape index
  // orientation: rotation of the shape's LOCAL frame (the one it was described in)
  // to the world; position: world position of the centre of mass. Velocities in
  // the world frame. A driven body keeps its velocity and angular velocity.
  int add_body(int shape, double density, const Vec3& position, const Quat& orientation,
               const Vec3& velocity, const Vec3& angular_velocity, bool driven);
  int add_wall(const Wall& wall);
  // Glues bodies a and b at every vertex pair whose sphere centres are r_a + r_b
  // apart within rel_tol x (r_a + r_b), at the current positions. fI_star and
  // fII_star: yield forces of each bond (N, > 0). Returns the interface index,
  // or -1 when no vertex pair touches. Throws std::invalid_argument on a bad
  // strength, a body pair already bonded, or a == b.
  int add_interface(int a, int b, double fI_star, double fII_star, double rel_tol = 1e-6);
  // Glues bodies a and b at the given vertex pairs (indices into each body's
  // shape vertices), whatever their current distance: a bonded sample read back
  // from a file. The bonds' reference length stays r_a + r_b.
  int add_interface_at(int a, int b, const std::vector<std::pair<int, int>>& vertex_pairs,
                       double fI_star, double fII_star);
  // Rigid groups: the bodies move as one rigid body (mass, centre of mass and
  // inertia tensor of the union; momentum and angular momentum kept), e.g. a
  // shell whose bonds cannot break, which then needs neither its bonds nor the
  // time step of its stiff bonded modes. Contacts are still found per body; the
  // forces on the members are summed into the group's resultant, and bonds and
  // contacts between two members of one group are skipped. Members must be free
  // (not driven, in no group). Returns the group index.
  int add_rigid_group(const std::vector<int>& bodies);
  // Every group's members go on as free bodies with their current (rigid)
  // velocities: e.g. a deposited sample about to be compressed.
  void dissolve_rigid_groups();
  int rigid_group_count() const { return static_cast<int>(gmass_.size()); }
  // Cluster bookkeeping for the records: cluster index and the body's index
  // within its cluster (-1, -1 = none).
  void set_cluster(int body, int cluster, int member);

  // Stability estimate of the explicit scheme (s): 2 / omega_max, with omega_max
  // bounded from every stiffness that can act on a body (see timestep.cpp).
  double critical_time_step() const { return time_step_estimate().dt; }
  TimeStepEstimate time_step_estimate() const;
  // Bound on omega_max^2 (rad^2/s^2) of the contacts active now (active_only) or
  // of every contact in the neighbour list: what the adaptive step uses.
  double contact_omega2_of(bool active_only) const;
  // contact_omega2_of(true) for a world without rigid groups, body by body in
  // parallel (the same value, bit for bit: see timestep.cpp).
  double contact_omega2_by_body() const;

  // --- stepping --------------------------------------------------------------
  // Computes the contacts and forces of the current state (done by the first
  // step() anyway; call it to observe the initial state).
  void prepare();
  void step();
  void run(std::int64_t steps) {
    for (std::int64_t s = 0; s < steps; ++s) step();
  }

  // --- state (world frame, SI) -------------------------------------------------
  std::int64_t step_count() const { return step_; }
  double time() const { return time_; }
  int body_count() const { return static_cast<int>(x_.size()); }
  const Vec3& position(int b) const { return x_[b]; }
  const Vec3& velocity(int b) const { return v_[b]; }
  Vec3 angular_velocity(int b) const { return omega_[b]; }
  Vec3 angular_momentum(int b) const;
  Quat orientation(int b) const;  // of the body's local (user) frame
  const Quat& body_orientation(int b) const { return q_[b]; }  // principal frame
  double mass(int b) const { return mass_[b]; }
  double volume(int b) const { return shapes_[shape_[b]].volume; }
  Vec3 principal_inertia(int b) const { return inertia_[b]; }
  int body_shape(int b) const { return shape_[b]; }
  int first_vertex(int b) const { return voff_[b]; }  // global index of b's vertex 0
  bool driven(int b) const { return driven_[b]; }
  const Shape& shape(int s) const { return shapes_[s]; }
  int shape_count() const { return static_cast<int>(shapes_.size()); }
  // Total contact + wall force and torque on a body at the last step (N, N m),
  // without gravity: the reaction of a driven body.
  const Vec3& contact_force(int b) const { return fc_[b]; }
  const Vec3& contact_torque(int b) const { return tc_[b]; }
  const std::vector<Wall>& walls() const { return walls_; }
  Wall& wall(int w) { return walls_[w]; }

  double kinetic_energy() const;   // translational + rotational (J)
  double potential_energy() const; // gravity, relative to z = 0 along -gravity (J)
  // Elastic energy stored in the contact springs and the intact bonds (J).
  double elastic_energy() const;
  // Deepest overlap of any active contact, body-body or wall (m; 0 when none).
  double max_overlap() const;
  const StepStats& stats() const { return stats_; }
  const StepProfile& profile() const { return profile_; }
  const AdaptiveStep& adaptive_step() const { return adaptive_; }
  const Diagnostics& diagnostics() const { return diag_; }
  const std::vector<VertexContact>& vertex_contacts() const { return vcon_; }
  const std::vector<EdgeContact>& edge_contacts() const { return econ_; }
  ContactCounts contact_counts() const;
  // Every active contact's kind, overlap and elastic force, from the contact
  // state of the last force evaluation (world/contact_samples.cpp).
  std::vector<ContactSample> contact_samples() const;
  const std::vector<BodyPair>& body_pairs() const { return pairs_; }
  const std::vector<WallContact>& wall_contacts() const { return wall_contacts_; }
  const WorldSettings& settings() const { return settings_; }
  WorldSettings& settings() { return settings_; }

  // 64-bit hash of every body's position, orientation and velocities (bitwise):
  // the determinism tests compare it across thread counts.
  std::uint64_t state_hash() const;

  // --- checkpoints (world/checkpoint.cpp) ---------------------------------------
  // save_state: every member that can change after setup (bodies' state, walls'
  // motion and reactions, the neighbour list with its contact history, bonds,
  // breaks, counters, diagnostics and the settings except parallel_min and
  // profile) as a versioned binary blob. load_state restores it into a world
  // set up by the same code (same shapes, bodies, walls and interfaces, in the
  // same order): stepping on gives the same bits as the world that was saved.
  // The blob carries the world's counts and a hash of its structure; a blob of
  // another world, another version or corrupt bytes throws std::runtime_error,
  // and the world is left as it was.
  std::string save_state() const;
  void load_state(const std::string& blob);
  friend struct WorldCheckpoint;  // checkpoint.cpp: the one field list of both directions

  // Update the features and the neighbour list for the current state without
  // stepping, and list every pair of overlapping rounded features (overlap larger
  // than rel_tol x the smaller rounding radius): a scene must start without any.
  struct Overlap {
    int body_a, body_b;  // body_b = -1 - wall index for a wall
    double overlap;      // m
  };
  std::vector<Overlap> initial_overlaps(double rel_tol);

  // Set a body's translational velocity (e.g. to impose a plate speed).
  void set_velocity(int b, const Vec3& v) { v_[b] = v; }

  // --- bonds ---------------------------------------------------------------------
  const std::vector<Bond>& bonds() const { return bonds_; }
  const std::vector<BondInterface>& interfaces() const { return ifaces_; }
  // Every interface failure so far, in time order (ties by interface index).
  const std::vector<InterfaceBreak>& breaks() const { return breaks_; }
  std::int64_t broken_bonds() const { return broken_bonds_; }
  std::int64_t broken_interfaces() const { return static_cast<std::int64_t>(breaks_.size()); }
  int cluster(int b) const { return cluster_[b]; }
  int cluster_member(int b) const { return member_[b]; }
  int cluster_count() const { return nclusters_; }
  // Clusters with at least one broken interface.
  int broken_clusters() const;
  // Fragments: connected components of the bodies linked by intact interfaces;
  // fragment_of()[b] numbers them 0.. in order of their lowest body.
  std::vector<int> fragment_of() const;
  int fragment_count() const;
  // Neighbour-list skin in use (m); 0 before the first rebuild.
  double skin() const { return skin_; }
  // A new skin (m, > 0) from the next step on (the list is rebuilt with it).
  void set_neighbor_skin(double skin) {
    settings_.neighbor_skin = skin;
    skin_ = skin;
    x_ref_.clear();
    forces_ready_ = false;
  }

 private:
  void update_features();                 // world positions of vertices, normals
  bool neighbor_list_stale() const;
  // The rebuild, a pipeline of the stages below (world/neighbor_list.cpp).
  void rebuild_neighbor_list();
  // Data handed between the stages (world/listing.hpp).
  struct Relisting;  // which bodies are listed anew, and the others' motions
  struct Capsules;   // every body's core capsule in the world frame
  struct Listing;    // body pairs and their contacts, in pair order
  double list_skin();                            // skin_, chosen at the first rebuild
  Relisting select_relisted(double skin);        // consumes relist_bodies_
  Capsules world_capsules() const;
  // Body pairs with a body listed anew, from the pair cache (rebuilt when stale).
  std::vector<std::array<int, 2>> broad_phase(const Relisting& relisted, const Capsules& caps,
                                              double skin);
  // Vertex and edge contacts of those pairs (world/narrow_phase.cpp).
  Listing narrow_phase(const std::vector<std::array<int, 2>>& pairs, const Relisting& relisted,
                       const Capsules& caps, double skin) const;
  std::vector<WallContact> list_wall_contacts(const Relisting& relisted, double skin) const;
  // The kept listings and the fresh ones in pair order, the contact history
  // carried over (world/contact_history.cpp); expected/found: active contacts
  // of the old list, and of those the ones carried on.
  Listing merge_listing(const Listing& fresh, const Relisting& relisted, bool sleep_ok,
                        std::int64_t* expected, std::int64_t* found) const;
  void carry_wall_history(std::vector<WallContact>* fresh, std::int64_t* expected,
                          std::int64_t* found) const;
  // The new lists in place, with zeroed per-contact results.
  void install_listing(Listing&& list, std::vector<WallContact>&& walls, bool sleep_ok);
  void index_pair_lists();                       // body -> pairs, body -> wall contacts (CSR)
  void commit_references(Relisting&& relisted);  // x_ref_, q_ref_, motion_, wall_ref_, stats_
  // The body-pair cache from a grid search (see pair_cache_).
  void build_pair_cache(double skin);
  void compute_contact_forces();
  void compute_wall_forces();
  void sum_body_forces();
  void compute_bond_forces();
  void drift_groups(double dt, bool listed);  // half kick, drift, members' state and features
  void sum_group_forces();                    // members' forces -> group resultants
  void kick_groups(double dt);                // second half kick, members' velocities
  void place_members(int g);                  // members' state from the group's
  bool same_group(int i, int j) const {
    return group_of_[i] >= 0 && group_of_[i] == group_of_[j];
  }
  // Bound on omega_max^2 of the contact springs (rad^2/s^2), timestep.cpp.
  // single: the bound of one contact instead of one per vertex.
  double contact_omega2(bool single = false) const;
  // The adaptive step (timestep.cpp).
  void choose_adaptive_dt();
  void apply_bond_breaks();  // after every force of the step: phi >= 0 breaks interfaces
  void index_bonds();        // per-body bond lists and bonded partners
  // Per body: the lowest body of its component of the intact-bond graph
  // (rigid_too = false leaves out the bonds inside a rigid group).
  std::vector<int> bonded_roots(bool rigid_too) const;
  // Whether bodies i and j (i < j) share an intact interface.
  bool bonded(int i, int j) const;
  // The world features of body b from its pose; R = q_[b].toRotationMatrix()
  // when the caller has it (the drift pass shares one per body with omega).
  void update_body_features(int b);
  void update_body_features(int b, const Mat3& R);
  void reset_sleep();  // every contact awake, every path 0
  // Whether the sleep state belongs to the current list and bodies.
  bool sleep_consistent() const {
    return path_.size() == x_.size() && vwake_.size() == vcon_.size() &&
           ewake_.size() == econ_.size() && pwake_.size() == pairs_.size();
  }
  // Largest displacement of any point of body b since its reference state (x_ref_,
  // q_ref_: the last rebuild that listed it anew) (m).
  double motion_bound(int b) const;
  // Largest displacement of any point of body b from pose (x0, q0) to its pose
  // now: |dx| + the rotation chord 2 bound |dq.vec| (m).
  double step_motion(int b, const Vec3& x0, const Quat& q0) const {
    return (x_[b] - x0).norm() + 2 * bound_[b] * (q_[b] * q0.conjugate()).vec().norm();
  }
  void note_problem(std::int64_t* counter, std::int64_t n, const std::string& what);
  void refresh_omega(int b);
  void refresh_omega(int b, const Mat3& R);  // R = q_[b].toRotationMatrix()
  // The features of every core in the world frame, for the contact kernels
  // (collision/contact_kernels.hpp).
  CoreFeatures core_features() const;
  // The closest point of body j's core to a vertex contact's vertex
  // (vertex_core_point over its candidates, without the vertex-vertex rule):
  // false when apart.
  bool core_point(const VertexContact& c, const CoreFeatures& core, CorePoint* out) const;
  // A vertex contact through the kernels: vertex_core_point over its candidates
  // (false: apart), then the vertex-vertex rule (vertex_pair_mutual, counted from
  // the body of lower index): false when c carries no contact. hint: the
  // contact's face hint (the force loop passes &c.last_face; others a copy).
  // gap (optional): when false, a lower bound on the vertex's distance from the
  // core minus r_i + r_j (m), 0 when none is known.
  bool evaluate_vertex(const VertexContact& c, const CoreFeatures& core, std::uint16_t* hint,
                       CorePoint* out, double* gap = nullptr) const;
  // Closest points of an edge contact when the pair touches and is valid
  // (edge_edge_contact, then edge_in_cone at both edges: see EdgeContact).
  // gap (optional): when false, a lower bound on the distance of the two
  // segments minus rsum (m), 0 or less when they may touch.
  bool edge_closest(const EdgeContact& c, Vec3* pa, Vec3* pb, double* dist2,
                    double* gap = nullptr) const;
  // Whether face g separates the rounded cores: every vertex of `body` is at
  // least rsum above its plane.
  bool separates(int g, int body, double rsum) const;
  int find_separating_face(int a, int b, double rsum) const;
  // Force on body j of one contact from its closest points; adds the torques.
  template <class C>
  Vec3 contact_force(C& c, const Vec3& pa, const Vec3& pb, double dist2, Vec3* ta, Vec3* tb,
                     std::int64_t* excessive) const;
  // Overlap (m) of a wall contact's vertex sphere with its wall (< 0: a gap), and
  // the unit normal from the body towards the wall.
  double wall_overlap(const WallContact& c, Vec3* normal) const;

  WorldSettings settings_;
  double skin_ = 0;
  bool forces_ready_ = false;  // force_/torque_ belong to the current state
  // Time over which the incremental (tangential, mode II) springs advance at the
  // current force evaluation: dt after a drift, 0 when prepare() evaluates a
  // state that has not moved since the last evaluation (s).
  double spring_dt_ = 0;
  std::int64_t step_ = 0;
  double time_ = 0;
  // omega_bonds^2 of the adaptive step (rad^2/s^2), computed once (< 0: not yet):
  // breaks only lower the true value, and a value recomputed from a deformed
  // state would change the bits of a resumed run.
  double omega_b2_ = -1;
  AdaptiveStep adaptive_;

  // Read-only after setup.
  std::vector<Shape> shapes_;
  // Per shape: the largest rotational mobility at its contact points (1/(kg)),
  // used by the time-step estimate.
  std::vector<double> shape_rot_mobility_;
  // Per shape: the capsule holding its core (neighbour-list culling).
  std::vector<CoreCapsule> shape_capsule_;

  // Per body (nbody).
  std::vector<int> shape_;            // shape index
  std::vector<double> mass_;          // kg
  std::vector<double> inv_mass_;      // 1/kg (0 for driven bodies)
  std::vector<Vec3> inertia_;         // principal moments (kg m^2)
  std::vector<Vec3> inv_inertia_;     // 1/(kg m^2) (0 for driven bodies)
  std::vector<std::uint8_t> driven_;
  std::vector<double> radius_;        // rounding radius r (m)
  std::vector<double> bound_;         // bounding radius about the centre of mass (m)
  std::vector<int> voff_, eoff_, foff_;  // first global vertex / edge / face

  std::vector<Vec3> x_;       // centre of mass (m)
  std::vector<Quat> q_;       // body (principal) frame -> world
  std::vector<Vec3> v_;       // m/s
  std::vector<Vec3> L_;       // angular momentum about the centre of mass (kg m^2/s)
  std::vector<Vec3> omega_;   // angular velocity (rad/s), derived from L and q
  std::vector<Vec3> force_;   // total force incl. gravity and damping (N)
  std::vector<Vec3> torque_;  // total torque (N m)
  std::vector<Vec3> fc_, tc_; // contact-only resultants (N, N m)

  // Global features (world frame), rewritten every step.
  std::vector<Vec3> wv_;                  // vertex positions (m)
  std::vector<int> vbody_;                // owning body per vertex
  std::vector<int> vnbr_start_{0}, vnbr_; // vertex -> neighbour vertices (CSR)
  std::vector<std::array<int, 2>> edge_;  // global vertex indices per edge
  std::vector<EdgeWorld> ew_;             // start and vector v1 - v0 (collision/contact_kernels.hpp)
  std::vector<double> ewl2_;              // squared edge lengths (m^2)
  std::vector<int> fstart_, fcount_;      // face -> range of fidx_
  std::vector<int> fidx_;                 // global vertex indices of faces
  std::vector<FaceWorld> fw_;             // outward unit normal, plane offset (m)

  std::vector<Wall> walls_;

  // Per edge: the two faces that meet at it (global face indices).
  std::vector<std::array<int, 2>> eface_;

  // Neighbour list.
  std::vector<BodyPair> pairs_;
  std::vector<VertexContact> vcon_;
  std::vector<EdgeContact> econ_;
  std::vector<std::int32_t> cand_;  // candidate features of the vertex contacts
  std::vector<WallContact> wall_contacts_;
  // Per-pair results (one slot each): force on body b, torques on a and b.
  std::vector<Vec3> pf_, pta_, ptb_;
  std::vector<Vec3> wf_, wt_; // wall contacts: force and torque on the body
  // Body -> its pairs (CSR): entry = 2 * pair + side, side 0 = body is a.
  std::vector<int> body_pstart_, body_pentries_;
  std::vector<int> body_wstart_;      // wall contacts are sorted by body
  // Per body: its state at the last rebuild that listed it anew, for the
  // staleness test (a rebuild lists anew only the bodies that have moved).
  std::vector<Vec3> x_ref_;
  std::vector<Quat> q_ref_;
  std::vector<Vec3> wall_ref_;
  std::vector<double> motion_;  // per body: motion_bound at this step (m)
  // Per free body: q_[b].toRotationMatrix() after this step's drift, computed
  // once there and read again by the second half kick (q does not change in
  // between). Scratch of step(): not valid outside it, not saved.
  std::vector<Mat3> drift_R_;
  // Contact sleep (compute_contact_forces). path_[b]: the sum of body b's
  // per-step motion bounds (any point of it, translation plus rotation chord)
  // since the sleep state was last reset (m, never decreasing). A listed contact
  // found apart by at least g when path_[a] + path_[b] was P cannot touch before
  // that sum reaches P + g, its wake (vwake_, ewake_: per vertex and edge
  // contact; pwake_: per pair, the smallest of its contacts', 0 while the pair
  // has an active contact); until then it is not evaluated. Derived data (not
  // saved): reset together (reset_sleep), and a wake of 0 evaluates, so
  // results do not depend on them.
  std::vector<double> path_;
  std::vector<double> vwake_, ewake_, pwake_;
  // Body-pair cache of the broad phase (rebuild_neighbor_list): every pair
  // (i < j, sorted) whose centres were within bound_i + bound_j + pair_skin_
  // when the cache was built, at positions x_pairs_. It holds every pair a
  // rebuild's sphere test can pass while no two centres have moved more than
  // pair_skin_ - skin_ in total, so most rebuilds filter it instead of searching
  // the grid. Derived data (not saved: an empty cache is rebuilt, and the list
  // built from it is the same).
  std::vector<std::array<int, 2>> pair_cache_;
  std::vector<Vec3> x_pairs_;
  double pair_skin_ = 0;

  // Bonds.
  std::vector<Bond> bonds_;
  std::vector<BondInterface> ifaces_;
  std::vector<InterfaceBreak> breaks_;
  std::int64_t broken_bonds_ = 0;
  std::vector<int> cluster_, member_;  // per body, -1 = none
  int nclusters_ = 0;
  bool bonds_indexed_ = false;
  bool relist_ = false;               // an interface broke: rebuild the neighbour list
  std::vector<int> relist_bodies_;    // the bodies of the interfaces broken since the last rebuild
  std::vector<Vec3> bf_, bta_, btb_;  // per bond: force on b, torques on a and b
  std::vector<int> body_bstart_, body_bentries_;  // body -> 2 * bond + side (CSR)
  std::vector<int> partner_start_, partner_iface_;  // body -> its interfaces (CSR)

  // Rigid groups (add_rigid_group).
  std::vector<int> group_of_;            // per body, -1 = free
  std::vector<Vec3> grel_x_;             // per body: centre of mass in its group's frame (m)
  std::vector<Quat> grel_q_;             // per body: body frame relative to its group's frame
  std::vector<int> gstart_{0}, gbody_;   // group -> members (CSR)
  std::vector<double> gmass_;            // kg
  std::vector<Vec3> ginertia_;           // principal moments (kg m^2)
  std::vector<Vec3> gx_, gv_, gL_, gomega_, gforce_, gtorque_;  // group state (world, SI)
  std::vector<Quat> gq_;                 // group principal frame -> world

  StepStats stats_;
  StepProfile profile_;
  Diagnostics diag_;
};

}  // namespace tube
