#pragma once
// tests/mcap/check.mjs's verdict on an MCAP file: node's independent readers (@mcap/core, and
// @foxglove/rosmsg2-serialization against the file's own schemas), as JSON with every decoded
// message; a test failure with what node said if they refuse it.
#include <gtest/gtest.h>

#include <cstdlib>
#include <nlohmann/json.hpp>
#include <string>

#include "child_process.hpp"  // read_file

namespace balancer::test {

inline nlohmann::json check_mcap(const std::string& file) {
  const std::string out = file + ".check.json", err = file + ".check.err";
  const std::string cmd = "node " + std::string(BALANCER_SOURCE_DIR) + "/tests/mcap/check.mjs " +
                          file + " --messages > " + out + " 2> " + err;
  const int rc = std::system(cmd.c_str());
  EXPECT_EQ(rc, 0) << "node's readers refused " << file << ":\n" << read_file(err);
  if (rc != 0) return nlohmann::json::object();
  return nlohmann::json::parse(read_file(out));
}

}  // namespace balancer::test
