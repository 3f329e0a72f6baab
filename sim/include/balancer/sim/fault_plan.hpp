#pragma once
// The faults balancer-sim injects into the hardware it plays (balancer-sim --fault): what a device
// stops doing, or starts getting wrong, and when, in world time. Parsed at set-up; asked every
// period (realtime: no allocation).

#include <cstdint>
#include <limits>
#include <string>
#include <string_view>
#include <vector>

namespace balancer {

enum class FaultKind : std::uint8_t {
  kImuSilent,        ///< imu-silent: no ARI or ACCS frames
  kMotorSilent,      ///< motor-silent:SIDE: that VESC sends no status frames (it still obeys)
  kBatteryMissing,   ///< battery-missing:SIDE: that VESC sends no STATUS_5
  kBatteryReading,   ///< battery-reading:SIDE:V: that VESC reports V; the battery is fine
  kUnderVoltage,     ///< under-voltage:V: the battery sags to V (both bridges, both readings)
  kVescFault,        ///< vesc-fault:SIDE:CODE: its firmware faults with mc_fault_code CODE
  kOverTemperature,  ///< over-temperature:SIDE:C: its FETs at C degrees (STATUS_4)
  kEncoderParity,    ///< encoder-parity:N: N periods of encoder replies with a wrong parity bit
  kEncoderError,     ///< encoder-error:N: N periods of replies with the error flag set
  kEncoderZero,      ///< encoder-zero: MISO stuck low, every reply 0x0000
  kEncoderOne,       ///< encoder-one: MISO stuck high, every reply 0xFFFF
  kCorruptFrames,    ///< corrupt-frames:N: one malformed frame per period, N in all
};

struct Fault {
  FaultKind kind = FaultKind::kImuSilent;
  int side = -1;       ///< 0 left, 1 right, -1 for kinds without a side
  double value = 0.0;  ///< volts, degrees C, a fault code or a count N, by kind
  std::int64_t start_ns = 0;
  std::int64_t end_ns = std::numeric_limits<std::int64_t>::max();  ///< +DURATION, else forever

  [[nodiscard]] bool active(std::int64_t t_ns) const noexcept {
    return t_ns >= start_ns && t_ns < end_ns;
  }
};

/// KIND[:ARG[:ARG]]@T[+DURATION], T and DURATION in seconds of world time. Throws
/// std::invalid_argument naming what is wrong.
[[nodiscard]] Fault parse_fault(std::string_view text);
/// Every kind with its arguments, one per line, for --help.
[[nodiscard]] std::string fault_kinds_help();

class FaultPlan {
 public:
  FaultPlan() = default;
  /// The counted kinds (encoder-parity:N, encoder-error:N, corrupt-frames:N) last N periods.
  FaultPlan(std::vector<Fault> faults, std::int64_t period_ns);
  /// The first fault of the kind (and of the side, for kinds with one) active at t_ns, or null.
  [[nodiscard]] const Fault* active(FaultKind kind, std::int64_t t_ns,
                                    int side = -1) const noexcept;
  [[nodiscard]] const std::vector<Fault>& faults() const noexcept { return faults_; }

 private:
  std::vector<Fault> faults_;
};

}  // namespace balancer
