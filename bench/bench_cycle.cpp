// One 1 kHz cycle of estimation + control, per controller (target <= 1 us median), the gap
// identifier's update during its routine, and one physics step of each plant model.
// Run: build/bench/balancer_bench_cycle
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numbers>

#include "balancer/config/config.hpp"
#include "balancer/control/controllers.hpp"
#include "balancer/control/gap_dither.hpp"
#include "balancer/estimation/control_input.hpp"
#include "balancer/estimation/gap_identifier.hpp"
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

// The identifier fed a rattle (its busiest case: a rebound every 15-30 ms, each measured by a
// bisection) under the routine's dither. Every 250th update analyses the last 1000 samples; the
// counter max_us is the slowest single update seen, that analysis.
void BM_GapIdentifierUpdate(benchmark::State& st) {
  const balancer::GapIdentifierParams p = balancer::gap_identifier_params(paper());
  balancer::GapIdentifier id(p);
  const balancer::GapDither d;
  const double w = p.contact_frequency_rad_s, v = 20.0, gap = 0.366;
  const double flight = gap / v, arc = std::numbers::pi / w, period = 2.0 * (flight + arc);
  long k = 0;
  double slowest_s = 0.0;
  for (auto _ : st) {
    const double t = static_cast<double>(k % 10000) * 1e-3;
    double u = std::fmod(t, period);
    const double delta = u < flight            ? -0.5 * gap + v * u
                         : (u -= flight) < arc ? 0.5 * gap + v / w * std::sin(w * u)
                         : (u -= arc) < flight ? 0.5 * gap - v * u
                                               : -0.5 * gap - v / w * std::sin(w * (u - flight));
    const auto start = std::chrono::steady_clock::now();
    id.update({delta + 2.0 * t, 0.01, 0.0, 0.01, 0.1, balancer::gap_dither_V(d, t)});
    slowest_s = std::max(
        slowest_s, std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
    if (++k % 10000 == 0) id.reset();  // a new routine every 10 s of samples
  }
  st.counters["max_us"] = slowest_s * 1e6;
}
BENCHMARK(BM_GapIdentifierUpdate);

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
