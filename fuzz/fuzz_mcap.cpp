// The lab's MCAP reader (balancer-lab plot) on arbitrary bytes, as a file on disk could hold
// them: decode_mcap_topic of /balancer/state. std::runtime_error, naming the input, is the
// reader's refusal; anything else escapes, and libFuzzer reports it as a crash. What it accepts
// holds one value per message in every column, for fields of the schema.
//
// Input: the file's bytes.

#include <algorithm>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <string_view>

#include "balancer/rt/recording/mcap_reader.hpp"
#include "fuzz_check.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  try {
    const balancer::mcap::McapTopic t =
        balancer::mcap::decode_mcap_topic(bytes, "input", "/balancer/state");
    FUZZ_CHECK(t.log_time_ns.size() == t.messages);
    for (const auto& [name, column] : t.columns) {
      FUZZ_CHECK(column.size() == t.messages);
      FUZZ_CHECK(std::find(t.fields.begin(), t.fields.end(), name) != t.fields.end());
    }
  } catch (const std::runtime_error& e) {
    FUZZ_CHECK(std::string_view(e.what()).starts_with("input"));
  }
  return 0;
}
