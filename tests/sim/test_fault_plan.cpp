// balancer-sim --fault: what the text says, and a message naming what is wrong when it is wrong.
#include <gtest/gtest.h>

#include <stdexcept>

#include "balancer/sim/fault_plan.hpp"

namespace balancer {
namespace {

constexpr std::int64_t kMs = 1000000;

TEST(FaultPlan, KindsSidesValuesAndTimes) {
  const Fault a = parse_fault("vesc-fault:right:4@2.5+0.25");
  EXPECT_EQ(a.kind, FaultKind::kVescFault);
  EXPECT_EQ(a.side, 1);
  EXPECT_EQ(a.value, 4.0);
  EXPECT_EQ(a.start_ns, 2500 * kMs);
  EXPECT_EQ(a.end_ns, 2750 * kMs);
  const Fault b = parse_fault("imu-silent@3");
  EXPECT_EQ(b.kind, FaultKind::kImuSilent);
  EXPECT_FALSE(b.active(3000 * kMs - 1));
  EXPECT_TRUE(b.active(3000 * kMs));
  EXPECT_TRUE(b.active(std::int64_t{1} << 62)) << "forever without +DURATION";
  // Counted kinds last N periods.
  const FaultPlan plan({parse_fault("encoder-parity:3@1"), parse_fault("motor-silent:left@1")},
                       kMs);
  EXPECT_NE(plan.active(FaultKind::kEncoderParity, 1002 * kMs), nullptr);
  EXPECT_EQ(plan.active(FaultKind::kEncoderParity, 1003 * kMs), nullptr);
  EXPECT_NE(plan.active(FaultKind::kMotorSilent, 1500 * kMs, 0), nullptr);
  EXPECT_EQ(plan.active(FaultKind::kMotorSilent, 1500 * kMs, 1), nullptr) << "the other side";
}

std::string error_of(const std::string& text) {
  try {
    (void)parse_fault(text);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

TEST(FaultPlan, MistakesAreNamed) {
  EXPECT_NE(error_of("imu-silent").find("expected KIND[:ARG]@T[+DURATION]"), std::string::npos);
  const std::string unknown = error_of("imu-gone@1");
  EXPECT_NE(unknown.find("unknown kind 'imu-gone'"), std::string::npos) << unknown;
  EXPECT_NE(unknown.find("motor-silent:left|right"), std::string::npos) << "the kinds listed";
  EXPECT_NE(error_of("motor-silent@1").find("takes motor-silent:left|right"), std::string::npos);
  EXPECT_NE(error_of("motor-silent:up@1").find("side 'up'"), std::string::npos);
  EXPECT_NE(error_of("under-voltage:lots@1").find("V: 'lots' is not a number"), std::string::npos);
  EXPECT_NE(error_of("under-voltage:99@1").find("V must be within"), std::string::npos);
  EXPECT_NE(error_of("encoder-parity:2.5@1").find("whole number"), std::string::npos);
  EXPECT_NE(error_of("encoder-parity:2@1+1").find("no +DURATION"), std::string::npos);
  EXPECT_NE(error_of("imu-silent@-1").find("T must be >= 0"), std::string::npos);
  EXPECT_NE(error_of("imu-silent@1+0").find("DURATION must be > 0"), std::string::npos);
  EXPECT_NE(error_of("imu-silent@nan").find("T: 'nan' is not a number"), std::string::npos);
}

}  // namespace
}  // namespace balancer
