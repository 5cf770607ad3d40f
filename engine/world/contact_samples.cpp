// The active contacts of the current state, one sample each: which features
// touch, how deep, and the elastic normal force f_n = k_n delta_n (the paper's
// linear normal law of section 2, "Not bonded contacts"; law/contact_law.hpp;
// walls take the same k_n).
// Read-only: the geometry is evaluated again from the world features of the
// last step, with the force loop's own kernels and its activity flags (so a
// vertex contact an edge contact took over, or the second of two touching
// vertex spheres, is not counted twice).
#include <algorithm>
#include <cmath>

#include "world/world.hpp"

namespace tube {

std::vector<ContactSample> World::contact_samples() const {
  std::vector<ContactSample> out;
  const CoreFeatures core = core_features();
  const double kn = settings_.kn;
  for (const VertexContact& c : cache_.vcon) {
    if (!c.active) continue;
    std::uint16_t hint = c.last_face;  // a copy: the sampler changes nothing
    CorePoint cp;
    if (!evaluate_vertex(c, core, &hint, &cp)) continue;
    const double overlap = model_.radius[c.i] + model_.radius[c.j] - std::sqrt(cp.dist2);
    if (!(overlap > 0)) continue;
    const ContactSample::Kind kind = cp.kind == FeatureKind::vertex ? ContactSample::Kind::vertex_vertex
                                     : cp.kind == FeatureKind::edge ? ContactSample::Kind::vertex_edge
                                                                    : ContactSample::Kind::vertex_face;
    out.push_back({kind, std::min(c.i, c.j), std::max(c.i, c.j), overlap,
                   std::min(model_.radius[c.i], model_.radius[c.j]), kn * overlap, c.ft.norm()});
  }
  for (const EdgeContact& c : cache_.econ) {
    if (!c.active) continue;
    Vec3 pa, pb;
    double d2 = 0;
    if (!edge_closest(c, &pa, &pb, &d2)) continue;
    const double overlap = model_.radius[c.i] + model_.radius[c.j] - std::sqrt(d2);
    if (!(overlap > 0)) continue;
    out.push_back({ContactSample::Kind::edge_edge, std::min(c.i, c.j), std::max(c.i, c.j), overlap,
                   std::min(model_.radius[c.i], model_.radius[c.j]), kn * overlap, c.ft.norm()});
  }
  for (const WallContact& c : cache_.wall_contacts) {
    if (!c.active) continue;
    Vec3 normal;
    const double overlap = wall_overlap(c, &normal);
    if (!(overlap > 0)) continue;
    out.push_back({ContactSample::Kind::wall, c.body, -1 - c.wall, overlap, model_.radius[c.body],
                   kn * overlap, c.ft.norm()});
  }
  return out;
}

}  // namespace tube
