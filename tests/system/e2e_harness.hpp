#pragma once
// What the end-to-end tests on vcan share: child processes (child_process.hpp), a raw-socket
// record of the bus, and one run of balancer-sim and balancerd (in lockstep, or on the wall clock)
// with its files.
#include <gtest/gtest.h>
#include <linux/can.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <poll.h>
#include <signal.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "support/child_process.hpp"

namespace balancer::e2e {

using namespace std::chrono_literals;

inline const std::string kConfig = BALANCER_SOURCE_DIR "/config/paper-robot.yaml";
inline const std::string kLockstepConfig = BALANCER_SOURCE_DIR "/config/lockstep.yaml";

using balancer::test::read_file;
using balancer::test::spawn;
using balancer::test::still_running;
using balancer::test::wait_exit;

inline nlohmann::json read_json(const std::string& file) {
  std::ifstream in(file);
  return nlohmann::json::parse(in);
}

// A CSV file with a header: column name -> values (numbers; a quoted text column reads as NaN).
inline std::map<std::string, std::vector<double>> read_csv(const std::string& file) {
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

// Every frame on a vcan (vcan0 unless told) with its kernel receive time, in bus order, from a raw
// socket of the test (not the project's code) that a thread drains as frames come, with a queue
// of 16 MB (seconds of traffic) and its own drop count (SO_RXQ_OVFL), so that a complete record
// is checked, not assumed. It may be bound to an interface that is still down. The duty commands to
// VESC 1 and 2 are what most tests look at.
class BusRecorder {
 public:
  explicit BusRecorder(const char* interface = "vcan0") {
    fd_ = socket(PF_CAN, SOCK_RAW, CAN_RAW);
    const int rcvbuf = 16 << 20, one = 1;
    setsockopt(fd_, SOL_SOCKET, SO_RCVBUFFORCE, &rcvbuf, sizeof rcvbuf);
    setsockopt(fd_, SOL_SOCKET, SO_RXQ_OVFL, &one, sizeof one);
    setsockopt(fd_, SOL_SOCKET, SO_TIMESTAMPNS, &one, sizeof one);
    ifreq ifr{};
    std::strncpy(ifr.ifr_name, interface, IFNAMSIZ - 1);
    sockaddr_can addr{};
    addr.can_family = AF_CAN;
    if (fd_ < 0 || ioctl(fd_, SIOCGIFINDEX, &ifr) != 0) return;
    addr.can_ifindex = ifr.ifr_ifindex;
    if (bind(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) return;
    ok_ = true;
    thread_ = std::thread([this] { run(); });
  }
  ~BusRecorder() { (void)stop(); }
  BusRecorder(const BusRecorder&) = delete;
  BusRecorder& operator=(const BusRecorder&) = delete;
  [[nodiscard]] bool ok() const { return ok_; }

  struct Frame {
    std::int64_t t_ns;  ///< kernel receive time (CLOCK_REALTIME)
    can_frame f;
  };
  struct Duty {
    int vesc;
    std::int32_t raw;  ///< duty * 100000, as the frame carries it
  };
  /// A duty command to VESC 1 or 2 (extended id 0x001 / 0x002, 4 bytes).
  static bool is_duty(const can_frame& f) {
    const canid_t id = f.can_id & (CAN_EFF_FLAG | CAN_RTR_FLAG | CAN_ERR_FLAG | CAN_EFF_MASK);
    return (id == (CAN_EFF_FLAG | 1u) || id == (CAN_EFF_FLAG | 2u)) && f.len == 4;
  }
  static std::int32_t raw_duty(const can_frame& f) {
    return static_cast<std::int32_t>((std::uint32_t{f.data[0]} << 24) |
                                     (std::uint32_t{f.data[1]} << 16) |
                                     (std::uint32_t{f.data[2]} << 8) | std::uint32_t{f.data[3]});
  }
  /// Stops recording; the duty commands seen, in bus order.
  std::vector<Duty> stop() {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
    if (fd_ >= 0) close(fd_);
    fd_ = -1;
    std::vector<Duty> d;
    for (const Frame& x : frames_) {
      if (is_duty(x.f)) d.push_back({static_cast<int>(x.f.can_id & CAN_EFF_MASK), raw_duty(x.f)});
    }
    return d;
  }
  /// The period a lockstep SYNC opens (standard id 0x080, 8 bytes, u64 big endian), else -1.
  static std::int64_t sync_of(const can_frame& f) {
    if (f.can_id != 0x080 || f.len != 8) return -1;
    std::uint64_t n = 0;
    for (int i = 0; i < 8; ++i) n = (n << 8) | f.data[i];
    return static_cast<std::int64_t>(n);
  }
  /// Every frame, after stop().
  [[nodiscard]] const std::vector<Frame>& frames() const { return frames_; }
  [[nodiscard]] std::uint32_t dropped() const { return dropped_; }
  /// Non-zero duties seen so far (while recording).
  [[nodiscard]] std::size_t nonzero() const { return nonzero_.load(); }
  /// Duties of zero (stops) seen so far (while recording).
  [[nodiscard]] std::size_t stops() const { return stops_.load(); }
  /// The newest lockstep SYNC period seen so far (while recording), -1 before the first.
  [[nodiscard]] std::int64_t sync_period() const { return sync_.load(); }

 private:
  void run() {
    for (bool last = false; !last;) {
      last = stop_;  // one more drain after stop(): nothing queued is left behind
      pollfd p{fd_, POLLIN, 0};
      if (poll(&p, 1, last ? 0 : 100) != 1) continue;
      can_frame f{};
      char control[CMSG_SPACE(sizeof(std::uint32_t)) + CMSG_SPACE(sizeof(timespec))];
      iovec iov{&f, sizeof f};
      msghdr m{};
      m.msg_iov = &iov;
      m.msg_iovlen = 1;
      for (;;) {
        m.msg_control = control;
        m.msg_controllen = sizeof control;
        if (recvmsg(fd_, &m, MSG_DONTWAIT) != static_cast<ssize_t>(sizeof f)) break;
        std::int64_t t = 0;
        for (cmsghdr* c = CMSG_FIRSTHDR(&m); c != nullptr; c = CMSG_NXTHDR(&m, c)) {
          if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SO_RXQ_OVFL)
            std::memcpy(&dropped_, CMSG_DATA(c), sizeof dropped_);
          if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SO_TIMESTAMPNS) {
            timespec ts;
            std::memcpy(&ts, CMSG_DATA(c), sizeof ts);
            t = ts.tv_sec * 1000000000LL + ts.tv_nsec;
          }
        }
        frames_.push_back({t, f});
        if (is_duty(f)) ++(raw_duty(f) != 0 ? nonzero_ : stops_);
        if (const std::int64_t n = sync_of(f); n >= 0) sync_ = n;
      }
    }
  }
  int fd_ = -1;
  bool ok_ = false;
  std::atomic<bool> stop_{false};
  std::uint32_t dropped_ = 0;
  std::atomic<std::size_t> nonzero_{0}, stops_{0};
  std::atomic<std::int64_t> sync_{-1};
  std::vector<Frame> frames_;
  std::thread thread_;
};
using DutyRecorder = BusRecorder;

// One run's processes and files: in lockstep (balancer-sim --lockstep, balancerd --sim-time), or
// on the wall clock, on vcan0 unless told. Recordings go to /tmp (a tmpfs in the QEMU guest:
// writing megabytes onto the 9p share stalls the emulated CPUs) and are copied to the build tree
// at the end for a look afterwards.
enum class Clock { kLockstep, kWall };

class RobotRun {
 public:
  explicit RobotRun(const std::string& name, Clock clock = Clock::kLockstep,
                    std::string interface = "vcan0")
      : dir_("/tmp/balancer-" + name + "-" + std::to_string(getpid())),
        keep_(BALANCER_BINARY_DIR "/" + name),
        sock_(dir_ + "/encoder.sock"),
        can_(std::move(interface)),
        clock_(clock) {
    std::filesystem::remove_all(dir_);
    std::filesystem::remove_all(keep_);
    std::filesystem::create_directories(dir_);
  }
  ~RobotRun() {
    for (const pid_t p : {rt_, sim_}) {
      if (p > 0 && waitpid(p, nullptr, WNOHANG) == 0) {
        kill(p, SIGKILL);
        waitpid(p, nullptr, 0);
      }
    }
    // What the run left, kept in the build folder for a look after a failure (never throws).
    std::error_code ignored;
    std::filesystem::remove(sock_, ignored);
    std::filesystem::copy(dir_, keep_, std::filesystem::copy_options::recursive, ignored);
    std::filesystem::remove_all(dir_, ignored);
  }
  [[nodiscard]] const std::string& dir() const { return dir_; }

  // balancer-sim at SCHED_FIFO 70 on CPU 0 (it plays hardware; in lockstep it pins itself to
  // that CPU, so that vcan keeps its frames in order). Returns once its encoder socket exists.
  // world_s: the world's duration (0: until SIGTERM).
  bool start_simulator(double world_s, std::uint64_t seed,
                       const std::vector<std::string>& extra = {}) {
    std::vector<std::string> argv = {"chrt",
                                     "-f",
                                     "70",
                                     "taskset",
                                     "-c",
                                     "0",
                                     BALANCER_SIM_EXE,
                                     "--config",
                                     kConfig,
                                     "--can",
                                     can_,
                                     "--spi-socket",
                                     sock_,
                                     "--initial-tilt",
                                     "0.05",
                                     "--seed",
                                     std::to_string(seed),
                                     "--summary-json",
                                     dir_ + "/sim.json",
                                     "--truth-csv",
                                     dir_ + "/truth.csv"};
    if (clock_ == Clock::kLockstep) argv.emplace_back("--lockstep");
    if (world_s > 0.0) argv.insert(argv.end(), {"--duration", std::to_string(world_s)});
    argv.insert(argv.end(), extra.begin(), extra.end());
    sim_ = spawn(argv, "/dev/null");
    for (int i = 0; i < 6000 && access(sock_.c_str(), F_OK) != 0; ++i)
      std::this_thread::sleep_for(100ms);
    return access(sock_.c_str(), F_OK) == 0;
  }
  // balancerd on CPU 1 (its loop by rt.cpu, its SCHED_FIFO publisher by taskset), in simulated
  // time in lockstep. Its abnormal-exit latch is this run's own (latch_file()), so that no test
  // meets another's.
  void start_balancerd(const std::vector<std::string>& args) {
    const std::string overlay = dir_ + "/latch.yaml";
    std::ofstream(overlay) << "rt:\n  latch_file: " << latch_file() << "\n";
    std::vector<std::string> argv = {"taskset", "-c", "1", BALANCERD_EXE, "--config", kConfig};
    if (clock_ == Clock::kLockstep) argv.insert(argv.end(), {"--config", kLockstepConfig});
    argv.insert(argv.end(), {"--config", overlay, "--can", can_, "--spi-socket", sock_,
                             "--stats-json", dir_ + "/rt.json"});
    if (clock_ == Clock::kLockstep) argv.emplace_back("--sim-time");
    argv.insert(argv.end(), args.begin(), args.end());
    rt_ = spawn(argv, "/dev/null");
  }
  int wait_balancerd() { return wait_exit(rt_); }
  int wait_simulator() { return wait_exit(sim_); }
  /// A simulator without --duration runs until told to stop.
  void stop_simulator() {
    kill(sim_, SIGTERM);
    EXPECT_EQ(wait_exit(sim_), 0) << "balancer-sim exits 0 on SIGTERM";
  }
  pid_t balancerd() const { return rt_; }
  [[nodiscard]] std::string latch_file() const { return dir_ + "/abnormal-exit"; }

 private:
  std::string dir_, keep_, sock_, can_;
  Clock clock_;
  pid_t sim_ = -1, rt_ = -1;
};

// The duties of a run, checked cycle by cycle: balancerd sends one command to each motor per
// cycle (left, then right), stops in every state but balancing, and stops both when it exits.
inline void expect_a_command_pair_per_cycle(const std::vector<DutyRecorder::Duty>& d,
                                            std::size_t cycles) {
  ASSERT_EQ(d.size(), 2 * cycles + 2) << "one command to each VESC per cycle, and the exit stops";
  for (std::size_t i = 0; i < d.size(); ++i) {
    ASSERT_EQ(d[i].vesc, i % 2 == 0 ? 1 : 2) << "frame " << i;
  }
  EXPECT_EQ(d[d.size() - 2].raw, 0) << "the exit stop to VESC 1";
  EXPECT_EQ(d[d.size() - 1].raw, 0) << "the exit stop to VESC 2";
}

}  // namespace balancer::e2e
