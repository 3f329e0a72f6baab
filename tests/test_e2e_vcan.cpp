// End to end on vcan0 (label "vcan", through scripts/with-vcan): balancer-sim plays the robot,
// the very balancerd binary balances it. candump records the bus independently of our decoders.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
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

TEST(EndToEnd, WeightedSwitchingBalancesTheSimulatedRobotFor20s) {
  const std::string dir = BALANCER_BINARY_DIR "/e2e";
  std::system(("mkdir -p " + dir).c_str());
  const std::string cfg = BALANCER_SOURCE_DIR "/config/paper-robot.yaml";
  const std::string sock = "/tmp/balancer-e2e-" + std::to_string(getpid()) + ".sock";  // not on 9p
  // candump -L: "(time) vcan0 ID#DATA". Only extended IDs 0x00000000-0x000000FF (VESC packet 0,
  // SET_DUTY, to any controller), with a 4 MB socket buffer: candump must not drop what we check.
  const pid_t dump =
      spawn({"candump", "-L", "-r", "4194304", "vcan0,00000000:DFFFFF00"}, dir + "/candump.log");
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
  kill(rt, SIGTERM);
  EXPECT_EQ(wait_exit(rt), 0) << "balancerd must exit 0 on SIGTERM";
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  kill(sim, SIGTERM);
  EXPECT_EQ(wait_exit(sim), 0) << "balancer-sim must exit 0 on SIGTERM";
  kill(dump, SIGINT);
  wait_exit(dump);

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

  // The last duty commands balancerd put on the bus are stops: packet 0 (SET_DUTY) to VESC 1 and
  // 2, IDs 00000001 / 00000002, data 00000000 (read from candump's text, not our decoder).
  std::ifstream log(dir + "/candump.log");
  std::string line, last1, last2;
  std::size_t frames = 0;
  while (std::getline(log, line)) {
    ++frames;
    if (line.find(" vcan0 00000001#") != std::string::npos) last1 = line;
    if (line.find(" vcan0 00000002#") != std::string::npos) last2 = line;
  }
  EXPECT_GT(frames, 36000u);  // both motors' commands, ~1 kHz for >= 18 s
  EXPECT_NE(last1.find("00000001#00000000"), std::string::npos) << last1;
  EXPECT_NE(last2.find("00000002#00000000"), std::string::npos) << last2;
}

}  // namespace
