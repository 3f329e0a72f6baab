#pragma once
// The fields of the IDL struct NAME_ of dds_idl/balancer.idl, in order, written as rosidl writes
// them in a .msg file: "type name", double as float64, boolean as bool, string<N> as string<=N.
#include <fstream>
#include <map>
#include <regex>
#include <string>
#include <vector>

namespace balancer::test {

inline std::vector<std::string> idl_fields(const std::string& type) {
  std::ifstream in(BALANCER_SOURCE_DIR "/dds_idl/balancer.idl");
  std::vector<std::string> out;
  const std::regex field(R"(^\s*([a-z0-9<>]+) ([a-z_0-9]+);.*$)");
  const std::map<std::string, std::string> ros = {{"double", "float64"}, {"boolean", "bool"}};
  bool inside = false;
  std::smatch m;
  for (std::string line; std::getline(in, line);) {
    if (line == "struct " + type + "_ {") inside = true;
    if (inside && line == "};") break;
    if (!inside || line.find_first_not_of(' ') == std::string::npos) continue;
    if (!std::regex_match(line, m, field)) {
      if (line.rfind("struct ", 0) != 0 && line.find_first_not_of(' ') != line.find("//"))
        out.push_back("? " + line);  // a line it does not understand: no .msg field matches it
      continue;
    }
    std::string t = m[1];
    if (ros.count(t) != 0) t = ros.at(t);
    if (t.rfind("string<", 0) == 0) t = "string<=" + t.substr(7, t.size() - 8);
    out.push_back(t + " " + m[2].str());
  }
  return out;
}

}  // namespace balancer::test
