#pragma once
// Reads back the MCAP files McapWriter writes (and any uncompressed MCAP file): every message of
// one topic, each decoded against the file's own ros2msg schema into its named fields. The
// decoding covers the schemas of the .msg files: primitive fields (bool, integers, float32/64) and
// strings, in plain little-endian CDR (XCDR1: each field aligned to its size, at most 8, from the
// end of the 4-byte encapsulation header). Throws std::runtime_error naming the file and what is
// wrong in it. For the lab (balancer-lab plot), not the loop.

#include <cstdint>
#include <map>
#include <string>
#include <string_view>
#include <vector>

namespace balancer::mcap {

struct McapTopic {
  std::string schema;               ///< e.g. balancer/msg/State
  std::vector<std::string> fields;  ///< the schema's fields, in order (constants left out)
  std::map<std::string, std::vector<double>> columns;  ///< numbers (bool 0/1); strings left out
  std::vector<std::uint64_t> log_time_ns;
  std::size_t messages = 0;
  bool complete = false;  ///< the file reached its footer (false: cut short, read to there)
};

/// Every message on `topic` (e.g. /balancer/state) in file order, decoded. A file cut short
/// (a killed recorder: no summary) is read up to its last whole chunk.
McapTopic read_mcap_topic(const std::string& file, const std::string& topic);
/// The same from the file's bytes; `name` names it in the errors.
McapTopic decode_mcap_topic(std::string_view bytes, const std::string& name,
                            const std::string& topic);

}  // namespace balancer::mcap
