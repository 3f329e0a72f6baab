#pragma once
// What an operator does to a running balancerd over DDS (loopback), with balancer-echo: arm it,
// read a count from its Diagnostics, read its recent events. Every wait is bounded by one
// deadline for the whole test, below ctest's TIMEOUT, so that a hang ends with a message.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "balancer/dds/dds.hpp"
#include "e2e_harness.hpp"

namespace balancer::e2e {

inline std::int64_t realtime_ns() {  // the clock of the bus's kernel receive stamps
  timespec ts;
  clock_gettime(CLOCK_REALTIME, &ts);
  return ts.tv_sec * 1000000000LL + ts.tv_nsec;
}

struct Deadline {
  std::chrono::steady_clock::time_point end;
  explicit Deadline(std::chrono::seconds s) : end(std::chrono::steady_clock::now() + s) {}
  [[nodiscard]] bool passed() const { return std::chrono::steady_clock::now() >= end; }
  /// What is left, at most `cap`.
  [[nodiscard]] std::chrono::seconds left(std::chrono::seconds cap) const {
    const auto l =
        std::chrono::duration_cast<std::chrono::seconds>(end - std::chrono::steady_clock::now());
    return std::clamp(l, std::chrono::seconds(0), cap);
  }
};

// balancer-echo ARGS on the loopback config, its stderr appended to ERR: its exit status.
inline int echo(const std::vector<std::string>& args, const std::string& err, const Deadline& d) {
  std::string cmd = std::string("exec ") + BALANCER_ECHO_EXE + " --cyclone-config " +
                    balancer::dds::kLoopbackConfig;
  for (const std::string& a : args) cmd += " " + a;
  return wait_exit(spawn({"sh", "-c", cmd + " 2>>" + err}, "/dev/null"),
                   d.left(std::chrono::seconds(120)));
}

// An arm, acknowledged by balancerd (balancer-echo's exit 0).
inline bool arm(const std::string& dir, const Deadline& d) {
  return echo({"--send", "arm", "--timeout", "60"}, dir + "/echo.err", d) == 0;
}

// Until the bus shows balancerd driving (200 more non-zero duties): first without a command if
// `arm_first` is false (armed at start), then with an arm, sent again after each 20 s without a
// drive (an emulator's stall may fault the robot in its warm-up, or slow the arm's discovery
// beyond its timeout). Returns the arms sent, -1 if it never drove before the deadline.
inline int arm_until_it_drives(const BusRecorder& bus, const std::string& dir, bool arm_first,
                               const Deadline& d) {
  const std::size_t before = bus.nonzero();
  for (int arms = 0; !d.passed(); ++arms) {
    if (arms > 0 || arm_first) (void)arm(dir, d);
    for (int i = 0; i < 2000 && !d.passed(); ++i) {
      if (bus.nonzero() >= before + 200) return arms + (arm_first ? 1 : 0);
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  }
  return -1;
}

// The samples balancer-echo TOPIC --csv takes in 20 s, or its first `count` (0: all), column by
// column as text, a late subscriber's first being the transient-local ones (the last
// Diagnostics, the last 64 events); empty if none came (discovery may take that long in an
// emulator: ask again).
inline std::vector<std::map<std::string, std::string>> samples(const std::string& topic, int count,
                                                               const std::string& dir,
                                                               const Deadline& d) {
  const std::string csv = dir + "/" + topic + ".csv";
  std::remove(csv.c_str());
  std::vector<std::map<std::string, std::string>> rows;
  std::vector<std::string> args = {topic, "--duration", "20", "--quiet", "--csv", csv};
  if (count > 0) args.insert(args.end(), {"--count", std::to_string(count)});
  if (echo(args, dir + "/echo.err", d) != 0) return rows;
  std::ifstream in(csv);
  std::string header, line;
  if (!std::getline(in, header)) return rows;
  std::vector<std::string> names;
  std::stringstream h(header);
  for (std::string n; std::getline(h, n, ',');) names.push_back(n);
  while (std::getline(in, line)) {
    std::map<std::string, std::string> row;
    std::stringstream values(line);
    std::size_t i = 0;
    // A text column is the last (Event's): the rest of the line, commas and all.
    for (std::string v; i + 1 < names.size() && std::getline(values, v, ','); ++i)
      row[names[i]] = v;
    std::string rest;
    std::getline(values, rest);
    if (i < names.size()) row[names[i]] = rest;
    rows.push_back(row);
  }
  return rows;
}

}  // namespace balancer::e2e
