// balancer-echo as a user runs it, against an in-process publisher on loopback: CSV recording and
// loss counting from sequence numbers (the publisher leaves a known gap).
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "balancer/dds/dds.hpp"
#include "balancer/dds/fields.hpp"

namespace {

using namespace std::chrono_literals;

// The robot's state writer is best effort (dds::kStateQos): the recorder, reliable by default,
// falls back to what the writer offers.
TEST(EchoCli, RecordsStateToCsvAndCountsTheGap) {
  const int domain = 150 + getpid() % 50;
  balancer::dds::use_config_file(balancer::dds::kLoopbackConfig);
  const balancer::dds::Participant p(domain);
  balancer::dds::Writer<balancer_msg_dds__State_> w(
      p, &balancer_msg_dds__State__desc, balancer::dds::kStateTopic, balancer::dds::kStateQos);
  const std::string csv =
      std::string(BALANCER_BINARY_DIR) + "/echo-test-" + std::to_string(getpid()) + ".csv";
  const std::string out = csv + ".out";
  const std::string cmd = std::string(BALANCER_ECHO_EXE) +
                          " state --duration 6 --quiet --stats --csv " + csv + " --domain " +
                          std::to_string(domain) + " --cyclone-config " +
                          balancer::dds::kLoopbackConfig + " > " + out;
  std::thread echo([&] { EXPECT_EQ(std::system(cmd.c_str()), 0); });
  ASSERT_TRUE(w.wait_for_match(5s)) << "balancer-echo never subscribed";
  std::this_thread::sleep_for(200ms);
  for (std::uint64_t seq = 1; seq <= 105; ++seq) {
    if (seq >= 50 && seq < 55) continue;  // the gap: 5 samples never sent
    balancer_msg_dds__State_ s{};
    s.sequence_number = seq;
    s.tilt_rad = 0.001 * static_cast<double>(seq);
    ASSERT_TRUE(w.write(s));
    std::this_thread::sleep_for(1ms);
  }
  echo.join();

  std::ifstream result(out);
  const auto j = nlohmann::json::parse(result);
  const auto received = j["received"].get<std::uint64_t>();
  EXPECT_GE(received, 95u);  // best effort on loopback: nothing else should be lost
  EXPECT_EQ(j["expected"].get<std::uint64_t>(), 105u);
  EXPECT_EQ(j["lost"].get<std::uint64_t>(), 105u - received);
  EXPECT_GE(j["lost"].get<std::uint64_t>(), 5u);

  std::ifstream rows(csv);
  std::string header;
  std::getline(rows, header);
  EXPECT_EQ(header.rfind("stamp_ns,sequence_number,tilt_rad,", 0), 0u) << header;
  std::string columns;  // the table's fields, which are the .msg's (test_dds_contract.cpp)
  balancer::dds::for_each_field(balancer_msg_dds__State_{}, [&](const char* name, const auto&) {
    if (!columns.empty()) columns += ',';
    columns += name;
  });
  EXPECT_EQ(header, columns);
  std::size_t n = 0;
  for (std::string line; std::getline(rows, line); ++n) {
    std::stringstream fields(line);
    std::string stamp, seq, tilt;
    std::getline(fields, stamp, ',');
    std::getline(fields, seq, ',');
    std::getline(fields, tilt, ',');
    const auto s = std::stoull(seq);
    EXPECT_FALSE(s >= 50 && s < 55) << "a sequence number that was never sent";
    EXPECT_NEAR(std::stod(tilt), 0.001 * static_cast<double>(s), 1e-12);
  }
  EXPECT_EQ(n, received);
  std::remove(csv.c_str());
  std::remove(out.c_str());
}

// A lockstep run's writer is reliable and keeps everything: the recorder gets every sample,
// the last ones too (it takes what its reader holds before it ends), and none twice.
TEST(EchoCli, RecordsEverySampleOfAReliableWriterToTheLast) {
  const int domain = 150 + (getpid() + 13) % 50;
  balancer::dds::use_config_file(balancer::dds::kLoopbackConfig);
  const balancer::dds::Participant p(domain);
  balancer::dds::Writer<balancer_msg_dds__State_> w(p, &balancer_msg_dds__State__desc,
                                                    balancer::dds::kStateTopic,
                                                    balancer::dds::kStateLosslessQos);
  const std::string out =
      std::string(BALANCER_BINARY_DIR) + "/echo-reliable-" + std::to_string(getpid()) + ".json";
  const pid_t echo = fork();
  if (echo == 0) {
    if (!freopen(out.c_str(), "w", stdout)) _exit(126);
    const std::string d = std::to_string(domain);
    execl(BALANCER_ECHO_EXE, BALANCER_ECHO_EXE, "state", "--quiet", "--stats", "--domain",
          d.c_str(), "--cyclone-config", balancer::dds::kLoopbackConfig, nullptr);
    _exit(127);
  }
  ASSERT_TRUE(w.wait_for_match(10s)) << "balancer-echo never subscribed";
  for (std::uint64_t seq = 0; seq < 2000; ++seq) {  // a burst, faster than it prints
    balancer_msg_dds__State_ s{};
    s.sequence_number = seq;
    ASSERT_TRUE(w.write(s));
  }
  ASSERT_TRUE(w.wait_for_acks(10s));
  std::this_thread::sleep_for(100ms);
  kill(echo, SIGTERM);
  int status = 0;
  waitpid(echo, &status, 0);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
  std::ifstream result(out);
  const auto j = nlohmann::json::parse(result);
  EXPECT_EQ(j["received"], 2000) << j.dump();
  EXPECT_EQ(j["lost"], 0);
  EXPECT_EQ(j["first_sequence"], 0);
  EXPECT_EQ(j["last_sequence"], 1999);
  std::remove(out.c_str());
}

// --send as an operator runs it: each command reaches a reliable reader with the fields that
// balancerd checks (check_command, rt/), and the tool exits 0 once it was acknowledged.
TEST(EchoCli, SendsEachCommandAndWaitsForItsAcknowledgement) {
  const int domain = 100 + (getpid() + 25) % 50;
  balancer::dds::use_config_file(balancer::dds::kLoopbackConfig);
  const balancer::dds::Participant p(domain);
  balancer::dds::Reader<balancer_msg_dds__Command_> reader(p, &balancer_msg_dds__Command__desc,
                                                           balancer::dds::kCommandTopic,
                                                           balancer::dds::kCommandQos);
  struct Case {
    const char* arg;
    int command;
    std::string controller;
  };
  for (const Case& c : {Case{"arm", 0, ""}, Case{"disarm", 1, ""}, Case{"estop", 2, ""},
                        Case{"identify-gap", 4, ""}, Case{"controller=pid", 3, "pid"}}) {
    const std::string cmd = std::string(BALANCER_ECHO_EXE) + " --send " + c.arg + " --domain " +
                            std::to_string(domain) + " --cyclone-config " +
                            balancer::dds::kLoopbackConfig + " 2>/dev/null";
    EXPECT_EQ(std::system(cmd.c_str()), 0) << c.arg;
    balancer_msg_dds__Command_ got[4];
    std::size_t n = 0;
    for (int i = 0; i < 500 && n == 0; ++i) {
      n = reader.take(std::span(got));
      std::this_thread::sleep_for(10ms);
    }
    ASSERT_EQ(n, 1u) << c.arg << ": one sample, already there when the tool returned";
    EXPECT_EQ(got[0].command, c.command) << c.arg;
    EXPECT_EQ(std::string(got[0].controller), c.controller) << c.arg;
    EXPECT_NE(got[0].sequence_number, 0u);
  }
}

TEST(EchoCli, BadArgumentsAreRefused) {
  EXPECT_NE(std::system((std::string(BALANCER_ECHO_EXE) + " bogus 2>/dev/null").c_str()), 0);
  EXPECT_NE(
      std::system((std::string(BALANCER_ECHO_EXE) + " --send arm --timeout 0 2>/dev/null").c_str()),
      0);
  EXPECT_NE(std::system((std::string(BALANCER_ECHO_EXE) + " --send fly --cyclone-config " +
                         balancer::dds::kLoopbackConfig + " 2>/dev/null")
                            .c_str()),
            0);
}

}  // namespace
