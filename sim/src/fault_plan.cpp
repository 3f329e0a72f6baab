#include "balancer/sim/fault_plan.hpp"

#include <array>
#include <charconv>
#include <cmath>
#include <stdexcept>

#include "balancer/drivers/nanoseconds.hpp"

namespace balancer {
namespace {

// What follows a kind's name: a side, a number (with its unit and range), both, or nothing.
struct KindSpec {
  FaultKind kind;
  const char* name;
  bool side;
  const char* number;  ///< the number's name for messages, or nullptr: none
  double min, max;
  const char* help;
};

constexpr std::array<KindSpec, 12> kKinds{{
    {FaultKind::kImuSilent, "imu-silent", false, nullptr, 0, 0, "the IMU sends nothing"},
    {FaultKind::kMotorSilent, "motor-silent", true, nullptr, 0, 0,
     "that VESC sends no status frames (it still obeys commands)"},
    {FaultKind::kBatteryMissing, "battery-missing", true, nullptr, 0, 0,
     "that VESC sends no STATUS_5 (input voltage)"},
    {FaultKind::kBatteryReading, "battery-reading", true, "V", 0, 60,
     "that VESC reports an input voltage of V; the battery is fine"},
    {FaultKind::kUnderVoltage, "under-voltage", false, "V", 0, 60,
     "the battery sags to V: both bridges and both readings"},
    {FaultKind::kVescFault, "vesc-fault", true, "CODE", 1, 255,
     "its firmware faults with mc_fault_code CODE (2 under-voltage, 4 over-current, 5 FET "
     "over-temperature...): it lets go of the motor and reports CODE to COMM_GET_VALUES"},
    {FaultKind::kOverTemperature, "over-temperature", true, "C", -40, 200,
     "its FETs at C degrees (STATUS_4)"},
    {FaultKind::kEncoderParity, "encoder-parity", false, "N", 1, 1e6,
     "N periods of encoder replies with a wrong parity bit"},
    {FaultKind::kEncoderError, "encoder-error", false, "N", 1, 1e6,
     "N periods of encoder replies with the error flag (EF) set"},
    {FaultKind::kEncoderZero, "encoder-zero", false, nullptr, 0, 0,
     "MISO stuck low: every encoder reply 0x0000 (an SPI device that is not there)"},
    {FaultKind::kEncoderOne, "encoder-one", false, nullptr, 0, 0,
     "MISO stuck high: every encoder reply 0xFFFF"},
    {FaultKind::kCorruptFrames, "corrupt-frames", false, "N", 1, 1e6,
     "one malformed frame per period for N periods: short VESC status, short STATUS_5, an "
     "unknown VESC packet, short ARI and ACCS, in turn"},
}};

double number(std::string_view s, const std::string& what) {
  double v = 0.0;
  const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
  if (s.empty() || r.ec != std::errc{} || r.ptr != s.data() + s.size() || !std::isfinite(v))
    throw std::invalid_argument(what + ": '" + std::string(s) + "' is not a number");
  return v;
}

}  // namespace

Fault parse_fault(std::string_view text) {
  const std::string whole = "--fault '" + std::string(text) + "'";
  const auto at = text.find('@');
  if (at == std::string_view::npos)
    throw std::invalid_argument(whole + ": expected KIND[:ARG]@T[+DURATION]");
  std::string_view head = text.substr(0, at);
  std::string_view when = text.substr(at + 1);
  const std::string_view name = head.substr(0, head.find(':'));
  const KindSpec* spec = nullptr;
  for (const KindSpec& k : kKinds) {
    if (name == k.name) spec = &k;
  }
  if (spec == nullptr)
    throw std::invalid_argument(whole + ": unknown kind '" + std::string(name) + "'; kinds:\n" +
                                fault_kinds_help());
  std::vector<std::string_view> args;
  for (auto colon = head.find(':'); colon != std::string_view::npos;) {
    head = head.substr(colon + 1);
    colon = head.find(':');
    args.push_back(head.substr(0, colon));
  }
  const std::size_t wanted = (spec->side ? 1 : 0) + (spec->number != nullptr ? 1 : 0);
  if (args.size() != wanted) {
    std::string form = spec->name;
    if (spec->side) form += ":left|right";
    if (spec->number != nullptr) form += std::string(":") + spec->number;
    throw std::invalid_argument(whole + ": " + spec->name + " takes " + form);
  }
  Fault f;
  f.kind = spec->kind;
  std::size_t i = 0;
  if (spec->side) {
    if (args[i] != "left" && args[i] != "right")
      throw std::invalid_argument(whole + ": side '" + std::string(args[i]) +
                                  "' is neither left nor right");
    f.side = args[i++] == "left" ? 0 : 1;
  }
  if (spec->number != nullptr) {
    f.value = number(args[i], whole + ": " + spec->number);
    if (f.value < spec->min || f.value > spec->max)
      throw std::invalid_argument(whole + ": " + spec->number + " must be within " +
                                  std::to_string(spec->min) + ".." + std::to_string(spec->max));
    if ((std::string_view(spec->number) == "N" || std::string_view(spec->number) == "CODE") &&
        f.value != std::floor(f.value))
      throw std::invalid_argument(whole + ": " + spec->number + " must be a whole number");
  }
  const auto plus = when.find('+');
  const double t = number(when.substr(0, plus), whole + ": T");
  if (t < 0.0) throw std::invalid_argument(whole + ": T must be >= 0 s");
  f.start_ns = seconds_to_ns(t);
  if (plus != std::string_view::npos) {
    const double d = number(when.substr(plus + 1), whole + ": DURATION");
    if (d <= 0.0) throw std::invalid_argument(whole + ": DURATION must be > 0 s");
    if (spec->number != nullptr && std::string_view(spec->number) == "N")
      throw std::invalid_argument(whole + ": " + spec->name + " lasts N periods, no +DURATION");
    f.end_ns = f.start_ns + seconds_to_ns(d);
  }
  return f;
}

std::string fault_kinds_help() {
  std::string s;
  for (const KindSpec& k : kKinds) {
    std::string form = k.name;
    if (k.side) form += ":left|right";
    if (k.number != nullptr) form += std::string(":") + k.number;
    s += "  " + form + ": " + k.help + "\n";
  }
  return s;
}

FaultPlan::FaultPlan(std::vector<Fault> faults, std::int64_t period_ns)
    : faults_(std::move(faults)) {
  for (Fault& f : faults_) {
    if (f.kind == FaultKind::kEncoderParity || f.kind == FaultKind::kEncoderError ||
        f.kind == FaultKind::kCorruptFrames) {
      f.end_ns = f.start_ns + static_cast<std::int64_t>(f.value) * period_ns;
    }
  }
}

const Fault* FaultPlan::active(FaultKind kind, std::int64_t t_ns, int side) const noexcept {
  for (const Fault& f : faults_) {
    if (f.kind == kind && (side < 0 || f.side == side) && f.active(t_ns)) return &f;
  }
  return nullptr;
}

}  // namespace balancer
