#include "balancer/rt/recording/mcap_reader.hpp"

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string_view>

#include "balancer/rt/recording/mcap_writer.hpp"  // crc32

namespace balancer::mcap {
namespace {

constexpr std::string_view kMagic{"\x89MCAP0\r\n", 8};

// A bounded little-endian cursor over bytes: reads past the end throw, naming the record.
class Cursor {
 public:
  Cursor(std::string_view bytes, std::string what) : b_(bytes), what_(std::move(what)) {}
  template <typename U>
  U get() {
    U v{};
    std::memcpy(&v, take(sizeof(U)).data(), sizeof(U));  // little-endian host
    return v;
  }
  std::string_view take(std::size_t n) {
    if (n > b_.size() - at_) throw std::runtime_error(what_ + ": cut short");
    const std::string_view s = b_.substr(at_, n);
    at_ += n;
    return s;
  }
  std::string_view string() { return take(get<std::uint32_t>()); }
  void align(std::size_t n) { at_ = std::min((at_ + n - 1) / n * n, b_.size()); }
  [[nodiscard]] bool done() const { return at_ >= b_.size(); }
  [[nodiscard]] std::string_view rest() const { return b_.substr(at_); }

 private:
  std::string_view b_;
  std::size_t at_ = 0;
  std::string what_;
};

struct Field {
  std::string type, name;
};

// A ros2msg definition's fields (no nested types: ours have none); constants, comments and
// blank lines left out.
std::vector<Field> parse_definition(std::string_view text, const std::string& where) {
  std::vector<Field> out;
  std::set<std::string> names;
  std::istringstream in{std::string(text)};
  for (std::string line; std::getline(in, line);) {
    if (line.starts_with("===")) break;  // a dependency's definition follows: ours have none
    if (const auto hash = line.find('#'); hash != std::string::npos) line.resize(hash);
    std::istringstream words(line);
    Field f;
    if (!(words >> f.type >> f.name)) continue;
    if (f.name.find('=') != std::string::npos) continue;  // a constant: TYPE NAME=VALUE
    std::string rest;
    if (words >> rest && rest.front() == '=') continue;  // TYPE NAME = VALUE
    if (!names.insert(f.name).second)
      throw std::runtime_error(where + ": field " + f.name + " twice");
    out.push_back(f);
  }
  if (out.empty()) throw std::runtime_error(where + ": a schema without fields");
  return out;
}

std::size_t size_of(const std::string& type) {
  if (type == "bool" || type == "byte" || type == "char" || type == "int8" || type == "uint8")
    return 1;
  if (type == "int16" || type == "uint16") return 2;
  if (type == "int32" || type == "uint32" || type == "float32") return 4;
  if (type == "int64" || type == "uint64" || type == "float64") return 8;
  return 0;
}

double read_number(Cursor& c, const std::string& type) {
  if (type == "bool" || type == "byte" || type == "uint8" || type == "char")
    return c.get<std::uint8_t>();
  if (type == "int8") return c.get<std::int8_t>();
  if (type == "int16") return c.get<std::int16_t>();
  if (type == "uint16") return c.get<std::uint16_t>();
  if (type == "int32") return c.get<std::int32_t>();
  if (type == "uint32") return c.get<std::uint32_t>();
  if (type == "float32") return c.get<float>();
  if (type == "int64") return static_cast<double>(c.get<std::int64_t>());
  if (type == "uint64") return static_cast<double>(c.get<std::uint64_t>());
  return c.get<double>();
}

struct Reader {
  std::string file, topic;
  std::map<std::uint16_t, std::string> schema_names, schema_text;
  std::uint16_t channel = 0;
  std::vector<Field> fields;
  McapTopic out;

  void decode(std::string_view data, std::uint64_t log_time) {
    const std::string where = file + ": a message on " + topic;
    if (data.size() < 4 || data[0] != 0x00 || data[1] != 0x01)
      throw std::runtime_error(where + ": not plain little-endian CDR (encapsulation 00 01)");
    Cursor c(data.substr(4), where);  // alignment counts from the end of the header
    for (const Field& f : fields) {
      if (f.type == "string" || f.type.rfind("string<=", 0) == 0) {
        c.align(4);
        (void)c.string();
        continue;
      }
      const std::size_t n = size_of(f.type);
      if (n == 0) throw std::runtime_error(where + ": field type " + f.type + " is not read");
      c.align(n);
      out.columns[f.name].push_back(read_number(c, f.type));
    }
    out.log_time_ns.push_back(log_time);
    ++out.messages;
  }

  void record(std::uint8_t op, std::string_view content, bool top) {
    char label[32];
    std::snprintf(label, sizeof label, ": record 0x%02x", op);
    Cursor c(content, file + label);
    if (op == 0x03) {  // Schema
      const auto id = c.get<std::uint16_t>();
      const std::string name(c.string());
      if (c.string() != "ros2msg") return;  // another encoding: not a schema this reader decodes
      schema_names[id] = name;
      schema_text[id] = c.string();
    } else if (op == 0x04) {  // Channel
      const auto id = c.get<std::uint16_t>();
      const auto schema_id = c.get<std::uint16_t>();
      if (c.string() != topic || channel != 0) return;
      if (c.string() != "cdr") throw std::runtime_error(file + ": " + topic + " is not CDR");
      if (schema_id == 0) throw std::runtime_error(file + ": " + topic + " has no schema");
      if (schema_text.count(schema_id) == 0) {
        throw std::runtime_error(file + ": " + topic +
                                 "'s schema is not a ros2msg one that came before its channel");
      }
      channel = id;
      out.schema = schema_names[schema_id];
      fields = parse_definition(schema_text[schema_id], file + ": " + out.schema);
      for (const Field& f : fields) out.fields.push_back(f.name);
    } else if (op == 0x05) {  // Message
      const auto id = c.get<std::uint16_t>();
      if (channel == 0 || id != channel) return;
      (void)c.get<std::uint32_t>();
      const auto log_time = c.get<std::uint64_t>();
      (void)c.get<std::uint64_t>();
      decode(c.rest(), log_time);
    } else if (op == 0x06) {  // Chunk
      if (!top) throw std::runtime_error(file + ": a chunk inside a chunk");
      (void)c.get<std::uint64_t>();
      (void)c.get<std::uint64_t>();
      (void)c.get<std::uint64_t>();
      const auto crc = c.get<std::uint32_t>();
      if (const auto compression = c.string(); !compression.empty())
        throw std::runtime_error(file + ": a chunk compressed with " + std::string(compression) +
                                 " (only uncompressed chunks are read)");
      const std::string_view inner = c.take(c.get<std::uint64_t>());
      const auto* bytes = reinterpret_cast<const std::uint8_t*>(inner.data());
      if (crc != 0 && crc32({bytes, inner.size()}) != crc)  // 0: not computed (the spec)
        throw std::runtime_error(file + ": a chunk's CRC does not match its records");
      records(inner, false);
    }
  }

  // Records until the end, the footer, or (at the top level) a record cut short.
  void records(std::string_view bytes, bool top) {
    Cursor c(bytes, file);
    while (!c.done()) {
      if (top && c.rest().size() < 9) return;  // cut short
      const auto op = c.get<std::uint8_t>();
      const auto length = c.get<std::uint64_t>();
      if (top && length > c.rest().size()) return;  // cut short mid-record: what came before
      if (top && op == 0x02) {                      // Footer: the summary is not needed
        out.complete = true;
        return;
      }
      record(op, c.take(length), top);
    }
  }
};

}  // namespace

McapTopic read_mcap_topic(const std::string& file, const std::string& topic) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw std::runtime_error(file + ": cannot read it");
  const std::string bytes{std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
  return decode_mcap_topic(bytes, file, topic);
}

McapTopic decode_mcap_topic(std::string_view bytes, const std::string& name,
                            const std::string& topic) {
  if (bytes.size() < kMagic.size() || bytes.substr(0, 8) != kMagic)
    throw std::runtime_error(name + ": not an MCAP file (no magic)");
  Reader r;
  r.file = name;
  r.topic = topic;
  r.records(bytes.substr(8), true);
  if (r.channel == 0) throw std::runtime_error(name + ": no channel " + topic);
  return r.out;
}

}  // namespace balancer::mcap
