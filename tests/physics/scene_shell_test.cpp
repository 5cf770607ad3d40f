// A whole bonded shell built from a spec (DESIGN.md section 2 geometry): solid
// volume and mass, its bonds, the fastest mode of the bonded ring, and that an
// unloaded shell stays intact and at rest.
#include <gtest/gtest.h>

#include <cmath>
#include <numeric>

#include <nlohmann/json.hpp>

#include "physics_util.hpp"
#include "scene/build.hpp"
#include "scene/shells.hpp"
#include "spec/parse.hpp"

namespace tube::phys {
namespace {

const auto* kSerial = ::testing::AddGlobalTestEnvironment(new SerialScenes);

constexpr double kSectorVolume = 1.48321e-7;  // m^3, DESIGN.md section 2

BuiltScene one_shell(nlohmann::json extra = nlohmann::json::object()) {
  nlohmann::json spec = {
      {"kind", "scene"},
      {"duration", 0.001},
      {"gravity", {0, 0, 0}},
      {"shells", {{{"position", {0.0, 0.0, 0.0}}}}},
  };
  spec.update(extra);
  return build_scene(parse_spec(spec));
}

using Shell = PhysicsTest;

TEST_F(Shell, SolidVolumeAndMassOfTheDefaultShell) {
  BuiltScene s = one_shell();
  const World& w = *s.world;
  const ProblemWatch watch(w);
  ASSERT_EQ(w.body_count(), 12);
  double volume = 0, mass = 0;
  for (int b = 0; b < w.body_count(); ++b) {
    volume += w.volume(b);
    mass += w.mass(b);
    EXPECT_EQ(w.cluster(b), 0);
    EXPECT_EQ(w.cluster_member(b), b);
  }
  EXPECT_LT(rel_err(volume, 12 * kSectorVolume), 1e-5);
  EXPECT_LT(rel_err(mass, 2000 * 12 * kSectorVolume), 1e-5);
  // 12 interfaces of 4 bonds, one fragment.
  EXPECT_EQ(w.interfaces().size(), 12u);
  EXPECT_EQ(w.bonds().size(), 48u);
  EXPECT_EQ(w.fragment_count(), 1);
  EXPECT_EQ(w.cluster_count(), 1);
}

TEST_F(Shell, FastestBondedModeOfTheRing) {
  // DESIGN.md section 2: "about 8.3e5 rad/s" for the default shell and bond law,
  // far above sqrt(k / m) = 1.4e5 rad/s of one sector on one spring. Ours is the
  // exact eigenvalue of the linearised ring: 8.8e5 rad/s.
  BuiltScene s = one_shell();
  const double w_b = s.estimate.omega_bonds;
  EXPECT_NEAR(w_b, 8.3e5, 0.1 * 8.3e5);
  // The default time step resolves it with omega dt well below 2.
  EXPECT_LT(w_b * s.world->params().dt, 0.25);
  // The shell's spectrum does not depend on where it is or how it is turned.
  BuiltScene t = one_shell({{"shells",
                             {{{"position", {1.0, -2.0, 3.0}},
                               {"orientation", {0.5, 0.5, 0.5, 0.5}}}}}});
  EXPECT_LT(rel_err(t.estimate.omega_bonds, w_b), 1e-9);
}

// The eigenvalue is the real stability limit of the bonded ring: velocity
// Verlet is stable for omega dt < 2. A ring set vibrating stays bounded at
// dt = 0.95 x 2 / omega_b and blows up at 1.05 x.
double vibration_growth(double dt_factor) {
  BuiltScene s = one_shell();
  World& w = *s.world;
  ProblemWatch watch(w);
  // Above the limit the ring blows up, which its World reports: that is what this
  // measures (a non-finite state counts as unbounded growth).
  if (dt_factor > 1) watch.expect_problems("dt above the ring's Verlet limit 2 / omega_b blows it up on purpose");
  w.set_dt(dt_factor * 2 / s.estimate.omega_bonds);
  w.set_velocity(0, Vec3(1e-4, 2e-4, -1e-4));
  w.set_velocity(5, Vec3(-2e-4, 1e-4, 3e-4));
  w.prepare();
  const double e0 = w.kinetic_energy();
  double emax = 0;
  for (int k = 0; k < 3000 && !w.diagnostics().any(); ++k) {
    w.step();
    emax = std::max(emax, w.kinetic_energy() + w.elastic_energy());
  }
  return w.diagnostics().any() ? INFINITY : emax / e0;
}

TEST_F(Shell, BondedModeIsTheStabilityLimit) {
  EXPECT_LT(vibration_growth(0.95), 10.0);
  EXPECT_GT(vibration_growth(1.05), 1e6);
}

TEST_F(Shell, UnloadedShellStaysIntactAndAtRest) {
  BuiltScene s = one_shell();
  World& w = *s.world;
  ProblemWatch watch(w);
  std::vector<Vec3> x0;
  for (int b = 0; b < w.body_count(); ++b) x0.push_back(w.position(b));
  w.prepare();
  double vmax = 0;
  for (int k = 0; k < 50; ++k) {
    w.run(1000);  // 50000 steps = 10 ms, ~1300 periods of the fastest mode
    for (int b = 0; b < w.body_count(); ++b) vmax = std::max(vmax, w.velocity(b).norm());
  }
  double drift = 0;
  for (int b = 0; b < w.body_count(); ++b) drift = std::max(drift, (w.position(b) - x0[b]).norm());
  EXPECT_EQ(w.broken_interfaces(), 0);
  // Round-off only: one ulp of a 1 cm coordinate is 1.7e-18 m, and k_I times
  // that is a 1e-11 N force noise.
  EXPECT_LT(vmax, 1e-9);    // m/s
  EXPECT_LT(drift, 1e-12);  // m
  double phi_max = -1e9;
  for (const Bond& b : w.bonds()) phi_max = std::max(phi_max, b.phi);
  EXPECT_NEAR(phi_max, -1.0, 1e-9);  // unloaded: phi = -1 exactly
}

TEST_F(Shell, SpinningShellStaysIntact) {
  // A rigid spin of 100 rad/s about the axis: the bonds carry the centripetal
  // force (m w^2 R ~ 2.4 N per sector, far below 4 f_I*), nothing breaks, the
  // angular momentum is conserved.
  BuiltScene s = one_shell({{"shells", {{{"position", {0.0, 0.0, 0.0}}, {"angular_velocity", {0, 0, 100}}}}}});
  World& w = *s.world;
  ProblemWatch watch(w);
  w.prepare();
  auto total_l = [&]() {
    Vec3 l = Vec3::Zero();
    for (int b = 0; b < w.body_count(); ++b)
      l += w.angular_momentum(b) + w.mass(b) * w.position(b).cross(w.velocity(b));
    return l;
  };
  const Vec3 l0 = total_l();
  w.run(20000);
  EXPECT_EQ(w.broken_interfaces(), 0);
  EXPECT_LT((total_l() - l0).norm() / l0.norm(), 1e-9);
}

TEST_F(Shell, WeibullStrengthsHaveTheMeanAndAreSeeded) {
  BondSettings bond;
  bond.fI = 85;
  bond.weibull_modulus = 4;
  StrengthSampler a(bond, 7), b(bond, 7), c(bond, 8);
  double sum = 0, sum2 = 0;
  const int n = 200000;
  bool differs = false;
  for (int k = 0; k < n; ++k) {
    const double x = a.next_fI();
    EXPECT_EQ(x, b.next_fI());
    differs |= x != c.next_fI();
    sum += x;
    sum2 += x * x;
  }
  EXPECT_TRUE(differs);
  const double mean = sum / n;
  // Weibull(m = 4): mean = scale Gamma(1.25), variance = scale^2 (Gamma(1.5) - Gamma(1.25)^2).
  const double scale = 85 / std::tgamma(1.25);
  const double sd = scale * std::sqrt(std::tgamma(1.5) - std::pow(std::tgamma(1.25), 2));
  EXPECT_NEAR(mean, 85, 4 * sd / std::sqrt(n));
  EXPECT_NEAR(std::sqrt(sum2 / n - mean * mean), sd, 0.01 * sd);
  bond.weibull_modulus = 0;
  StrengthSampler fixed(bond, 7);
  EXPECT_EQ(fixed.next_fI(), 85);
}

TEST_F(Shell, ShellsAndClustersInAScene) {
  // Two boxes glued by `clusters` next to a shell: 1 + 12 interfaces.
  nlohmann::json box = {{"shape", {{"box", {{"size", {0.01, 0.01, 0.01}}, {"rounding_radius", 0.001}}}}}};
  nlohmann::json b0 = box, b1 = box;
  b0["position"] = {0.1, 0, 0};
  b1["position"] = {0.11, 0, 0};
  BuiltScene s = one_shell({{"bodies", {b0, b1}}, {"clusters", {{{"bodies", {0, 1}}}}}});
  const World& w = *s.world;
  const ProblemWatch watch(w);
  EXPECT_EQ(w.body_count(), 14);
  EXPECT_EQ(w.interfaces().size(), 13u);
  EXPECT_EQ(w.interfaces()[0].bond1 - w.interfaces()[0].bond0, 4);
  EXPECT_EQ(w.cluster(0), 0);
  EXPECT_EQ(w.cluster(2), 1);  // the shell's sectors come after the bodies
  EXPECT_EQ(w.fragment_count(), 2);
}

}  // namespace
}  // namespace tube::phys
