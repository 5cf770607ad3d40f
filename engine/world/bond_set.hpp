// The World's bond set: the bonds, their interfaces and the interface
// failures, with the per-bond results and the per-body bond lists. Written by
// the bond stages (world/bonds.cpp: setup, index_bonds, compute_bond_forces,
// apply_bond_breaks). Saved in checkpoints by its own serialiser
// (world/checkpoint.cpp).
#pragma once

#include <cstdint>
#include <vector>

#include "core/types.hpp"

namespace tube {

// Bonds (paper section 2.1, Fig. 2b, Eqs. 2.1-2.2; DESIGN.md section 2). Two
// bodies of a cluster are glued at the vertex pairs whose spheres touch; the
// bonds of one body pair form its interface, which breaks as a whole. A bond is
// a spring between the two vertex centres: mode I along their line (opening),
// mode II an incremental spring in the plane normal to it (sliding), both
// elastic until the yield function phi (Eq. 2.2) reaches 0. While an interface
// is intact its two bodies are not searched for frictional contacts (the bonds
// carry all of their interaction); once broken they are an ordinary pair.
struct Bond {
  std::int32_t va, vb;      // global vertex indices: of the interface's body a, of body b
  std::int32_t iface;       // its interface
  Vec3 fII = Vec3::Zero();  // mode-II spring: tangential force on body b, world frame (N)
  double fI = 0;            // mode-I force at the last evaluation, > 0 in compression (N)
  double phi = -1;          // yield function, Eq. 2.2, at the last evaluation (-)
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

struct BondSet {
  std::vector<Bond> bonds;
  std::vector<BondInterface> ifaces;
  std::vector<InterfaceBreak> breaks;
  std::int64_t broken_bonds = 0;
  bool indexed = false;                           // the per-body lists below are built
  std::vector<Vec3> bf, bta, btb;                 // per bond: force on b, torques on a and b
  std::vector<int> body_bstart, body_bentries;    // body -> 2 * bond + side (CSR)
  std::vector<int> partner_start, partner_iface;  // body -> its interfaces (CSR)
};

}  // namespace tube
