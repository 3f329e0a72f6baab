// balancer_write_dds_types OUT_DIR: the DDS types of the field tables as files, at build time
// (dds_idl/CMakeLists.txt): OUT_DIR/balancer.idl for idlc, OUT_DIR/msg/NAME.msg for ROS 2 and
// the packages, OUT_DIR/include/balancer/dds/msg_definitions.hpp for the MCAP schemas. A table
// that ROS 2 or the IDL would refuse, or a file it cannot write, ends it with exit 1 and why.
#include <exception>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <stdexcept>
#include <string>

#include "balancer/dds/dds_schema.hpp"

namespace {

namespace fs = std::filesystem;

void write(const fs::path& file, const std::string& text) {
  fs::create_directories(file.parent_path());
  std::ofstream out(file, std::ios::binary);
  out << text;
  out.close();
  if (!out) throw std::runtime_error(file.string() + ": cannot write");
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: balancer_write_dds_types OUT_DIR\n";
    return 2;
  }
  try {
    namespace schema = balancer::dds::schema;
    const fs::path dir = argv[1];
    const auto topics = schema::topics();
    for (const schema::Topic& t : topics) schema::check(t);
    write(dir / "balancer.idl", schema::idl(topics));
    for (const schema::Topic& t : topics)
      write(dir / "msg" / (std::string(t.name) + ".msg"), schema::msg(t));
    write(dir / "include/balancer/dds/msg_definitions.hpp", schema::msg_definitions_header(topics));
  } catch (const std::exception& e) {
    std::cerr << "balancer_write_dds_types: " << e.what() << '\n';
    return 1;
  }
  return 0;
}
