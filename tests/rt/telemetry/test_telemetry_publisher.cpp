// balancerd's publisher thread against DDS peers on loopback in the same process: what the loop
// pushes arrives field by field, commands are validated before the loop sees them, and every
// rejection is an event. The .msg files' constants match the C++ enumerations.
#include <gtest/gtest.h>
#include <spdlog/sinks/null_sink.h>
#include <spdlog/sinks/ostream_sink.h>
#include <spdlog/spdlog.h>
#include <unistd.h>
#include <cctype>

#include <chrono>
#include <cstring>
#include <filesystem>
#include <map>
#include <sstream>
#include <thread>
#include <vector>

#include "balancer/dds/dds_schema.hpp"
#include "balancer/rt/loop/control_loop.hpp"
#include "balancer/rt/loop/telemetry_fields.hpp"
#include "balancer/rt/telemetry/telemetry_publisher.hpp"

namespace balancer {
namespace {

using namespace std::chrono_literals;

balancer_msg_dds__Command_ command(std::uint8_t kind, const char* controller = "") {
  balancer_msg_dds__Command_ c{};
  c.sequence_number = 7;
  c.command = kind;
  std::strncpy(c.controller, controller, sizeof c.controller - 1);
  return c;
}

TEST(CheckCommand, AcceptsExactlyTheDocumentedCommands) {
  EXPECT_TRUE(check_command(command(0)).accepted);
  EXPECT_EQ(check_command(command(0)).command.kind, CommandKind::kArm);
  EXPECT_EQ(check_command(command(1)).command.kind, CommandKind::kDisarm);
  const CommandCheck sel = check_command(command(3, "pid"));
  ASSERT_TRUE(sel.accepted);
  EXPECT_EQ(sel.command.kind, CommandKind::kSelectController);
  EXPECT_EQ(sel.command.controller, ControllerKind::kPid);
  EXPECT_EQ(check_command(command(3, "weighted")).command.controller, ControllerKind::kWeighted);
  const CommandCheck gap = check_command(command(4));
  ASSERT_TRUE(gap.accepted) << gap.note;
  EXPECT_EQ(gap.command.kind, CommandKind::kIdentifyGap);
}

TEST(CheckCommand, RejectsWithAReason) {
  const CommandCheck unknown = check_command(command(9));
  EXPECT_FALSE(unknown.accepted);
  EXPECT_NE(unknown.note.find("unknown command 9"), std::string::npos) << unknown.note;
  const CommandCheck bad_name = check_command(command(3, "fast"));
  EXPECT_FALSE(bad_name.accepted);
  EXPECT_NE(bad_name.note.find("fast"), std::string::npos) << bad_name.note;
  EXPECT_FALSE(check_command(command(3, "")).accepted);
  EXPECT_FALSE(check_command(command(0, "lqr")).accepted) << "arm takes no controller";
  const CommandCheck gap_named = check_command(command(4, "lqr"));
  EXPECT_FALSE(gap_named.accepted);
  EXPECT_NE(gap_named.note.find("identify gap takes no controller name"), std::string::npos)
      << gap_named.note;
  balancer_msg_dds__Command_ unterminated = command(3);
  std::memset(unterminated.controller, 'x', sizeof unterminated.controller);
  EXPECT_FALSE(check_command(unterminated).accepted);
}

TEST(CheckCommand, EstopIsHonouredEvenWithJunkInTheOtherFields) {
  balancer_msg_dds__Command_ c = command(2);
  std::memset(c.controller, 'x', sizeof c.controller);
  const CommandCheck r = check_command(c);
  EXPECT_TRUE(r.accepted);
  EXPECT_EQ(r.command.kind, CommandKind::kEstop);
  EXPECT_FALSE(r.note.empty());
}

// NAME=value constants of a .msg file, as the generator writes them (dds_idl/src/dds_topics.cpp).
std::map<std::string, int> msg_constants(std::string_view type) {
  std::map<std::string, int> out;
  for (const dds::schema::Topic& t : dds::schema::topics()) {
    if (t.name != type) continue;
    for (const dds::schema::Constant& c : t.constants) out[std::string(c.name)] = c.value;
  }
  EXPECT_FALSE(out.empty()) << type;
  return out;
}

TEST(MsgContract, ConstantsMatchTheEnumerations) {
  const auto state = msg_constants("State");
  // One CONTROLLER_ constant per controller, named after it ("load-lqr": CONTROLLER_LOAD_LQR).
  std::size_t controllers = 0;
  for (const auto& [name, value] : state) controllers += name.starts_with("CONTROLLER_") ? 1 : 0;
  EXPECT_EQ(controllers, kAllControllers.size());
  for (const ControllerKind k : kAllControllers) {
    std::string name = std::string("CONTROLLER_") + to_string(k);
    for (char& ch : name) ch = ch == '-' ? '_' : static_cast<char>(std::toupper(ch));
    ASSERT_TRUE(state.contains(name)) << name;
    EXPECT_EQ(state.at(name), static_cast<int>(k)) << name;
  }
  EXPECT_EQ(state.at("CONTROLLER_WEIGHTED"), 3) << "the paper's controllers keep their numbers";
  EXPECT_EQ(state.at("LAW_BACKLASH"), static_cast<int>(ControlLaw::kBacklash));
  EXPECT_EQ(state.at("LAW_BLENDED"), static_cast<int>(ControlLaw::kBlended));
  EXPECT_EQ(state.at("STATE_BALANCING"), static_cast<int>(LoopState::kBalancing));
  EXPECT_EQ(state.at("STATE_FALLEN"), static_cast<int>(LoopState::kFallen));
  EXPECT_EQ(state.at("STATE_ESTOP"), static_cast<int>(LoopState::kEstop));
  const auto event = msg_constants("Event");
  EXPECT_EQ(event.size(), static_cast<std::size_t>(LoopEvent::kGapRoutine) + 1)
      << "one constant per LoopEvent";
  EXPECT_EQ(event.at("FAULT"), static_cast<int>(LoopEvent::kFault));
  EXPECT_EQ(event.at("STARTED_DISARMED"), static_cast<int>(LoopEvent::kStartedDisarmed));
  EXPECT_EQ(event.at("DRIVER_FAULT"), static_cast<int>(LoopEvent::kDriverFault));
  EXPECT_EQ(event.at("CAN_LINK"), static_cast<int>(LoopEvent::kCanLink));
  EXPECT_EQ(event.at("ARM_EXPIRED"), static_cast<int>(LoopEvent::kArmExpired));
  EXPECT_EQ(event.at("GAP_ROUTINE"), static_cast<int>(LoopEvent::kGapRoutine));
  EXPECT_EQ(event.at("SENSORS_FRESH"), static_cast<int>(LoopEvent::kSensorsFresh));
  EXPECT_EQ(event.at("FELL"), static_cast<int>(LoopEvent::kFell));
  EXPECT_EQ(event.at("EMERGENCY_STOP"), static_cast<int>(LoopEvent::kEmergencyStop));
  EXPECT_EQ(event.at("COMMAND_REJECTED"), static_cast<int>(LoopEvent::kCommandRejected));
  EXPECT_EQ(event.at("COMMAND_QUEUE_FULL"), static_cast<int>(LoopEvent::kCommandQueueFull));
  const auto cmd = msg_constants("Command");
  EXPECT_EQ(cmd.at("ESTOP"), 2);
  EXPECT_EQ(cmd.at("SELECT_CONTROLLER"), 3);
  EXPECT_EQ(cmd.at("IDENTIFY_GAP"), 4);
  const auto diag = msg_constants("Diagnostics");
  EXPECT_EQ(diag.at("GAP_METHOD_NONE"), static_cast<int>(GapMethod::kNone));
  EXPECT_EQ(diag.at("GAP_METHOD_PLATEAUS"), static_cast<int>(GapMethod::kPlateaus));
  EXPECT_EQ(diag.at("GAP_METHOD_REBOUNDS"), static_cast<int>(GapMethod::kRebounds));
  EXPECT_EQ(diag.at("GAP_ROUTINE_RUNNING"), static_cast<int>(GapRoutineState::kRunning));
  EXPECT_EQ(diag.at("GAP_ROUTINE_ABORTED"), static_cast<int>(GapRoutineState::kAborted));
}

class Publisher : public ::testing::Test {
 protected:
  Publisher() {
    config.domain_id = static_cast<int>(100 + getpid() % 100);
    config.cyclone_config = dds::kLoopbackConfig;
    config.commands_enabled = true;
  }
  TelemetryConfig config;
  Telemetry telemetry;
  std::shared_ptr<spdlog::logger> log =
      std::make_shared<spdlog::logger>("test", std::make_shared<spdlog::sinks::null_sink_mt>());
};

template <typename T, typename Pred>
bool take_until(dds::Reader<T>& r, Pred done, std::chrono::milliseconds timeout = 5s) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  T buf[64];
  while (std::chrono::steady_clock::now() < end) {
    const std::size_t n = r.take(std::span<T>(buf, 64));
    for (std::size_t i = 0; i < n; ++i) {
      if (done(buf[i])) return true;
    }
    std::this_thread::sleep_for(2ms);
  }
  return false;
}

// Commands from anyone on the network are allowed only by telemetry.security: plain, and said so;
// with DDS Security (an enclave made by scripts/make-keystore) nothing is said.
TEST_F(Publisher, UnsecuredCommandsAreWarnedAbout) {
  const std::string keys = ::testing::TempDir() + "publisher-keys-" + std::to_string(getpid());
  ASSERT_EQ(std::system(("rm -rf " + keys + " && " BALANCER_SOURCE_DIR "/scripts/make-keystore " +
                         keys + " balancerd:daemon >/dev/null")
                            .c_str()),
            0);
  struct Case {
    bool commands, secured, warned;
  };
  for (const Case c :
       {Case{true, false, true}, Case{false, false, false}, Case{true, true, false}}) {
    config.commands_enabled = c.commands;
    config.dds_security = c.secured;
    config.enclave = c.secured ? keys + "/enclaves/balancerd" : "";
    std::ostringstream lines;
    spdlog::logger captured("test", std::make_shared<spdlog::sinks::ostream_sink_st>(lines));
    { TelemetryPublisher pub(telemetry, config, captured); }
    const bool warned =
        lines.str().find("[warning] commands without DDS Security") != std::string::npos;
    EXPECT_EQ(warned, c.warned) << "commands " << c.commands << ", secured " << c.secured << ": "
                                << lines.str();
  }
  std::filesystem::remove_all(keys);
}

// Events are transient-local: a subscriber that comes later (balancer-echo events, an operator
// looking at why the robot stopped) gets the last 64, in order, not only the newest.
TEST_F(Publisher, ALateSubscriberGetsTheLast64Events) {
  TelemetryPublisher pub(telemetry, config, *log);
  const std::uint64_t first = pub.counters().events_written;  // STARTED, and so on
  for (int i = 0; i < 80; ++i) {
    pub.publish_event(LogRecord{i, LoopEvent::kOverrun, i, 0.0}, EventText{"overrun", true});
  }
  dds::Participant peer(config.domain_id);
  dds::Reader<balancer_msg_dds__Event_> late(peer, &balancer_msg_dds__Event__desc,
                                             dds::kEventsTopic, dds::kEventsQos);
  std::vector<std::int64_t> values;
  EXPECT_TRUE(take_until(
      late,
      [&](const auto& e) {
        values.push_back(e.value);
        return values.size() >= 64;
      },
      30s))
      << values.size() << " of " << pub.counters().events_written - first;
  std::this_thread::sleep_for(200ms);
  balancer_msg_dds__Event_ more[8];
  EXPECT_EQ(late.take(std::span(more)), 0u) << "the last 64, no more";
  for (std::size_t i = 0; i < values.size(); ++i)
    EXPECT_EQ(values[i], static_cast<std::int64_t>(16 + i));
}

// Field i of a sample: i + 1 (a bool: i odd), so that a field copied into another's place shows.
template <typename T>
void set_distinct(T& v, int i) {
  v = static_cast<T>(i + 1);
}
void set_distinct(bool& v, int i) {
  v = i % 2 == 1;
}
#define BALANCER_SET_FIELD(type, member, wire, doc) set_distinct(s.member, i++);
#define BALANCER_EXPECT_FIELD(type, member, wire, doc) \
  EXPECT_EQ(got.wire, sent.member) << #member " -> " #wire;

// Every field of the tables, each with a value of its own: the loop's sample and the DDS one
// agree on all (and the publisher's own counts are its own, whatever the loop left in them).
TEST_F(Publisher, StateAndDiagnosticsArriveFieldByField) {
  TelemetryPublisher pub(telemetry, config, *log);
  dds::Participant peer(config.domain_id);
  dds::Reader<balancer_msg_dds__State_> state(peer, &balancer_msg_dds__State__desc,
                                              dds::kStateTopic, dds::kStateQos);
  ASSERT_TRUE(state.wait_for_match(5s));
  {
    StateSample s;
    int i = 0;
    BALANCER_STATE_FIELDS(BALANCER_SET_FIELD)
    telemetry.state.push(s);
    balancer_msg_dds__State_ got{};
    ASSERT_TRUE(take_until(state, [&](const auto& x) {
      got = x;
      return true;
    }));
    const StateSample& sent = s;
    BALANCER_STATE_FIELDS(BALANCER_EXPECT_FIELD)
    EXPECT_EQ(got.voltage_cmd_v, 14.0) << "the 14th field, by its two names";
  }
  // Diagnostics are transient-local: a subscriber that comes later still gets the last one.
  DiagnosticsSample s;
  int i = 0;
  BALANCER_DIAGNOSTICS_FIELDS(BALANCER_SET_FIELD)
  pub.set_mcap_lost(463);
  telemetry.diagnostics.push(s);
  std::this_thread::sleep_for(100ms);
  dds::Reader<balancer_msg_dds__Diagnostics_> late(peer, &balancer_msg_dds__Diagnostics__desc,
                                                   dds::kDiagnosticsTopic, dds::kDiagnosticsQos);
  balancer_msg_dds__Diagnostics_ got{};
  ASSERT_TRUE(take_until(late, [&](const auto& x) {
    got = x;
    return true;
  }));
  DiagnosticsSample sent = s;  // but for the publisher's four
  sent.state_samples_dropped = 0;
  sent.commands_rejected = 0;
  sent.dds_write_failures = 0;
  sent.mcap_lost = 463;
  BALANCER_DIAGNOSTICS_FIELDS(BALANCER_EXPECT_FIELD)
  EXPECT_EQ(pub.counters().state_written, 1u);
}
#undef BALANCER_SET_FIELD
#undef BALANCER_EXPECT_FIELD

TEST_F(Publisher, ValidCommandsReachTheLoopRejectedOnesBecomeEventsEstopAlwaysGetsThrough) {
  TelemetryPublisher pub(telemetry, config, *log);
  dds::Participant peer(config.domain_id);
  dds::Writer<balancer_msg_dds__Command_> cmd(peer, &balancer_msg_dds__Command__desc,
                                              dds::kCommandTopic, dds::kCommandQos);
  dds::Reader<balancer_msg_dds__Event_> events(peer, &balancer_msg_dds__Event__desc,
                                               dds::kEventsTopic, dds::kEventsQos);
  ASSERT_TRUE(cmd.wait_for_match(5s));
  ASSERT_TRUE(events.wait_for_match(5s));
  ASSERT_TRUE(cmd.write(command(3, "pid")));
  LoopCommand lc;
  const auto until = std::chrono::steady_clock::now() + 5s;
  bool got = false;
  while (!got && std::chrono::steady_clock::now() < until) {
    got = telemetry.commands.pop(lc);
    std::this_thread::sleep_for(2ms);
  }
  ASSERT_TRUE(got);
  EXPECT_EQ(lc.kind, CommandKind::kSelectController);
  EXPECT_EQ(lc.controller, ControllerKind::kPid);

  balancer_msg_dds__Command_ bad = command(3, "fast");
  bad.sequence_number = 4242;
  ASSERT_TRUE(cmd.write(bad));
  std::string text;
  EXPECT_TRUE(take_until(events, [&](const balancer_msg_dds__Event_& e) {
    text = e.text;
    return e.kind == static_cast<std::uint8_t>(LoopEvent::kCommandRejected) && e.value == 4242;
  }));
  EXPECT_NE(text.find("fast"), std::string::npos) << text;
  EXPECT_FALSE(telemetry.commands.pop(lc)) << "a rejected command never reaches the loop";

  // Fill the loop's queue (nobody drains it here): the e-stop must still get through.
  for (int i = 0; i < 20; ++i) ASSERT_TRUE(cmd.write(command(1)));
  ASSERT_TRUE(cmd.write(command(2)));
  const auto until2 = std::chrono::steady_clock::now() + 5s;
  while (!telemetry.estop.load() && std::chrono::steady_clock::now() < until2)
    std::this_thread::sleep_for(2ms);
  EXPECT_TRUE(telemetry.estop.load());
  EXPECT_TRUE(take_until(events, [](const balancer_msg_dds__Event_& e) {
    return e.kind == static_cast<std::uint8_t>(LoopEvent::kCommandQueueFull);
  })) << "the commands the queue could not take are reported";
  const PublisherCounters c = pub.counters();
  EXPECT_EQ(c.commands_received, 23u);
  EXPECT_GE(c.commands_rejected, 1u + (20u - decltype(telemetry.commands)::capacity()));
}

TEST_F(Publisher, CommandsAreNotEvenSubscribedWhenDisabled) {
  config.commands_enabled = false;
  TelemetryPublisher pub(telemetry, config, *log);
  dds::Participant peer(config.domain_id);
  dds::Writer<balancer_msg_dds__Command_> cmd(peer, &balancer_msg_dds__Command__desc,
                                              dds::kCommandTopic, dds::kCommandQos);
  EXPECT_FALSE(cmd.wait_for_match(500ms));
}

}  // namespace
}  // namespace balancer
