// Fragment labels and broken-cluster flags from a hand-built bond set with known
// components (io/fragments.hpp).
#include "io/fragments.hpp"

#include <gtest/gtest.h>

#include <stdexcept>
#include <vector>

namespace tube {
namespace {

// Eight bodies. Intact bonds join {0, 1, 2} (0-1 twice, as the 4 bonds of an
// interface) and {3, 4, 5} (3-5 and 5-4: body 4 is reached through 5, so its
// component is numbered at body 3, not at 4); 2-3, 4-6 and 6-7 are broken, so 6
// and 7 are fragments of their own.
struct Bonds {
  std::vector<std::int32_t> a = {0, 0, 1, 2, 2, 3, 5, 6, 4};
  std::vector<std::int32_t> b = {1, 1, 2, 3, 3, 5, 4, 7, 6};
  std::vector<std::int8_t> intact = {1, 1, 1, 0, 0, 1, 1, 0, 0};
};

TEST(Fragments, ComponentsOfTheIntactBondsNumberedByTheirLowestBody) {
  const Bonds s;
  EXPECT_EQ(fragment_labels(8, s.a, s.b, s.intact), (std::vector<std::int64_t>{0, 0, 0, 1, 1, 1, 2, 3}));
}

TEST(Fragments, AllIntactIsOneFragmentAndNoBondsOneEach) {
  Bonds s;
  s.intact.assign(s.intact.size(), 1);
  EXPECT_EQ(fragment_labels(8, s.a, s.b, s.intact), std::vector<std::int64_t>(8, 0));
  // Bodies 8 and 9 have no bonds at all: fragments 1 and 2.
  EXPECT_EQ(fragment_labels(10, s.a, s.b, s.intact),
            (std::vector<std::int64_t>{0, 0, 0, 0, 0, 0, 0, 0, 1, 2}));
  EXPECT_EQ(fragment_labels(3, {}, {}, {}), (std::vector<std::int64_t>{0, 1, 2}));
  EXPECT_TRUE(fragment_labels(0, {}, {}, {}).empty());
}

TEST(Fragments, LabelsDoNotDependOnTheBondOrder) {
  // A ring 4-3-2-1-0 listed from the high end, with 1-0 broken: {0}, {1..4};
  // the union of higher roots into lower ones must still label body 1's set 1.
  const std::vector<std::int32_t> a = {4, 3, 2, 1}, b = {3, 2, 1, 0};
  const std::vector<std::int8_t> intact = {1, 1, 1, 0};
  EXPECT_EQ(fragment_labels(5, a, b, intact), (std::vector<std::int64_t>{0, 1, 1, 1, 1}));
}

TEST(Fragments, BrokenFlagsMarkEveryBodyOfABrokenCluster) {
  // Clusters: {0, 1} intact, {2, 3} with a broken bond; bodies 4..6 in no cluster,
  // 4-5 broken (both flagged), 6 without bonds.
  const std::vector<std::int64_t> cluster = {0, 0, 1, 1, -1, -1, -1};
  const std::vector<std::int32_t> a = {0, 2, 2, 4}, b = {1, 3, 3, 5};
  const std::vector<std::int8_t> intact = {1, 1, 0, 0};
  EXPECT_EQ(broken_flags(cluster, a, b, intact), (std::vector<std::int8_t>{0, 0, 1, 1, 1, 1, 0}));
  const std::vector<std::int8_t> all = {1, 1, 1, 1};
  EXPECT_EQ(broken_flags(cluster, a, b, all), std::vector<std::int8_t>(7, 0));
}

TEST(Fragments, BadBondSetsAreErrors) {
  const Bonds s;
  std::vector<std::int8_t> short_states(s.intact.begin(), s.intact.end() - 1);
  EXPECT_THROW(fragment_labels(8, s.a, s.b, short_states), std::invalid_argument);
  EXPECT_THROW(fragment_labels(7, s.a, s.b, s.intact), std::invalid_argument);  // body 7 of 7
  std::vector<std::int32_t> negative = s.a;
  negative[0] = -1;
  EXPECT_THROW(fragment_labels(8, negative, s.b, s.intact), std::invalid_argument);
  std::vector<std::int8_t> two = s.intact;
  two[0] = 2;
  EXPECT_THROW(fragment_labels(8, s.a, s.b, two), std::invalid_argument);
  const std::vector<std::int64_t> cluster(7, 0);  // 7 bodies, a bond names body 7
  EXPECT_THROW(broken_flags(cluster, s.a, s.b, s.intact), std::invalid_argument);
}

}  // namespace
}  // namespace tube
