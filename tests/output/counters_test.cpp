// The counter registry (include/dsr/counters.hpp): each rule combines and reports as it says,
// and every counter of a stage's struct is in its list (one that is not would never be reported).
#include <set>
#include <string>

#include <gtest/gtest.h>

#include "dsr/forward_pass.hpp"
#include "dsr/geometry_pass.hpp"
#include "dsr/lighting_pass.hpp"
#include "dsr/ray_scene.hpp"
#include "dsr/scene.hpp"
#include "dsr/shadow_maps.hpp"
#include "dsr/stats.hpp"

namespace dsr {
namespace {

#define TEST_COUNTERS(X)                                                                                               \
  X(summed, "summed", Sum)                                                                                             \
  X(greatest, "greatest", Max)                                                                                         \
  X(last, "last", Last)                                                                                                \
  X(time_ns, "time_ms", NsAsMs)

struct TestCounters {
  DSR_COUNTERS(TestCounters, TEST_COUNTERS)
};

TEST(Counters, EachRuleCombinesAndReportsAsItSays) {
  TestCounters a, b;
  a.summed = 2, a.greatest = 7, a.last = 5, a.time_ns = 1'000'000;
  b.summed = 3, b.greatest = 4, b.last = 9, b.time_ns = 2'000'000;
  TestCounters c = a;
  combine_counters(c, b);
  EXPECT_EQ(c.summed, 5u);
  EXPECT_EQ(c.greatest, 7u);
  EXPECT_EQ(c.last, 9u);
  EXPECT_EQ(c.time_ns, 3'000'000u);
  RenderStats stats; // two samples reported in turn
  add_counters(stats, a);
  add_counters(stats, b);
  EXPECT_EQ(stats.counters["summed"], 5u);
  EXPECT_EQ(stats.counters["greatest"], 7u);
  EXPECT_EQ(stats.counters["last"], 9u);
  EXPECT_DOUBLE_EQ(stats.measures["time_ms"], 3.0);
  EXPECT_EQ(stats.counters.count("time_ms"), 0u);
}

// The number of counters in a struct's list, and that their stats names are distinct.
template <typename Counters> size_t listed(std::set<std::string> *names = nullptr) {
  size_t n = 0;
  Counters::for_each_counter([&](const char *name, CounterRule, uint64_t Counters::*) {
    ++n;
    if (names) {
      EXPECT_TRUE(names->insert(name).second) << name;
    }
  });
  return n;
}

TEST(Counters, EveryCounterOfAStageIsInItsList) {
  // Structs of counters alone: every field is listed.
  EXPECT_EQ(listed<GeometryCounters>() * sizeof(uint64_t), sizeof(GeometryCounters));
  EXPECT_EQ(listed<LoadCounters>() * sizeof(uint64_t), sizeof(LoadCounters));
  // With measures beside them: the listed counters and those measures.
  EXPECT_EQ(listed<LightingCounters>() * sizeof(uint64_t) + sizeof(double) + sizeof(uint64_t) +
                sizeof(std::vector<ShadowMapError>),
            sizeof(LightingCounters));
  EXPECT_EQ(listed<ShadowMapCounters>() * sizeof(uint64_t), sizeof(ShadowMapCounters));
  EXPECT_EQ(listed<RaySceneStats>() * sizeof(uint64_t) + 2 * sizeof(double), sizeof(RaySceneStats));
  std::set<std::string> names;
  listed<GeometryCounters>(&names);
  listed<LoadCounters>(&names);
  listed<ShadowMapCounters>(&names);
}

} // namespace
} // namespace dsr
