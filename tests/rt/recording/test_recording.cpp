// What balancerd --record writes and balancer-lab replay reads: a loss noted by the writer thread,
// the frames in can-utils' log format, every kind of companion line read back as written, and a
// bad line named.
#include <gtest/gtest.h>

#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "balancer/rt/loop/telemetry.hpp"
#include "balancer/rt/recording/record_writer.hpp"
#include "balancer/rt/recording/recording.hpp"

namespace balancer {
namespace {

// The writer's side of a loss: a ring that filled before it ran. The loss is noted before the
// first entry it writes after it (early, never late), so nothing is claimed complete.
TEST(RecordWriter, ALossIsNotedBeforeTheEntriesThatFollowIt) {
  const auto dir =
      std::filesystem::temp_directory_path() / ("balancer-record-loss-" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  const std::string path = (dir / "frames.log").string();
  const auto recorder = std::make_unique<Recorder>();
  RecordEntry cycle;
  cycle.kind = RecordKind::kCycle;
  for (std::size_t i = 0; i < Recorder::kCapacity + 5; ++i) {
    cycle.t_ns = static_cast<std::int64_t>(i);
    (void)recorder->push(cycle);
  }
  EXPECT_EQ(recorder->dropped(), 5u);
  RecordingHeader header;
  header.controller = "lqr";
  {
    RecordWriter writer(*recorder, path, header);
    writer.finish();
    EXPECT_FALSE(writer.write_failed());
  }
  const Recording rec = read_recording(path);
  EXPECT_EQ(rec.lost, 5u);
  EXPECT_TRUE(rec.ended);
  EXPECT_EQ(rec.entries.size(), Recorder::kCapacity);
  EXPECT_EQ(rec.complete_entries, 0u);
  // A second recording to the same file keeps the first as frames.log.1.
  { RecordWriter writer(*recorder, path, header); }
  EXPECT_EQ(read_recording(path + ".1").entries.size(), Recorder::kCapacity);
  EXPECT_TRUE(read_recording(path).entries.empty());
  std::filesystem::remove_all(dir);
}

TEST(RecordingFile, ABadLineIsNamedWithItsNumber) {
  const auto dir = std::filesystem::temp_directory_path() /
                   ("balancer-recording-bad-" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  const std::string path = (dir / "frames.log").string();
  {
    std::ofstream out(path + ".companion");
    write_companion_header(out, {"wall", "can0", "lqr", false, "a: 1\nb: 2", "x86_64 test"});
    out << "cycle 1000\nrx 5 00000B01 9 00\n";
  }
  try {
    (void)read_recording(path);
    ADD_FAILURE() << "a frame of 9 bytes was read";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(
        std::string(e.what()).find("frames.log.companion:11: a frame's length must be at most 8"),
        std::string::npos)
        << e.what();
  }
  std::filesystem::remove_all(dir);
  EXPECT_THROW((void)read_recording(path), std::runtime_error) << "no companion";
}

TEST(RecordingFile, LinesAreInCanUtilsLogFormat) {
  can_frame eff{};
  eff.can_id = 0x00000B01u | CAN_EFF_FLAG;
  eff.len = 4;
  eff.data[0] = 0x00;
  eff.data[1] = 0x01;
  eff.data[2] = 0xAB;
  eff.data[3] = 0xFF;
  EXPECT_EQ(can_log_line(eff, 12'345'678'901, "can0"), "(12.345678) can0 00000B01#0001ABFF");
  can_frame sff{};
  sff.can_id = 0x123;
  EXPECT_EQ(can_log_line(sff, 1'000, "vcan0"), "(0.000001) vcan0 123#");
  sff.can_id |= CAN_RTR_FLAG;
  EXPECT_EQ(can_log_line(sff, 0, "vcan0"), "(0.000000) vcan0 123#R");
  RecordEntry spi;
  spi.kind = RecordKind::kSpi;
  spi.ok = true;
  spi.words = 2;
  spi.spi_tx = {0xFFFF, 0x0000};
  spi.spi_rx = {0x1234, 0x8001};
  EXPECT_EQ(companion_line(spi), "spi 1 2 FFFF 0000 1234 8001");
}

// Every kind of companion line, written as the writer writes it and read back, field for field.
TEST(RecordingFile, EveryKindOfEntryReadsBackAsWritten) {
  const auto dir = std::filesystem::temp_directory_path() /
                   ("balancer-recording-kinds-" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  const std::string path = (dir / "frames.log").string();
  std::vector<RecordEntry> written;
  const auto add = [&written](RecordKind k, std::int64_t t, std::int64_t n = 0) -> RecordEntry& {
    RecordEntry e;
    e.kind = k;
    e.t_ns = t;
    e.n = n;
    return written.emplace_back(e);
  };
  add(RecordKind::kStartDisarmed, 5);
  add(RecordKind::kCycle, 1'000'000);
  add(RecordKind::kEstop, 0);
  RecordEntry& cmd = add(RecordKind::kCommand, 0);
  cmd.command = static_cast<std::uint8_t>(CommandKind::kSelectController);
  cmd.controller = static_cast<std::uint8_t>(ControllerKind::kLoadLqr);
  RecordEntry& rx = add(RecordKind::kReceived, 999'999);
  rx.frame.can_id = 0x0CF02A80u | CAN_EFF_FLAG;
  rx.frame.len = 8;
  for (int b = 0; b < 8; ++b) rx.frame.data[b] = static_cast<std::uint8_t>(0x11 * b);
  RecordEntry& end = add(RecordKind::kReceiveEnd, 0, 1);
  end.link_up = false;
  end.level = static_cast<std::uint8_t>(CanErrorState::Level::kPassive);
  add(RecordKind::kBusNow, 1'000'123);
  RecordEntry& spi = add(RecordKind::kSpi, 0);
  spi.ok = false;
  spi.words = 1;
  spi.spi_tx[0] = 0xFFFF;
  spi.spi_rx[0] = 0x4001;
  RecordEntry& tx = add(RecordKind::kSent, 1'000'200);
  tx.frame.can_id = 0x001u | CAN_EFF_FLAG;
  tx.frame.len = 4;
  tx.frame.data[3] = 0x7F;
  tx.ok = false;
  tx.link_up = false;
  tx.level = static_cast<std::uint8_t>(CanErrorState::Level::kBusOff);
  add(RecordKind::kOverrun, 2'000'000, 3);
  add(RecordKind::kStop, 3'000'000);
  {
    std::ofstream out(path + ".companion");
    write_companion_header(out, {"simulation", "vcan0", "pid", true, "a: 1\n", "arm test"});
    for (const RecordEntry& e : written) out << companion_line(e) << '\n';
    out << "end 0\n";
  }
  const Recording rec = read_recording(path);
  EXPECT_EQ(rec.header.clock, "simulation");
  EXPECT_EQ(rec.header.controller, "pid");
  EXPECT_TRUE(rec.header.commands);
  EXPECT_EQ(rec.header.build, "arm test");
  EXPECT_EQ(rec.header.config_yaml, "a: 1\n");
  EXPECT_TRUE(rec.ended);
  ASSERT_EQ(rec.entries.size(), written.size());
  for (std::size_t i = 0; i < written.size(); ++i) {
    const RecordEntry& a = written[i];
    const RecordEntry& b = rec.entries[i];
    EXPECT_EQ(a.kind, b.kind) << i;
    EXPECT_EQ(a.t_ns, b.t_ns) << i;
    EXPECT_EQ(a.n, b.n) << i;
    EXPECT_EQ(a.ok, b.ok) << i;
    EXPECT_EQ(a.link_up, b.link_up) << i;
    EXPECT_EQ(a.level, b.level) << i;
    EXPECT_EQ(a.command, b.command) << i;
    EXPECT_EQ(a.controller, b.controller) << i;
    EXPECT_EQ(a.words, b.words) << i;
    EXPECT_EQ(a.spi_tx, b.spi_tx) << i;
    EXPECT_EQ(a.spi_rx, b.spi_rx) << i;
    EXPECT_EQ(a.frame.can_id, b.frame.can_id) << i;
    EXPECT_EQ(a.frame.len, b.frame.len) << i;
    EXPECT_EQ(std::memcmp(a.frame.data, b.frame.data, 8), 0) << i;
  }
  // Malformed loss and end lines, each named with its line: 7 header lines, the config's
  // and its end, 11 entries.
  for (const auto& [line, what] : std::vector<std::pair<std::string, std::string>>{
           {"lost x", ":21: 'x' is not a number"},
           {"lost 99999999999999999999", ":21: '99999999999999999999' is not a number"},
           {"end 1 2", ":21: unexpected '2' at the end"},
           {"lost 0", ":21: the count of entries lost only grows"},
           {"rx 1 00000001 1 00", ":22: rx lines without their rx-end"}}) {
    {
      std::ofstream out(path + ".companion");
      write_companion_header(out, {"wall", "can0", "lqr", false, "a: 1\n", "x"});
      for (const RecordEntry& e : written) out << companion_line(e) << '\n';
      out << line << "\ncycle 9\nend 0\n";
    }
    try {
      (void)read_recording(path);
      ADD_FAILURE() << line << " was read";
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find("frames.log.companion" + what), std::string::npos)
          << line << ": " << e.what();
    }
  }
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace balancer
