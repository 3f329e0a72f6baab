// DDS command validation: check_command on every Command_ sample a peer could publish. The
// sample arrives deserialized by Cyclone (bounded string<16>: a char[17] that a malformed or
// hostile writer need not terminate), so every byte of it is the fuzzer's.
//
// Input: the command byte, the 17 bytes of the controller field, the 8 of the sequence number
// (missing bytes are zero).

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>

#include "balancer/control/controllers.hpp"
#include "balancer/rt/telemetry/telemetry_publisher.hpp"
#include "fuzz_check.hpp"

namespace {

using namespace balancer;

balancer_msg_dds__Command_ sample_from(const std::uint8_t* data, std::size_t size) {
  std::uint8_t bytes[1 + sizeof(balancer_msg_dds__Command_::controller) + 8] = {};
  std::memcpy(bytes, data, std::min(size, sizeof bytes));
  balancer_msg_dds__Command_ c{};
  c.command = bytes[0];
  std::memcpy(c.controller, bytes + 1, sizeof c.controller);
  std::memcpy(&c.sequence_number, bytes + 1 + sizeof c.controller, sizeof c.sequence_number);
  return c;
}

bool is_a_controller_name(std::string_view name) {
  for (const ControllerKind k : kAllControllers) {
    if (name == to_string(k)) return true;
  }
  return false;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const balancer_msg_dds__Command_ c = sample_from(data, size);
  const void* nul = std::memchr(c.controller, '\0', sizeof c.controller);
  const bool terminated = nul != nullptr;
  const std::string_view name(c.controller, terminated ? std::strlen(c.controller) : 0);

  const CommandCheck r = check_command(c);
  FUZZ_CHECK(r.accepted || !r.note.empty());  // a refusal always says why
  switch (c.command) {
    case 0:
    case 1:
    case 4: {
      FUZZ_CHECK(r.accepted == (terminated && name.empty()));
      const CommandKind kind = c.command == 0   ? CommandKind::kArm
                               : c.command == 1 ? CommandKind::kDisarm
                                                : CommandKind::kIdentifyGap;
      if (r.accepted) FUZZ_CHECK(r.command.kind == kind);
      break;
    }
    case 2:  // e-stop is honoured whatever else the sample holds
      FUZZ_CHECK(r.accepted && r.command.kind == CommandKind::kEstop);
      FUZZ_CHECK(r.note.empty() == (terminated && name.empty()));
      break;
    case 3:
      FUZZ_CHECK(r.accepted == (terminated && is_a_controller_name(name)));
      if (r.accepted) {
        FUZZ_CHECK(r.command.kind == CommandKind::kSelectController);
        FUZZ_CHECK(name == to_string(r.command.controller));
      }
      break;
    default:
      FUZZ_CHECK(!r.accepted);
      FUZZ_CHECK(r.note.find("unknown command " + std::to_string(c.command)) != std::string::npos);
  }
  // Validation is a pure function of the sample: the same answer twice.
  const CommandCheck again = check_command(c);
  FUZZ_CHECK(again.accepted == r.accepted && again.note == r.note &&
             again.command.kind == r.command.kind &&
             again.command.controller == r.command.controller);
  return 0;
}
