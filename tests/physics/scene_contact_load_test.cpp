// World::contact_samples and the contact-load report of `dem inspect`
// (scene/contact_load.cpp) on scenes whose contacts are known exactly: a sphere
// pressed by a set overlap onto a face, an edge and a vertex of a rounded box's
// core, and onto a floor. Each must give one sample of the right kind, its
// overlap delta to round-off and the elastic normal force k_n delta of the
// linear law (DESIGN.md section 2), and the report must count the pairs, kinds
// and walls as the scene has them.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>

#include "physics_util.hpp"
#include "scene/contact_load.hpp"

namespace tube {
namespace {

const auto* kSerial = ::testing::AddGlobalTestEnvironment(new phys::SerialScenes);
using ContactSamples = phys::PhysicsTest;  // fails a test whose World reported a problem
using ContactLoad = phys::PhysicsTest;

constexpr double kKn = 5.5e6;   // N/m
constexpr double kRho = 2000;   // kg/m^3
constexpr double kH = 0.01;     // half side of the box's core (m)
constexpr double kRb = 0.001;   // box rounding (m)
constexpr double kRs = 0.005;   // sphere radius (m)
constexpr double kDelta = 2e-5; // imposed overlap (m)

// A rounded box at the origin and a sphere whose centre is kRb + kRs - kDelta
// from the core point `core` along `dir` (unit): the overlap is kDelta.
std::unique_ptr<phys::TestWorld> sphere_on_box(const Vec3& core, const Vec3& dir) {
  auto w = std::make_unique<phys::TestWorld>(phys::base_settings(kKn, 1e-7));
  const int box = w->add_shape(make_box(Vec3::Constant(2 * (kH + kRb)), kRb));
  const int ball = w->add_shape(make_sphere(kRs));
  phys::add_free_body(*w, box, kRho, Vec3::Zero());
  phys::add_free_body(*w, ball, kRho, core + (kRb + kRs - kDelta) * dir.normalized());
  w->prepare();
  return w;
}

void expect_one(const World& w, ContactSample::Kind kind) {
  const std::vector<ContactSample> s = w.contact_samples();
  ASSERT_EQ(s.size(), 1u);
  EXPECT_EQ(s[0].kind, kind);
  EXPECT_EQ(s[0].a, 0);
  EXPECT_EQ(s[0].b, 1);
  EXPECT_NEAR(s[0].overlap, kDelta, 1e-12);
  EXPECT_DOUBLE_EQ(s[0].rounding, kRb);
  EXPECT_NEAR(s[0].normal_force, kKn * kDelta, 1e-12 * kKn);
  EXPECT_EQ(s[0].tangential_force, 0.0);
}

TEST_F(ContactSamples, SphereOnAFaceIsOneVertexFaceContact) {
  const auto w = sphere_on_box(Vec3(0.3 * kH, -0.2 * kH, kH), Vec3::UnitZ());
  expect_one(*w, ContactSample::Kind::vertex_face);
}

TEST_F(ContactSamples, SphereOnAnEdgeIsOneVertexEdgeContact) {
  const auto w = sphere_on_box(Vec3(0.1 * kH, kH, kH), Vec3(0, 1, 1));
  expect_one(*w, ContactSample::Kind::vertex_edge);
}

TEST_F(ContactSamples, SphereOnACornerIsOneVertexVertexContact) {
  const auto w = sphere_on_box(Vec3(kH, kH, kH), Vec3(1, 1, 1));
  expect_one(*w, ContactSample::Kind::vertex_vertex);
}

TEST_F(ContactSamples, ApartGivesNone) {
  auto w = std::make_unique<phys::TestWorld>(phys::base_settings(kKn, 1e-7));
  const int ball = w->add_shape(make_sphere(kRs));
  phys::add_free_body(*w, ball, kRho, Vec3::Zero());
  phys::add_free_body(*w, ball, kRho, Vec3(2 * kRs + 1e-6, 0, 0));
  w->prepare();
  EXPECT_TRUE(w->contact_samples().empty());
}

// Two spheres touching each other (one vertex-vertex contact, counted once
// although each vertex lists the other) and the first also a floor.
TEST_F(ContactLoad, ReportCountsPairsKindsAndWalls) {
  auto w = std::make_unique<phys::TestWorld>(phys::base_settings(kKn, 1e-7));
  const int ball = w->add_shape(make_sphere(kRs));
  phys::add_free_body(*w, ball, kRho, Vec3(0, 0, kRs - kDelta));                       // on the floor
  phys::add_free_body(*w, ball, kRho, Vec3(2 * kRs - 3 * kDelta, 0, kRs - kDelta));  // beside it
  w->add_wall(phys::plane_wall("floor", Vec3(0, 0, 0), Vec3::UnitZ()));
  w->set_cluster(0, 0, 0);
  w->set_cluster(1, 1, 0);
  w->prepare();
  const nlohmann::json r = contact_load_report(*w);
  // Both spheres on the floor (2 wall contacts) and one contact between them.
  EXPECT_EQ(r["active_contacts"], 3);
  EXPECT_EQ(r["by_kind"]["vertex_vertex"]["count"], 1);
  EXPECT_NEAR(r["by_kind"]["vertex_vertex"]["overlap_over_r"]["max"].get<double>(), 3 * kDelta / kRs, 1e-9);
  EXPECT_EQ(r["by_kind"]["wall"]["count"], 2);
  EXPECT_EQ(r["walls"]["floor"]["count"], 2);
  EXPECT_NEAR(r["walls"]["floor"]["normal_force_N"].get<double>(), 2 * kKn * kDelta, 1e-9);
  EXPECT_NEAR(r["normal_force_N"].get<double>(), 5 * kKn * kDelta, 1e-9);
  EXPECT_EQ(r["body_pairs"]["touching"], 1);
  EXPECT_EQ(r["body_pairs"]["by_contact_count"][0]["pairs"], 1);
  EXPECT_DOUBLE_EQ(r["body_pairs"]["by_contact_count"][0]["normal_force_share"].get<double>(), 1.0);
  EXPECT_EQ(r["body_pairs"]["between_shells"]["pairs"], 1);
  EXPECT_EQ(r["body_pairs"]["inside_one_shell"]["pairs"], 0);
  EXPECT_EQ(r["bonds"]["intact"], 0);
}

}  // namespace
}  // namespace tube
