// balancer-echo as a user runs it, against an in-process publisher on loopback: CSV recording and
// loss counting from sequence numbers (the publisher leaves a known gap).
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "balancer/dds/dds.hpp"

namespace {

using namespace std::chrono_literals;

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

TEST(EchoCli, BadArgumentsAreRefused) {
  EXPECT_NE(std::system((std::string(BALANCER_ECHO_EXE) + " bogus 2>/dev/null").c_str()), 0);
  EXPECT_NE(std::system((std::string(BALANCER_ECHO_EXE) + " --send fly --cyclone-config " +
                         balancer::dds::kLoopbackConfig + " 2>/dev/null")
                            .c_str()),
            0);
}

}  // namespace
