// The DEM world: rigid spheropolyhedral bodies, walls, sub-element contacts, and
// the time step as a pipeline (World::step). SI units everywhere.
//
// Data is split by who writes it (STYLE.md 1; Box2D's body/sim/state, MuJoCo's
// mjModel/mjData), one struct per writer:
//   WorldModel   (model_, world/model.hpp)      setup only: shapes, masses, inertia,
//                radii, bounds, feature offsets and topology, clusters
//   BodyState    (state_, world/state.hpp)      the integrator: step, time, x, q, v, L, omega
//   StepScratch  (scratch_, world/state.hpp)    the stages of a step: world features,
//                resultants, each body's rotation matrix
//   ContactCache (cache_, world/contact_cache.hpp)  the neighbour-list stages and the
//                force loop: lists, contact history, references, sleep, pair cache
//   BondSet      (bond_set_, world/bond_set.hpp)    the bond stages
// plus the walls (moved by drivers and the drift, their reactions by the sums),
// the rigid groups, the adaptive step's state and the counters.
//
// World::step() is one pass through these stages (world.cpp), each writing
// only what is listed:
//   1. kick + drift      half kick, drift, omega, world features and motion of each
//                        body in one pass      -> state_, scratch_.wv/ew/fw/drift_R,
//                                                 cache_.path/motion, walls_ points
//   2. neighbour list    when stale, rebuild_neighbor_list (its own stages:
//                        world/neighbor_list.cpp)          -> cache_
//   3. contact forces    compute_contact_forces, compute_wall_forces: one result
//                        slot per pair and wall contact    -> cache_ (history, slots, sleep)
//   4. bond forces       compute_bond_forces: one slot per bond -> bond_set_
//   5. sums              sum_body_forces (and the groups'): the slots summed per
//                        body in a fixed order, gravity, damping
//                                                           -> scratch_.force/torque/fc/tc,
//                                                              walls_ reactions
//   6. kick              second half kick, the finite check -> state_
//   7. breaks            apply_bond_breaks: phi >= 0 breaks interfaces
//                                                           -> bond_set_, cache_.relist
//   8. adaptive dt       choose_adaptive_dt (when on)       -> params_.dt, adaptive_
// Stages 3-5 are one function, force_stages, for step() and prepare().
// prepare() runs the world features and stages 2-5, 7 and 8 for a state that
// has not moved (the forces the first step starts from). Results are written
// into one slot per contact or bond and summed afterwards, so they are the same
// bits whatever the number of OpenMP threads (no atomics, no reductions of
// doubles).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "collision/contact_kernels.hpp"
#include "core/types.hpp"
#include "geometry/shape.hpp"
#include "world/bond_set.hpp"
#include "world/contact_cache.hpp"
#include "world/model.hpp"
#include "world/settings.hpp"
#include "world/state.hpp"

namespace tube {

// Counts of listed and active contacts by closest-feature kind.
struct ContactCounts {
  std::int64_t listed_vertex = 0, listed_edge = 0, listed_wall = 0;
  std::int64_t active_vv = 0, active_ve = 0, active_vf = 0, active_ee = 0, active_wall = 0;
};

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
  // of every contact in the neighbour list: what the adaptive step uses. Not
  // const: they write only their scratch (bound_), nothing a result depends on.
  // prune = false solves every touched owner's 6 x 6 exactly instead of ruling
  // most out by cheaper bounds: the same value, bit for bit, slowly (what the
  // tests compare the pruned bound with).
  double contact_omega2_of(bool active_only, bool prune = true);
  // contact_omega2_of(true) for a world without rigid groups, body by body in
  // parallel (the same value, bit for bit: see timestep.cpp).
  double contact_omega2_by_body(bool prune = true);

  // --- stepping --------------------------------------------------------------
  // Computes the contacts and forces of the current state (done by the first
  // step() anyway; call it to observe the initial state).
  void prepare();
  void step();
  void run(std::int64_t steps) {
    for (std::int64_t s = 0; s < steps; ++s) step();
  }

  // --- state (world frame, SI) -------------------------------------------------
  std::int64_t step_count() const { return state_.step; }
  double time() const { return state_.time; }
  int body_count() const { return static_cast<int>(state_.x.size()); }
  const Vec3& position(int b) const { return state_.x[b]; }
  const Vec3& velocity(int b) const { return state_.v[b]; }
  Vec3 angular_velocity(int b) const { return state_.omega[b]; }
  Vec3 angular_momentum(int b) const;
  Quat orientation(int b) const;  // of the body's local (user) frame
  const Quat& body_orientation(int b) const { return state_.q[b]; }  // principal frame
  double mass(int b) const { return model_.mass[b]; }
  double volume(int b) const { return model_.shapes[model_.shape[b]].volume; }
  Vec3 principal_inertia(int b) const { return model_.inertia[b]; }
  int body_shape(int b) const { return model_.shape[b]; }
  int first_vertex(int b) const { return model_.voff[b]; }  // global index of b's vertex 0
  bool driven(int b) const { return model_.driven[b]; }
  const Shape& shape(int s) const { return model_.shapes[s]; }
  int shape_count() const { return static_cast<int>(model_.shapes.size()); }
  // Total contact + wall force and torque on a body at the last step (N, N m),
  // without gravity: the reaction of a driven body.
  const Vec3& contact_force(int b) const { return scratch_.fc[b]; }
  const Vec3& contact_torque(int b) const { return scratch_.tc[b]; }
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
  const std::vector<VertexContact>& vertex_contacts() const { return cache_.vcon; }
  const std::vector<EdgeContact>& edge_contacts() const { return cache_.econ; }
  ContactCounts contact_counts() const;
  // Every active contact's kind, overlap and elastic force, from the contact
  // state of the last force evaluation (world/contact_samples.cpp).
  std::vector<ContactSample> contact_samples() const;
  const std::vector<BodyPair>& body_pairs() const { return cache_.pairs; }
  const std::vector<WallContact>& wall_contacts() const { return cache_.wall_contacts; }
  // The settings the world was built with: read-only (settings.hpp), apart from
  // the machine tuning below, which no result depends on.
  const WorldSettings& settings() const { return settings_; }
  void set_parallel_min(int n) { settings_.parallel_min = n; }
  void set_profile(bool on) { settings_.profile = on; }
  // What changes during a run (StepParams, settings.hpp): the time step, set by a
  // scene's builder and re-chosen by the adaptive step, and the phase parameters
  // a driver switches. set_params checks every value (std::invalid_argument
  // naming it) and changes nothing if one is wrong; set_dt sets dt alone (> 0).
  const StepParams& params() const { return params_; }
  void set_params(const StepParams& p);
  void set_dt(double dt);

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
  void set_velocity(int b, const Vec3& v) { state_.v[b] = v; }

  // --- bonds ---------------------------------------------------------------------
  const std::vector<Bond>& bonds() const { return bond_set_.bonds; }
  const std::vector<BondInterface>& interfaces() const { return bond_set_.ifaces; }
  // Every interface failure so far, in time order (ties by interface index).
  const std::vector<InterfaceBreak>& breaks() const { return bond_set_.breaks; }
  std::int64_t broken_bonds() const { return bond_set_.broken_bonds; }
  std::int64_t broken_interfaces() const {
    return static_cast<std::int64_t>(bond_set_.breaks.size());
  }
  int cluster(int b) const { return model_.cluster[b]; }
  int cluster_member(int b) const { return model_.member[b]; }
  int cluster_count() const { return model_.nclusters; }
  // Fragments: connected components of the bodies linked by intact interfaces;
  // fragment_of()[b] numbers them 0.. in order of their lowest body.
  std::vector<int> fragment_of() const;
  int fragment_count() const;
  // Neighbour-list skin in use (m); 0 before the first rebuild.
  double skin() const { return cache_.skin; }
  // A new skin (m, > 0) from the next step on (the list is rebuilt with it).
  void set_neighbor_skin(double skin) {
    cache_.skin = skin;  // kept by the list from now on (list_skin) and saved with it
    cache_.x_ref.clear();
    scratch_.forces_ready = false;
  }

 private:
  void update_features();                 // world positions of vertices, normals
  bool neighbor_list_stale() const;
  // The rebuild, a pipeline of the stages below (world/neighbor_list.cpp).
  void rebuild_neighbor_list();
  // Data handed between the stages (world/listing.hpp).
  struct Relisting;                        // which bodies are listed anew, and the others' motions
  struct Capsules;                         // every body's core capsule in the world frame
  struct Listing;                          // body pairs and their contacts, in pair order
  double list_skin();                      // cache_.skin, chosen at the first rebuild
  Relisting select_relisted(double skin);  // consumes cache_.relist_bodies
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
  // The references of the bodies listed anew, cache_.motion, cache_.wall_ref, stats_.
  void commit_references(Relisting&& relisted);
  // The body-pair cache from a grid search (see cache_.pair_cache).
  void build_pair_cache(double skin);
  // The force stages. spring_dt: the time over which the incremental
  // (tangential, mode II) springs advance at this evaluation: dt after a drift,
  // 0 when prepare() evaluates a state that has not moved since the last
  // evaluation (s).
  class PhaseClock;  // world.cpp: the profile's clock of step() and force_stages
  void force_stages(double spring_dt, PhaseClock& clock);  // stages 3-5, in order
  void compute_contact_forces(double spring_dt);
  void compute_wall_forces(double spring_dt);
  void sum_body_forces();
  void compute_bond_forces(double spring_dt);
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
  // The world features of body b from its pose; R = state_.q[b].toRotationMatrix()
  // when the caller has it (the drift pass shares one per body with omega).
  void update_body_features(int b);
  void update_body_features(int b, const Mat3& R);
  void reset_sleep();  // every contact awake, every path 0
  // Whether the sleep state belongs to the current list and bodies.
  bool sleep_consistent() const {
    return cache_.path.size() == state_.x.size() && cache_.vwake.size() == cache_.vcon.size() &&
           cache_.ewake.size() == cache_.econ.size() && cache_.pwake.size() == cache_.pairs.size();
  }
  // Largest displacement of any point of body b since its reference state (cache_.x_ref,
  // cache_.q_ref: the last rebuild that listed it anew) (m).
  double motion_bound(int b) const;
  // Largest displacement of any point of body b from pose (x0, q0) to its pose
  // now: |dx| + the rotation chord 2 bound |dq.vec| (m).
  double step_motion(int b, const Vec3& x0, const Quat& q0) const {
    return (state_.x[b] - x0).norm() +
           2 * model_.bound[b] * (state_.q[b] * q0.conjugate()).vec().norm();
  }
  void note_problem(std::int64_t* counter, std::int64_t n, const std::string& what);
  void refresh_omega(int b);
  void refresh_omega(int b, const Mat3& R);  // R = state_.q[b].toRotationMatrix()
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
  Vec3 contact_force(C& c, const Vec3& pa, const Vec3& pb, double dist2, double spring_dt, Vec3* ta,
                     Vec3* tb, std::int64_t* excessive) const;
  // Overlap (m) of a wall contact's vertex sphere with its wall (< 0: a gap), and
  // the unit normal from the body towards the wall.
  double wall_overlap(const WallContact& c, Vec3* normal) const;

  // The data, split by who writes it (see the top of this file).
  WorldSettings settings_;  // construction; machine tuning only after
  StepParams params_;       // the builder, the drivers, the adaptive step
  WorldModel model_;     // setup only
  BodyState state_;      // the integrator
  StepScratch scratch_;  // the stages of a step: features, resultants
  BoundScratch bound_;   // the adaptive bound's sums (timestep.cpp)
  ContactCache cache_;   // the neighbour-list stages and the force loop
  BondSet bond_set_;     // the bond stages
  // Walls: set up, moved by drivers and the drift, their reactions written by the sums.
  std::vector<Wall> walls_;
  // omega_bonds^2 of the adaptive step (rad^2/s^2), computed once (< 0: not yet):
  // breaks only lower the true value, and a value recomputed from a deformed
  // state would change the bits of a resumed run.
  double omega_b2_ = -1;
  AdaptiveStep adaptive_;

  // Rigid groups (add_rigid_group, dissolve_rigid_groups).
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
