// One 1 kHz cycle of estimation + control, per controller (target <= 1 us median), and one
// physics step of each plant model. Run: build/bench/balancer_bench_cycle
#include <benchmark/benchmark.h>

#include <cmath>

#include "balancer/config/config.hpp"
#include "balancer/control/controllers.hpp"
#include "balancer/estimation/control_input.hpp"
#include "balancer/sim/robot_model.hpp"

namespace {

const balancer::Config& paper() {
  static const balancer::Config c = balancer::load_config(BALANCER_CONFIG_DIR "/paper-robot.yaml");
  return c;
}

void BM_EstimateAndControl(benchmark::State& st, balancer::ControllerKind kind) {
  const balancer::Config& c = paper();
  balancer::StateEstimator estimator(c.estimation);
  auto controller = balancer::make_controller(kind, c.robot, c.control);
  long k = 0;
  for (auto _ : st) {
    balancer::Measurements m;
    m.accel_x_mps2 = 0.2 * std::sin(0.01 * k);
    m.accel_z_mps2 = 9.8;
    m.gyro_rad_s = 0.1 * std::cos(0.01 * k);
    m.motor_angle_rad = 0.5 * std::sin(0.2 * k);  // reversals: backlash mode comes and goes
    benchmark::DoNotOptimize(controller->step(balancer::control_input(estimator.update(m, true))));
    ++k;
  }
}
BENCHMARK_CAPTURE(BM_EstimateAndControl, lqr, balancer::ControllerKind::kLqr);
BENCHMARK_CAPTURE(BM_EstimateAndControl, pid, balancer::ControllerKind::kPid);
BENCHMARK_CAPTURE(BM_EstimateAndControl, switching, balancer::ControllerKind::kSwitching);
BENCHMARK_CAPTURE(BM_EstimateAndControl, weighted, balancer::ControllerKind::kWeighted);
BENCHMARK_CAPTURE(BM_EstimateAndControl, load_lqr, balancer::ControllerKind::kLoadLqr);

void BM_PhysicsStep(benchmark::State& st, balancer::BacklashModelKind kind) {
  const balancer::RobotModel m(paper().robot, kind);
  balancer::RobotState s = m.rest_state(0.01);
  long k = 0;
  for (auto _ : st) {
    m.step(s, {(k / 200) % 2 ? 6.0 : -6.0, 0.0}, 5e-5);
    benchmark::DoNotOptimize(s);
    ++k;
    if (k % 20000 == 0) s = m.rest_state(0.01);  // keep it near upright
  }
}
BENCHMARK_CAPTURE(BM_PhysicsStep, none, balancer::BacklashModelKind::kNone);
BENCHMARK_CAPTURE(BM_PhysicsStep, hysteresis, balancer::BacklashModelKind::kHysteresis);
BENCHMARK_CAPTURE(BM_PhysicsStep, sandwich, balancer::BacklashModelKind::kSandwich);

}  // namespace

BENCHMARK_MAIN();
