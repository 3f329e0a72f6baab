#pragma once
// The lab's default inputs (the paper robot, the ball screw): files the balancer package installs
// in /usr/share/balancer/ and the source tree keeps in config/.

#include <string>

namespace balancer {

/// relative (e.g. "config/paper-robot.yaml") where this program's installation keeps it (the
/// running executable's ../share/balancer/), else in the source tree it was built from.
std::string data_file(const std::string& relative);

}  // namespace balancer
