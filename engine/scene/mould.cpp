#include "scene/mould.hpp"

#include <algorithm>
#include <limits>

namespace tube {

double packing_top(const World& w) {
  double top = -std::numeric_limits<double>::infinity();
  for (int b = 0; b < w.body_count(); ++b) {
    const Mat3 R = w.body_orientation(b).toRotationMatrix();
    const Shape& s = w.shape(w.body_shape(b));
    for (const Vec3& v : s.vertices) top = std::max(top, (w.position(b) + R * v).z() + s.radius);
  }
  return top;
}

void add_top_plate(World& w, double z) {
  Wall top;
  top.name = "top";
  top.point = Vec3(0, 0, z);
  top.normal = -Vec3::UnitZ();
  w.add_wall(top);
}

void add_mould(World& w, double diameter) {
  Wall bottom;
  bottom.name = "bottom";
  bottom.point = Vec3::Zero();
  bottom.normal = Vec3::UnitZ();
  w.add_wall(bottom);
  Wall mould;
  mould.kind = Wall::Kind::cylinder;
  mould.name = "mould";
  mould.point = Vec3::Zero();
  mould.axis = Vec3::UnitZ();
  mould.radius = 0.5 * diameter;
  w.add_wall(mould);
}

}  // namespace tube
