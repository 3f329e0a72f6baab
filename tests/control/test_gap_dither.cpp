// The gap routine's dither: its square wave, and what cannot be run named.
#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <string>

#include "balancer/control/gap_dither.hpp"

namespace balancer {
namespace {

TEST(GapDither, IsASquareWaveAtAThenTwiceAAlternatingEverySecond) {
  const GapDither d{1.5, 5.0, 10.0};
  EXPECT_DOUBLE_EQ(gap_dither_V(d, 0.0), 1.5);
  EXPECT_DOUBLE_EQ(gap_dither_V(d, 0.099), 1.5);
  EXPECT_DOUBLE_EQ(gap_dither_V(d, 0.1), -1.5);  // reversals every 1 / (2 f) = 0.1 s
  EXPECT_DOUBLE_EQ(gap_dither_V(d, 0.95), -1.5);
  EXPECT_DOUBLE_EQ(gap_dither_V(d, 1.0), 3.0);  // the second second: 2A, starting positive
  EXPECT_DOUBLE_EQ(gap_dither_V(d, 1.1), -3.0);
  EXPECT_DOUBLE_EQ(gap_dither_V(d, 2.0), 1.5);
  EXPECT_DOUBLE_EQ(gap_dither_V(d, 9.999), -3.0);
  EXPECT_DOUBLE_EQ(gap_dither_V(d, 10.0), 0.0);
  EXPECT_DOUBLE_EQ(gap_dither_V(d, -0.001), 0.0);
  EXPECT_DOUBLE_EQ(gap_dither_V(d, std::nan("")), 0.0);
  // k * 1 ms lands on the reversals, whatever the rounding of k * 0.001.
  int reversals = 0;
  for (int k = 1; k < 10000; ++k) {
    reversals += gap_dither_V(d, k * 0.001) * gap_dither_V(d, (k - 1) * 0.001) < 0.0 ? 1 : 0;
  }
  EXPECT_EQ(reversals, 99);
}

TEST(GapDither, RejectsWhatCannotBeRunNamingIt) {
  auto message = [](const GapDither& d) {
    try {
      validate(d);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_EQ(message({}), "");
  EXPECT_NE(message({0.0, 5.0, 10.0}).find("amplitude_V"), std::string::npos);
  EXPECT_NE(message({7.0, 5.0, 10.0}).find("amplitude_V"), std::string::npos);
  EXPECT_NE(message({1.5, 0.5, 10.0}).find("frequency_hz"), std::string::npos);
  EXPECT_NE(message({1.5, 2.3, 10.0}).find("whole half periods"), std::string::npos);
  EXPECT_NE(message({1.5, 10.0, 10.0}).find("plateau window"), std::string::npos);
  EXPECT_NE(message({1.5, 5.0, 0.5}).find("duration_s"), std::string::npos);
  EXPECT_NE(message({1.5, 5.0, std::nan("")}).find("duration_s"), std::string::npos);
}

}  // namespace
}  // namespace balancer
