// End to end on vcan0 (label "vcan", through scripts/with-vcan): balancer-sim plays the robot,
// the very balancerd binary balances it. A plain CAN_RAW socket of the test (not the project's
// code) checks the last frames on the bus.
#include <gtest/gtest.h>
#include <linux/can.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <signal.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstring>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "balancer/dds/dds.hpp"

namespace {

pid_t spawn(const std::vector<std::string>& argv, const std::string& stdout_file) {
  const pid_t pid = fork();
  if (pid == 0) {
    std::vector<char*> args;
    for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    if (!stdout_file.empty()) {
      if (!freopen(stdout_file.c_str(), "w", stdout)) _exit(126);
    }
    execvp(args[0], args.data());
    _exit(127);
  }
  return pid;
}

int wait_exit(pid_t pid) {
  int status = 0;
  waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

nlohmann::json read_json(const std::string& file) {
  std::ifstream in(file);
  return nlohmann::json::parse(in);
}

// A raw socket on vcan0 that receives the duty commands to VESC 1 and 2 (IDs 0x00000001/2).
int open_command_listener() {
  const int fd = socket(PF_CAN, SOCK_RAW, CAN_RAW);
  if (fd < 0) return -1;
  const can_filter filters[2] = {{CAN_EFF_FLAG | 0x1u, CAN_EFF_FLAG | CAN_RTR_FLAG | CAN_EFF_MASK},
                                 {CAN_EFF_FLAG | 0x2u, CAN_EFF_FLAG | CAN_RTR_FLAG | CAN_EFF_MASK}};
  setsockopt(fd, SOL_CAN_RAW, CAN_RAW_FILTER, filters, sizeof filters);
  const int rcvbuf = 4 << 20;
  setsockopt(fd, SOL_SOCKET, SO_RCVBUFFORCE, &rcvbuf, sizeof rcvbuf);
  ifreq ifr{};
  std::strcpy(ifr.ifr_name, "vcan0");
  sockaddr_can addr{};
  addr.can_family = AF_CAN;
  if (ioctl(fd, SIOCGIFINDEX, &ifr) != 0) return -1;
  addr.can_ifindex = ifr.ifr_ifindex;
  if (bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) return -1;
  return fd;
}

// A CSV file with a header: column name -> values (numbers; a quoted text column reads as NaN).
std::map<std::string, std::vector<double>> read_csv(const std::string& file) {
  std::ifstream in(file);
  std::string line;
  std::vector<std::string> names;
  std::map<std::string, std::vector<double>> cols;
  if (!std::getline(in, line)) return cols;
  std::stringstream header(line);
  for (std::string n; std::getline(header, n, ',');) names.push_back(n);
  while (std::getline(in, line)) {
    std::stringstream row(line);
    std::size_t i = 0;
    for (std::string v; i < names.size() && std::getline(row, v, ','); ++i) {
      char* end = nullptr;
      const double x = std::strtod(v.c_str(), &end);
      cols[names[i]].push_back(end != v.c_str() ? x : std::nan(""));
    }
  }
  return cols;
}

// The duty commands to VESC 1 and 2, (VESC id, duty) in bus order, from a raw listener that a
// thread drains as they come: left alone for seconds, its queue would fill and keep the oldest.
class DutyRecorder {
 public:
  DutyRecorder() : fd_(open_command_listener()) {
    if (fd_ >= 0) thread_ = std::thread([this] { run(); });
  }
  ~DutyRecorder() { (void)stop(); }
  [[nodiscard]] bool ok() const { return fd_ >= 0; }
  std::vector<std::pair<int, double>> stop() {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
    if (fd_ >= 0) close(fd_);
    fd_ = -1;
    return duties_;
  }

 private:
  void run() {
    can_frame f{};
    while (!stop_) {
      while (recv(fd_, &f, sizeof f, MSG_DONTWAIT) == static_cast<ssize_t>(sizeof f)) {
        if (f.len != 4) continue;
        const auto raw = static_cast<std::int32_t>(
            (std::uint32_t{f.data[0]} << 24) | (std::uint32_t{f.data[1]} << 16) |
            (std::uint32_t{f.data[2]} << 8) | std::uint32_t{f.data[3]});
        duties_.emplace_back(static_cast<int>(f.can_id & CAN_EFF_MASK), raw / 100000.0);
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
  }
  int fd_;
  std::atomic<bool> stop_{false};
  std::vector<std::pair<int, double>> duties_;
  std::thread thread_;
};

// balancer-sim on CPU 0 at SCHED_FIFO 70, with its summary and truth log in `dir` and its
// encoder socket at `sock` (under /tmp: a Unix socket cannot live on the guest's 9p share). It
// plays hardware, which does not wait for other processes: at SCHED_OTHER the recorders beside it
// stalled it for up to 1.4 s in the emulated guest, and the robot fell. Returns once the socket
// is there and the simulator has had time to open the bus (slow in an emulated guest); -1 if not.
pid_t start_simulator(const std::string& cfg, const std::string& dir, const std::string& sock) {
  const pid_t sim = spawn({"chrt", "-f", "70", "taskset", "-c", "0", BALANCER_SIM_EXE, "--config",
                           cfg, "--can", "vcan0", "--spi-socket", sock, "--initial-tilt", "0.05",
                           "--summary-json", dir + "/sim.json", "--truth-csv", dir + "/truth.csv"},
                          "/dev/null");
  for (int i = 0; i < 300 && access(sock.c_str(), F_OK) != 0; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  if (access(sock.c_str(), F_OK) != 0) {
    kill(sim, SIGKILL);
    wait_exit(sim);
    return -1;
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  return sim;
}

TEST(EndToEnd, WeightedSwitchingBalancesTheSimulatedRobotFor20s) {
  const std::string dir = BALANCER_BINARY_DIR "/e2e";
  std::system(("mkdir -p " + dir).c_str());
  const std::string cfg = BALANCER_SOURCE_DIR "/config/paper-robot.yaml";
  const std::string sock = "/tmp/balancer-e2e-" + std::to_string(getpid()) + ".sock";
  // The simulator on CPU 0, all of balancerd on CPU 1 (its telemetry thread is SCHED_FIFO too).
  const pid_t sim = start_simulator(cfg, dir, sock);
  ASSERT_GT(sim, 0) << "balancer-sim did not create " << sock;
  const pid_t rt =
      spawn({"taskset", "-c", "1", BALANCERD_EXE, "--config", cfg, "--can", "vcan0", "--spi-socket",
             sock, "--controller", "weighted", "--stats-json", dir + "/rt.json"},
            "/dev/null");
  std::this_thread::sleep_for(std::chrono::seconds(23));  // ~2 s to arm and warm up, then 20 s up
  const int listener = open_command_listener();
  ASSERT_GE(listener, 0);
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  kill(rt, SIGTERM);
  EXPECT_EQ(wait_exit(rt), 0) << "balancerd must exit 0 on SIGTERM";
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  kill(sim, SIGTERM);
  EXPECT_EQ(wait_exit(sim), 0) << "balancer-sim must exit 0 on SIGTERM";

  const auto r = read_json(dir + "/rt.json");
  const auto s = read_json(dir + "/sim.json");
  // The guest is software-emulated: late cycles happen; the rate must still be about 1 kHz.
  EXPECT_GT(r["rate_hz"].get<double>(), 900.0) << r.dump(2);
  EXPECT_LT(r["rate_hz"].get<double>(), 1010.0);
  EXPECT_EQ(r["state"], "balancing") << r.dump(2);
  EXPECT_FALSE(r["fell"].get<bool>());
  EXPECT_GT(r["balancing_cycles"].get<double>(), 18000.0);  // >= 18 s of control at ~1 kHz
  // The loop reads its bus every cycle: its socket queue never overflowed (what queued up while
  // balancerd started is discarded before the first cycle and counted apart).
  EXPECT_EQ(r["can"]["kernel_drops"], 0) << r["can"].dump();
  EXPECT_GT(r["can"]["discarded_at_start"].get<double>(), 0.0);
  EXPECT_FALSE(s["fell"].get<bool>()) << s.dump(2);  // the model's own truth
  EXPECT_GT(s["released_at_s"].get<double>(), 0.0);
  EXPECT_LT(s["max_lag_s"].get<double>(), 0.1) << "the simulator did not keep real time";
  EXPECT_LT(s["world_paused_s"].get<double>(), 0.1) << "the simulated world stood still";
  EXPECT_LT(std::abs(s["final_tilt_rad"].get<double>()), 0.3);
  EXPECT_TRUE(s["motors_released_at_end"].get<bool>());
  EXPECT_GT(s["vesc_commands"][0].get<double>(), 18000.0);  // ~1 kHz to each VESC for >= 18 s
  EXPECT_GT(s["vesc_commands"][1].get<double>(), 18000.0);

  // The last duty command balancerd put on the bus for each VESC is a stop: SET_DUTY (packet 0)
  // with data 00 00 00 00, read as raw bytes.
  can_frame f{};
  can_frame last[2]{};
  int frames = 0;
  while (recv(listener, &f, sizeof f, MSG_DONTWAIT) == static_cast<ssize_t>(sizeof f)) {
    ++frames;
    last[(f.can_id & CAN_EFF_MASK) == 1 ? 0 : 1] = f;
  }
  close(listener);
  ASSERT_GT(frames, 2) << "the commands before the stop were seen too";
  for (const can_frame& l : last) {
    ASSERT_EQ(l.len, 4) << std::hex << l.can_id;
    EXPECT_EQ(l.data[0] | l.data[1] | l.data[2] | l.data[3], 0)
        << "the last command to " << std::hex << l.can_id << " is not zero duty";
  }
}

// Telemetry through DDS while the robot balances: balancer-echo records 10 s of 1 kHz state,
// commands switch the controller live, a malformed one is rejected with an event, and an e-stop
// stops the motors on the bus. PID then LQR: this test is about the telemetry, and the weighted
// switching controller (tested above) sways on this model (docs/results.md); it fell here once
// in 11 runs under the emulator's timing, before any command.
TEST(EndToEnd, DdsTelemetryAndCommandsOnTheBalancingRobot) {
  namespace dds = balancer::dds;
  // Recordings in /tmp (a tmpfs in the QEMU guest: writing megabytes onto the 9p share stalls the
  // emulated CPUs), copied to build/e2e-dds at the end for a look afterwards.
  const std::string dir = "/tmp/balancer-e2e-dds-" + std::to_string(getpid());
  const std::string keep = BALANCER_BINARY_DIR "/e2e-dds";
  std::system(("rm -rf " + dir + " " + keep + " && mkdir -p " + dir).c_str());
  const std::string cfg = BALANCER_SOURCE_DIR "/config/paper-robot.yaml";
  const std::string echo = BALANCER_ECHO_EXE;
  const std::string dds_cfg = dds::kLoopbackConfig;
  const std::string sock = "/tmp/balancer-e2e-dds-" + std::to_string(getpid()) + ".sock";
  const pid_t sim = start_simulator(cfg, dir, sock);
  ASSERT_GT(sim, 0) << "balancer-sim did not create " << sock;
  // All of balancerd on CPU 1: its loop (rt.cpu), its SCHED_FIFO publisher and Cyclone's threads
  // (taskset), so that neither preempts the simulator on CPU 0. The state recorder shares CPU 1
  // (a 1 kHz recorder beside the simulator made the emulated machine stall it, sometimes for a
  // second); the event recorder and the short-lived command senders, whose DDS start-up is a
  // burst of work, run on CPU 0 so that they cannot starve the state recorder.
  const pid_t rt =
      spawn({"taskset", "-c", "1", BALANCERD_EXE, "--config", cfg, "--can", "vcan0", "--spi-socket",
             sock, "--controller", "pid", "--commands", "--stats-json", dir + "/rt.json"},
            "/dev/null");
  const pid_t events = spawn({"taskset", "-c", "0", echo, "events", "--duration", "30", "--csv",
                              dir + "/events.csv", "--quiet", "--cyclone-config", dds_cfg},
                             "/dev/null");
  std::this_thread::sleep_for(std::chrono::seconds(3));  // armed, warmed up, balancing
  const pid_t state = spawn({"taskset", "-c", "1", echo, "state", "--duration", "10", "--csv",
                             dir + "/state.csv", "--stats", "--quiet", "--cyclone-config", dds_cfg},
                            dir + "/echo-stats.json");
  std::this_thread::sleep_for(std::chrono::seconds(4));
  EXPECT_EQ(wait_exit(spawn({"taskset", "-c", "0", echo, "--send", "controller=lqr",
                             "--cyclone-config", dds_cfg},
                            "")),
            0);
  std::this_thread::sleep_for(std::chrono::seconds(2));
  {  // A command no CLI would send: unknown command number, written by the test's own writer.
    dds::use_config_file(dds_cfg);
    dds::Participant p(0);
    dds::Writer<balancer_msg_dds__Command_> w(p, &balancer_msg_dds__Command__desc,
                                              dds::kCommandTopic, dds::kCommandQos);
    ASSERT_TRUE(w.wait_for_match(std::chrono::seconds(5)));
    balancer_msg_dds__Command_ bad{};
    bad.sequence_number = 777001;
    bad.command = 9;
    ASSERT_TRUE(w.write(bad));
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
  }
  EXPECT_EQ(wait_exit(state), 0);
  DutyRecorder recorder;
  ASSERT_TRUE(recorder.ok());
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  EXPECT_EQ(wait_exit(spawn(
                {"taskset", "-c", "0", echo, "--send", "estop", "--cyclone-config", dds_cfg}, "")),
            0);
  std::this_thread::sleep_for(std::chrono::seconds(1));
  const auto duties = recorder.stop();
  kill(rt, SIGTERM);
  EXPECT_EQ(wait_exit(rt), 0);
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  kill(events, SIGTERM);
  EXPECT_EQ(wait_exit(events), 0);
  kill(sim, SIGTERM);
  EXPECT_EQ(wait_exit(sim), 0);

  std::system(("cp -r " + dir + " " + keep).c_str());
  const auto r = read_json(dir + "/rt.json");
  const auto sim_summary = read_json(dir + "/sim.json");
  // The simulator's log stamps each step with when it ran, so the comparison below holds even
  // when the emulated machine made it late (it then played the robot late for balancerd too;
  // beyond its 10 ms catch-up the world stood still).
  std::cerr << "simulator: max lag " << sim_summary["max_lag_s"] << " s, late cycles "
            << sim_summary["late_cycles"] << ", world paused " << sim_summary["world_paused_s"]
            << " s in " << sim_summary["pauses"] << " pauses\n";
  EXPECT_EQ(r["state"], "estop") << r.dump(2);
  EXPECT_EQ(r["controller"], "lqr");
  EXPECT_FALSE(r["fell"].get<bool>());
  EXPECT_EQ(r["telemetry"]["commands_rejected"], 1) << r.dump(2);

  // >= 99.9 % of the 1 kHz state samples arrived, counted from their sequence numbers.
  const auto stats = read_json(dir + "/echo-stats.json");
  const double expected = stats["expected"].get<double>();
  EXPECT_GT(expected, 9000.0) << stats.dump();  // 10 s at ~1 kHz
  EXPECT_LE(stats["lost"].get<double>(), 0.001 * expected) << stats.dump();
  std::cerr << "state over DDS: " << stats.dump() << '\n';

  // The recording is the robot's: against the simulator's own log at the same instant. The tilt
  // rate (gyro-based, hardly filtered) must follow the simulator's closely; the tilt estimate is
  // noisier than the truth under the 30 Hz gear chatter, so it gets the estimator's accuracy bound.
  auto st = read_csv(dir + "/state.csv");
  auto truth = read_csv(dir + "/truth.csv");
  ASSERT_GT(st["stamp_ns"].size(), 9000u);
  ASSERT_GT(truth["mono_ns"].size(), 1000u);
  std::vector<double> est_tilt, true_tilt, est_rate, true_rate;
  std::size_t j = 0, lqr_from = 0, pid = 0;
  const auto& tm = truth["mono_ns"];
  for (std::size_t i = 0; i < st["stamp_ns"].size(); ++i) {
    const double t = st["stamp_ns"][i];
    while (j + 1 < tm.size() && tm[j + 1] <= t) ++j;
    // Balancing, within the simulator's log. Its last row at or before t is the state the robot
    // showed at t, however long ago it was written: a simulator the emulated machine stalls
    // (for longer than the IMU timeout the loop faults, and those samples are out anyway)
    // holds the world still, it does not move it unlogged.
    if (st["loop_state"][i] != 2 || t < tm.front() || t > tm.back()) continue;
    est_tilt.push_back(st["tilt_rad"][i]);
    true_tilt.push_back(truth["tilt_rad"][j]);
    est_rate.push_back(st["tilt_rate_rad_s"][i]);
    true_rate.push_back(truth["tilt_rate_rad_s"][j]);
    if (st["controller"][i] == 1) ++pid;
    if (st["controller"][i] == 0 && lqr_from == 0) lqr_from = i;
  }
  ASSERT_GT(est_tilt.size(), 0.9 * expected);
  const auto rms_diff = [](const std::vector<double>& a, const std::vector<double>& b) {
    double s = 0.0;
    for (std::size_t i = 0; i < a.size(); ++i) s += (a[i] - b[i]) * (a[i] - b[i]);
    return std::sqrt(s / static_cast<double>(a.size()));
  };
  const auto correlation = [](const std::vector<double>& a, const std::vector<double>& b) {
    const double n = static_cast<double>(a.size());
    double ma = 0.0, mb = 0.0;
    for (std::size_t i = 0; i < a.size(); ++i) ma += a[i] / n, mb += b[i] / n;
    double ab = 0.0, aa = 0.0, bb = 0.0;
    for (std::size_t i = 0; i < a.size(); ++i) {
      ab += (a[i] - ma) * (b[i] - mb);
      aa += (a[i] - ma) * (a[i] - ma);
      bb += (b[i] - mb) * (b[i] - mb);
    }
    return ab / std::sqrt(aa * bb);
  };
  const double rate_corr = correlation(est_rate, true_rate);
  const double tilt_err = rms_diff(est_tilt, true_tilt);
  std::cerr << "over " << est_tilt.size() << " samples: tilt rate correlation " << rate_corr
            << ", RMS difference " << rms_diff(est_rate, true_rate)
            << " rad/s; tilt RMS difference " << tilt_err << " rad\n";
  EXPECT_GT(rate_corr, 0.95);
  EXPECT_LT(tilt_err, 0.05);
  // The controller switch is in the recording: pid first, lqr from the switch to the end.
  EXPECT_GT(pid, 1000u);
  ASSERT_GT(lqr_from, 0u);
  for (std::size_t i = lqr_from; i < st["controller"].size(); ++i) {
    ASSERT_EQ(st["controller"][i], 0) << "row " << i;
  }

  // Events: the switch, the rejection (with the test's sequence number) and the e-stop.
  auto ev = read_csv(dir + "/events.csv");
  bool selected = false, rejected = false, estop = false, started = false;
  for (std::size_t i = 0; i < ev["kind"].size(); ++i) {
    const auto kind = static_cast<int>(ev["kind"][i]);
    started |= kind == 10;
    selected |= kind == 15 && ev["value"][i] == 0;
    rejected |= kind == 16 && ev["value"][i] == 777001;
    estop |= kind == 14;
  }
  EXPECT_TRUE(selected);
  EXPECT_TRUE(rejected);
  EXPECT_TRUE(estop);

  // E-stop on the bus: from some frame on, every duty command to both VESCs is zero, and the
  // loop kept sending them (about 1 kHz each) for the second that followed.
  ASSERT_GT(duties.size(), 100u);
  std::size_t last_nonzero = 0;
  for (std::size_t i = 0; i < duties.size(); ++i) {
    if (duties[i].second != 0.0) last_nonzero = i + 1;
  }
  EXPECT_GT(last_nonzero, 0u) << "the robot was driven before the e-stop";
  EXPECT_GT(duties.size() - last_nonzero, 1000u) << "zero duty after the e-stop";
}

}  // namespace
