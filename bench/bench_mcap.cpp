// What an MCAP log costs: McapWriter::write of one state message (its 140 bytes of CDR, as
// Cyclone serializes State_), to a file in /tmp, with the chunks of the recorders (1 MiB). The
// bytes per message include its record and its index entry.
#include <benchmark/benchmark.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "balancer/rt/recording/mcap_writer.hpp"

namespace {

void BM_McapWriteState(benchmark::State& state) {
  const std::string file = "/tmp/balancer-bench-" + std::to_string(getpid()) + ".mcap";
  std::vector<std::uint8_t> cdr(140, 0x5A);
  cdr[0] = 0x00;
  cdr[1] = 0x01;  // plain little-endian CDR
  std::uint64_t n = 0;
  {
    balancer::mcap::McapWriter w(file, "ros2", "bench");
    const auto schema = w.add_schema("balancer/msg/State", "ros2msg", "float64 tilt_rad\n");
    const auto channel = w.add_channel(schema, "/balancer/state", "cdr", {});
    for (auto _ : state) {
      ++n;
      w.write(channel, static_cast<std::uint32_t>(n), n * 1'000'000, n * 1'000'000, cdr);
    }
    w.finish();
  }
  const auto bytes = static_cast<double>(std::filesystem::file_size(file));
  state.counters["bytes_per_message"] = bytes / static_cast<double>(n);
  state.counters["messages_per_s"] =
      benchmark::Counter(static_cast<double>(n), benchmark::Counter::kIsRate);
  std::remove(file.c_str());
}
BENCHMARK(BM_McapWriteState);

}  // namespace

BENCHMARK_MAIN();
