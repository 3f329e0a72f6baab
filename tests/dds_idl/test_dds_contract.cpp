// The DDS contract of the generated types, end to end for each of the four: a sample with a value
// of its own in every field of the table, written by Cyclone (the generated IDL, as idlc compiled
// it), taken as its CDR bytes, put in an MCAP file under the generated .msg as its schema, and
// decoded by the lab's reader and by node's ROS 2 readers (@foxglove/rosmsg2-serialization): every
// field comes back by its name, in order, with its value. balancer-echo's columns are the same
// fields (balancer/dds/fields.hpp), so its CSV header is the .msg's field list.
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <type_traits>
#include <vector>

#include "balancer/dds/dds.hpp"
#include "balancer/dds/fields.hpp"
#include "balancer/dds/msg_definitions.hpp"
#include "balancer/rt/loop/telemetry_fields.hpp"
#include "balancer/rt/recording/mcap_reader.hpp"
#include "balancer/rt/recording/mcap_writer.hpp"
#include "support/mcap_check.hpp"

namespace {

using namespace std::chrono_literals;

// Field i's own value: i + 1, a bool i odd, a string "field i".
template <typename T>
void set_distinct(T& v, int i) {
  v = static_cast<T>(i + 1);
}
void set_distinct(bool& v, int i) {
  v = i % 2 == 1;
}
template <std::size_t N>
void set_distinct(char (&text)[N], int i) {
  std::snprintf(text, N, "field %d", i);
}

#define BALANCER_SET_SAMPLE_FIELD(type, member, wire, doc) set_distinct(s.wire, i++);
#define BALANCER_SET_WIRE_FIELD(type, wire, doc) set_distinct(s.wire, i++);
void set_distinct(balancer_msg_dds__State_& s) {
  int i = 0;
  BALANCER_STATE_FIELDS(BALANCER_SET_SAMPLE_FIELD)
}
void set_distinct(balancer_msg_dds__Diagnostics_& s) {
  int i = 0;
  BALANCER_DIAGNOSTICS_FIELDS(BALANCER_SET_SAMPLE_FIELD)
}
void set_distinct(balancer_msg_dds__Event_& s) {
  int i = 0;
  BALANCER_EVENT_FIELDS(BALANCER_SET_WIRE_FIELD)
}
void set_distinct(balancer_msg_dds__Command_& s) {
  int i = 0;
  BALANCER_COMMAND_FIELDS(BALANCER_SET_WIRE_FIELD)
}
#undef BALANCER_SET_SAMPLE_FIELD
#undef BALANCER_SET_WIRE_FIELD

// One sample through Cyclone on loopback: its CDR bytes as a reader takes them off the wire.
template <typename T>
std::vector<std::uint8_t> cdr_of(const T& sample, const dds_topic_descriptor_t* type,
                                 const char* topic) {
  const balancer::dds::Participant p(100 + getpid() % 100);
  balancer::dds::Writer<T> w(p, type, topic, balancer::dds::kCommandQos);
  balancer::dds::CdrReader r(p, type, topic, balancer::dds::kCommandQos);
  EXPECT_TRUE(r.wait_for_match(10s));
  EXPECT_TRUE(w.write(sample));
  EXPECT_TRUE(w.wait_for_acks(10s));
  std::vector<balancer::dds::CdrSample> taken;
  for (int i = 0; i < 500 && taken.empty(); ++i) {
    r.take(taken);
    std::this_thread::sleep_for(10ms);
  }
  EXPECT_EQ(taken.size(), 1u) << topic;
  return taken.empty() ? std::vector<std::uint8_t>{} : taken.front().bytes;
}

// The value as node's readers print it: 64-bit integers as strings (bigints), uint8 as numbers.
template <typename V>
nlohmann::json as_node_prints(const V& v) {
  if constexpr (std::is_integral_v<V> && !std::is_same_v<V, bool> && sizeof(V) == 8) {
    return std::to_string(v);
  } else {
    return v;
  }
}

// `type` (State, ...) on `dds_topic`, under the .msg text `definition` in the MCAP file.
template <typename T>
void expect_every_field_back(const std::string& type, std::string_view definition,
                             const dds_topic_descriptor_t* descriptor, const char* dds_topic) {
  T sample{};
  set_distinct(sample);
  const std::vector<std::uint8_t> cdr = cdr_of(sample, descriptor, dds_topic);
  const std::string topic = std::string(dds_topic).substr(2);  // ROS 2's name: without "rt"
  const std::string file = std::string(BALANCER_BINARY_DIR) + "/contract-" +
                           std::to_string(getpid()) + "-" + type + ".mcap";
  {
    balancer::mcap::McapWriter w(file, "ros2", "balancer tests");
    const auto schema = w.add_schema("balancer/msg/" + type, "ros2msg", definition);
    w.write(w.add_channel(schema, topic, "cdr", {}), 1, 1, 1, cdr);
    w.finish();
  }
  const balancer::mcap::McapTopic lab = balancer::mcap::read_mcap_topic(file, topic);
  nlohmann::json node = balancer::test::check_mcap(file);
  ASSERT_EQ(lab.messages, 1u) << type;
  ASSERT_EQ(node["topics"][topic]["count"], 1) << type;
  const nlohmann::json& decoded = node["topics"][topic]["messages"][0];
  std::vector<std::string> columns;
  balancer::dds::for_each_field(sample, [&](const char* field, const auto& v) {
    columns.push_back(field);
    const nlohmann::json got = decoded.contains(field) ? decoded.at(field) : nlohmann::json();
    EXPECT_EQ(got, as_node_prints(v)) << type << "." << field;
    if constexpr (!std::is_same_v<std::decay_t<decltype(v)>, std::string>) {
      ASSERT_TRUE(lab.columns.contains(field)) << type << "." << field;
      EXPECT_EQ(lab.columns.at(field).at(0), static_cast<double>(v)) << type << "." << field;
    }
  });
  EXPECT_EQ(lab.fields, columns) << type << ": the .msg's fields are balancer-echo's columns";
  EXPECT_EQ(decoded.size(), columns.size()) << type << ": node decoded no other field";
  EXPECT_EQ(node["topics"][topic]["fields"], columns.size()) << type;
  for (const std::string& f : {file, file + ".check.json", file + ".check.err"})
    std::remove(f.c_str());
}

TEST(DdsContract, EveryFieldCrossesTheWireAndIsReadBackByTheGeneratedMsg) {
  namespace msg = balancer::dds::msg_definition;
  namespace dds = balancer::dds;
  dds::use_config_file(dds::kLoopbackConfig);
  expect_every_field_back<balancer_msg_dds__State_>(
      "State", msg::kState, &balancer_msg_dds__State__desc, dds::kStateTopic);
  expect_every_field_back<balancer_msg_dds__Diagnostics_>("Diagnostics", msg::kDiagnostics,
                                                          &balancer_msg_dds__Diagnostics__desc,
                                                          dds::kDiagnosticsTopic);
  expect_every_field_back<balancer_msg_dds__Event_>(
      "Event", msg::kEvent, &balancer_msg_dds__Event__desc, dds::kEventsTopic);
  expect_every_field_back<balancer_msg_dds__Command_>(
      "Command", msg::kCommand, &balancer_msg_dds__Command__desc, dds::kCommandTopic);
}

}  // namespace
