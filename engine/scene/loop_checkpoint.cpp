#include "scene/loop_checkpoint.hpp"

#include "scene/run.hpp"

namespace tube {

namespace {

void put_vec3s(BlobWriter& o, const std::vector<Vec3>& v) {
  std::vector<double> flat;
  flat.reserve(3 * v.size());
  for (const Vec3& x : v) flat.insert(flat.end(), {x.x(), x.y(), x.z()});
  o.put_vector(flat);
}
std::vector<Vec3> get_vec3s(BlobReader& in) {
  const std::vector<double> flat = in.get_vector<double>();
  std::vector<Vec3> v;
  for (size_t k = 0; k + 2 < flat.size(); k += 3) v.emplace_back(flat[k], flat[k + 1], flat[k + 2]);
  return v;
}

}  // namespace

void put_snapshot(BlobWriter& o, const Snapshot& s) {
  o.put(s.time);
  o.put(s.step);
  put_vec3s(o, s.position);
  std::vector<double> q;
  for (const Quat& x : s.orientation) q.insert(q.end(), {x.w(), x.x(), x.y(), x.z()});
  o.put_vector(q);
  put_vec3s(o, s.velocity);
  put_vec3s(o, s.angular_velocity);
  o.put_vector(s.cluster);
  o.put<std::uint8_t>(s.bond_state ? 1 : 0);
  if (s.bond_state) o.put_vector(*s.bond_state);
}
Snapshot get_snapshot(BlobReader& in) {
  Snapshot s;
  s.time = in.get<double>();
  s.step = in.get<std::int64_t>();
  s.position = get_vec3s(in);
  const std::vector<double> q = in.get_vector<double>();
  for (size_t k = 0; k + 3 < q.size(); k += 4) s.orientation.emplace_back(q[k], q[k + 1], q[k + 2], q[k + 3]);
  s.velocity = get_vec3s(in);
  s.angular_velocity = get_vec3s(in);
  s.cluster = in.get_vector<std::int64_t>();
  if (in.get<std::uint8_t>()) s.bond_state = in.get_vector<std::int8_t>();
  return s;
}

std::string save_snapshot_walls(const std::vector<Snapshot>& snaps) {
  BlobWriter o;
  o.put<std::uint64_t>(snaps.size());
  for (const Snapshot& sn : snaps) {
    o.put<std::uint8_t>(sn.walls ? 1 : 0);
    if (!sn.walls) continue;
    put_vec3s(o, sn.walls->position);
    put_vec3s(o, sn.walls->velocity);
    put_vec3s(o, sn.walls->force);
  }
  return o.bytes();
}
void load_snapshot_walls(const std::string& bytes, const std::string& what, std::vector<Snapshot>& snaps) {
  BlobReader in(bytes, what);
  if (in.get<std::uint64_t>() != snaps.size()) throw RunFailed(what + ": wall states of another snapshot count");
  for (Snapshot& sn : snaps) {
    if (!in.get<std::uint8_t>()) continue;
    Snapshot::Walls wl;
    wl.position = get_vec3s(in);
    wl.velocity = get_vec3s(in);
    wl.force = get_vec3s(in);
    sn.walls = std::move(wl);
  }
}

}  // namespace tube
