// The telemetry ring: the newest N values survive, the overwritten ones are counted, and a reader
// racing the writer never sees a torn value.
#include <gtest/gtest.h>

#include <thread>

#include "balancer/rt/realtime/latest_ring.hpp"

namespace balancer {
namespace {

struct Wide {  // wider than one word, so a torn copy would show as unequal words
  std::uint64_t words[9];
};

TEST(LatestRing, KeepsTheNewestAndCountsTheOverwritten) {
  LatestRing<std::uint64_t, 8> ring;
  std::uint64_t v = 0;
  EXPECT_FALSE(ring.pop(v));
  for (std::uint64_t i = 0; i < 13; ++i) ring.push(i);
  for (std::uint64_t want = 5; want < 13; ++want) {
    ASSERT_TRUE(ring.pop(v));
    EXPECT_EQ(v, want);
  }
  EXPECT_FALSE(ring.pop(v));
  EXPECT_EQ(ring.dropped(), 5u);
  EXPECT_EQ(ring.pushed(), 13u);
  ring.push(13);  // and it goes on from there
  ASSERT_TRUE(ring.pop(v));
  EXPECT_EQ(v, 13u);
  EXPECT_EQ(ring.dropped(), 5u);
}

TEST(LatestRing, AReaderRacingTheWriterSeesWholeValuesInOrderAndLosesNoneUncounted) {
  LatestRing<Wide, 16> ring;
  constexpr std::uint64_t kValues = 2'000'000;
  std::thread writer([&] {
    for (std::uint64_t i = 1; i <= kValues; ++i) {
      Wide w;
      for (auto& x : w.words) x = i;
      ring.push(w);
    }
  });
  std::uint64_t received = 0, last = 0, torn = 0, out_of_order = 0;
  Wide w;
  while (last < kValues) {
    if (!ring.pop(w)) continue;
    for (const auto x : w.words) torn += x != w.words[0] ? 1 : 0;
    out_of_order += w.words[0] <= last ? 1 : 0;
    last = w.words[0];
    ++received;
  }
  writer.join();
  EXPECT_EQ(torn, 0u);
  EXPECT_EQ(out_of_order, 0u);
  EXPECT_EQ(received + ring.dropped(), kValues);
  EXPECT_GT(received, 0u);
}

}  // namespace
}  // namespace balancer
