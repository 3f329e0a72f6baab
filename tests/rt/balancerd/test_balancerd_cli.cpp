// balancerd --check-config as an operator runs it: the shipped robot file passes, a file with
// mistakes fails with one line per mistake naming its key, and no device is touched.
#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

namespace {

struct Output {
  int status;
  std::string out;
  std::string err;
};

Output run(const std::string& args) {
  // One file per test: ctest runs this file's tests in parallel processes.
  const std::string err_file = ::testing::TempDir() + "balancerd-cli-" +
                               ::testing::UnitTest::GetInstance()->current_test_info()->name() +
                               ".err";
  const std::string cmd = std::string(BALANCERD_EXE) + " " + args + " 2>" + err_file;
  FILE* pipe = popen(cmd.c_str(), "r");
  if (pipe == nullptr) return {-1, "", "popen failed"};
  std::string out;
  std::array<char, 4096> buf{};
  while (std::fgets(buf.data(), buf.size(), pipe) != nullptr) out += buf.data();
  const int rc = pclose(pipe);
  std::stringstream err;
  err << std::ifstream(err_file).rdbuf();
  return {WIFEXITED(rc) ? WEXITSTATUS(rc) : -1, out, err.str()};
}

std::string robot_text() {
  std::stringstream s;
  s << std::ifstream(BALANCER_CONFIG_DIR "/paper-robot.yaml").rdbuf();
  return s.str();
}

std::string replaced(std::string text, const std::string& from, const std::string& to) {
  const auto at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  return at == std::string::npos ? text : text.replace(at, from.size(), to);
}

// Beside the shipped file, so that its relative Cyclone path still resolves.
std::string write_beside_shipped(const std::string& name, const std::string& text) {
  const std::string path = ::testing::TempDir() + name;
  std::string t = replaced(text, "cyclone_config: ../dds_idl/",
                           "cyclone_config: " BALANCER_SOURCE_DIR "/dds_idl/");
  std::ofstream(path) << t;
  return path;
}

TEST(BalancerdCli, TheShippedRobotFileChecksOk) {
  const Output o = run("--check-config " BALANCER_CONFIG_DIR "/paper-robot.yaml");
  EXPECT_EQ(o.status, 0) << o.err;
  EXPECT_EQ(o.out, BALANCER_CONFIG_DIR "/paper-robot.yaml: ok\n");
  EXPECT_EQ(o.err, "");
}

TEST(BalancerdCli, EachMistakeIsOneLineNamingItsKeyAndNoDeviceIsOpened) {
  std::string t = robot_text();
  t = replaced(t, "can_interface: can0", "can_interface: nocan9");  // exists nowhere: not opened
  t = replaced(t, "spidev_device: /dev/spidev0.0", "spidev_device: /dev/nospi9.9");
  const std::string good = write_beside_shipped("check-good.yaml", t);
  const Output ok = run("--check-config " + good);
  EXPECT_EQ(ok.status, 0) << ok.err;

  t = replaced(t, "fall_tilt_rad: 0.8", "fall_tilt_rad: 1e300");
  t = replaced(t, "timeout_s: 0.004", "timeout_s: .nan");
  t = replaced(t, "gear_ratio: 18", "gear_ration: 18");
  const std::string bad = write_beside_shipped("check-bad.yaml", t);
  const Output o = run("--check-config " + bad);
  EXPECT_EQ(o.status, 1);
  EXPECT_EQ(o.out, "");
  const std::string p = bad + ": ";
  EXPECT_EQ(o.err, p + "robot.gear_ratio: missing\n" + p +
                       "robot.gear_ration: unknown key (misspelt, or not used by this version)\n" +
                       p + "devices.imu.timeout_s: must be a finite number, got '.nan'\n" + p +
                       "rt.fall_tilt_rad: must be within 0.05..1.5, got 1e+300\n");
}

// With DDS Security, the check reads the enclave too: a robot whose identity lacks a file is told
// so before it is started.
TEST(BalancerdCli, AnEnclaveThatLacksAFileFailsTheCheck) {
  const std::string keys = ::testing::TempDir() + "check-keys";
  std::filesystem::remove_all(keys);
  ASSERT_EQ(std::system((BALANCER_SOURCE_DIR "/scripts/make-keystore " + keys +
                         " balancerd:daemon >/dev/null")
                            .c_str()),
            0);
  const std::string enclave = keys + "/enclaves/balancerd";
  std::string t = replaced(robot_text(), "security: plain", "security: dds");
  t = replaced(t, "enclave: \"\"", "enclave: " + enclave);
  const std::string file = write_beside_shipped("check-secured.yaml", t);
  const Output ok = run("--check-config " + file);
  EXPECT_EQ(ok.status, 0) << ok.err;
  std::remove((enclave + "/key.pem").c_str());
  const Output o = run("--check-config " + file);
  EXPECT_EQ(o.status, 1);
  EXPECT_EQ(o.err, file + ": DDS Security: the enclave " + enclave + " has no key.pem\n");
}

TEST(BalancerdCli, AFileThatIsNotThereIsNamed) {
  const Output o = run("--check-config /nonexistent/robot.yaml");
  EXPECT_EQ(o.status, 1);
  EXPECT_EQ(o.err, "/nonexistent/robot.yaml: cannot open the configuration file\n");
}

// The daemon itself, given a file with mistakes: EX_CONFIG (78), which the unit does not restart
// on (RestartPreventExitStatus=78), and every mistake on its own line of the log.
TEST(BalancerdCli, TheDaemonExitsWithExConfigOnAMistakeNamingTheKey) {
  std::string t = replaced(robot_text(), "gear_ratio: 18", "gear_ration: 18");
  t = replaced(t, "  priority: 80 ", "  priority: 200 ");
  const std::string bad = write_beside_shipped("daemon-bad.yaml", t);
  const Output o = run("--config " + bad);
  EXPECT_EQ(o.status, 78);
  EXPECT_EQ(o.out, "");
  EXPECT_NE(o.err.find(bad + ": robot.gear_ratio: missing\n"), std::string::npos) << o.err;
  EXPECT_NE(o.err.find(bad + ": rt.priority: must be within 1..99, got 200\n"), std::string::npos)
      << o.err;
}

// /etc/balancer/robot.yaml as the package installs it (packaging/CMakeLists.txt makes it): the
// paper robot, line for line, but for a header and four lines: DDS from the cyclonedds.xml
// installed beside it, commands on, a service that comes up disarmed, and the latch where a power
// cut leaves it. And it checks ok.
TEST(BalancerdCli, TheInstalledRobotFileIsThePaperRobotComingUpDisarmed) {
  const std::string installed = BALANCER_ETC_DIR "/robot.yaml";
  const Output o = run("--check-config " + installed);
  EXPECT_EQ(o.status, 0) << o.err;
  EXPECT_TRUE(std::filesystem::exists(BALANCER_ETC_DIR "/cyclonedds.xml"));

  const auto lines = [](const std::string& text) {
    std::vector<std::string> v;
    std::istringstream in(text);
    for (std::string l; std::getline(in, l);) v.push_back(l);
    return v;
  };
  std::stringstream text;
  text << std::ifstream(installed).rdbuf();
  const std::vector<std::string> paper = lines(robot_text());
  const std::vector<std::string> etc = lines(text.str());
  ASSERT_GE(etc.size(), paper.size() + 3) << "a header of at least 3 lines";
  const std::size_t header = etc.size() - paper.size();
  EXPECT_EQ(etc[0].rfind("# /etc/balancer/robot.yaml", 0), 0U) << etc[0];
  for (std::size_t i = 0; i < header; ++i) EXPECT_EQ(etc[i].front(), '#') << etc[i];
  std::vector<std::pair<std::string, std::string>> changed;
  for (std::size_t i = 0; i < paper.size(); ++i) {
    if (paper[i] != etc[header + i]) changed.emplace_back(paper[i], etc[header + i]);
  }
  // Each change, as the start of the paper's line and of the installed one (comments follow).
  const std::vector<std::pair<std::string, std::string>> expected = {
      {"  latch_file: /run/balancer/abnormal-exit ",
       "  latch_file: /var/lib/balancer/abnormal-exit "},
      {"  cyclone_config: ../dds_idl/cyclonedds-loopback.xml ",
       "  cyclone_config: cyclonedds.xml "},
      {"    enabled: false ", "    enabled: true "},
      {"    start_armed: true ", "    start_armed: false "}};
  ASSERT_EQ(changed.size(), expected.size());
  for (std::size_t i = 0; i < expected.size(); ++i) {
    EXPECT_EQ(changed[i].first.rfind(expected[i].first, 0), 0U) << changed[i].first;
    EXPECT_EQ(changed[i].second.rfind(expected[i].second, 0), 0U) << changed[i].second;
  }
}

}  // namespace
