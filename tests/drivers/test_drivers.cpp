// Byte-exact encoders and decoders, against vectors worked out by hand from the protocol facts
// in shared/reference/protocols.md (section numbers in the comments), not from the code.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <numbers>
#include <vector>

#include "balancer/drivers/as5047p.hpp"
#include "balancer/drivers/can_bits.hpp"
#include "balancer/drivers/j1939_imu.hpp"
#include "balancer/drivers/socketcan_bus.hpp"
#include "balancer/drivers/spi_device.hpp"
#include "balancer/drivers/vesc_motor.hpp"
#include "balancer/drivers/vesc_protocol.hpp"

namespace balancer {
namespace {

can_frame make(canid_t id, std::vector<std::uint8_t> bytes) {
  can_frame f{};
  f.can_id = id;
  f.len = static_cast<std::uint8_t>(bytes.size());
  if (!bytes.empty()) std::memcpy(f.data, bytes.data(), bytes.size());
  return f;
}

void expect_bytes(const can_frame& f, canid_t id, std::vector<std::uint8_t> bytes) {
  EXPECT_EQ(f.can_id, id);
  ASSERT_EQ(f.len, bytes.size());
  for (std::size_t i = 0; i < bytes.size(); ++i) EXPECT_EQ(f.data[i], bytes[i]) << "byte " << i;
}

// --- VESC (1.1-1.3) ---
TEST(Vesc, CommandsAreBigEndianScaledInt32) {
  // 51 A to VESC 23: the example of the VESC documentation: ID 0x117, 51000 = 0x0000C738.
  expect_bytes(vesc::set_current(23, 51.0), CAN_EFF_FLAG | 0x117, {0x00, 0x00, 0xC7, 0x38});
  // duty 0.25 to all: 25000 = 0x61A8.
  expect_bytes(vesc::set_duty(255, 0.25), CAN_EFF_FLAG | 0x0FF, {0x00, 0x00, 0x61, 0xA8});
  // duty -0.5 to VESC 5: -50000 = 0xFFFF3CB0.
  expect_bytes(vesc::set_duty(5, -0.5), CAN_EFF_FLAG | 0x005, {0xFF, 0xFF, 0x3C, 0xB0});
  // duty beyond +-1 is clamped: 100000 = 0x000186A0.
  expect_bytes(vesc::set_duty(5, 3.0), CAN_EFF_FLAG | 0x005, {0x00, 0x01, 0x86, 0xA0});
}

// A NaN cast to int32 is undefined (INT32_MIN on x86-64: full reverse to the firmware). The
// codec refuses non-finite values: a duty of NaN or infinity goes out as zero, a stop.
TEST(Vesc, NonFiniteValuesGoOutAsZero) {
  for (const double bad : {std::nan(""), double{INFINITY}, double{-INFINITY}}) {
    expect_bytes(vesc::set_duty(5, bad), CAN_EFF_FLAG | 0x005, {0, 0, 0, 0});
    expect_bytes(vesc::set_current(5, bad), CAN_EFF_FLAG | 0x105, {0, 0, 0, 0});
    const auto s = vesc::decode_status5(vesc::encode_status5(5, {7, bad}));
    ASSERT_TRUE(s.has_value());
    EXPECT_EQ(s->input_V, 0.0);
  }
}

TEST(Vesc, StatusFramesDecode) {
  // STATUS (9) from VESC 5: ERPM -1000 = FFFFFC18, 12.3 A = 123 = 007B, duty -0.25 = -250 = FF06.
  const auto s1 = vesc::decode_status1(
      make(CAN_EFF_FLAG | 0x0905, {0xFF, 0xFF, 0xFC, 0x18, 0x00, 0x7B, 0xFF, 0x06}));
  ASSERT_TRUE(s1);
  EXPECT_EQ(s1->erpm, -1000);
  EXPECT_DOUBLE_EQ(s1->current_A, 12.3);
  EXPECT_DOUBLE_EQ(s1->duty, -0.25);
  // STATUS_5 (27 = 0x1B): tachometer 123456 = 0001E240, 12.1 V = 121 = 0079.
  const auto s5 = vesc::decode_status5(
      make(CAN_EFF_FLAG | 0x1B05, {0x00, 0x01, 0xE2, 0x40, 0x00, 0x79, 0x00, 0x00}));
  ASSERT_TRUE(s5);
  EXPECT_EQ(s5->tachometer, 123456);
  EXPECT_DOUBLE_EQ(s5->input_V, 12.1);
  // STATUS_4 (16 = 0x10): FET 45.5 C = 455 = 01C7; motor -3.2 C = -32 = FFE0; 1.5 A = 15 = 000F;
  // PID position 90 deg = 4500 = 1194.
  const auto s4 = vesc::decode_status4(
      make(CAN_EFF_FLAG | 0x1005, {0x01, 0xC7, 0xFF, 0xE0, 0x00, 0x0F, 0x11, 0x94}));
  ASSERT_TRUE(s4);
  EXPECT_DOUBLE_EQ(s4->fet_temp_C, 45.5);
  EXPECT_DOUBLE_EQ(s4->motor_temp_C, -3.2);
  EXPECT_DOUBLE_EQ(s4->input_current_A, 1.5);
  EXPECT_DOUBLE_EQ(s4->pid_pos_deg, 90.0);
}

TEST(Vesc, EncodersAreTheDecodersInverse) {
  expect_bytes(vesc::encode_status1(5, {-1000, 12.3, -0.25}), CAN_EFF_FLAG | 0x0905,
               {0xFF, 0xFF, 0xFC, 0x18, 0x00, 0x7B, 0xFF, 0x06});
  expect_bytes(vesc::encode_status5(5, {123456, 12.1}), CAN_EFF_FLAG | 0x1B05,
               {0x00, 0x01, 0xE2, 0x40, 0x00, 0x79, 0x00, 0x00});
  EXPECT_DOUBLE_EQ(*vesc::decode_duty(vesc::set_duty(5, -0.5)), -0.5);
  EXPECT_DOUBLE_EQ(*vesc::decode_current(vesc::set_current(23, 51.0)), 51.0);
}

TEST(Vesc, ForeignFramesAreNotVesc) {
  EXPECT_FALSE(vesc::address_of(make(0x105, {1, 2, 3, 4})));  // standard frame
  EXPECT_FALSE(
      vesc::address_of(make(CAN_EFF_FLAG | 0x0CF02A80, {0, 0, 0, 0, 0, 0, 0, 0})));  // J1939
  EXPECT_FALSE(vesc::address_of(make(CAN_EFF_FLAG | CAN_RTR_FLAG | 0x0905, {})));
  EXPECT_FALSE(vesc::decode_status1(make(CAN_EFF_FLAG | 0x0905, {0, 0, 0, 0, 0, 0})));  // DLC 6
  EXPECT_FALSE(
      vesc::decode_status1(make(CAN_EFF_FLAG | 0x1B05, {0, 0, 0, 0, 0, 0, 0, 0})));  // a STATUS_5
}

// The fault code, asked of VESC 1 by a host with id 254 (0xFE), as the firmware's sources frame
// it (docs/vesc-fault-code.md): CAN_PACKET_PROCESS_SHORT_BUFFER (8) to 0x801, [sender 0xFE, send
// mode 0, COMM_GET_VALUES_SELECTIVE 0x32, mask 0x00008000 = bit 15, the fault code]; the answer
// to 0x8FE: [VESC 1, send mode 1, 0x32, the mask echoed, the code].
TEST(Vesc, FaultCodeRequestAndAnswerInOneFrameEach) {
  expect_bytes(vesc::request_fault_code(1, 0xFE), CAN_EFF_FLAG | 0x801,
               {0xFE, 0x00, 0x32, 0x00, 0x00, 0x80, 0x00});
  const can_frame answer =
      make(CAN_EFF_FLAG | 0x8FE, {0x01, 0x01, 0x32, 0x00, 0x00, 0x80, 0x00, 0x05});
  const auto r = vesc::decode_fault_reply(answer, 0xFE);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->from, 1);
  EXPECT_EQ(r->code, 5);  // FAULT_CODE_OVER_TEMP_FET
  EXPECT_STREQ(vesc::fault_name(5), "OVER_TEMP_FET");
  EXPECT_STREQ(vesc::fault_name(30), "PHASE_OUTPUT_ERROR");
  EXPECT_STREQ(vesc::fault_name(31), "unknown");
  expect_bytes(vesc::encode_fault_reply(1, 0xFE, 5), CAN_EFF_FLAG | 0x8FE,
               {0x01, 0x01, 0x32, 0x00, 0x00, 0x80, 0x00, 0x05});
  EXPECT_EQ(vesc::decode_fault_request(vesc::request_fault_code(1, 0xFE), 1), 0xFE);
  // Not an answer: to another host, a request (send mode 0), another mask, another length.
  EXPECT_FALSE(vesc::decode_fault_reply(answer, 0xFD));
  can_frame request_mode = answer;
  request_mode.data[1] = 0;
  EXPECT_FALSE(vesc::decode_fault_reply(request_mode, 0xFE));
  can_frame other_mask = answer;
  other_mask.data[5] = 0x81;
  EXPECT_FALSE(vesc::decode_fault_reply(other_mask, 0xFE));
  can_frame cut = answer;
  cut.len = 7;
  EXPECT_FALSE(vesc::decode_fault_reply(cut, 0xFE));
}

TEST(VescMotor, TakesItsOwnAnswerTemperaturesAndCountsShortStatus) {
  VescMotor left(1, 0xFE), right(2, 0xFE);
  const can_frame answer_from_2 = vesc::encode_fault_reply(2, 0xFE, 4);
  EXPECT_FALSE(left.on_frame(answer_from_2, 10)) << "the other VESC's answer";
  EXPECT_TRUE(right.on_frame(answer_from_2, 10));
  EXPECT_EQ(right.status().fault_code, 4);
  EXPECT_EQ(right.status().last_fault_ns, 10);
  EXPECT_EQ(left.status().last_fault_ns, 0);
  // STATUS_4 of VESC 1: FET 81.2 C = 812 = 032C.
  EXPECT_TRUE(left.on_frame(make(CAN_EFF_FLAG | 0x1001, {0x03, 0x2C, 0, 0, 0, 0, 0, 0}), 20));
  EXPECT_DOUBLE_EQ(left.status().fet_temp_C, 81.2);
  EXPECT_EQ(left.status().last_temp_ns, 20);
  // A STATUS cut to 5 bytes is consumed and counted, and refreshes nothing.
  EXPECT_TRUE(left.on_frame(make(CAN_EFF_FLAG | 0x0901, {0, 0, 0, 0, 0}), 30));
  EXPECT_EQ(left.status().rejected_frames, 1u);
  EXPECT_EQ(left.status().last_status_ns, 0);
  // Its own request, seen on the bus (another host asking): not a status, not consumed.
  EXPECT_FALSE(left.on_frame(vesc::request_fault_code(1, 0xFD), 40));
  // The answers reach it through its filters: one for the answers to the host.
  bool answers_pass = false;
  for (const can_filter& f : left.filters()) {
    answers_pass |= (answer_from_2.can_id & f.can_mask) == (f.can_id & f.can_mask);
  }
  EXPECT_TRUE(answers_pass);
}

// --- J1939 IMU (3.1-3.3) ---
TEST(J1939, IdentifiersOfTheAceinnaDefaults) {
  EXPECT_EQ(j1939::make_can_id({3, j1939::kPgnAngularRate, 0x80}), CAN_EFF_FLAG | 0x0CF02A80u);
  EXPECT_EQ(j1939::make_can_id({2, j1939::kPgnAcceleration, 0x80}), CAN_EFF_FLAG | 0x08F02D80u);
  EXPECT_EQ(j1939::make_can_id({3, j1939::kPgnSlope, 0x80}), CAN_EFF_FLAG | 0x0CF02980u);
  const auto id = j1939::parse_can_id(CAN_EFF_FLAG | 0x0CF02A80u);
  ASSERT_TRUE(id);
  EXPECT_EQ(id->priority, 3);
  EXPECT_EQ(id->pgn, 0xF02Au);
  EXPECT_EQ(id->source_address, 0x80);
  // PDU1 (PF < 240): the PS byte is a destination, not part of the PGN. Request 0xEA00 to 0x80.
  EXPECT_EQ(j1939::parse_can_id(CAN_EFF_FLAG | 0x18EA80F9u)->pgn, 0xEA00u);
}

TEST(J1939, AngularRateLittleEndianWithOffset) {
  // pitch +10 deg/s: (10 + 250) * 128 = 33280 = 0x8200 -> 00 82; roll 0 -> 32000 = 0x7D00 -> 00 7D;
  // yaw -250 deg/s -> 0 -> 00 00.
  const can_frame f =
      make(CAN_EFF_FLAG | 0x0CF02A80u, {0x00, 0x82, 0x00, 0x7D, 0x00, 0x00, 0xFF, 0x00});
  const auto r = j1939::decode_angular_rate(f);
  ASSERT_TRUE(r.value) << static_cast<int>(r.error);
  EXPECT_NEAR(r.value->pitch_rad_s, 10.0 * std::numbers::pi / 180.0, 1e-12);
  EXPECT_NEAR(r.value->roll_rad_s, 0.0, 1e-12);
  EXPECT_NEAR(r.value->yaw_rad_s, -250.0 * std::numbers::pi / 180.0, 1e-12);
  j1939::AngularRate in;
  in.pitch_rad_s = 10.0 * std::numbers::pi / 180.0;
  in.yaw_rad_s = -250.0 * std::numbers::pi / 180.0;
  expect_bytes(j1939::encode_angular_rate(3, 0x80, in), CAN_EFF_FLAG | 0x0CF02A80u,
               {0x00, 0x82, 0x00, 0x7D, 0x00, 0x00, 0xC0, 0x00});
}

TEST(J1939, AccelerationLittleEndianWithOffset) {
  // lateral 0 -> 32000 = 7D00; longitudinal 9.81 -> 32981 = 80D5; vertical -9.81 -> 31019 = 792B.
  j1939::Acceleration a{0.0, 9.81, -9.81};
  const can_frame f = j1939::encode_acceleration(2, 0x80, a);
  expect_bytes(f, CAN_EFF_FLAG | 0x08F02D80u, {0x00, 0x7D, 0xD5, 0x80, 0x2B, 0x79, 0x80, 0x00});
  const auto d = j1939::decode_acceleration(f);
  ASSERT_TRUE(d.value);
  EXPECT_NEAR(d.value->longitudinal_mps2, 9.81, 1e-9);
  EXPECT_NEAR(d.value->vertical_mps2, -9.81, 1e-9);
}

TEST(J1939, InvalidFramesAreRejectedWithAReason) {
  using E = j1939::DecodeError;
  EXPECT_EQ(j1939::decode_angular_rate(
                make(CAN_EFF_FLAG | 0x0CF02A80u, {0x00, 0xFB, 0, 0x7D, 0, 0x7D, 0, 0}))
                .error,
            E::kNotAvailable);  // raw 0xFB00
  EXPECT_EQ(j1939::decode_angular_rate(
                make(CAN_EFF_FLAG | 0x0CF02A80u, {0, 0x7D, 0, 0x7D, 0, 0x7D, 0x02, 0}))
                .error,
            E::kSensorError);  // pitch figure of merit 2
  EXPECT_EQ(
      j1939::decode_angular_rate(make(CAN_EFF_FLAG | 0x0CF02A80u, {0, 0x7D, 0, 0x7D, 0, 0x7D, 0}))
          .error,
      E::kBadLength);
  EXPECT_EQ(
      j1939::decode_angular_rate(make(CAN_EFF_FLAG | 0x0CF02980u, {0, 0, 0, 0, 0, 0, 0, 0})).error,
      E::kWrongPgn);
  EXPECT_EQ(j1939::decode_acceleration(
                make(CAN_EFF_FLAG | 0x08F02D80u, {0, 0x7D, 0, 0x7D, 0, 0x7D, 0x20, 0}))
                .error,
            E::kSensorError);  // vertical figure of merit 2
}

// A non-finite measurement goes out as J1939's "not available", which the decoder rejects.
TEST(J1939, NonFiniteValuesGoOutAsNotAvailable) {
  const can_frame rate = j1939::encode_angular_rate(3, 0x80, {.pitch_rad_s = std::nan("")});
  EXPECT_EQ(rate.data[0], 0xFF);
  EXPECT_EQ(rate.data[1], 0xFF);
  EXPECT_EQ(j1939::decode_angular_rate(rate).error, j1939::DecodeError::kNotAvailable);
  for (const double inf : {double{INFINITY}, double{-INFINITY}}) {  // not a full-scale reading
    const can_frame r = j1939::encode_angular_rate(3, 0x80, {.pitch_rad_s = inf});
    EXPECT_EQ(j1939::decode_angular_rate(r).error, j1939::DecodeError::kNotAvailable) << inf;
  }
  // A huge finite rate (whose deg/s overflows to infinity) is full scale: 250 deg/s.
  const auto huge =
      j1939::decode_angular_rate(j1939::encode_angular_rate(3, 0x80, {.pitch_rad_s = 1e308}));
  ASSERT_TRUE(huge.value) << "the fuzzer's find: fuzz/corpus/j1939/crash-huge-finite-rate-...";
  EXPECT_NEAR(huge.value->pitch_rad_s, 250.0 * std::numbers::pi / 180.0, 1e-3);
  const can_frame late = j1939::encode_angular_rate(3, 0x80, {.latency_s = INFINITY});
  EXPECT_EQ(late.data[7], 0xFF) << "latency not available";
  const can_frame accel = j1939::encode_acceleration(2, 0x80, {0.0, -INFINITY, 9.81});
  EXPECT_EQ(j1939::decode_acceleration(accel).error, j1939::DecodeError::kNotAvailable);
}

// --- AS5047P (4.2, 4.3, 6.4) ---
TEST(As5047p, CommandWordsOfTheRegisterTable) {
  EXPECT_EQ(as5047p::read_command(as5047p::kAngleCom), 0xFFFF);
  EXPECT_EQ(as5047p::read_command(as5047p::kErrfl), 0x4001);
  EXPECT_EQ(as5047p::read_command(as5047p::kDiaagc), 0xFFFC);
  EXPECT_EQ(as5047p::read_command(as5047p::kNop), 0xC000);
  EXPECT_EQ(as5047p::read_command(0x3FFD), 0x7FFD);  // MAG
  EXPECT_EQ(as5047p::read_command(0x0018), 0xC018);  // SETTINGS1
}

TEST(As5047p, RepliesCarryParityAndTheErrorFlag) {
  // 0x1234 has five 1-bits: bit 15 set -> 0x9234. With EF: 0x5234 has six -> bit 15 clear.
  EXPECT_EQ(as5047p::data_reply(0x1234, false), 0x9234);
  EXPECT_EQ(as5047p::data_reply(0x1234, true), 0x5234);
  const auto good = as5047p::decode(0x9234);
  EXPECT_TRUE(good.parity_ok);
  EXPECT_FALSE(good.error_flag);
  EXPECT_EQ(good.data, 0x1234);
  EXPECT_FALSE(as5047p::decode(0x9235).parity_ok);  // one bit flipped
  EXPECT_TRUE(as5047p::decode(0x5234).error_flag);
}

// A pipelined AS5047P written from the datasheet's description: each frame's reply is the
// register addressed by the previous frame; EF is set after a bad-parity command until ERRFL is
// read.
class FakeAs5047p final : public SpiDevice {
 public:
  std::uint16_t angle = 0;
  int corrupt_frame = -1;  ///< flip a bit of this reply of the next message
  bool fail_transfer = false;
  int stuck = -1;  ///< MISO stuck: every reply bit reads this (0 or 1)
  std::vector<std::uint16_t> commands;
  bool transfer(std::span<const std::uint16_t> tx, std::span<std::uint16_t> rx) noexcept override {
    if (fail_transfer) return false;
    for (std::size_t i = 0; i < tx.size(); ++i) {
      commands.push_back(tx[i]);
      rx[i] = stuck < 0 ? pending_ : (stuck ? 0xFFFF : 0x0000);
      if (static_cast<int>(i) == corrupt_frame) rx[i] ^= 0x0001;
      const std::uint16_t address = tx[i] & 0x3FFF;
      if (!as5047p::parity_ok(tx[i])) {
        error_ = true;
        pending_ = as5047p::data_reply(0, error_);
      } else if (address == as5047p::kErrfl) {
        pending_ = as5047p::data_reply(error_ ? 0x4 : 0x0, false);  // PARERR
        error_ = false;
      } else if (address == as5047p::kDiaagc) {
        pending_ = as5047p::data_reply(as5047p::kDiaagcLf | 0x5A, error_);  // LF, some AGC
      } else {
        pending_ = as5047p::data_reply(angle, error_);
      }
    }
    corrupt_frame = -1;
    return true;
  }
  void send_bad_parity_command() {
    std::uint16_t rx[1];
    const std::uint16_t bad[1] = {0x7FFF};  // ANGLECOM read with the wrong parity bit
    (void)transfer(bad, rx);
  }

 private:
  std::uint16_t pending_ = 0;
  bool error_ = false;
};

TEST(As5047pEncoder, UnwrapsOverTurnsBothWays) {
  FakeAs5047p chip;
  As5047pEncoder enc(chip);
  const double step = 2 * std::numbers::pi / 16384;
  chip.angle = 16000;
  auto r = enc.read();
  ASSERT_TRUE(r.valid);
  EXPECT_NEAR(r.angle_rad, 16000 * step, 1e-12);
  chip.angle = 300;  // forward through zero
  r = enc.read();
  EXPECT_NEAR(r.angle_rad, (16384 + 300) * step, 1e-12);
  chip.angle = 16383;  // back through zero
  r = enc.read();
  EXPECT_NEAR(r.angle_rad, 16383 * step, 1e-12);
  // Each read sent ANGLECOM then DIAAGC (the fresh angle is the second reply).
  ASSERT_EQ(chip.commands.size(), 6u);
  for (std::size_t i = 0; i < 6; ++i) EXPECT_EQ(chip.commands[i], i % 2 == 0 ? 0xFFFF : 0xFFFC);
}

TEST(As5047pEncoder, BadParityErrorFlagAndFailedTransfersAreCountedNotUsed) {
  FakeAs5047p chip;
  As5047pEncoder enc(chip);
  chip.angle = 1000;
  ASSERT_TRUE(enc.read().valid);
  chip.corrupt_frame = 0;  // the first reply is not the one used
  EXPECT_TRUE(enc.read().valid);
  EXPECT_EQ(enc.counters().parity_errors, 0u);
  chip.corrupt_frame = 1;  // the angle itself
  EXPECT_FALSE(enc.read().valid);
  EXPECT_EQ(enc.counters().parity_errors, 1u);
  chip.send_bad_parity_command();  // the chip now sets EF
  EXPECT_FALSE(enc.read().valid);
  EXPECT_EQ(enc.counters().error_flags, 1u);
  EXPECT_FALSE(enc.read().valid);  // this read clears ERRFL
  EXPECT_EQ(chip.commands[chip.commands.size() - 2], 0x4001);
  EXPECT_EQ(enc.last_error_register(), 0x4);  // PARERR
  EXPECT_TRUE(enc.read().valid);
  chip.fail_transfer = true;
  EXPECT_FALSE(enc.read().valid);
  EXPECT_EQ(enc.counters().transfer_failures, 1u);
}

// A disconnected chip: MISO low reads 0x0000 (even parity, EF clear: angle 0 to a parity check),
// MISO high reads 0xFFFF. Neither is an angle; a real angle of 0 still is.
TEST(As5047pEncoder, AStuckDataLineIsNotAnAngle) {
  FakeAs5047p chip;
  As5047pEncoder enc(chip);
  chip.angle = 0;
  ASSERT_TRUE(enc.read().valid);
  const auto zero = enc.read();
  ASSERT_TRUE(zero.valid) << "a shaft at count 0 is a real reading";
  EXPECT_EQ(zero.counts, 0);
  for (const int level : {0, 1}) {
    chip.stuck = level;
    for (int i = 0; i < 5; ++i) EXPECT_FALSE(enc.read().valid) << "stuck " << level;
  }
  EXPECT_EQ(enc.counters().stuck_replies, 10u);
  EXPECT_EQ(enc.counters().parity_errors, 0u);
  chip.stuck = -1;   // reconnected
  (void)enc.read();  // its first DIAAGC reply is the stuck line's last word
  EXPECT_TRUE(enc.read().valid);
}

// --- spidev message layout (6.3, 6.4) ---
TEST(Spidev, EachFrameIsOneTransferWithCsReleasedBetween) {
  SpidevConfig c;
  c.speed_hz = 4000000;
  c.bits_per_word = 8;
  c.cs_high_delay_us = 1;
  const std::uint16_t tx[2] = {0x4001, 0xFFFF};
  std::uint8_t tx_bytes[4], rx_bytes[4] = {0x9A, 0xBC, 0x12, 0x34};
  spi_ioc_transfer x[2];
  ASSERT_EQ(build_spi_transfers(c, tx, tx_bytes, rx_bytes, x), 2u);
  EXPECT_EQ(tx_bytes[0], 0x40);  // MSB first
  EXPECT_EQ(tx_bytes[1], 0x01);
  EXPECT_EQ(tx_bytes[2], 0xFF);
  EXPECT_EQ(x[0].len, 2u);
  EXPECT_EQ(x[0].tx_buf, reinterpret_cast<std::uintptr_t>(tx_bytes));
  EXPECT_EQ(x[1].rx_buf, reinterpret_cast<std::uintptr_t>(rx_bytes + 2));
  EXPECT_EQ(x[0].cs_change, 1);  // CS high between frames
  EXPECT_EQ(x[1].cs_change, 0);  // and released at the end of the message
  EXPECT_EQ(x[0].delay_usecs, 1);
  EXPECT_EQ(x[0].speed_hz, 4000000u);
  EXPECT_EQ(x[0].bits_per_word, 8);
  EXPECT_EQ(x[0].pad, 0);
  std::uint16_t rx[2];
  read_spi_words(c, rx_bytes, rx);
  EXPECT_EQ(rx[0], 0x9ABC);
  EXPECT_EQ(rx[1], 0x1234);
  EXPECT_EQ(sizeof(spi_ioc_transfer), 32u);
}

TEST(Spidev, SixteenBitWordsUseCpuByteOrder) {
  SpidevConfig c;
  c.bits_per_word = 16;
  const std::uint16_t tx[1] = {0x4001};
  std::uint8_t tx_bytes[2], rx_bytes[2];
  spi_ioc_transfer x[1];
  (void)build_spi_transfers(c, tx, tx_bytes, rx_bytes, x);
  std::uint16_t back;
  std::memcpy(&back, tx_bytes, 2);
  EXPECT_EQ(back, 0x4001);
  EXPECT_EQ(x[0].bits_per_word, 16);
}

TEST(Spidev, AMissingDeviceIsNamed) {
  SpidevConfig c;
  c.device = "/dev/spidev-none.0";
  try {
    LinuxSpidev s(c);
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/dev/spidev-none.0"), std::string::npos);
  }
}

// --- SocketCAN error frames (5.4) and bus time (5.9) ---
TEST(CanErrors, DecodeBusOffPassiveCountersAndRestart) {
  CanErrorState s;
  decode_error_frame(make(CAN_ERR_FLAG | CAN_ERR_CRTL | CAN_ERR_CNT, {0, 0x20, 0, 0, 0, 0, 130, 5}),
                     s);
  EXPECT_EQ(s.level, CanErrorState::Level::kPassive);  // data[1] 0x20 = TX error-passive
  EXPECT_EQ(s.tx_error_counter, 130);
  EXPECT_EQ(s.rx_error_counter, 5);
  decode_error_frame(make(CAN_ERR_FLAG | CAN_ERR_BUSOFF, {0, 0, 0, 0, 0, 0, 0, 0}), s);
  EXPECT_EQ(s.level, CanErrorState::Level::kBusOff);
  EXPECT_EQ(s.bus_off, 1u);
  decode_error_frame(make(CAN_ERR_FLAG | CAN_ERR_RESTARTED, {0, 0, 0, 0, 0, 0, 0, 0}), s);
  EXPECT_EQ(s.level, CanErrorState::Level::kActive);
  decode_error_frame(
      make(CAN_ERR_FLAG | CAN_ERR_LOSTARB | CAN_ERR_CRTL, {7, 0x01, 0, 0, 0, 0, 0, 0}), s);
  EXPECT_EQ(s.lost_arbitration, 1u);
  EXPECT_EQ(s.rx_overflows, 1u);
  EXPECT_EQ(s.error_frames, 4u);
}

TEST(CanBits, WorstCaseFrameLengths) {
  EXPECT_EQ(worst_case_frame_bits(make(CAN_EFF_FLAG | 1, {1, 2, 3, 4})), 120u);
  EXPECT_EQ(worst_case_frame_bits(make(CAN_EFF_FLAG | 1, {1, 2, 3, 4, 5, 6, 7, 8})), 160u);
  EXPECT_EQ(worst_case_frame_bits(make(0x123, {1, 2, 3, 4, 5, 6, 7, 8})), 135u);
  EXPECT_EQ(worst_case_frame_bits(make(0x123, {})), 55u);
  BusLoadMeter m(1e6);
  for (int i = 0; i < 1000; ++i) m.add(make(CAN_EFF_FLAG | 1, {1, 2, 3, 4}));  // 1 kHz VESC command
  EXPECT_DOUBLE_EQ(m.load(1.0), 0.12);  // 120 kbit in 1 s of a 1 Mbit/s bus
}

}  // namespace
}  // namespace balancer
