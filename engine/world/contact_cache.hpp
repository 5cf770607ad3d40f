// The World's contact cache: the neighbour list (body pairs and their vertex,
// edge and wall contacts, with the tangential spring history), what the list
// was built against (reference poses, the broad phase's pair cache) and the
// contact sleep. Written by the neighbour-list stages (world/neighbor_list.cpp,
// narrow_phase.cpp, contact_history.cpp) and, for the contacts' state and
// per-pair results, by the force loop (world/contacts.cpp). Saved in
// checkpoints by its own serialiser, except what is derived (world/checkpoint.cpp).
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "collision/contact_kernels.hpp"
#include "core/types.hpp"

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
  std::int32_t vertex;  // global vertex index (owned by body i)
  std::int32_t i, j;
  std::int32_t cand;                  // first candidate feature in World::cache_.cand
  std::uint16_t nface, nedge, nvert;  // candidate faces, then edges, then vertices
  std::uint8_t active;                // 1 when the vertex sphere overlaps j's rounded core
  FeatureKind kind;                   // closest feature of j at the last evaluation
  // Candidate face that held the vertex last: a search hint of
  // vertex_core_point (the result does not depend on it), kept by the force loop.
  std::uint16_t last_face;
  Vec3 ft;  // tangential spring force on body j, world frame (N)
};

struct EdgeContact {
  std::int32_t ea, eb;  // global edges of body i and body j
  std::int32_t i, j;
  std::uint8_t active;
  Vec3 ft;  // tangential spring force on body j, world frame (N)
};

// The contacts of one body pair (a < b), contiguous in the lists.
struct BodyPair {
  std::int32_t a, b;
  std::int32_t v0, v1;  // range of vertex contacts
  std::int32_t e0, e1;  // range of edge contacts
  // A face of one body with every vertex sphere of the other at least r_a + r_b
  // above its plane separates the pair: while it still does, the pair's
  // contacts need no evaluation (temporal coherence). -1 = none known.
  std::int32_t sep_face = -1;
  std::uint8_t live = 1;  // some contact of the pair may hold state (active/ft)
};

// One listed vertex-wall pair.
struct WallContact {
  std::int32_t body;
  std::int32_t vertex;  // global vertex index
  std::int32_t wall;
  std::uint8_t active;
  Vec3 ft;  // tangential spring force on the body, world frame (N)
};

struct ContactCache {
  double skin = 0;  // neighbour-list skin in use (m); 0 before the first rebuild
  std::vector<BodyPair> pairs;
  std::vector<VertexContact> vcon;
  std::vector<EdgeContact> econ;
  std::vector<std::int32_t> cand;  // candidate features of the vertex contacts
  std::vector<WallContact> wall_contacts;
  // Per-pair results (one slot each): force on body b, torques on a and b.
  std::vector<Vec3> pf, pta, ptb;
  std::vector<Vec3> wf, wt;  // wall contacts: force and torque on the body
  // Body -> its pairs (CSR): entry = 2 * pair + side, side 0 = body is a.
  std::vector<int> body_pstart, body_pentries;
  std::vector<int> body_wstart;  // wall contacts are sorted by body
  // Per body: its state at the last rebuild that listed it anew, for the
  // staleness test (a rebuild lists anew only the bodies that have moved).
  std::vector<Vec3> x_ref;
  std::vector<Quat> q_ref;
  std::vector<Vec3> wall_ref;
  std::vector<double> motion;  // per body: motion_bound at this step (m)
  // An interface broke (World::apply_bond_breaks): rebuild the list, listing
  // anew the bodies of the interfaces broken since the last rebuild.
  bool relist = false;
  std::vector<int> relist_bodies;
  // Contact sleep (World::compute_contact_forces). path[b]: the sum of body b's
  // per-step motion bounds (any point of it, translation plus rotation chord)
  // since the sleep state was last reset (m, never decreasing). A listed contact
  // found apart by at least g when path[a] + path[b] was P cannot touch before
  // that sum reaches P + g, its wake (vwake, ewake: per vertex and edge
  // contact; pwake: per pair, the smallest of its contacts', 0 while the pair
  // has an active contact); until then it is not evaluated. Derived data (not
  // saved): reset together (World::reset_sleep), and a wake of 0 evaluates, so
  // results do not depend on them.
  std::vector<double> path;
  std::vector<double> vwake, ewake, pwake;
  // Body-pair cache of the broad phase (World::broad_phase): every pair
  // (i < j, sorted) whose centres were within bound_i + bound_j + pair_skin
  // when the cache was built, at positions x_pairs. It holds every pair a
  // rebuild's sphere test can pass while no two centres have moved more than
  // pair_skin - skin in total, so most rebuilds filter it instead of searching
  // the grid. Derived data (not saved: an empty cache is rebuilt, and the list
  // built from it is the same).
  std::vector<std::array<int, 2>> pair_cache;
  std::vector<Vec3> x_pairs;
  double pair_skin = 0;
};

}  // namespace tube
