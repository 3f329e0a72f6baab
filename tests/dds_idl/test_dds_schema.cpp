// What the DDS types' writer makes of a topic (dds_idl/src/dds_schema.cpp): the IDL struct and
// the .msg file, to the byte, and a clear refusal of what ROS 2 or the IDL would refuse. The
// project's own topics pass; test_dds_contract.cpp shows that what it writes for them is read
// back from the wire field by field.
#include <gtest/gtest.h>

#include <stdexcept>
#include <string>

#include "balancer/dds/dds_schema.hpp"

namespace balancer::dds::schema {
namespace {

Topic small() {
  return {"Small",
          "A topic of two fields.\n\nIts second line.",
          {{"MODE_OFF", 0}, {"MODE_ON", 1}},
          {{"int64", "int64", "stamp_ns", "when"}, {"string<8>", "string<=8", "text", ""}}};
}

TEST(DdsSchema, AMsgFileIsTheCommentTheConstantsAndTheFields) {
  EXPECT_EQ(msg(small()),
            "# A topic of two fields.\n"
            "#\n"
            "# Its second line.\n"
            "uint8 MODE_OFF=0\n"
            "uint8 MODE_ON=1\n"
            "int64 stamp_ns\n"
            "string<=8 text\n");
}

TEST(DdsSchema, TheIdlHasAFinalStructPerTopicInRos2sModules) {
  const std::string idl_text = idl({small()});
  EXPECT_NE(idl_text.find("module balancer {\nmodule msg {\nmodule dds_ {\n"), std::string::npos);
  EXPECT_NE(idl_text.find("@final\n"
                          "struct Small_ {\n"
                          "  int64 stamp_ns;  // when\n"
                          "  string<8> text;\n"
                          "};\n"),
            std::string::npos)
      << idl_text;
  EXPECT_NE(idl_text.find("do not edit"), std::string::npos) << "marked as generated";
}

TEST(DdsSchema, TheHeaderHoldsEachMsgTextAsWritten) {
  const std::string h = msg_definitions_header({small()});
  EXPECT_NE(h.find("inline constexpr std::string_view kSmall = R\"msg(" + msg(small()) + ")msg\";"),
            std::string::npos)
      << h;
}

std::string refusal(const Topic& t) {
  try {
    check(t);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "accepted";
}

TEST(DdsSchema, NamesRos2WouldRefuseAreNamedWithTheRule) {
  for (const char* bad : {"Tilt_rad", "tilt__rad", "tilt_", "2tilt", "_tilt", "tilt-rad", ""}) {
    Topic t = small();
    t.fields[1].name = bad;
    EXPECT_EQ(
        refusal(t).rfind(
            "Small.msg: field '" + std::string(bad) + "': a ROS 2 field name is lower case", 0),
        0u)
        << refusal(t);
  }
  Topic twice = small();
  twice.fields[1].name = "stamp_ns";
  EXPECT_EQ(refusal(twice), "Small.msg: field 'stamp_ns' twice");
  Topic lower = small();
  lower.constants[0].name = "mode_off";
  EXPECT_EQ(
      refusal(lower).rfind("Small.msg: constant 'mode_off': a ROS 2 constant name is upper", 0),
      0u);
  Topic wide = small();
  wide.constants[1].value = 256;
  EXPECT_EQ(refusal(wide), "Small.msg: constant 'MODE_ON': 256 is not a uint8");
  Topic two_lines = small();
  two_lines.fields[0].doc = "when\nand where";
  EXPECT_EQ(refusal(two_lines), "Small.msg: field 'stamp_ns': its doc is more than one line");
  Topic empty = small();
  empty.fields.clear();
  EXPECT_EQ(refusal(empty), "Small.msg: no fields");
  Topic unnamed = small();
  unnamed.name = "small";
  EXPECT_EQ(refusal(unnamed), "a topic type 'small': ROS 2 wants CamelCase letters and digits");
}

TEST(DdsSchema, TheProjectsTopicsPass) {
  const std::vector<Topic> all = topics();
  ASSERT_EQ(all.size(), 4u);
  for (const Topic& t : all) EXPECT_EQ(refusal(t), "accepted") << t.name;
  EXPECT_EQ(all[0].name, "State");
  EXPECT_EQ(all[0].fields[13].name, "voltage_cmd_v") << "the member voltage_cmd_V, on the wire";
  EXPECT_EQ(all[0].fields[13].idl_type, "double");
  EXPECT_EQ(all[0].fields[13].msg_type, "float64");
  EXPECT_EQ(all[2].fields.back().idl_type, "string<96>");
  EXPECT_EQ(all[2].fields.back().msg_type, "string<=96");
}

}  // namespace
}  // namespace balancer::dds::schema
