// The fixture and the data of the result-file tests (result_file_test.cpp,
// result_file_errors_test.cpp).
#pragma once

#include "temp_dir.hpp"
#include "io/result_file.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <random>

#include "io/hdf5.hpp"

namespace tube::result_test {

namespace fs = std::filesystem;


// A fresh directory per test, removed afterwards.
class ResultFileTest : public ::testing::Test {
 protected:
  std::string file(const std::string& name) const { return tmp_.file(name); }

  test::TempDir tmp_{"tube-io-test"};
};

// Doubles compared by their bits: a round trip must not even flip a NaN payload
// or the sign of zero.
inline void expect_same_bits(double a, double b) {
  EXPECT_EQ(std::bit_cast<std::uint64_t>(a), std::bit_cast<std::uint64_t>(b)) << a << " vs " << b;
}
inline void expect_same_bits(const std::vector<double>& a, const std::vector<double>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) expect_same_bits(a[i], b[i]);
}
inline void expect_same_bits(const std::vector<Vec3>& a, const std::vector<Vec3>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i)
    for (int k = 0; k < 3; ++k) expect_same_bits(a[i][k], b[i][k]);
}
inline void expect_same_bits(const std::vector<Quat>& a, const std::vector<Quat>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i)
    for (int k = 0; k < 4; ++k) expect_same_bits(a[i].coeffs()[k], b[i].coeffs()[k]);
}

inline void expect_same(const Snapshot& a, const Snapshot& b) {
  expect_same_bits(a.time, b.time);
  EXPECT_EQ(a.step, b.step);
  expect_same_bits(a.position, b.position);
  expect_same_bits(a.orientation, b.orientation);
  expect_same_bits(a.velocity, b.velocity);
  expect_same_bits(a.angular_velocity, b.angular_velocity);
  EXPECT_EQ(a.cluster, b.cluster);
  EXPECT_EQ(a.bond_state, b.bond_state);
  EXPECT_EQ(a.fragment, b.fragment);
  EXPECT_EQ(a.broken, b.broken);
  ASSERT_EQ(a.mesh.has_value(), b.mesh.has_value());
  if (a.mesh) {
    EXPECT_EQ(a.mesh->points, b.mesh->points);  // float32 both ways: exact
    EXPECT_EQ(a.mesh->velocity, b.mesh->velocity);
    EXPECT_EQ(a.mesh->fragment, b.mesh->fragment);
    EXPECT_EQ(a.mesh->broken, b.mesh->broken);
  }
}

// Values with awkward bits: full-precision randoms, -0, subnormals, extremes.
inline std::vector<double> awkward_doubles(std::size_t n, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<double> v(n);
  for (double& x : v) x = u(rng) * std::pow(10.0, static_cast<int>(rng() % 40) - 20);
  const double specials[] = {-0.0, std::numeric_limits<double>::denorm_min(),
                             std::numeric_limits<double>::max(), 1.0 / 3.0};
  for (std::size_t i = 0; i < std::min<std::size_t>(n, 4); ++i) v[i] = specials[i];
  return v;
}

inline std::vector<Vec3> vec3s(std::size_t n, unsigned seed) {
  const std::vector<double> d = awkward_doubles(3 * n, seed);
  std::vector<Vec3> out(n);
  for (std::size_t i = 0; i < n; ++i) out[i] = Vec3(d[3 * i], d[3 * i + 1], d[3 * i + 2]);
  return out;
}

inline Snapshot make_state(std::size_t n, unsigned seed, bool bonds) {
  Snapshot s;
  s.time = 0.125 + seed * 1e-7;
  s.step = 1000 + seed;
  s.position = vec3s(n, seed);
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g;
  for (std::size_t i = 0; i < n; ++i) {
    s.orientation.push_back(Quat(g(rng), g(rng), g(rng), g(rng)).normalized());
    s.cluster.push_back(i % 3 == 0 ? -1 : static_cast<std::int64_t>(i / 12));
  }
  s.velocity = vec3s(n, seed + 1);
  s.angular_velocity = vec3s(n, seed + 2);
  if (bonds) s.bond_state = std::vector<std::int8_t>{0, 1, 2, -1, 127, -128};
  return s;
}

inline RootInfo make_root(const std::string& run_id) {
  RootInfo r;
  r.run_id = run_id;
  r.kind = "deposition";
  r.engine_version = "0.1.0";
  r.spec = {{"kind", "deposition"}, {"tubes", 12}, {"dt", 1e-6}, {"name", "d\u00e9p\u00f4t"}};
  r.extra = {{"git_revision", "abc1234"}, {"host", "lab-01"}};
  return r;
}

inline BodyTable make_bodies(std::size_t n) {
  BodyTable b;
  b.mass = awkward_doubles(n, 11);
  b.volume = awkward_doubles(n, 12);
  b.inertia = vec3s(n, 13);
  for (std::size_t i = 0; i < n; ++i) {
    b.cluster.push_back(i < 2 ? -1 : static_cast<std::int64_t>(i / 4));
    b.shape.push_back(i < 2 ? 0 : 1);
  }
  b.shapes.push_back({"sphere", 2e-3, {Vec3::Zero()}, {}});
  // A unit-ish tetrahedron, faces CCW from outside.
  b.shapes.push_back({"polyhedron",
                      0.5e-3,
                      {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1)},
                      {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}}});
  return b;
}

// Runs `f`, expects a std::runtime_error whose message contains `path`.
inline void expect_error_naming(const std::function<void()>& f, const std::string& path) {
  try {
    f();
    ADD_FAILURE() << "no exception for " << path;
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "not a runtime_error: " << e.what();
  }
}

inline void write_minimal(const std::string& path, const std::string& run_id) {
  ResultWriter w(path);
  w.write_root(make_root(run_id));
  w.write_history({"step", "time"}, {{0, 1, 2}, {0, 0.5, 1}});
  w.commit();
}

inline MeshTable make_mesh() {
  MeshTable m;
  m.triangles = {{0, 1, 2}, {3, 4, 3}};
  m.point_body = {0, 0, 0, 1, 1};
  m.point_vertex = {0, 1, 2, 0, 1};
  m.body_points = vec3s(5, 21);
  m.point_cluster = {-1, -1, -1, 7, 7};
  m.first_point = {0, 3, 5};
  return m;
}

inline Snapshot::Mesh make_mesh_state(std::size_t p, float seed) {
  Snapshot::Mesh m;
  for (std::size_t i = 0; i < 3 * p; ++i) {
    m.points.push_back(seed + 0.1f * static_cast<float>(i));
    m.velocity.push_back(-seed * static_cast<float>(i));
  }
  for (std::size_t i = 0; i < p; ++i) {
    m.fragment.push_back(static_cast<std::int32_t>(i / 3));
    m.broken.push_back(static_cast<std::int8_t>(i % 2));
  }
  return m;
}

}  // namespace tube::result_test
