// The four DDS types: their fields from the tables, and what their .msg files say besides (the
// comment at the top, the named constants). The constants mirror the C++ enumerations
// (MsgContract.ConstantsMatchTheEnumerations checks them): append, never renumber.
#include <cstddef>
#include <cstdint>
#include <string>
#include <type_traits>
#include <utility>

#include "balancer/dds/dds_schema.hpp"
#include "balancer/rt/loop/telemetry_fields.hpp"

namespace balancer::dds::schema {
namespace {

template <typename T>
constexpr bool kNoWireType = false;
template <typename T>
constexpr bool kBoundedString = false;
template <std::size_t N>
constexpr bool kBoundedString<BoundedString<N>> = true;

// A table's C++ type as the IDL and a .msg name it (idlc maps each back to that C++ type; the
// copy into the DDS types checks it, to_dds in rt/telemetry).
template <typename T>
Field field(std::string_view name, std::string_view doc) {
  const auto named = [&](std::string idl, std::string msg) {
    return Field{std::move(idl), std::move(msg), name, doc};
  };
  if constexpr (std::is_same_v<T, std::int64_t>) {
    return named("int64", "int64");
  } else if constexpr (std::is_same_v<T, std::uint64_t>) {
    return named("uint64", "uint64");
  } else if constexpr (std::is_same_v<T, std::uint32_t>) {
    return named("uint32", "uint32");
  } else if constexpr (std::is_same_v<T, std::uint8_t>) {
    return named("uint8", "uint8");
  } else if constexpr (std::is_same_v<T, bool>) {
    return named("boolean", "bool");
  } else if constexpr (std::is_same_v<T, double>) {
    return named("double", "float64");
  } else if constexpr (kBoundedString<T>) {
    const std::string n = std::to_string(T::kMaxBytes);
    return named("string<" + n + ">", "string<=" + n);
  } else {
    static_assert(kNoWireType<T>, "a telemetry field of a type the IDL has no name for here");
  }
}

#define BALANCER_SAMPLE_ROW(type, member, wire, doc) field<type>(#wire, doc),
#define BALANCER_WIRE_ROW(type, wire, doc) field<type>(#wire, doc),

Topic state() {
  return {"State",
          "balancerd's state, every cycle or decimated (topic /balancer/state). Mirrors State_ in "
          "balancer.idl.\n"
          "sequence_number counts published samples: a gap is samples lost on the way.",
          {{"CONTROLLER_LQR", 0},
           {"CONTROLLER_PID", 1},
           {"CONTROLLER_SWITCHING", 2},
           {"CONTROLLER_WEIGHTED", 3},
           {"CONTROLLER_LOAD_LQR", 4},
           {"LAW_LQR", 0},
           {"LAW_PID", 1},
           {"LAW_BACKLASH", 2},
           {"LAW_BLENDED", 3},
           {"STATE_WAITING", 0},
           {"STATE_WARMUP", 1},
           {"STATE_BALANCING", 2},
           {"STATE_FAULT", 3},
           {"STATE_FALLEN", 4},
           {"STATE_DISARMED", 5},
           {"STATE_ESTOP", 6}},
          {BALANCER_STATE_FIELDS(BALANCER_SAMPLE_ROW)}};
}

Topic diagnostics() {
  return {"Diagnostics",
          "Loop and device health, about 10 Hz (topic /balancer/diagnostics). Mirrors "
          "Diagnostics_.\n"
          "Latency and compute percentiles are since start; bus_load is over the last interval; "
          "a device\n"
          "age of -1 means nothing received yet. loop_state as in State.msg.",
          {{"CAN_ERROR_ACTIVE", 0},
           {"CAN_ERROR_WARNING", 1},
           {"CAN_ERROR_PASSIVE", 2},
           {"CAN_BUS_OFF", 3},
           {"GAP_METHOD_NONE", 0},
           {"GAP_METHOD_PLATEAUS", 1},
           {"GAP_METHOD_REBOUNDS", 2},
           {"GAP_ROUTINE_NEVER", 0},
           {"GAP_ROUTINE_RUNNING", 1},
           {"GAP_ROUTINE_DONE", 2},
           {"GAP_ROUTINE_ABORTED", 3}},
          {BALANCER_DIAGNOSTICS_FIELDS(BALANCER_SAMPLE_ROW)}};
}

Topic event() {
  return {"Event",
          "Mode changes, faults and their clearing, start and stop (topic /balancer/events). "
          "Mirrors Event_.\n"
          "The kinds are balancer::LoopEvent (rt/loop/include/balancer/rt/loop/events.hpp); value "
          "and measure are\n"
          "explained there per kind; text is the log line.",
          {{"SENSORS_FRESH", 0},
           {"BALANCING", 1},
           {"RESUMED", 2},
           {"IMU_STALE", 3},
           {"ENCODER_STALE", 4},
           {"MOTOR_STALE", 5},
           {"FELL", 6},
           {"OVERRUN", 7},
           {"CAN_ERROR_LEVEL", 8},
           {"STOP_SENT", 9},
           {"STARTED", 10},
           {"STOPPING", 11},
           {"ARMED", 12},
           {"DISARMED", 13},
           {"EMERGENCY_STOP", 14},
           {"CONTROLLER_SELECTED", 15},
           {"COMMAND_REJECTED", 16},
           {"COMMAND_QUEUE_FULL", 17},
           {"FAULT", 18},
           {"FAULT_LATCHED", 19},
           {"WAITING_UPRIGHT", 20},
           {"STARTED_DISARMED", 21},
           {"DRIVER_FAULT", 22},
           {"CAN_LINK", 23},
           {"ARM_EXPIRED", 24},
           {"GAP_ROUTINE", 25}},
          {BALANCER_EVENT_FIELDS(BALANCER_WIRE_ROW)}};
}

Topic command() {
  return {"Command",
          "Commands to balancerd, off unless enabled in its config (topic /balancer/command). "
          "Mirrors Command_.",
          {{"ARM", 0}, {"DISARM", 1}, {"ESTOP", 2}, {"SELECT_CONTROLLER", 3}, {"IDENTIFY_GAP", 4}},
          {BALANCER_COMMAND_FIELDS(BALANCER_WIRE_ROW)}};
}

#undef BALANCER_SAMPLE_ROW
#undef BALANCER_WIRE_ROW

}  // namespace

std::vector<Topic> topics() {
  return {state(), diagnostics(), event(), command()};
}

}  // namespace balancer::dds::schema
