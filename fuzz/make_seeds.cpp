// Writes the seed corpus (fuzz/corpus/<target>/): meaningful valid inputs built with the
// project's own encoders and the shipped robot file, so that each fuzzer starts from what the
// devices really send. `scripts/fuzz seeds` runs it; the files it writes are checked in.

#include <linux/can.h>
#include <linux/can/error.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "balancer/dds/fields.hpp"
#include "balancer/dds/msg_definitions.hpp"
#include "balancer/drivers/as5047p.hpp"
#include "balancer/drivers/j1939_imu.hpp"
#include "balancer/drivers/vesc_protocol.hpp"
#include "balancer/rt/recording/mcap_writer.hpp"
#include "balancer/rt/telemetry/telemetry_publisher.hpp"

namespace {

using namespace balancer;
namespace fs = std::filesystem;
using Bytes = std::vector<std::uint8_t>;

fs::path corpus;

void write(const std::string& target, const std::string& name, const Bytes& bytes) {
  const fs::path dir = corpus / target;
  fs::create_directories(dir);
  std::ofstream out(dir / name, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(bytes.data()),
            static_cast<std::streamsize>(bytes.size()));
}

std::string read_text(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// can_input.hpp's format: the device's id, then raw struct can_frame.
Bytes can_input(std::uint8_t device_id, const std::vector<can_frame>& frames) {
  Bytes b{device_id};
  for (const can_frame& f : frames) {
    const auto* p = reinterpret_cast<const std::uint8_t*>(&f);
    b.insert(b.end(), p, p + sizeof f);
  }
  return b;
}

can_frame raw_frame(canid_t id, std::uint8_t len) {
  can_frame f{};
  f.can_id = id;
  f.len = len;
  return f;
}

void vesc_seeds() {
  using namespace vesc;
  can_frame echo = set_duty(1, 0.29);  // our own command, as the bus echoes it
  write("vesc", "status-stream-id1",
        can_input(1, {encode_status1(1, {12000, 3.5, 0.25}), encode_status5(1, {123456, 12.3}),
                      encode_status4(1, {45.2, 60.1, 1.5, 90.0}),
                      encode_status1(2, {-500, -1.0, 0.1}), echo, set_current(1, -2.5)}));
  write("vesc", "status1-reverse-id2",
        can_input(2, {encode_status1(2, {-30000, -40.0, -0.95}), encode_status5(2, {-7, 9.1})}));
  write("vesc", "commands-id2",
        can_input(2, {set_duty(2, -1.0), set_duty(kBroadcastId, 0.0), set_current(2, 10.0)}));
  // The fault-code exchange with balancerd's host id 254: the request, both VESCs' answers
  // (5: FET over-temperature, 0: none).
  write("vesc", "fault-code-exchange-id1",
        can_input(1, {request_fault_code(1, 254), encode_fault_reply(1, 254, 5),
                      encode_fault_reply(2, 254, 0)}));
  can_frame short_status5 = encode_status5(1, {42, 12.6});
  short_status5.len = 6;  // the shortest STATUS_5 the decoder takes
  write("vesc", "status5-dlc6-id1", can_input(1, {short_status5}));
  write("vesc", "not-vesc-frames",
        can_input(1, {raw_frame(0x123, 8), raw_frame(CAN_EFF_FLAG | CAN_RTR_FLAG | 0x0901, 0),
                      raw_frame(CAN_ERR_FLAG | CAN_ERR_BUSOFF, 8),
                      j1939::encode_angular_rate(3, 0x80, {})}));
}

void j1939_seeds() {
  using namespace j1939;
  std::vector<can_frame> stream;
  for (int i = 0; i < 4; ++i) {
    const double t = 0.001 * i;
    stream.push_back(encode_angular_rate(3, 0x80, {0.1 * std::sin(t), -0.2, 0.05, {}, 0.001}));
    stream.push_back(encode_acceleration(2, 0x80, {0.1, 0.2 * i, 9.81}));
  }
  write("j1939", "ari-accs-sa128", can_input(0x80, stream));
  write("j1939", "full-scale-sa128",
        can_input(0x80, {encode_angular_rate(3, 0x80, {4.3, -4.3, 10.0, {}, 0.2}),
                         encode_acceleration(2, 0x80, {-320.0, 322.0, 1e9})}));
  can_frame not_available = encode_angular_rate(3, 0x80, {NAN, 0.0, 0.0, {}, 0.0});
  can_frame sensor_error = encode_acceleration(2, 0x80, {0.0, 0.0, 9.81});
  sensor_error.data[6] = 0x82;  // lateral axis merit 2: error
  can_frame short_ari = encode_angular_rate(3, 0x80, {});
  short_ari.len = 6;
  write("j1939", "rejected-sa128", can_input(0x80, {not_available, sensor_error, short_ari}));
  can_frame request = raw_frame(make_can_id({6, 0xEA80, 0xF9}), 3);  // PDU1: request to 0x80
  request.data[0] = 0x2A;
  request.data[1] = 0xF0;
  write("j1939", "other-sources",
        can_input(0x80, {encode_angular_rate(3, 0x81, {}), request, vesc::encode_status1(1, {})}));
}

// as5047p target's format: bits_per_word flag, then records of (fail flag, two reply words).
void put_record(Bytes& b, bool bits16, std::uint16_t diag, std::uint16_t angle, bool fail = false) {
  b.push_back(fail ? 1 : 0);
  for (const std::uint16_t w : {diag, angle}) {
    if (bits16) {
      const auto* p = reinterpret_cast<const std::uint8_t*>(&w);
      b.insert(b.end(), p, p + 2);
    } else {
      b.push_back(static_cast<std::uint8_t>(w >> 8));
      b.push_back(static_cast<std::uint8_t>(w & 0xFF));
    }
  }
}

void as5047p_seeds() {
  using as5047p::data_reply;
  const std::uint16_t diag_ok = data_reply(as5047p::kDiaagcLf | 0x0080, false);  // LF, AGC 128
  for (const bool bits16 : {false, true}) {
    Bytes b{static_cast<std::uint8_t>(bits16 ? 1 : 0)};
    for (const std::uint16_t counts : {100, 4000, 9000, 16000, 16380, 5, 16300, 8200}) {
      put_record(b, bits16, diag_ok, data_reply(counts, false));
    }
    write("as5047p", bits16 ? "turning-16bit" : "turning-8bit", b);
  }
  Bytes ef{0};
  put_record(ef, false, diag_ok, data_reply(1234, false));
  put_record(ef, false, diag_ok, data_reply(0, true));        // EF: the driver reads ERRFL next
  put_record(ef, false, diag_ok, data_reply(0x0004, false));  // ERRFL: parity error
  put_record(ef, false, diag_ok, data_reply(1240, false));
  write("as5047p", "error-flag-then-errfl", ef);
  Bytes faults{0};
  put_record(faults, false, diag_ok, data_reply(2000, false));
  put_record(faults, false, diag_ok, data_reply(2001, false), true);  // transfer failed
  put_record(faults, false, diag_ok,
             static_cast<std::uint16_t>(data_reply(2002, false) ^ 0x0001));  // bad parity
  put_record(faults, false, 0x0000, 0x0000);                                 // MISO stuck low
  put_record(faults, false, 0xFFFF, 0xFFFF);                                 // MISO stuck high
  put_record(faults, false, diag_ok, data_reply(2003, false));
  write("as5047p", "failures", faults);
}

Bytes command(std::uint8_t kind, const char* controller) {
  Bytes b{kind};
  char field[sizeof(balancer_msg_dds__Command_::controller)] = {};
  std::strncpy(field, controller, sizeof field - 1);
  b.insert(b.end(), field, field + sizeof field);
  for (int i = 0; i < 8; ++i) b.push_back(i == 0 ? 7 : 0);  // sequence number 7
  return b;
}

void command_seeds() {
  write("command", "arm", command(0, ""));
  write("command", "disarm", command(1, ""));
  write("command", "estop", command(2, ""));
  for (const char* name : {"lqr", "pid", "switching", "weighted", "load-lqr"}) {
    write("command", std::string("select-") + name, command(3, name));
  }
  write("command", "select-unknown", command(3, "fast"));
  write("command", "arm-with-name", command(0, "lqr"));
  write("command", "identify-gap", command(4, ""));
  write("command", "identify-gap-with-name", command(4, "lqr"));
  Bytes junk = command(2, "");
  std::memset(junk.data() + 1, 'x', sizeof(balancer_msg_dds__Command_::controller));
  write("command", "estop-unterminated", junk);
  write("command", "unknown-9", command(9, ""));
}

void config_seeds(const fs::path& source) {
  const std::string robot = read_text(source / "config/paper-robot.yaml");
  const auto text = [](const std::string& s) { return Bytes(s.begin(), s.end()); };
  write("config", "paper-robot", text(robot));
  // fuzz_config.cpp's two-file form: a lockstep overlay, which also clears the Cyclone file
  // (relative to config/, not to the scratch folder the two files are written to).
  write("config", "paper-robot-lockstep-overlay",
        text(robot + "\n#--- overlay ---\n" + read_text(source / "config/lockstep.yaml") +
             "telemetry:\n  cyclone_config: \"\"\n"));
  std::string misspelt = robot;
  misspelt.replace(misspelt.find("gravity_mps2"), 12, "gravity_mps");
  write("config", "paper-robot-misspelt-key", text(misspelt));
  write("config", "not-a-map", text("- robot\n- control\n"));
}

// State_'s CDR body: each field aligned to its own size (XCDR1), from the body's start.
std::size_t state_cdr_body_bytes() {
  std::size_t n = 0;
  dds::for_each_field(balancer_msg_dds__State_{}, [&](const char*, const auto& v) {
    n = (n + sizeof v - 1) / sizeof v * sizeof v + sizeof v;
  });
  return n;
}

// MCAP files as the recorders write them: the state schema the build wrote from the field
// tables, messages of plain little-endian CDR (a State_ of zeros but its sequence number and
// tilt), a chunk of two.
void mcap_seeds() {
  const std::string state(dds::msg_definition::kState);
  const std::string event(dds::msg_definition::kEvent);
  const auto file = [&](const std::string& name, int messages) {
    const fs::path path = fs::temp_directory_path() / ("balancer-seed-" + name + ".mcap");
    {
      mcap::McapWriter w(path.string(), "ros2", "make_seeds", 300);
      const auto s = w.add_schema("balancer/msg/State", "ros2msg", state);
      const auto e = w.add_schema("balancer/msg/Event", "ros2msg", event);
      const auto ch = w.add_channel(s, "/balancer/state", "cdr", {{"offered_qos_profiles", ""}});
      (void)w.add_channel(e, "/balancer/events", "cdr", {});
      for (int i = 0; i < messages; ++i) {
        Bytes cdr(4 + state_cdr_body_bytes(), 0);
        cdr[1] = 0x01;
        cdr[12] = static_cast<std::uint8_t>(i);
        const double tilt = 0.01 * i;
        std::memcpy(cdr.data() + 20, &tilt, sizeof tilt);
        const auto t = static_cast<std::uint64_t>(i) * 1'000'000;
        w.write(ch, static_cast<std::uint32_t>(i), t, t, cdr);
      }
    }
    const std::string bytes = read_text(path);
    fs::remove(path);
    write("mcap", name, Bytes(bytes.begin(), bytes.end()));
  };
  file("state-5", 5);
  file("no-messages", 0);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: make_seeds CORPUS_DIR (fuzz/corpus)\n";
    return 2;
  }
  corpus = argv[1];
  vesc_seeds();
  j1939_seeds();
  as5047p_seeds();
  command_seeds();
  config_seeds(BALANCER_SOURCE_DIR);
  mcap_seeds();
  std::cout << "make_seeds: wrote the seeds under " << corpus.string() << "\n";
  return 0;
}
