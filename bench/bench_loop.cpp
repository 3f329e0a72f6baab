// balancerd's loop on this host without its devices: the same real-time set-up (enter_realtime)
// and schedule (run_cyclic), and the same ControlLoop cycle with the real drivers on the
// in-memory bus, fed each cycle with what the IMU and both VESCs send for a robot standing
// still, and the AS5047P model behind the SPI interface. Its telemetry ring and log are drained
// by a thread off the loop's CPU, as balancerd's publisher drains them. Its wake-up latency is
// comparable with cyclictest's: scripts/bench-latency runs both interleaved.
// Usage: balancer_bench_loop CONFIG CYCLES PRIORITY CPU [HISTOGRAM_FILE]
//   HISTOGRAM_FILE: the wake-up and compute times, "wake|compute MICROSECONDS COUNT" per
//   non-empty 1 us bucket, "wake_max_ns N", "compute_max_ns N" and "overruns N"
//   (scripts/bench-latency adds its blocks up).
#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <memory>
#include <thread>

#include "balancer/config/config.hpp"
#include "balancer/rt/cyclic.hpp"
#include "balancer/rt/realtime_setup.hpp"
#include "still_robot.hpp"

namespace {

using namespace balancer;

void write_histogram(std::ofstream& out, const char* name, const LatencyHistogram& h) {
  for (int us = 0; us < LatencyHistogram::kBuckets; ++us) {
    if (const std::uint64_t c = h.bucket(us)) out << name << ' ' << us << ' ' << c << '\n';
  }
  if (const std::uint64_t c = h.overflow())
    out << name << ' ' << LatencyHistogram::kBuckets << ' ' << c << '\n';
  out << name << "_max_ns " << h.max_ns() << '\n';
}

void write_histograms(const std::string& path, const CyclicStats& s) {
  std::ofstream out(path);
  write_histogram(out, "wake", s.wake);
  write_histogram(out, "compute", s.compute);
  out << "overruns " << s.overruns << '\n';
  if (!out) throw std::runtime_error("cannot write " + path);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 5 && argc != 6) {
    std::cerr << "usage: balancer_bench_loop CONFIG CYCLES PRIORITY CPU [HISTOGRAM_FILE]\n";
    return 2;
  }
  try {
    Config c = load_config(argv[1]);
    const long cycles = std::atol(argv[2]);
    c.rt.priority = std::atoi(argv[3]);
    c.rt.cpu = std::atoi(argv[4]);
    if (cycles <= 0) throw std::runtime_error("CYCLES must be a positive number");
    // As balancerd: every other thread off the loop's CPU.
    (void)keep_off_cpu(c.rt.cpu);

    auto stats = std::make_unique<CyclicStats>();
    bench::StillRobotLoop robot(c, parse_controller(c.rt.controller), stats.get());
    Telemetry& telemetry = robot.telemetry();
    LogRing& log = robot.log();

    std::atomic<bool> stop{false};
    std::atomic<bool> draining{true};
    std::uint64_t samples = 0;
    std::thread drain([&] {
      while (draining.load()) {
        for (StateSample s; telemetry.state.pop(s);) ++samples;
        for (DiagnosticsSample d; telemetry.diagnostics.pop(d);) {
        }
        for (LogRecord r; log.pop(r);) {
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
      }
    });
    {
      const RealtimeHold held = enter_realtime(c.rt, "bench-loop", [](const std::string&) {});
      run_cyclic(
          seconds_to_ns(c.control.period_s), seconds_to_ns(cycles * c.control.period_s), stop,
          *stats, [&](std::int64_t now) { robot.cycle(now); },
          [&](std::int64_t now, std::int64_t missed) { robot.loop().note_overrun(now, missed); });
      robot.loop().stop(clock_ns(CLOCK_MONOTONIC));
    }
    draining.store(false);
    drain.join();
    if (argc == 6) write_histograms(argv[5], *stats);
    const auto& w = stats->wake;
    std::printf(
        "balancer loop  cycles %llu  overruns %llu  wake-up latency us: p50 %.0f  p99 %.0f  p999 "
        "%.0f  max %.1f  | compute us: p50 %.0f p99 %.0f max %.1f  (%s, %s, %llu state samples)\n",
        static_cast<unsigned long long>(stats->cycles),
        static_cast<unsigned long long>(stats->overruns), w.percentile_us(0.5),
        w.percentile_us(0.99), w.percentile_us(0.999), w.max_us(),
        stats->compute.percentile_us(0.5), stats->compute.percentile_us(0.99),
        stats->compute.max_us(), c.rt.controller.c_str(), to_string(robot.loop().state()),
        static_cast<unsigned long long>(samples));
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "balancer_bench_loop: " << e.what() << '\n';
    return 1;
  }
}
