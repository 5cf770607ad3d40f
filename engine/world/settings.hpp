// Every knob of the World, with its unit. Defaults are the paper's values where
// the paper gives one (DESIGN.md section 2); the run spec (schemas/) overrides them.
//
// WorldSettings is read-only once the World is built. The few values that do
// change during a run live apart, in StepParams (World::params), with the one
// place that changes each: the time step (the scene's builder sets it from the
// stability estimate, the adaptive step re-chooses it after every step) and
// the parameters a driver switches between the phases of one world (an
// oedometer that first deposits its sample in the same world, then compresses
// it with another friction and with breakable bonds).
#pragma once

#include "core/types.hpp"

namespace tube {

struct WorldSettings {
  // Frictional contact law (paper section 2.1, Fig. 3d-f).
  double kn = 5.5e6;            // normal stiffness k_n (N/m)
  double kt = 5.5e6;            // tangential stiffness k_t (N/m)
  double friction = 0.3;        // Coulomb coefficient between bodies (-)
  double wall_friction = 0.3;   // Coulomb coefficient against walls (-)
  double normal_damping = 0.0;  // damping ratio zeta: c_n = 2 zeta sqrt(k_n m_eff) (-)

  // Bond law (paper section 2.1, Eqs. 2.1-2.2, Fig. 3a-c). Yield forces are per
  // interface (World::add_interface).
  double kI = 5.5e6;            // mode I (opening) stiffness k_I (N/m)
  double kII = 5.5e6;           // mode II (sliding) stiffness k_II (N/m)
  double q = 2;                 // exponent of the yield function (-)
  bool bonds_breakable = true;  // false: bonds never break (deposition)
  // The bond's dashpot (damping ratio normal_damping) acts on the opening
  // velocity; with bond_tangential_damping also on the sliding one (on k_II).
  // bond_yield_on_total_force: Eq. 2.2 takes f_I and f_II with their dashpots
  // (the paper's code's form); false: the elastic forces of Eq. 2.1.
  bool bond_tangential_damping = false;
  bool bond_yield_on_total_force = false;
  // (friction, wall_friction, bonds_breakable, dt and adaptive_dt_fraction are
  // the StepParams' values at construction.)

  // Time integration.
  double dt = 1e-6;  // time step (s); 0: to be chosen (World::set_dt) before the first step
  // > 0: adaptive time step. After every step dt becomes this fraction of
  // 2 / omega_max, omega_max bounded from the bonds and the contacts active now,
  // growing by at most 5 % per step (World::choose_adaptive_dt, timestep.cpp).
  // 0: dt stays as set (-).
  double adaptive_dt_fraction = 0;
  double numerical_damping = 0.0;  // Cundall damping of body resultants, [0, 1) (-)
  Vec3 gravity = Vec3(0, 0, -9.81);  // (m/s^2)

  // Neighbour list: feature pairs closer than r_a + r_b + skin are listed; the list
  // is rebuilt when bodies may have moved the skin (m). <= 0: 0.2 x the smallest
  // rounding radius of the bodies present at the first step.
  double neighbor_skin = 0;
  // A rebuild lists anew only the bodies that have moved more than this fraction
  // of the skin since they were last listed; the others keep their contacts
  // (World::rebuild_neighbor_list). Machine tuning like parallel_min: results do
  // not depend on it, only the cost of a rebuild and how often one comes. At
  // most 0.45 is used; 0 lists anew every body that has moved at all; < 0 lists
  // every body anew at every rebuild (the full rebuild, for comparisons).
  double relist_fraction = 0.25;
  // Contact sleep: a listed contact found apart by a gap g is not evaluated again
  // until its bodies may have moved g towards each other (World::cache_.path).
  // Machine tuning: results do not depend on it (false: every listed contact is
  // evaluated at every step, for comparisons).
  bool contact_sleep = true;

  // Monitors: an overlap larger than this fraction of the smaller rounding radius
  // of the pair counts as excessive (the cores would interpenetrate soon) (-).
  double max_overlap_fraction = 1.0;

  // Loops over fewer items than this run on one thread: for a small scene the
  // cost of waking a second thread (and of a busy machine delaying it at every
  // barrier) exceeds the work. Results do not depend on it: every loop gives the
  // same bits whatever the thread count (tests set it to 1 to prove that).
  int parallel_min = 256;

  // Time the phases of each step (World::profile()); off by default.
  bool profile = false;
};

// What changes during a run (see the top of this file). SI units.
struct StepParams {
  double dt = 0;                    // the next step's time step (s; 0: not chosen yet)
  double adaptive_dt_fraction = 0;  // > 0: dt re-chosen after every step (WorldSettings)
  double friction = 0.3;            // Coulomb coefficient between bodies (-)
  double wall_friction = 0.3;       // Coulomb coefficient against walls (-)
  bool bonds_breakable = true;      // false: bonds never break (deposition)

  static StepParams from(const WorldSettings& s) {
    return {s.dt, s.adaptive_dt_fraction, s.friction, s.wall_friction, s.bonds_breakable};
  }
};

}  // namespace tube
