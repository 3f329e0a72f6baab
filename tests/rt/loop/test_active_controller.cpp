// The loop's active controller on its own (label "unit"): a switch resets the new controller and
// holds the robot where it is (bumpless), a resume keeps the place, a take-over takes a new one,
// and load-lqr's time driving is kept for the gap routine. Fake controllers record what they see.
#include <gtest/gtest.h>

#include "balancer/estimation/state_estimator.hpp"
#include "balancer/rt/loop/active_controller.hpp"
#include "balancer/rt/loop/robot_config.hpp"
#include "loop_step_devices.hpp"

namespace balancer {
namespace {

struct Recording final : Controller {
  ControlInput seen;
  int resets = 0;
  ControlOutput step(const ControlInput& in) noexcept override {
    seen = in;
    return {};
  }
  void reset() noexcept override { ++resets; }
};

struct Controllers {
  std::array<Recording, kAllControllers.size()> fakes;
  LoopControllers loop(ControllerKind active) {
    LoopControllers lc;
    for (std::size_t i = 0; i < fakes.size(); ++i) lc.by_kind[i] = &fakes[i];
    lc.active = active;
    return lc;
  }
  Recording& of(ControllerKind k) { return fakes[static_cast<std::size_t>(k)]; }
};

EstimatedState at(double wheel_rad, double load_wheel_rad) {
  EstimatedState e;
  e.wheel_rad = wheel_rad;
  e.load.wheel_rad = load_wheel_rad;
  return e;
}

TEST(ActiveController, AMissingControllerIsRefusedAtSetUp) {
  Controllers c;
  LoopControllers lc = c.loop(ControllerKind::kLqr);
  lc.by_kind[1] = nullptr;
  EXPECT_THROW(ActiveController{lc}, std::invalid_argument);
}

TEST(ActiveController, ATakeOverHoldsWhereTheRobotIsAndAResumeKeepsThatPlace) {
  Controllers c;
  ActiveController a(c.loop(ControllerKind::kLqr));
  a.take_over();
  EXPECT_EQ(c.of(ControllerKind::kLqr).resets, 1);
  (void)a.step(at(2.0, 1.5));
  EXPECT_EQ(c.of(ControllerKind::kLqr).seen.wheel_rad, 0.0);
  (void)a.step(at(2.25, 1.75));
  EXPECT_EQ(c.of(ControllerKind::kLqr).seen.wheel_rad, 0.25);
  EXPECT_EQ(c.of(ControllerKind::kLqr).seen.load.wheel_rad, 0.25);
  a.resume();
  EXPECT_EQ(c.of(ControllerKind::kLqr).resets, 2);
  (void)a.step(at(3.0, 2.5));
  EXPECT_EQ(c.of(ControllerKind::kLqr).seen.wheel_rad, 1.0) << "the place before the fault";
}

TEST(ActiveController, ASwitchIsBumplessAndResetsOnlyTheNewController) {
  test::StepDevices d;
  StateEstimator estimator(d.c.estimation);
  Controllers c;
  ActiveController a(c.loop(ControllerKind::kLqr));
  a.take_over();
  (void)a.step(at(0.0, 0.0));
  a.select(ControllerKind::kWeighted, true, 5, estimator);
  EXPECT_EQ(a.kind(), ControllerKind::kWeighted);
  EXPECT_EQ(c.of(ControllerKind::kWeighted).resets, 1);
  EXPECT_EQ(c.of(ControllerKind::kLqr).resets, 1) << "only its take-over's";
  (void)a.step(at(4.0, 3.0));
  EXPECT_EQ(c.of(ControllerKind::kWeighted).seen.wheel_rad, 0.0) << "held where it took over";
  EXPECT_EQ(c.of(ControllerKind::kLqr).seen.wheel_rad, 0.0) << "the old one saw nothing new";
}

TEST(ActiveController, LoadLqrsTimeDrivingCountsFromItsSelectionWhileBalancing) {
  test::StepDevices d;
  StateEstimator estimator(d.c.estimation);
  Controllers c;
  ActiveController a(c.loop(ControllerKind::kWeighted));
  const std::int64_t s = 1000000000;
  a.restart_clock(0);
  EXPECT_FALSE(a.load_lqr_for(5 * s, s)) << "weighted drives";
  a.select(ControllerKind::kLoadLqr, false, 1 * s, estimator);
  EXPECT_FALSE(a.load_lqr_for(5 * s, s)) << "selected while not balancing";
  a.restart_clock(2 * s);  // balancing began
  EXPECT_FALSE(a.load_lqr_for(3 * s - 1, s));
  EXPECT_TRUE(a.load_lqr_for(3 * s, s));
  a.select(ControllerKind::kLoadLqr, true, 4 * s, estimator);
  EXPECT_FALSE(a.load_lqr_for(4 * s + s / 2, s)) << "a new selection starts its time again";
  EXPECT_TRUE(a.load_lqr_for(5 * s, s));
}

}  // namespace
}  // namespace balancer
