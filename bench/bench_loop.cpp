// balancerd's loop on this host without its devices: the same real-time set-up (enter_realtime)
// and schedule (run_cyclic), and the same ControlLoop cycle with the real drivers on the
// in-memory bus, fed each cycle with what the IMU and both VESCs send for a robot standing
// still, and the AS5047P model behind the SPI interface. Its telemetry ring and log are drained
// by a thread off the loop's CPU, as balancerd's publisher drains them. The loop is brought to
// balancing first (a 50 ms warm-up, not measured), so that every measured cycle runs the
// estimator and the controller; it fails if the loop leaves balancing. Its wake-up latency is
// comparable with cyclictest's: scripts/bench-latency runs both interleaved.
// Usage: balancer_bench_loop CYCLES PRIORITY CPU HISTOGRAM_FILE|- CONFIG [OVERLAY...]
//   HISTOGRAM_FILE: the wake-up and compute times, "wake|compute MICROSECONDS COUNT" per
//   non-empty 1 us bucket (20000: beyond 20 ms), "wake_max_ns N", "compute_max_ns N" and
//   "overruns N" (scripts/bench-latency adds its blocks up).
#include <atomic>
#include <charconv>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <memory>
#include <string_view>
#include <thread>
#include <vector>

#include "balancer/config/config.hpp"
#include "balancer/rt/realtime/cyclic.hpp"
#include "balancer/rt/realtime/realtime_setup.hpp"
#include "still_robot.hpp"

namespace {

using namespace balancer;

long whole_number(std::string_view name, std::string_view text, long lo, long hi) {
  long v = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (ec != std::errc{} || end != text.data() + text.size() || v < lo || v > hi) {
    throw std::runtime_error(std::string(name) + " must be a whole number within " +
                             std::to_string(lo) + ".." + std::to_string(hi) + ", got '" +
                             std::string(text) + "'");
  }
  return v;
}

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
  if (argc < 6) {
    std::cerr << "usage: balancer_bench_loop CYCLES PRIORITY CPU HISTOGRAM_FILE|- CONFIG "
                 "[OVERLAY...]\n";
    return 2;
  }
  try {
    const long cycles = whole_number("CYCLES", argv[1], 1, 100'000'000);
    Config c = load_config(std::vector<std::string>(argv + 5, argv + argc));
    c.rt.priority = static_cast<int>(whole_number("PRIORITY", argv[2], 1, 99));
    c.rt.cpu = static_cast<int>(whole_number("CPU", argv[3], 0, 1023));
    const std::string histogram = argv[4];
    c.rt.estimator_warmup_s = 0.05;  // not measured: the loop balances before the measured run
    // As balancerd: every other thread off the loop's CPU.
    (void)keep_off_cpu(c.rt.cpu);

    auto stats = std::make_unique<CyclicStats>();
    bench::StillRobotLoop robot(c, parse_controller(c.rt.controller), stats.get());
    Telemetry& telemetry = robot.telemetry();
    LogRing& log = robot.log();
    std::uint64_t samples = 0;
    // A jthread: joined (after its stop is asked) also when the set-up below throws.
    std::jthread drain([&](std::stop_token stop) {
      while (!stop.stop_requested()) {
        for (StateSample s; telemetry.state.pop(s);) ++samples;
        for (DiagnosticsSample d; telemetry.diagnostics.pop(d);) {
        }
        for (LogRecord r; log.pop(r);) {
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
      }
    });
    const std::int64_t period_ns = seconds_to_ns(c.control.period_s);
    std::uint64_t balancing_before = 0;
    {
      const RealtimeHold held = enter_realtime(c.rt, "bench-loop", [](const std::string&) {});
      std::atomic<bool> stop{false};
      CyclicStats priming;
      run_cyclic(
          period_ns, seconds_to_ns(0.2), stop, priming, [&](std::int64_t now) { robot.cycle(now); },
          [](std::int64_t, std::int64_t) {});
      if (robot.loop().state() != LoopState::kBalancing) {
        throw std::runtime_error(std::string("the loop did not reach balancing in 0.2 s (") +
                                 to_string(robot.loop().state()) + ")");
      }
      balancing_before = robot.loop().stats().balancing_cycles;
      run_cyclic(
          period_ns, cycles * period_ns, stop, *stats, [&](std::int64_t now) { robot.cycle(now); },
          [&](std::int64_t now, std::int64_t missed) { robot.loop().note_overrun(now, missed); });
      robot.loop().stop(clock_ns(CLOCK_MONOTONIC));
    }
    drain.request_stop();
    drain.join();
    const std::uint64_t balancing = robot.loop().stats().balancing_cycles - balancing_before;
    if (balancing != stats->cycles) {
      throw std::runtime_error("the loop balanced in " + std::to_string(balancing) + " of " +
                               std::to_string(stats->cycles) + " measured cycles (now " +
                               to_string(robot.loop().state()) + ")");
    }
    if (histogram != "-") write_histograms(histogram, *stats);
    const auto& w = stats->wake;
    std::printf(
        "balancer loop  cycles %llu  overruns %llu  wake-up latency us: p50 %.0f  p99 %.0f  p999 "
        "%.0f  max %.1f  | compute us: p50 %.0f p99 %.0f max %.1f  (%s, every cycle balancing, "
        "%llu state samples)\n",
        static_cast<unsigned long long>(stats->cycles),
        static_cast<unsigned long long>(stats->overruns), w.percentile_us(0.5),
        w.percentile_us(0.99), w.percentile_us(0.999), w.max_us(),
        stats->compute.percentile_us(0.5), stats->compute.percentile_us(0.99),
        stats->compute.max_us(), c.rt.controller.c_str(), static_cast<unsigned long long>(samples));
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "balancer_bench_loop: " << e.what() << '\n';
    return 1;
  }
}
