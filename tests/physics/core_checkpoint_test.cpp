// Checkpoints (World::save_state / load_state): a run stopped, saved, rebuilt by
// the same set-up code, loaded and stepped on gives the same bits as the run that
// never stopped, whatever was going on at the checkpoint (contacts with history,
// a wall squeezing a box, bonds loaded, one interface broken before it and one
// after it, settings changed mid-run). A blob of another world, or a corrupt one,
// is refused and leaves the world as it was.
#include <gtest/gtest.h>

#include <bit>
#include <cstdint>
#include <stdexcept>
#include <string>

#include "checkpoint_scene.hpp"

namespace tube::phys {
namespace {

const auto* kSerial = ::testing::AddGlobalTestEnvironment(new SerialScenes);

constexpr int kBefore = 3000;  // steps before the checkpoint: first break at ~75
constexpr int kAfter = 3000;   // and after it: second break at ~5300

// Offset of the first differing byte of two blobs, or -1 (a readable failure
// instead of two 40 kB strings).
long first_difference(const std::string& a, const std::string& b) {
  const std::size_t n = std::min(a.size(), b.size());
  for (std::size_t k = 0; k < n; ++k)
    if (a[k] != b[k]) return static_cast<long>(k);
  return a.size() == b.size() ? -1 : static_cast<long>(n);
}

std::uint64_t bits(double d) { return std::bit_cast<std::uint64_t>(d); }

// Everything observable the tests compare besides the state hash.
void expect_same_outputs(const World& a, const World& b) {
  EXPECT_EQ(a.step_count(), b.step_count());
  EXPECT_EQ(bits(a.time()), bits(b.time()));
  ASSERT_EQ(a.walls().size(), b.walls().size());
  for (std::size_t w = 0; w < a.walls().size(); ++w)
    for (int k = 0; k < 3; ++k) {
      EXPECT_EQ(bits(a.walls()[w].force[k]), bits(b.walls()[w].force[k])) << a.walls()[w].name;
      EXPECT_EQ(bits(a.walls()[w].point[k]), bits(b.walls()[w].point[k])) << a.walls()[w].name;
    }
  ASSERT_EQ(a.breaks().size(), b.breaks().size());
  for (std::size_t k = 0; k < a.breaks().size(); ++k) {
    EXPECT_EQ(a.breaks()[k].step, b.breaks()[k].step);
    EXPECT_EQ(a.breaks()[k].iface, b.breaks()[k].iface);
    EXPECT_EQ(bits(a.breaks()[k].fI_ratio), bits(b.breaks()[k].fI_ratio));
  }
  EXPECT_EQ(a.broken_bonds(), b.broken_bonds());
  EXPECT_EQ(a.stats().rebuilds, b.stats().rebuilds);
  EXPECT_EQ(a.stats().active_contacts, b.stats().active_contacts);
  EXPECT_EQ(a.diagnostics().non_finite, b.diagnostics().non_finite);
  EXPECT_EQ(a.diagnostics().excessive_overlaps, b.diagnostics().excessive_overlaps);
  EXPECT_EQ(a.diagnostics().lost_contacts, b.diagnostics().lost_contacts);
  EXPECT_EQ(a.diagnostics().first_what, b.diagnostics().first_what);
  for (int i = 0; i < a.body_count(); ++i)
    for (int k = 0; k < 3; ++k)
      EXPECT_EQ(bits(a.contact_force(i)[k]), bits(b.contact_force(i)[k])) << i;
  EXPECT_EQ(bits(a.elastic_energy()), bits(b.elastic_energy()));
  // Every saved member, bit for bit.
  EXPECT_EQ(first_difference(a.save_state(), b.save_state()), -1);
}

std::string load_error(World& w, const std::string& blob) {
  try {
    w.load_state(blob);
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "";
}

using Checkpoint = phys::PhysicsTest;

TEST_F(Checkpoint, ResumedRunIsBitIdenticalToTheUninterruptedOne) {
  auto a = make_checkpoint_scene();
  a->run(kBefore);
  // Mid-run changes the checkpoint must carry (a driver's doing).
  StepParams phase = a->params();
  phase.friction = 0.5;
  a->set_params(phase);
  a->wall(1).velocity = Vec3(0.003, 0.001, 0);
  const std::string blob = a->save_state();

  // The checkpoint is taken in the middle of things.
  const ContactCounts c = a->contact_counts();
  EXPECT_GT(c.active_vf, 0);
  EXPECT_GT(c.active_ve + c.active_ee, 0);
  EXPECT_GT(c.active_wall, 0);
  EXPECT_GT(a->walls()[1].force.norm(), 10.0);  // the pusher squeezes box 3
  EXPECT_GE(a->stats().rebuilds, 5);
  EXPECT_EQ(a->broken_interfaces(), 1);
  double fII = 0;
  for (const Bond& bd : a->bonds())
    if (a->interfaces()[bd.iface].intact) fII = std::max(fII, bd.fII.norm());
  EXPECT_GT(fII, 0);

  auto b = make_checkpoint_scene();
  b->set_parallel_min(1);  // machine tuning: not in the blob, kept
  b->load_state(blob);
  EXPECT_EQ(b->settings().parallel_min, 1);
  EXPECT_EQ(b->params().friction, 0.5);
  EXPECT_EQ(b->params().dt, a->params().dt);
  EXPECT_EQ(b->settings().friction, a->settings().friction);  // the value at construction
  EXPECT_EQ(b->step_count(), kBefore);
  // What a resumed driver observes first (reactions, contact forces, breaks)
  // is what the saved run showed, and nothing was lost or changed on the way.
  expect_same_outputs(*a, *b);
  EXPECT_EQ(b->state_hash(), a->state_hash());
  EXPECT_EQ(first_difference(b->save_state(), blob), -1);

  const std::int64_t rebuilds_at_checkpoint = a->stats().rebuilds;
  auto twin = make_checkpoint_scene();  // the uninterrupted run, stepped alongside
  twin->run(kBefore);
  twin->set_params(phase);
  twin->wall(1).velocity = Vec3(0.003, 0.001, 0);
  for (int done = 0; done < kAfter; done += 500) {
    twin->run(500);
    b->run(500);
    ASSERT_EQ(b->state_hash(), twin->state_hash())
        << "diverged within steps " << kBefore + done << ".." << kBefore + done + 500;
  }
  a->run(kAfter);
  EXPECT_EQ(a->state_hash(), b->state_hash());
  expect_same_outputs(*a, *b);
  // The resumed run did its own rebuilds and its own break.
  EXPECT_GT(b->stats().rebuilds, rebuilds_at_checkpoint);
  EXPECT_EQ(b->broken_interfaces(), 2);
}

TEST_F(Checkpoint, RightAfterABreak) {
  // The step that breaks an interface leaves a list rebuild pending for the
  // next one (the pair turns into an ordinary contact): the checkpoint carries it.
  auto a = make_checkpoint_scene();
  while (a->broken_interfaces() == 0 && a->step_count() < 1000) a->step();
  ASSERT_EQ(a->broken_interfaces(), 1);
  ASSERT_EQ(a->breaks().front().step, a->step_count());
  auto b = make_checkpoint_scene();
  b->load_state(a->save_state());
  a->run(500);
  b->run(500);
  EXPECT_EQ(a->state_hash(), b->state_hash());
  expect_same_outputs(*a, *b);
}

TEST_F(Checkpoint, StepZeroBlobLoadsAtOnceAndResetsAWorldThatMovedOn) {
  auto a = make_checkpoint_scene();
  const std::string blob = a->save_state();  // before prepare(): no list, no forces
  auto b = make_checkpoint_scene();
  b->load_state(blob);
  EXPECT_EQ(first_difference(b->save_state(), blob), -1);
  // A world that has stepped on (its list rebuilt, an interface broken) goes
  // back to step 0 entirely.
  auto c = make_checkpoint_scene();
  c->run(300);
  ASSERT_EQ(c->broken_interfaces(), 1);
  c->load_state(blob);
  EXPECT_EQ(c->step_count(), 0);
  EXPECT_EQ(c->broken_interfaces(), 0);
  EXPECT_EQ(first_difference(c->save_state(), blob), -1);
  a->run(1000);
  b->run(1000);
  c->run(1000);
  EXPECT_EQ(a->state_hash(), b->state_hash());
  EXPECT_EQ(a->state_hash(), c->state_hash());
  expect_same_outputs(*a, *b);
  expect_same_outputs(*a, *c);
  // And a blob saved right after prepare() (forces of the initial state ready).
  auto d = make_checkpoint_scene(), e = make_checkpoint_scene();
  d->prepare();
  e->load_state(d->save_state());
  d->run(200);
  e->run(200);
  expect_same_outputs(*d, *e);
}

TEST_F(Checkpoint, BlobOfAnotherWorldIsRefusedAndTheWorldLeftAsItWas) {
  auto a = make_checkpoint_scene();
  a->run(100);
  const std::string blob = a->save_state();

  CheckpointSceneOptions fewer;
  fewer.drop_last_body = true;
  auto b = make_checkpoint_scene(fewer);
  b->run(10);
  const std::string before = b->save_state();
  const std::string e = load_error(*b, blob);
  EXPECT_NE(e.find("does not match this world"), std::string::npos) << e;
  EXPECT_NE(e.find("13 bodies (this world: 12)"), std::string::npos) << e;
  EXPECT_NE(e.find("vertices"), std::string::npos) << e;
  EXPECT_EQ(first_difference(b->save_state(), before), -1);

  // Same counts, other masses: the structure hash tells them apart.
  CheckpointSceneOptions heavier;
  heavier.density = 2500;
  auto h = make_checkpoint_scene(heavier);
  const std::string eh = load_error(*h, blob);
  EXPECT_NE(eh.find("same counts"), std::string::npos) << eh;
  EXPECT_EQ(h->step_count(), 0);

  // Same counts, other clusters: the clusters are the model's (set up, not
  // saved), so the structure hash covers them too, and they stay as set up.
  auto k = make_checkpoint_scene();
  const int last_of_pair = 7;  // the free bonded pair's second body, cluster 0 member 1
  ASSERT_EQ(k->cluster(last_of_pair), 0);
  ASSERT_EQ(k->cluster_member(last_of_pair), 1);
  k->set_cluster(last_of_pair, 1, 0);
  const std::string ek = load_error(*k, blob);
  EXPECT_NE(ek.find("same counts"), std::string::npos) << ek;
  EXPECT_EQ(k->cluster(last_of_pair), 1);
  EXPECT_EQ(k->cluster_count(), 2);
}

TEST_F(Checkpoint, CorruptBlobsAreRefused) {
  auto a = make_checkpoint_scene();
  a->run(500);
  const std::string blob = a->save_state();
  auto b = make_checkpoint_scene();
  b->run(20);
  const std::string before = b->save_state();

  EXPECT_NE(load_error(*b, "").find("not a tube-dem world state"), std::string::npos);
  EXPECT_NE(load_error(*b, before.substr(0, 4)).find("not a tube-dem world state"),
            std::string::npos);
  std::string v2 = blob;
  v2[8] = 99;
  EXPECT_NE(load_error(*b, v2).find("version 99 not supported"), std::string::npos)
      << load_error(*b, v2);
  EXPECT_NE(load_error(*b, blob + "x").find("unexpected bytes"), std::string::npos);
  // Every truncation is an error (a sample of lengths, and the last byte).
  for (std::size_t n = 8; n < blob.size(); n += n < 200 ? 1 : 61)
    ASSERT_NE(load_error(*b, blob.substr(0, n)), "") << "cut to " << n << " of " << blob.size();
  EXPECT_NE(load_error(*b, blob.substr(0, blob.size() - 1)).find("truncated"), std::string::npos);
  // A flipped byte either changes a value (load succeeds: the file container's
  // checksum is what catches those) or is refused; it never crashes, and a
  // refused blob leaves the world as it was.
  int refused = 0;
  for (std::size_t at = 12; at < blob.size(); at += 13) {
    std::string bad = blob;
    bad[at] = static_cast<char>(bad[at] ^ 0x5a);
    auto c = make_checkpoint_scene();
    // A flip inside the saved diagnostics loads as garbage problem counts (found by
    // the fixture: e.g. non_finite = 6.5e18 at step -1); that state is what this
    // test provokes, not a problem of the physics.
    c->expect_problems("a flipped byte may land in the saved diagnostics counters");
    const std::string c0 = c->save_state();
    if (load_error(*c, bad) != "") {
      ++refused;
      ASSERT_EQ(first_difference(c->save_state(), c0), -1) << "byte " << at;
    }
  }
  EXPECT_GT(refused, 0);
  EXPECT_EQ(first_difference(b->save_state(), before), -1);
}

}  // namespace
}  // namespace tube::phys
