// Bond law (paper Eqs. 2.1 and 2.2) between two bodies, against closed forms:
// interface stiffness 4 k_I in tension and 4 k_II in shear, failure at 4 f_I* in
// pure tension and 4 f_II* in pure shear, the mixed-mode failure force of Eq. 2.2,
// what happens after the break, and the exact bonded eigenfrequency of the
// time-step estimate.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <tuple>

#include "physics_util.hpp"

namespace tube::phys {
namespace {

const auto* kSerial = ::testing::AddGlobalTestEnvironment(new SerialScenes);

constexpr double kI = 5.5e6, kII = 5.5e6;  // N/m
constexpr double fIs = 85, fIIs = 50;      // N
constexpr double kSize = 0.01, kR = 0.001;  // box edge and rounding radius (m)
constexpr double kSpeed = 0.01;             // imposed speed (m/s)
constexpr double kDt = 1e-7;                // s

WorldSettings bond_settings() {
  WorldSettings s = base_settings(5.5e6, kDt);
  s.kI = kI;
  s.kII = kII;
  s.q = 2;
  return s;
}

// Two rounded boxes face to face along x (their skins touch on the plane
// x = kSize / 2): the 4 corner vertex pairs of the touching faces are bonded.
// Body 1 is driven at `velocity`; body 0 is held fixed, or (held = false) free
// but 1e12 times denser, so that it can meet body 1 in a contact (two driven
// bodies are never searched for contacts).
struct Pair {
  TestWorld w;
  int iface;
  explicit Pair(const Vec3& velocity, const WorldSettings& s = bond_settings(), bool held = true)
      : w(s) {
    const int box = w.add_shape(make_box(Vec3::Constant(kSize), kR));
    w.add_body(box, held ? 2000 : 2e15, Vec3::Zero(), Quat::Identity(), Vec3::Zero(),
               Vec3::Zero(), held);
    w.add_body(box, 2000, Vec3(kSize, 0, 0), Quat::Identity(), velocity, Vec3::Zero(), true);
    iface = w.add_interface(0, 1, fIs, fIIs);
  }
  // Force the bonds exert on body 1 (N).
  Vec3 force() const { return w.contact_force(1); }
  Vec3 displacement() const { return w.position(1) - Vec3(kSize, 0, 0); }
};

using Bond = phys::PhysicsTest;

TEST_F(Bond, FourBondsAtTheTouchingCornerPairs) {
  Pair p(Vec3::Zero());
  ASSERT_EQ(p.iface, 0);
  EXPECT_EQ(p.w.bonds().size(), 4u);
  for (const tube::Bond& b : p.w.bonds()) {
    const double d = (p.w.shape(0).vertices[b.va] - p.w.shape(0).vertices[b.vb - 8]).norm();
    EXPECT_NEAR(d, kSize - 2 * kR, 1e-15);  // vertex b.va of body 0 faces vertex b.vb of body 1
  }
  // Bodies that do not touch get no interface.
  TestWorld w(bond_settings());
  const int box = w.add_shape(make_box(Vec3::Constant(kSize), kR));
  w.add_body(box, 2000, Vec3::Zero(), Quat::Identity(), Vec3::Zero(), Vec3::Zero(), false);
  w.add_body(box, 2000, Vec3(kSize * 1.01, 0, 0), Quat::Identity(), Vec3::Zero(), Vec3::Zero(), false);
  EXPECT_EQ(w.add_interface(0, 1, fIs, fIIs), -1);
  EXPECT_THROW(w.add_interface(0, 0, fIs, fIIs), std::invalid_argument);
  EXPECT_THROW(w.add_interface(0, 1, 0.0, fIIs), std::invalid_argument);
  EXPECT_THROW(w.add_interface(0, 1, fIs, std::nan("")), std::invalid_argument);
}

// Pulls or shears until the interface breaks; returns the largest force seen
// and checks the stiffness on the way.
struct Loading {
  double peak = 0;            // largest |force| before the break (N)
  double stiffness = 0;       // |force| / |displacement| at a quarter of the way (N/m)
  std::int64_t break_step = -1;
  Vec3 force_after = Vec3::Zero();  // the step after the break (N)
};

Loading load_to_failure(const Vec3& direction, Pair& p) {
  Loading out;
  p.w.prepare();
  for (int s = 0; s < 200000 && p.w.broken_interfaces() == 0; ++s) {
    p.w.step();
    const double f = p.force().norm();
    if (p.w.broken_interfaces() == 0 || p.w.breaks().front().step == p.w.step_count()) {
      out.peak = std::max(out.peak, f);
    }
    if (out.stiffness == 0 && f > 0.25 * 4 * fIIs) out.stiffness = f / p.displacement().norm();
  }
  (void)direction;
  if (p.w.broken_interfaces() == 1) {
    out.break_step = p.w.breaks().front().step;
    p.w.step();
    out.force_after = p.force();
  }
  return out;
}

TEST_F(Bond, PureTensionStiffnessAndStrength) {
  const Vec3 dir(1, 0, 0);
  Pair p(kSpeed * dir);
  const Loading l = load_to_failure(dir, p);
  // Interface stiffness 4 k_I (Eq. 2.1 x 4 bonds in parallel).
  EXPECT_LT(rel_err(l.stiffness, 4 * kI), 1e-9);
  // Failure at 4 f_I*: the force grows by 4 k_I v dt per step, so the last
  // force before the break is within one increment of it.
  const double step_df = 4 * kI * kSpeed * kDt;
  EXPECT_NEAR(l.peak, 4 * fIs, step_df + 1e-9);
  EXPECT_GE(l.peak, 4 * fIs - 1e-9);
  ASSERT_GE(l.break_step, 0);
  const InterfaceBreak& b = p.w.breaks().front();
  EXPECT_NEAR(b.fI_ratio, -1.0, step_df / (4 * fIs) + 1e-12);
  EXPECT_NEAR(b.fII_ratio, 0.0, 1e-9);
  EXPECT_EQ(p.w.broken_bonds(), 4);
  // After the break the separated pair feels nothing: no force jump beyond
  // the brittle drop itself (no spurious repulsion from the released bonds).
  EXPECT_EQ(l.force_after.norm(), 0.0);
  EXPECT_EQ(p.w.fragment_count(), 2);
}

TEST_F(Bond, PureShearStiffnessAndStrength) {
  const Vec3 dir(0, 1, 0);
  Pair p(kSpeed * dir);
  const Loading l = load_to_failure(dir, p);
  // 4 k_II, up to the second-order opening of the bonds as they tilt.
  EXPECT_LT(rel_err(l.stiffness, 4 * kII), 1e-4);
  // 4 f_II*: the opening adds -f_I / f_I* = k_I d^2 / (2 (2r)) / f_I* to phi at a
  // shear displacement d = f_II* / k_II (a 2.2e-3 relative effect here).
  const double d = fIIs / kII;
  const double opening = kI * d * d / (2 * 2 * kR) / fIs;
  EXPECT_NEAR(l.peak / (4 * fIIs), std::sqrt(1 - opening), 1e-3);
  EXPECT_EQ(p.w.breaks().front().fI_ratio < 0, true);  // the tilt opens the bonds a little
  // After a shear failure the spheres no longer overlap: no force.
  EXPECT_LT(l.force_after.norm(), 1e-9);
}

// Mixed mode: displacement at angle theta from the bond normal (theta < 90 deg
// opens the interface). Per bond f_I = -k_I d cos(theta), f_II = k_II d sin(theta),
// and Eq. 2.2 with q = 2 gives the failure displacement d from
//   (k_I cos / f_I*) d + (k_II sin / f_II*)^2 d^2 = 1.
TEST_F(Bond, MixedModeFailureForceFollowsEquation22) {
  for (double deg : {15.0, 45.0, 75.0, 120.0}) {
    const double th = deg * kPi / 180;
    const Vec3 dir(std::cos(th), std::sin(th), 0);
    Pair p(kSpeed * dir);
    const Loading l = load_to_failure(dir, p);
    const double a = std::pow(kII * std::sin(th) / fIIs, 2), b = kI * std::cos(th) / fIs;
    const double d = (-b + std::sqrt(b * b + 4 * a)) / (2 * a);
    const double expected = 4 * d * std::hypot(kI * std::cos(th), kII * std::sin(th));
    EXPECT_LT(rel_err(l.peak, expected), 3e-3) << "theta = " << deg << " deg";
    const InterfaceBreak& br = p.w.breaks().front();
    // The recorded ratios satisfy Eq. 2.2 at the break.
    EXPECT_NEAR(-br.fI_ratio + br.fII_ratio * br.fII_ratio - 1, 0.0, 2e-3) << deg;
  }
}

// The paper's code's bond (bond.tangential_damping, bond.yield_on_total_force):
// with damping ratio zeta the bond dashpots are c = 2 zeta sqrt(k m_eff), on the
// opening velocity (k_I) and, when asked, on the sliding one (k_II). Here
// m_eff = m (both bodies driven: the smaller mass).
double dashpot(const TestWorld& w, double k, double zeta) {
  return 2 * zeta * std::sqrt(k * std::min(w.mass(0), w.mass(1)));
}

TEST_F(Bond, TangentialDashpotAddsItsForceInShear) {
  const double zeta = 0.5;
  for (bool on : {false, true}) {
    WorldSettings s = bond_settings();
    s.normal_damping = zeta;
    s.bond_tangential_damping = on;
    Pair p(Vec3(0, kSpeed, 0), s);
    p.w.prepare();
    p.w.run(200);  // d = 2e-7 m: far below the strength
    const double d = p.displacement().y();
    const double ct = on ? dashpot(p.w, kII, zeta) : 0.0;
    // 4 bonds: spring 4 k_II d and dashpot 4 c_t v against the sliding, up to the
    // second-order tilt of the bonds (d / (2 r) = 1e-4 here).
    EXPECT_LT(rel_err(-p.force().y(), 4 * (kII * d + ct * kSpeed)), 1e-3) << on;
    if (on) {
      EXPECT_GT(4 * ct * kSpeed, 0.5 * 4 * kII * d);  // the dashpot is not negligible here
    }
  }
}

TEST_F(Bond, YieldOnTotalForceBreaksWhenSpringAndDashpotReachTheStrength) {
  const double zeta = 0.5;
  const double step_df = 4 * kI * kSpeed * kDt;
  for (bool total : {false, true}) {
    WorldSettings s = bond_settings();
    s.normal_damping = zeta;
    s.bond_yield_on_total_force = total;
    Pair p(Vec3(kSpeed, 0, 0), s);
    const Loading l = load_to_failure(Vec3(1, 0, 0), p);
    ASSERT_GE(l.break_step, 0) << total;
    // Opening at v: per bond the elastic f_I = -k_I d and the dashpot -c_n v.
    // Elastic yield: k_I d reaches f_I*, and the bond then carries f_I* + c_n v.
    // Total yield: k_I d + c_n v reaches f_I*.
    const double cnv = dashpot(p.w, kI, zeta) * kSpeed;
    const double expected = total ? 4 * fIs : 4 * (fIs + cnv);
    EXPECT_NEAR(l.peak, expected, step_df + 1e-9) << total;
    // The recorded ratio is the elastic force's.
    EXPECT_NEAR(p.w.breaks().front().fI_ratio, total ? -(fIs - cnv) / fIs : -1.0,
                step_df / (4 * fIs) + 1e-12) << total;
  }
}

// The bond law's form is not in the checkpoint but in its structure hash: a
// state saved with the paper's code's form does not load into a world with the
// default form, nor the other way, and one saved with the default form loads
// into the default form (the hash is the one of blobs made before the options).
TEST_F(Bond, CheckpointRefusesAnotherBondForm) {
  auto saved = [](bool damp_t, bool total) {
    WorldSettings s = bond_settings();
    s.normal_damping = 0.5;
    s.bond_tangential_damping = damp_t;
    s.bond_yield_on_total_force = total;
    Pair p(Vec3(0, kSpeed, 0), s);
    p.w.prepare();
    p.w.run(50);
    return p.w.save_state();
  };
  auto load_error = [](bool damp_t, bool total, const std::string& blob) -> std::string {
    WorldSettings s = bond_settings();
    s.normal_damping = 0.5;
    s.bond_tangential_damping = damp_t;
    s.bond_yield_on_total_force = total;
    Pair p(Vec3(0, kSpeed, 0), s);
    try {
      p.w.load_state(blob);
    } catch (const std::runtime_error& e) {
      return e.what();
    }
    return "";
  };
  const std::string plain = saved(false, false), damped = saved(true, false),
                    total = saved(false, true);
  EXPECT_EQ(load_error(false, false, plain), "");
  EXPECT_EQ(load_error(true, false, damped), "");
  EXPECT_EQ(load_error(false, true, total), "");
  for (const auto& [blob, damp_t, tot] :
       {std::tuple{plain, true, false}, std::tuple{plain, false, true},
        std::tuple{damped, false, false}, std::tuple{damped, false, true},
        std::tuple{total, false, false}, std::tuple{total, true, true}}) {
    const std::string e = load_error(damp_t, tot, blob);
    EXPECT_NE(e.find("same counts"), std::string::npos) << damp_t << tot << ": " << e;
  }
}

TEST_F(Bond, UnbreakableBondsHold) {
  WorldSettings s = bond_settings();
  s.bonds_breakable = false;
  Pair p(Vec3(kSpeed, 0, 0), s);
  p.w.run(20000);  // 2 mm: far beyond f_I*
  EXPECT_EQ(p.w.broken_interfaces(), 0);
  EXPECT_NEAR(p.force().x(), -4 * kI * p.displacement().x(), 1e-6);
}

TEST_F(Bond, BrokenPairBecomesAnOrdinaryFrictionalContact) {
  // Break in tension, then push the pieces back together: the frictional
  // contact law carries them (the pair has joined the contact search).
  WorldSettings s = bond_settings();
  Pair p(Vec3(kSpeed, 0, 0), s, false);
  load_to_failure(Vec3(1, 0, 0), p);
  ASSERT_EQ(p.w.broken_interfaces(), 1);
  const double gap = p.displacement().x();
  p.w.set_velocity(1, Vec3(-kSpeed, 0, 0));
  const int back = static_cast<int>(std::ceil((gap + 1e-5) / (kSpeed * kDt)));
  p.w.run(back);
  const double overlap = -p.displacement().x();
  ASSERT_GT(overlap, 0);
  // Aligned faces: 4 vertex-vertex contacts of stiffness k_n in parallel.
  EXPECT_LT(rel_err(p.force().x(), 4 * s.kn * overlap), 1e-6);
  EXPECT_EQ(p.w.contact_counts().active_vv, 4);
}

TEST_F(Bond, BondedEigenfrequencyOfTwoSpheresIsExact) {
  // Two bonded spheres of radius r: along the bond omega^2 = 2 k_I / m; across
  // it, translation and rolling couple: omega^2 = k_II (2/m + 2 r^2 / I) = 7 k_II / m.
  WorldSettings s = bond_settings();
  s.kII = 2e6;
  TestWorld w(s);
  const double r = 0.002;
  const int sph = w.add_shape(make_sphere(r));
  w.add_body(sph, 2000, Vec3::Zero(), Quat::Identity(), Vec3::Zero(), Vec3::Zero(), false);
  w.add_body(sph, 2000, Vec3(2 * r, 0, 0), Quat::Identity(), Vec3::Zero(), Vec3::Zero(), false);
  ASSERT_EQ(w.add_interface(0, 1, fIs, fIIs), 0);
  const double m = w.mass(0);
  const TimeStepEstimate est = w.time_step_estimate();
  const double expected = std::sqrt(std::max(2 * s.kI, 7 * s.kII) / m);
  EXPECT_LT(rel_err(est.omega_bonds, expected), 1e-9);
  EXPECT_LT(rel_err(est.dt, 2 / std::hypot(est.omega_bonds, est.omega_contacts)), 1e-12);
}

TEST_F(Bond, ElasticVibrationConservesEnergy) {
  // A free bonded pair set vibrating (no damping): bond elastic energy plus
  // kinetic energy stays constant, a check of the mode-II spring's rotation
  // with the bodies.
  WorldSettings s = bond_settings();
  TestWorld w(s);
  const int box = w.add_shape(make_box(Vec3::Constant(kSize), kR));
  w.add_body(box, 2000, Vec3::Zero(), Quat::Identity(), Vec3(0.001, 0.002, 0), Vec3(0, 0, 3),
             false);
  w.add_body(box, 2000, Vec3(kSize, 0, 0), Quat::Identity(), Vec3(-0.001, -0.001, 0.002),
             Vec3(1, 0, -2), false);
  ASSERT_EQ(w.add_interface(0, 1, 1e9, 1e9), 0);
  w.prepare();
  const double e0 = total_energy(w);
  double worst = 0;
  for (int k = 0; k < 20; ++k) {
    w.run(1000);
    worst = std::max(worst, std::abs(total_energy(w) - e0) / e0);
  }
  EXPECT_LT(worst, 2e-3);
  EXPECT_EQ(w.broken_interfaces(), 0);
}

}  // namespace
}  // namespace tube::phys
