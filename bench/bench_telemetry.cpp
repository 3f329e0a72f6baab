// What telemetry costs the RT thread at 1 kHz. One run on the run_cyclic schedule (1 ms,
// SCHED_FIFO if permitted) alternates blocks of 250 cycles between three variants of the cycle,
// so that the drift of a shared machine hits all three alike:
//   no telemetry: estimation + control (weighted switching) only;
//   ring only:    the same plus the loop's telemetry work, a StateSample into a Telemetry ring
//                 every cycle and a DiagnosticsSample every 100th, into rings nobody drains;
//   ring + DDS:   the same into the rings that balancerd's TelemetryPublisher thread drains into
//                 Cyclone DDS on loopback, read by a subscriber thread in this process.
// The publisher thread lives through the whole run (idle when its rings are empty), started
// before the cycle thread is pinned, as in balancerd. Each cycle is timed in ns, so the cache
// cost of the publisher between cycles counts. Target: ring + DDS <= 1 us above no telemetry.
// Usage: balancer_bench_telemetry CONFIG CYCLES   (scripts/bench-telemetry)
#include <spdlog/sinks/null_sink.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>
#include <thread>
#include <vector>

#include "balancer/config/config.hpp"
#include "balancer/control/control_input.hpp"
#include "balancer/control/controllers.hpp"
#include "balancer/rt/realtime/cyclic.hpp"
#include "balancer/rt/realtime/realtime_setup.hpp"
#include "balancer/rt/telemetry/telemetry_publisher.hpp"

namespace {

constexpr int kBlock = 250;
constexpr std::array<const char*, 3> kNames = {"no telemetry", "ring only", "ring + DDS"};

double percentile(std::vector<std::int64_t>& v, double p) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : static_cast<double>(v[static_cast<std::size_t>(p * (v.size() - 1))]);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 3) {
    std::cerr << "usage: balancer_bench_telemetry CONFIG CYCLES\n";
    return 2;
  }
  try {
    balancer::Config c = balancer::load_config(argv[1]);
    const long cycles = std::atol(argv[2]);
    if (cycles < 3 * kBlock) throw std::invalid_argument("CYCLES must be at least 750");
    auto log =
        std::make_shared<spdlog::logger>("bench", std::make_shared<spdlog::sinks::null_sink_mt>());
    auto published = std::make_unique<balancer::Telemetry>();
    auto undrained = std::make_unique<balancer::Telemetry>();
    balancer::TelemetryConfig tc = c.telemetry;
    tc.domain_id = static_cast<int>(100 + getpid() % 100);
    tc.cyclone_config = balancer::dds::kLoopbackConfig;
    balancer::TelemetryPublisher publisher(*published, tc, *log);
    balancer::dds::Participant peer(tc.domain_id);
    std::atomic<bool> reading{true};
    std::atomic<std::uint64_t> received{0};
    std::thread reader([&] {
      balancer::dds::Reader<balancer_msg_dds__State_> r(peer, &balancer_msg_dds__State__desc,
                                                        balancer::dds::kStateTopic,
                                                        balancer::dds::kStateQos);
      balancer_msg_dds__State_ buf[64];
      while (reading) {
        received += r.take(std::span(buf));
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
      }
    });
    std::this_thread::sleep_for(std::chrono::seconds(1));  // discovery
    balancer::RealtimeHold held;
    try {
      held = balancer::enter_realtime(c.rt, "bench-telemetry", [](const std::string&) {});
    } catch (const std::exception& e) {
      std::cerr << "balancer_bench_telemetry: no real-time set-up (" << e.what()
                << "); timing as an ordinary process\n";
    }
    balancer::StateEstimator estimator(c.estimation);
    auto controller =
        balancer::make_controller(balancer::ControllerKind::kWeighted, c.robot, c.control);
    std::array<std::vector<std::int64_t>, 3> ns;
    for (auto& v : ns) v.reserve(static_cast<std::size_t>(cycles));
    auto stats = std::make_unique<balancer::CyclicStats>();
    std::atomic<bool> stop{false};
    std::uint64_t k = 0;
    double sink = 0.0;
    balancer::run_cyclic(
        static_cast<std::int64_t>(c.control.period_s * 1e9),
        static_cast<std::int64_t>(cycles * c.control.period_s * 1e9), stop, *stats,
        [&](std::int64_t mono) {
          const auto mode = static_cast<std::size_t>(k / kBlock % 3);
          const std::int64_t start = balancer::clock_ns(CLOCK_MONOTONIC);
          balancer::Measurements m;
          m.accel_x_mps2 = 0.2 * std::sin(0.01 * k);
          m.accel_z_mps2 = 9.8;
          m.gyro_rad_s = 0.1 * std::cos(0.01 * k);
          m.motor_angle_rad = 0.5 * std::sin(0.2 * k);
          const balancer::EstimatedState e = estimator.update(m, true);
          const balancer::ControlOutput out = controller->step(balancer::control_input(e));
          sink += out.voltage_V;
          if (mode > 0) {
            balancer::Telemetry& t = mode == 1 ? *undrained : *published;
            // What ControlLoop::publish fills.
            balancer::StateSample s = balancer::state_sample(e, m.motor_angle_rad, out);
            s.stamp_ns = mono;
            s.sequence = k;
            s.duty_left = out.voltage_V / 12.0;
            s.duty_right = -s.duty_left;
            t.state.push(s);
            if (k % 100 == 0) {
              balancer::DiagnosticsSample g;
              g.stamp_ns = mono;
              g.cycles = k;
              t.diagnostics.push(g);
            }
          }
          ++k;
          auto& v = ns[mode];
          if (v.size() < v.capacity()) v.push_back(balancer::clock_ns(CLOCK_MONOTONIC) - start);
        },
        [](std::int64_t, std::int64_t) {});
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    publisher.stop();
    reading = false;
    reader.join();
    const double base = percentile(ns[0], 0.5);
    std::printf("blocks of %d cycles alternating, %llu cycles, %llu overruns (sink %.3g)\n", kBlock,
                static_cast<unsigned long long>(stats->cycles),
                static_cast<unsigned long long>(stats->overruns), sink);
    for (std::size_t i = 0; i < 3; ++i) {
      const double p50 = percentile(ns[i], 0.5);
      std::printf("%-13s %6zu cycles  cycle ns: p50 %6.0f  p90 %6.0f  p99 %6.0f   p50 %+5.0f ns\n",
                  kNames[i], ns[i].size(), p50, percentile(ns[i], 0.9), percentile(ns[i], 0.99),
                  p50 - base);
    }
    const balancer::PublisherCounters pc = publisher.counters();
    std::printf("DDS: published %llu state samples, ring dropped %llu, subscriber received %llu\n",
                static_cast<unsigned long long>(pc.state_written),
                static_cast<unsigned long long>(pc.state_dropped),
                static_cast<unsigned long long>(received.load()));
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "balancer_bench_telemetry: " << e.what() << '\n';
    return 1;
  }
}
