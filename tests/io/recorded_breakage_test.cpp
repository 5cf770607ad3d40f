// recorded_breakage(): what a viewer shows of a state read back from result.h5. The
// engine's recorded labels win; a file without them is labelled by the engine's rule
// from its bonds; the clusters are counted from the flags.
#include "io/recorded_breakage.hpp"

#include <gtest/gtest.h>

namespace tube {
namespace {

// Two clusters of two bodies each, one bond inside each: bodies 0-1 (cluster 0),
// 2-3 (cluster 1), and a loose body 4.
Snapshot state(std::optional<std::vector<std::int8_t>> bond_state) {
  Snapshot s;
  s.position.assign(5, Vec3::Zero());
  s.cluster = {0, 0, 1, 1, -1};
  s.bond_state = std::move(bond_state);
  return s;
}

BondTable bonds() {
  BondTable b;
  b.body_a = {0, 2};
  b.body_b = {1, 3};
  return b;
}

TEST(RecordedBreakage, AFileWithoutLabelsIsLabelledByTheEnginesRule) {
  const RecordedBreakage b = recorded_breakage(state(std::vector<std::int8_t>{1, 0}), bonds());
  EXPECT_EQ(b.fragment, (std::vector<std::int64_t>{0, 0, 1, 2, 3}));
  EXPECT_EQ(b.broken, (std::vector<std::int8_t>{0, 0, 1, 1, 0}));
  EXPECT_EQ(b.clusters, 2);
  EXPECT_EQ(b.clusters_broken, 1);
}

TEST(RecordedBreakage, TheRecordedLabelsAreRead) {
  // Labels that the bond states would not give: they are the file's, so they win.
  Snapshot s = state(std::vector<std::int8_t>{1, 1});
  s.fragment = std::vector<std::int64_t>{0, 1, 2, 2, 3};
  s.broken = std::vector<std::int8_t>{1, 1, 1, 1, 0};
  const RecordedBreakage b = recorded_breakage(s, bonds());
  EXPECT_EQ(b.fragment, *s.fragment);
  EXPECT_EQ(b.broken, *s.broken);
  EXPECT_EQ(b.clusters, 2);
  EXPECT_EQ(b.clusters_broken, 2);
}

TEST(RecordedBreakage, WithoutBondsAClusterIsOnePiece) {
  const RecordedBreakage b = recorded_breakage(state(std::nullopt), BondTable{});
  EXPECT_EQ(b.fragment, (std::vector<std::int64_t>{0, 0, 1, 1, 2}));
  EXPECT_EQ(b.broken, (std::vector<std::int8_t>(5, 0)));
  EXPECT_EQ(b.clusters_broken, 0);
}

TEST(RecordedBreakage, BondArraysThatDisagreeAreRefused) {
  EXPECT_THROW(recorded_breakage(state(std::vector<std::int8_t>{1}), bonds()), std::invalid_argument);
}

}  // namespace
}  // namespace tube
