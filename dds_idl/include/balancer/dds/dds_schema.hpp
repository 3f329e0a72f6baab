#pragma once
// The DDS types as text: the topics of the field tables (balancer/rt/loop/telemetry_fields.hpp)
// with what their .msg files say besides the fields (an opening comment, named constants), and
// their IDL and ROS 2 .msg renderings. Build time (balancer_write_dds_types writes them into the
// build folder for idlc, the MCAP schemas and the packages) and tests; not for the loop.

#include <string>
#include <string_view>
#include <vector>

namespace balancer::dds::schema {

struct Field {
  std::string idl_type;   ///< e.g. double, boolean, string<96>
  std::string msg_type;   ///< the same in a .msg: float64, bool, string<=96
  std::string_view name;  ///< the wire name
  std::string_view doc;   ///< one line, or empty
};

/// A .msg constant, `uint8 NAME=value`: what a number of a field means (State's loop_state...).
struct Constant {
  std::string_view name;
  int value = 0;
};

struct Topic {
  std::string_view name;     ///< State: the file State.msg and the IDL struct State_
  std::string_view comment;  ///< the .msg file's opening comment, lines without their "# "
  std::vector<Constant> constants;
  std::vector<Field> fields;
};

/// State, Diagnostics, Event and Command, their fields from the tables.
[[nodiscard]] std::vector<Topic> topics();

/// Throws std::invalid_argument naming the topic and what ROS 2 or the IDL would refuse in it:
/// a field or constant name not in ROS 2's form (fields lower_case, constants UPPER_CASE, from a
/// letter, no "__", no trailing "_"), a name twice, a constant out of uint8, a doc of two lines.
void check(const Topic& t);

/// balancer.idl: every topic as a @final struct NAME_ in module balancer::msg::dds_.
[[nodiscard]] std::string idl(const std::vector<Topic>& topics);
/// NAME.msg: the comment, the constants, the fields, as rosidl reads them.
[[nodiscard]] std::string msg(const Topic& t);
/// balancer/dds/msg_definitions.hpp: each topic's .msg text as a constant kNAME.
[[nodiscard]] std::string msg_definitions_header(const std::vector<Topic>& topics);

}  // namespace balancer::dds::schema
