// The balancerd schedule on this host, without its devices: the same run_cyclic timing loop,
// real-time set-up and estimator + controller compute on synthetic measurements. Its wake-up
// latency is comparable with cyclictest's (scripts/bench-latency runs both side by side).
// Usage: balancer_bench_loop CONFIG CYCLES PRIORITY CPU
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <memory>

#include "balancer/config/config.hpp"
#include "balancer/control/controllers.hpp"
#include "balancer/estimation/control_input.hpp"
#include "balancer/rt/cyclic.hpp"
#include "balancer/rt/realtime_setup.hpp"

int main(int argc, char** argv) {
  if (argc != 5) {
    std::cerr << "usage: balancer_bench_loop CONFIG CYCLES PRIORITY CPU\n";
    return 2;
  }
  try {
    balancer::Config c = balancer::load_config(argv[1]);
    const long cycles = std::atol(argv[2]);
    c.rt.priority = std::atoi(argv[3]);
    c.rt.cpu = std::atoi(argv[4]);
    balancer::StateEstimator estimator(c.estimation);
    auto controller =
        balancer::make_controller(balancer::ControllerKind::kWeighted, c.robot, c.control);
    balancer::enter_realtime(c.rt, "bench-loop", [](const std::string&) {});
    auto stats = std::make_unique<balancer::CyclicStats>();
    std::atomic<bool> stop{false};
    long k = 0;
    double sink = 0.0;
    balancer::run_cyclic(
        static_cast<std::int64_t>(c.control.period_s * 1e9),
        static_cast<std::int64_t>(cycles * c.control.period_s * 1e9), stop, *stats,
        [&](std::int64_t) {
          balancer::Measurements m;
          m.accel_x_mps2 = 0.2 * std::sin(0.01 * k);
          m.gyro_rad_s = 0.1 * std::cos(0.01 * k);
          m.motor_angle_rad = 0.5 * std::sin(0.2 * k++);
          sink += controller->step(balancer::control_input(estimator.update(m, true))).voltage_V;
        },
        [](std::int64_t, std::int64_t) {});
    const auto& w = stats->wake;
    std::printf(
        "balancer loop  cycles %llu  overruns %llu  wake-up latency us: p50 %.0f  p99 %.0f  p999 "
        "%.0f  max %.1f"
        "  | compute us: p50 %.0f p99 %.0f max %.1f  (sink %.3g)\n",
        static_cast<unsigned long long>(stats->cycles),
        static_cast<unsigned long long>(stats->overruns), w.percentile_us(0.5),
        w.percentile_us(0.99), w.percentile_us(0.999), w.max_us(),
        stats->compute.percentile_us(0.5), stats->compute.percentile_us(0.99),
        stats->compute.max_us(), sink);
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "balancer_bench_loop: " << e.what() << '\n';
    return 1;
  }
}
