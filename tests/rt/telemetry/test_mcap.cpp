// The MCAP logs, read back by independent readers: @mcap/core (its indexed reader, as Foxglove
// opens a file, and its stream reader) and @foxglove/rosmsg2-serialization decoding every message
// against the file's own ros2msg schema (tests/mcap/check.mjs, run by node; scripts/setup
// installs the packages at the versions tests/mcap/package-lock.json pins).
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>

#include "balancer/dds/dds.hpp"
#include "balancer/dds/fields.hpp"
#include "balancer/dds/msg_definitions.hpp"
#include "balancer/rt/recording/mcap_reader.hpp"
#include "balancer/rt/recording/mcap_writer.hpp"
#include "balancer/rt/telemetry/mcap_recorder.hpp"
#include "support/child_process.hpp"
#include "support/mcap_check.hpp"

namespace {

using namespace std::chrono_literals;
using balancer::test::read_file;

std::string temp(const std::string& name) {
  return std::string(BALANCER_BINARY_DIR) + "/mcap-" + std::to_string(getpid()) + "-" + name;
}

TEST(Mcap, Crc32IsZlibs) {
  const std::string check = "123456789";  // the CRC-32 catalogue's check input and value
  const auto bytes = [](const std::string& s) {
    return std::span(reinterpret_cast<const std::uint8_t*>(s.data()), s.size());
  };
  EXPECT_EQ(balancer::mcap::crc32(bytes(check)), 0xCBF43926u);
  EXPECT_EQ(balancer::mcap::crc32(bytes("6789"), balancer::mcap::crc32(bytes("12345"))),
            0xCBF43926u);
  EXPECT_EQ(balancer::mcap::crc32({}), 0u);
}

// How many fields State_ has, and its CDR body's size: each field aligned to its own size
// (XCDR1), from the body's start.
std::size_t state_fields() {
  std::size_t n = 0;
  balancer::dds::for_each_field(balancer_msg_dds__State_{}, [&](const char*, const auto&) { ++n; });
  return n;
}
std::size_t state_cdr_body_bytes() {
  std::size_t n = 0;
  balancer::dds::for_each_field(balancer_msg_dds__State_{}, [&](const char*, const auto& v) {
    n = (n + sizeof v - 1) / sizeof v * sizeof v + sizeof v;
  });
  return n;
}

// A State_ of zeros but its sequence number and the tilt's 8 bytes, "TILTBITS" (a marker the
// damaged-file test finds), in plain little-endian CDR as Cyclone writes it: encapsulation
// 00 01 00 00, then the fields, sequence_number at body offset 8, tilt_rad at 16.
std::vector<std::uint8_t> state_cdr(std::uint64_t seq) {
  std::vector<std::uint8_t> b(4 + state_cdr_body_bytes(), 0);
  b[1] = 0x01;
  for (int i = 0; i < 8; ++i) b[12 + i] = static_cast<std::uint8_t>(seq >> (8 * i));
  const std::string marker = "TILTBITS";
  std::copy(marker.begin(), marker.end(), b.begin() + 20);
  return b;
}

std::string state_definition() {
  return std::string(balancer::dds::msg_definition::kState);
}

// The writer's edges, through node's readers: a file with no message, a channel added after
// messages (the open chunk closes first), one message a chunk.
TEST(Mcap, TheWritersEdgesAreReadByNode) {
  const std::string empty = temp("empty.mcap");
  {
    balancer::mcap::McapWriter w(empty, "ros2", "balancer tests");
    const auto s = w.add_schema("balancer/msg/State", "ros2msg", state_definition());
    w.add_channel(s, "/balancer/state", "cdr", {});
    w.finish();
    EXPECT_THROW(w.write(1, 1, 1, 1, state_cdr(1)), std::runtime_error) << "after finish()";
  }
  auto j = balancer::test::check_mcap(empty);
  EXPECT_EQ(j["messages"], 0);
  EXPECT_EQ(j["chunks"], 0);
  EXPECT_EQ(j["topics"]["/balancer/state"]["count"], 0);

  const std::string edges = temp("edges.mcap");
  {
    balancer::mcap::McapWriter w(edges, "ros2", "balancer tests", 1);  // a chunk per message
    const auto s = w.add_schema("balancer/msg/State", "ros2msg", state_definition());
    const auto a = w.add_channel(s, "/a", "cdr", {});
    for (std::uint64_t i = 1; i <= 3; ++i) w.write(a, 1, i * 10, i * 10, state_cdr(i));
    const auto b = w.add_channel(s, "/b", "cdr", {{"offered_qos_profiles", ""}});
    for (std::uint64_t i = 4; i <= 5; ++i) w.write(b, 1, i * 10, i * 10, state_cdr(i));
    w.write(a, 1, 60, 60, state_cdr(6));
  }  // finished by the destructor
  j = balancer::test::check_mcap(edges);
  EXPECT_EQ(j["messages"], 6);
  EXPECT_EQ(j["chunks"], 6);
  ASSERT_EQ(j["topics"]["/a"]["count"], 4);
  EXPECT_EQ(j["topics"]["/a"]["messages"][3]["sequence_number"], "6");
  EXPECT_EQ(j["topics"]["/b"]["messages"][1]["sequence_number"], "5");
  std::remove(empty.c_str());
  std::remove(edges.c_str());
}

// The lab's reader refuses a damaged file by name, and reads one cut short to its last chunk.
TEST(Mcap, TheLabsReaderNamesWhatIsWrongWithAFile) {
  const std::string file = temp("damaged.mcap");
  {
    balancer::mcap::McapWriter w(file, "ros2", "balancer tests", 1000);
    const auto s = w.add_schema("balancer/msg/State", "ros2msg", state_definition());
    const auto a = w.add_channel(s, "/balancer/state", "cdr", {});
    for (std::uint64_t i = 0; i < 40; ++i) w.write(a, 1, i, i, state_cdr(i));
  }
  const std::string good = read_file(file);
  const auto whole = balancer::mcap::decode_mcap_topic(good, "good", "/balancer/state");
  EXPECT_TRUE(whole.complete);
  ASSERT_EQ(whole.messages, 40u);
  EXPECT_EQ(whole.columns.at("sequence_number")[39], 39.0);
  const auto error_of = [](const std::string& bytes, const std::string& topic) {
    try {
      (void)balancer::mcap::decode_mcap_topic(bytes, "f.mcap", topic);
    } catch (const std::runtime_error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(error_of(good, "/other"), "f.mcap: no channel /other");
  EXPECT_EQ(error_of("\x89MCAP", "/balancer/state"), "f.mcap: not an MCAP file (no magic)");
  // One byte of the first message's CDR (its tilt) changed: its chunk's CRC no longer matches.
  std::string damaged = good;
  const std::size_t at = damaged.find("TILTBITS");
  ASSERT_NE(at, std::string::npos);
  damaged[at] ^= 0x40;
  EXPECT_EQ(error_of(damaged, "/balancer/state"),
            "f.mcap: a chunk's CRC does not match its records");
  // Cut in the middle of the second chunk (each of 1000 bytes and more holds 6 messages): the
  // first chunk's 6 messages.
  const auto cut =
      balancer::mcap::decode_mcap_topic(good.substr(0, at + 1400), "cut", "/balancer/state");
  EXPECT_FALSE(cut.complete);
  EXPECT_EQ(cut.messages, 6u);
  std::remove(file.c_str());
}

struct Publishers {
  explicit Publishers(const balancer::dds::Participant& p)
      : state(p, &balancer_msg_dds__State__desc, balancer::dds::kStateTopic,
              balancer::dds::kStateLosslessQos),
        diagnostics(p, &balancer_msg_dds__Diagnostics__desc, balancer::dds::kDiagnosticsTopic,
                    balancer::dds::kDiagnosticsQos),
        events(p, &balancer_msg_dds__Event__desc, balancer::dds::kEventsTopic,
               balancer::dds::kEventsQos) {}
  // The recorder subscribed to all three topics.
  bool matched() const {
    return state.wait_for_match(30s) && events.wait_for_match(30s) &&
           diagnostics.wait_for_match(30s);
  }
  // 3 events and 2 diagnostics, acknowledged (so held by the recorder's readers), then the
  // states 1..120 without 50..54, acknowledged too.
  void publish() {
    for (std::uint64_t seq = 1; seq <= 3; ++seq) {
      balancer_msg_dds__Event_ e{};
      e.stamp_ns = static_cast<std::int64_t>(seq) * 1000;
      e.sequence_number = seq;
      e.kind = static_cast<std::uint8_t>(9 + seq);
      e.value = -static_cast<std::int64_t>(seq) * 1'000'000'000'000LL;  // beyond 32 bits
      e.measure = 0.25 * static_cast<double>(seq);
      std::snprintf(e.text, sizeof e.text, "event %d: 'quoted', \"and\" utf-8 \xc2\xb0",
                    static_cast<int>(seq));
      ASSERT_TRUE(events.write(e));
    }
    for (std::uint64_t seq = 1; seq <= 2; ++seq) {
      balancer_msg_dds__Diagnostics_ d{};
      d.sequence_number = seq;
      d.loop_state = static_cast<std::uint8_t>(seq);
      ASSERT_TRUE(diagnostics.write(d));
      // The writer keeps the last one only (kDiagnosticsQos): the next would replace it.
      ASSERT_TRUE(diagnostics.wait_for_acks(30s));
    }
    ASSERT_TRUE(events.wait_for_acks(30s));
    for (std::uint64_t seq = 1; seq <= 120; ++seq) {
      if (seq >= 50 && seq < 55) continue;
      balancer_msg_dds__State_ s{};
      s.stamp_ns = static_cast<std::int64_t>(seq) * 20'000'000;  // 2.4 s: plot's FFT from 1 s
      s.tilt_rate_rad_s = std::sin(0.3 * static_cast<double>(seq));
      s.sequence_number = seq;
      s.tilt_rad = 0.001 * static_cast<double>(seq) + 1e-17;  // not a round number
      s.duty_left = -0.1 * static_cast<double>(seq);
      s.backlash_mode = seq % 2 == 0;
      s.controller = 4;
      ASSERT_TRUE(state.write(s));
    }
    ASSERT_TRUE(state.wait_for_acks(30s));
  }
  balancer::dds::Writer<balancer_msg_dds__State_> state;
  balancer::dds::Writer<balancer_msg_dds__Diagnostics_> diagnostics;
  balancer::dds::Writer<balancer_msg_dds__Event_> events;
};

// What node decoded equals what was published, field by field (values computed here).
void expect_published(const nlohmann::json& j) {
  ASSERT_TRUE(j.contains("topics")) << j.dump();
  const auto& state = j["topics"]["/balancer/state"];
  EXPECT_EQ(state["schema"], "balancer/msg/State");
  EXPECT_EQ(state["fields"], state_fields());
  ASSERT_EQ(state["count"], 115);
  std::uint64_t expected = 1;
  for (const auto& m : state["messages"]) {
    if (expected == 50) expected = 55;
    EXPECT_EQ(m["sequence_number"], std::to_string(expected));  // uint64: a bigint in node
    EXPECT_EQ(m["stamp_ns"], std::to_string(expected * 20'000'000));
    EXPECT_EQ(m["tilt_rate_rad_s"].get<double>(), std::sin(0.3 * static_cast<double>(expected)));
    EXPECT_EQ(m["tilt_rad"].get<double>(), 0.001 * static_cast<double>(expected) + 1e-17);
    EXPECT_EQ(m["duty_left"].get<double>(), -0.1 * static_cast<double>(expected));
    EXPECT_EQ(m["backlash_mode"].get<bool>(), expected % 2 == 0);
    EXPECT_EQ(m["controller"], 4);
    ++expected;
  }
  const auto& events = j["topics"]["/balancer/events"];
  EXPECT_EQ(events["schema"], "balancer/msg/Event");
  ASSERT_EQ(events["count"], 3);
  for (int i = 0; i < 3; ++i) {
    const auto& e = events["messages"][i];
    EXPECT_EQ(e["kind"], 10 + i);
    EXPECT_EQ(e["value"], std::to_string(-(i + 1) * 1'000'000'000'000LL));
    EXPECT_EQ(e["measure"].get<double>(), 0.25 * (i + 1));
    EXPECT_EQ(e["text"], "event " + std::to_string(i + 1) + ": 'quoted', \"and\" utf-8 \xc2\xb0");
  }
  const auto& diagnostics = j["topics"]["/balancer/diagnostics"];
  EXPECT_EQ(diagnostics["schema"], "balancer/msg/Diagnostics");
  ASSERT_EQ(diagnostics["count"], 2);
  EXPECT_EQ(diagnostics["messages"][1]["loop_state"], 2);
  EXPECT_EQ(j["messages"], 120);
}

// In process, small chunks: many chunks, each with its index, and a schema per channel.
TEST(Mcap, TheRecorderWritesWhatWasPublishedAsNodesReadersDecodeIt) {
  const int domain = 100 + (getpid() + 31) % 50;
  balancer::dds::use_config_file(balancer::dds::kLoopbackConfig);
  const balancer::dds::Participant p(domain);
  const std::string file = temp("in-process.mcap");
  balancer::dds::McapRecorder rec(p, file, "balancer tests", {.chunk_bytes = 1024});
  Publishers pub(p);
  ASSERT_TRUE(pub.matched()) << "the recorder never subscribed to all three";
  pub.publish();
  rec.finish();  // acknowledged: every sample is in the recorder's readers
  const auto& t = rec.topics();
  EXPECT_EQ(t[0].written, 115u);
  EXPECT_EQ(t[0].lost, 5u);
  EXPECT_EQ(t[0].first_sequence, 1u);
  EXPECT_EQ(t[0].last_sequence, 120u);
  EXPECT_EQ(t[1].written, 2u);
  EXPECT_EQ(t[2].written, 3u);
  const auto j = balancer::test::check_mcap(file);
  expect_published(j);
  EXPECT_GT(j["chunks"].get<int>(), 10) << "1 KiB chunks: about 20 expected";

  // The lab's reader (balancer-lab plot) gets the same numbers, through its own decoding.
  const balancer::mcap::McapTopic state = balancer::mcap::read_mcap_topic(file, "/balancer/state");
  EXPECT_EQ(state.schema, "balancer/msg/State");
  ASSERT_EQ(state.messages, 115u);
  ASSERT_EQ(state.columns.at("tilt_rad").size(), 115u);
  for (std::size_t i = 0; i < 115; ++i) {
    const double seq = static_cast<double>(i < 49 ? i + 1 : i + 6);
    EXPECT_EQ(state.columns.at("sequence_number")[i], seq);
    EXPECT_EQ(state.columns.at("tilt_rad")[i], 0.001 * seq + 1e-17);
    EXPECT_EQ(state.columns.at("duty_left")[i], -0.1 * seq);
    EXPECT_EQ(state.columns.at("backlash_mode")[i], static_cast<int>(seq) % 2 == 0 ? 1.0 : 0.0);
    EXPECT_EQ(state.columns.at("controller")[i], 4.0);
  }
  const balancer::mcap::McapTopic events =
      balancer::mcap::read_mcap_topic(file, "/balancer/events");
  EXPECT_EQ(events.messages, 3u);
  EXPECT_EQ(events.columns.at("value")[2], -3e12) << "after the string of the one before";

  // balancer-lab plot draws it: the tilt in its figure's data is the published one.
  const std::string out = temp("plot");
  ASSERT_EQ(std::system(
                (std::string(BALANCER_LAB_EXE) + " plot " + file + " --out " + out + " > /dev/null")
                    .c_str()),
            0);
  std::ifstream drawn(out + "/data/mcap-" + std::to_string(getpid()) + "-in-process.csv");
  std::string line;
  std::getline(drawn, line);  // the header
  std::size_t rows = 0;
  for (; std::getline(drawn, line); ++rows) {
    const double seq = static_cast<double>(rows < 49 ? rows + 1 : rows + 6);
    const std::string tilt =
        line.substr(line.find(',') + 1, line.find(',', line.find(',') + 1) - line.find(',') - 1);
    EXPECT_NEAR(std::stod(tilt), 0.001 * seq, 1e-9) << line;
  }
  EXPECT_EQ(rows, 115u);
  std::filesystem::remove_all(out);

  // A recording cut short (a killed recorder: no summary, a chunk cut) is read to its last
  // whole chunk.
  std::filesystem::resize_file(file, std::filesystem::file_size(file) * 2 / 3);
  const auto cut = balancer::mcap::read_mcap_topic(file, "/balancer/state");
  EXPECT_GT(cut.messages, 30u);
  EXPECT_LT(cut.messages, 115u);
  EXPECT_EQ(cut.columns.at("sequence_number").front(), 1.0);
  std::remove(file.c_str());
}

// A disk that is full (/dev/full: the first flush fails): the file ends there, and every
// message taken is counted, none as written.
TEST(Mcap, AFullDiskEndsTheFileAndWhatItKeptOutIsCounted) {
  const int domain = 100 + (getpid() + 41) % 50;
  balancer::dds::use_config_file(balancer::dds::kLoopbackConfig);
  const balancer::dds::Participant p(domain);
  balancer::dds::McapRecorder rec(p, "/dev/full", "balancer tests", {.chunk_bytes = 1024});
  Publishers pub(p);
  ASSERT_TRUE(pub.matched()) << "the recorder never subscribed to all three";
  pub.publish();
  rec.finish();
  EXPECT_NE(rec.error().find("/dev/full: writing the MCAP file failed"), std::string::npos)
      << rec.error();
  const auto& state = rec.topics()[0];
  EXPECT_EQ(state.taken, 115u);
  EXPECT_EQ(state.written, 0u) << "nothing reached the disk";
  EXPECT_EQ(state.unwritten, 115u);
  EXPECT_EQ(rec.topics()[2].unwritten, 3u) << "the events too";
}

// balancer-echo --mcap as a user runs it: stops after --count states, then takes what is left.
TEST(EchoCli, RecordsTheThreeTopicsToMcap) {
  const int domain = 150 + (getpid() + 37) % 50;
  balancer::dds::use_config_file(balancer::dds::kLoopbackConfig);
  const balancer::dds::Participant p(domain);
  Publishers pub(p);
  const std::string file = temp("echo.mcap"), out = file + ".json";
  const pid_t echo = balancer::test::spawn(
      {BALANCER_ECHO_EXE, "--mcap", file, "--count", "115", "--duration", "120", "--domain",
       std::to_string(domain), "--cyclone-config", balancer::dds::kLoopbackConfig},
      out);
  ASSERT_TRUE(pub.matched()) << "balancer-echo never subscribed";
  pub.publish();
  ASSERT_EQ(balancer::test::wait_exit(echo, 200s), 0);
  const auto summary = nlohmann::json::parse(read_file(out));
  EXPECT_EQ(summary["/balancer/state"]["written"], 115) << summary.dump();
  EXPECT_EQ(summary["/balancer/state"]["lost"], 5);
  EXPECT_EQ(summary["/balancer/events"]["written"], 3);
  expect_published(balancer::test::check_mcap(file));
  std::remove(file.c_str());
  std::remove(out.c_str());
}

TEST(EchoCli, AnMcapFileThatFailsToWriteEndsItWithExit1) {
  const int domain = 150 + (getpid() + 43) % 50;
  balancer::dds::use_config_file(balancer::dds::kLoopbackConfig);
  const balancer::dds::Participant p(domain);
  Publishers pub(p);
  const std::string out = temp("full.json"), err = temp("full.err");
  const pid_t echo = balancer::test::spawn(
      {BALANCER_ECHO_EXE, "--mcap", "/dev/full", "--count", "115", "--domain",
       std::to_string(domain), "--cyclone-config", balancer::dds::kLoopbackConfig},
      out, err);
  ASSERT_TRUE(pub.matched()) << "balancer-echo never subscribed";
  pub.publish();
  // No --duration: it ends on the error (the count of written states would never be reached).
  ASSERT_EQ(balancer::test::wait_exit(echo, 200s), 1) << read_file(err);
  EXPECT_NE(read_file(err).find("/dev/full: writing the MCAP file failed"), std::string::npos)
      << read_file(err);
  const auto summary = nlohmann::json::parse(read_file(out));
  EXPECT_EQ(summary["/balancer/state"]["written"], 0) << summary.dump();
  EXPECT_GT(summary["/balancer/state"]["unwritten"].get<int>(), 0);
  std::remove(out.c_str());
  std::remove(err.c_str());
}

TEST(EchoCli, AnMcapFileItCannotWriteIsNamed) {
  const std::string err = temp("unwritable.err");
  const int rc = std::system((std::string(BALANCER_ECHO_EXE) +
                              " --mcap /nonexistent/dir/run.mcap --duration 1 --cyclone-config " +
                              balancer::dds::kLoopbackConfig + " 2> " + err)
                                 .c_str());
  EXPECT_EQ(WEXITSTATUS(rc), 2);
  EXPECT_NE(read_file(err).find("/nonexistent/dir/run.mcap: cannot write an MCAP file"),
            std::string::npos)
      << read_file(err);
  EXPECT_NE(
      std::system(
          (std::string(BALANCER_ECHO_EXE) + " --mcap x.mcap --csv x.csv 2>/dev/null").c_str()),
      0);
  std::remove(err.c_str());
}

}  // namespace
