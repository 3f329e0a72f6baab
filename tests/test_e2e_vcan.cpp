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

#include <chrono>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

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

TEST(EndToEnd, WeightedSwitchingBalancesTheSimulatedRobotFor20s) {
  const std::string dir = BALANCER_BINARY_DIR "/e2e";
  std::system(("mkdir -p " + dir).c_str());
  const std::string cfg = BALANCER_SOURCE_DIR "/config/paper-robot.yaml";
  const std::string sock = "/tmp/balancer-e2e-" + std::to_string(getpid()) + ".sock";  // not on 9p
  // The simulator on CPU 0, balancerd pinned to CPU 1 by the config (rt.cpu).
  const pid_t sim = spawn({"taskset", "-c", "0", BALANCER_SIM_EXE, "--config", cfg, "--can",
                           "vcan0", "--spi-socket", sock, "--initial-tilt", "0.05",
                           "--summary-json", dir + "/sim.json", "--truth-csv", dir + "/truth.csv"},
                          "/dev/null");
  // balancerd needs the simulator's encoder socket: wait for it (slow to appear in an emulated
  // guest).
  for (int i = 0; i < 300 && access(sock.c_str(), F_OK) != 0; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  ASSERT_EQ(access(sock.c_str(), F_OK), 0) << "balancer-sim did not create " << sock;
  std::this_thread::sleep_for(std::chrono::milliseconds(200));  // and let it open the bus
  const pid_t rt = spawn({BALANCERD_EXE, "--config", cfg, "--can", "vcan0", "--spi-socket", sock,
                          "--controller", "weighted", "--stats-json", dir + "/rt.json"},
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
  EXPECT_FALSE(s["fell"].get<bool>()) << s.dump(2);         // the model's own truth
  EXPECT_GT(s["released_at_s"].get<double>(), 0.0);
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

}  // namespace
