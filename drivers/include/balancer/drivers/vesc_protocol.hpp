#pragma once
// VESC CAN protocol (vedderb/bldc comm_can.c): 29-bit IDs (packet id << 8 | controller id),
// big-endian signed payloads. Facts and sources: shared/reference/protocols.md section 1.

#include <linux/can.h>

#include <cstdint>
#include <optional>

namespace balancer::vesc {

enum class Packet : std::uint8_t {
  kSetDuty = 0,             ///< i32 duty * 100000
  kSetCurrent = 1,          ///< i32 A * 1000
  kProcessShortBuffer = 8,  ///< u8 sender id; u8 send mode; a COMM_ packet of up to 6 bytes
  kStatus1 = 9,             ///< i32 ERPM; i16 current A*10; i16 duty*1000
  kStatus4 = 16,  ///< i16 FET C*10; i16 motor C*10; i16 input current A*10; i16 PID pos deg*50
  kStatus5 = 27,  ///< i32 tachometer; i16 input voltage V*10; 2 bytes reserved
};

/// Broadcast controller id: every VESC executes it.
inline constexpr std::uint8_t kBroadcastId = 255;

/// COMM_GET_VALUES_SELECTIVE (commands.c): COMM_GET_VALUES' fields chosen by a 32-bit mask, the
/// reply starting with the command byte and the mask. Asked for the fault code alone, request
/// and reply each fit one PROCESS_SHORT_BUFFER frame, and the reply names the VESC it is from.
inline constexpr std::uint8_t kCommGetValuesSelective = 50;
inline constexpr std::uint32_t kValuesFaultCode = 1u << 15;  ///< mask bit of the fault code
/// mc_fault_code's name without FAULT_CODE_ (datatypes.h: 0 NONE ... 30 PHASE_OUTPUT_ERROR;
/// codes are only ever appended), or "unknown" beyond. Any non-zero code is a fault.
[[nodiscard]] const char* fault_name(std::uint8_t code) noexcept;

/// The host's request for a VESC's fault code: PROCESS_SHORT_BUFFER to controller_id, from
/// host_id, send mode 0 (process and answer the sender over CAN).
[[nodiscard]] can_frame request_fault_code(std::uint8_t controller_id,
                                           std::uint8_t host_id) noexcept;
struct FaultReport {
  std::uint8_t from = 0;  ///< the VESC that answered
  std::uint8_t code = 0;  ///< mc_fault_code
};
/// The answer, a PROCESS_SHORT_BUFFER to host_id (send mode 1: a reply) with the fault code;
/// nothing for any other frame.
[[nodiscard]] std::optional<FaultReport> decode_fault_reply(const can_frame& f,
                                                            std::uint8_t host_id) noexcept;
/// The simulator's side: the host id of a fault-code request to controller_id, and the answer.
[[nodiscard]] std::optional<std::uint8_t> decode_fault_request(const can_frame& f,
                                                               std::uint8_t controller_id) noexcept;
[[nodiscard]] can_frame encode_fault_reply(std::uint8_t controller_id, std::uint8_t host_id,
                                           std::uint8_t code) noexcept;

[[nodiscard]] can_frame set_duty(std::uint8_t controller_id,
                                 double duty) noexcept;  ///< clamps to +-1
[[nodiscard]] can_frame set_current(std::uint8_t controller_id, double amps) noexcept;

struct Status1 {
  std::int32_t erpm = 0;
  double current_A = 0.0;
  double duty = 0.0;
};
struct Status4 {
  double fet_temp_C = 0.0;
  double motor_temp_C = 0.0;
  double input_current_A = 0.0;
  double pid_pos_deg = 0.0;
};
struct Status5 {
  std::int32_t tachometer = 0;
  double input_V = 0.0;
};

/// The packet and controller id of an extended frame whose bits 28..16 are zero; nothing for
/// standard, RTR or error frames and for frames another protocol owns.
struct Address {
  Packet packet;
  std::uint8_t controller_id;
};
[[nodiscard]] std::optional<Address> address_of(const can_frame& f) noexcept;

[[nodiscard]] std::optional<Status1> decode_status1(const can_frame& f) noexcept;  ///< needs DLC 8
[[nodiscard]] std::optional<Status4> decode_status4(const can_frame& f) noexcept;
[[nodiscard]] std::optional<Status5> decode_status5(const can_frame& f) noexcept;
/// Commands, as a VESC decodes them (used by the simulator).
[[nodiscard]] std::optional<double> decode_duty(const can_frame& f) noexcept;     ///< DLC >= 4
[[nodiscard]] std::optional<double> decode_current(const can_frame& f) noexcept;  ///< DLC 4

/// Status frames as the firmware sends them (used by the simulator).
[[nodiscard]] can_frame encode_status1(std::uint8_t id, const Status1& s) noexcept;
[[nodiscard]] can_frame encode_status4(std::uint8_t id, const Status4& s) noexcept;
[[nodiscard]] can_frame encode_status5(std::uint8_t id, const Status5& s) noexcept;

}  // namespace balancer::vesc
