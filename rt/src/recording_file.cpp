#include "balancer/rt/recording_file.hpp"

#include <charconv>
#include <cinttypes>
#include <cstdio>
#include <fstream>
#include <istream>
#include <ostream>
#include <sstream>
#include <stdexcept>

namespace balancer {
namespace {

struct KindName {
  RecordKind kind;
  std::string_view name;
};
constexpr KindName kKindNames[] = {
    {RecordKind::kCycle, "cycle"},     {RecordKind::kStop, "stop"},
    {RecordKind::kOverrun, "overrun"}, {RecordKind::kStartDisarmed, "start-disarmed"},
    {RecordKind::kReceived, "rx"},     {RecordKind::kReceiveEnd, "rx-end"},
    {RecordKind::kSent, "tx"},         {RecordKind::kBusNow, "now"},
    {RecordKind::kSpi, "spi"},         {RecordKind::kCommand, "command"},
    {RecordKind::kEstop, "estop"},
};

std::string_view name_of(RecordKind k) {
  for (const KindName& n : kKindNames) {
    if (n.kind == k) return n.name;
  }
  return "?";
}

void append_hex(std::string& s, unsigned v, int digits) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "%0*X", digits, v);
  s += buf;
}

std::string frame_fields(const can_frame& f) {
  std::string s;
  append_hex(s, f.can_id, 8);
  s += ' ';
  s += std::to_string(f.len);
  s += ' ';
  if (f.len == 0) s += '-';
  for (int i = 0; i < f.len && i < CAN_MAX_DLEN; ++i) append_hex(s, f.data[i], 2);
  return s;
}

// The fields of one companion line, parsed in order; the first failure names the line.
class Fields {
 public:
  Fields(std::string_view line, const std::string& where) : rest_(line), where_(where) {}
  std::string_view word() {
    while (!rest_.empty() && rest_.front() == ' ') rest_.remove_prefix(1);
    const std::size_t end = rest_.find(' ');
    const std::string_view w = rest_.substr(0, end);
    rest_.remove_prefix(end == std::string_view::npos ? rest_.size() : end);
    if (w.empty()) fail("a field is missing");
    return w;
  }
  template <typename T>
  T number(int base = 10) {
    const std::string_view w = word();
    T v{};
    const auto [p, ec] = std::from_chars(w.data(), w.data() + w.size(), v, base);
    if (ec != std::errc() || p != w.data() + w.size())
      fail("'" + std::string(w) + "' is not a number");
    return v;
  }
  bool flag() {
    const auto v = number<int>();
    if (v != 0 && v != 1) fail("a flag must be 0 or 1");
    return v == 1;
  }
  can_frame frame() {
    can_frame f{};
    f.can_id = number<std::uint32_t>(16);
    const auto len = number<unsigned>();
    if (len > CAN_MAX_DLEN) fail("a frame's length must be at most 8");
    f.len = static_cast<std::uint8_t>(len);
    const std::string_view data = word();
    if (len == 0 ? data != "-" : data.size() != 2 * len) fail("the data does not have its length");
    for (unsigned i = 0; i < len; ++i) {
      unsigned byte = 0;
      const auto [p, ec] = std::from_chars(data.data() + 2 * i, data.data() + 2 * i + 2, byte, 16);
      if (ec != std::errc() || p != data.data() + 2 * i + 2) fail("the data is not hexadecimal");
      f.data[i] = static_cast<std::uint8_t>(byte);
    }
    return f;
  }
  void end() {
    while (!rest_.empty() && rest_.front() == ' ') rest_.remove_prefix(1);
    if (!rest_.empty()) fail("unexpected '" + std::string(rest_) + "' at the end");
  }
  [[noreturn]] void fail(const std::string& what) const {
    throw std::runtime_error(where_ + ": " + what);
  }

 private:
  std::string_view rest_;
  const std::string& where_;
};

RecordEntry parse_entry(std::string_view line, const std::string& where) {
  Fields in(line, where);
  const std::string_view tag = in.word();
  RecordEntry e;
  bool known = false;
  for (const KindName& n : kKindNames) {
    if (n.name == tag) {
      e.kind = n.kind;
      known = true;
    }
  }
  if (!known) in.fail("unknown entry '" + std::string(tag) + "'");
  switch (e.kind) {
    case RecordKind::kCycle:
    case RecordKind::kStop:
    case RecordKind::kStartDisarmed:
    case RecordKind::kBusNow:
      e.t_ns = in.number<std::int64_t>();
      break;
    case RecordKind::kOverrun:
      e.t_ns = in.number<std::int64_t>();
      e.n = in.number<std::int64_t>();
      break;
    case RecordKind::kReceived:
      e.t_ns = in.number<std::int64_t>();
      e.frame = in.frame();
      break;
    case RecordKind::kReceiveEnd:
      e.n = in.number<std::int64_t>();
      e.link_up = in.flag();
      e.level = in.number<std::uint8_t>();
      break;
    case RecordKind::kSent:
      e.t_ns = in.number<std::int64_t>();
      e.frame = in.frame();
      e.ok = in.flag();
      e.link_up = in.flag();
      e.level = in.number<std::uint8_t>();
      break;
    case RecordKind::kSpi: {
      e.ok = in.flag();
      const auto n = in.number<unsigned>();
      if (n > e.spi_tx.size()) in.fail("more SPI words than a transfer has");
      e.words = static_cast<std::uint8_t>(n);
      for (unsigned i = 0; i < n; ++i) e.spi_tx[i] = in.number<std::uint16_t>(16);
      for (unsigned i = 0; i < n; ++i) e.spi_rx[i] = in.number<std::uint16_t>(16);
      break;
    }
    case RecordKind::kCommand:
      e.command = in.number<std::uint8_t>();
      e.controller = in.number<std::uint8_t>();
      if (e.command > static_cast<std::uint8_t>(CommandKind::kIdentifyGap) ||
          e.controller >= kAllControllers.size())
        in.fail("no such command or controller");
      break;
    case RecordKind::kEstop:
      break;
  }
  in.end();
  return e;
}

std::string header_value(std::istream& in, std::string_view key, const std::string& path,
                         int& line_no) {
  std::string line;
  ++line_no;
  if (!std::getline(in, line) || line.rfind(std::string(key) + ' ', 0) != 0) {
    throw std::runtime_error(path + ":" + std::to_string(line_no) + ": expected '" +
                             std::string(key) + " ...'");
  }
  return line.substr(key.size() + 1);
}

}  // namespace

std::string can_log_line(const can_frame& f, std::int64_t t_ns, std::string_view iface) {
  char stamp[40];
  std::snprintf(stamp, sizeof stamp, "(%" PRId64 ".%06" PRId64 ") ", t_ns / 1000000000,
                (t_ns % 1000000000) / 1000);
  std::string s = stamp;
  s += iface;
  s += ' ';
  if ((f.can_id & CAN_EFF_FLAG) != 0 || (f.can_id & CAN_ERR_FLAG) != 0) {
    append_hex(s, f.can_id & (CAN_EFF_MASK | CAN_ERR_FLAG), 8);
  } else {
    append_hex(s, f.can_id & CAN_SFF_MASK, 3);
  }
  s += '#';
  if ((f.can_id & CAN_RTR_FLAG) != 0) {
    s += 'R';
    return s;
  }
  for (int i = 0; i < f.len && i < CAN_MAX_DLEN; ++i) append_hex(s, f.data[i], 2);
  return s;
}

std::string companion_line(const RecordEntry& e) {
  std::string s(name_of(e.kind));
  const auto num = [&s](std::int64_t v) {
    s += ' ';
    s += std::to_string(v);
  };
  switch (e.kind) {
    case RecordKind::kCycle:
    case RecordKind::kStop:
    case RecordKind::kStartDisarmed:
    case RecordKind::kBusNow:
      num(e.t_ns);
      break;
    case RecordKind::kOverrun:
      num(e.t_ns);
      num(e.n);
      break;
    case RecordKind::kReceived:
      num(e.t_ns);
      s += ' ' + frame_fields(e.frame);
      break;
    case RecordKind::kReceiveEnd:
      num(e.n);
      num(e.link_up);
      num(e.level);
      break;
    case RecordKind::kSent:
      num(e.t_ns);
      s += ' ' + frame_fields(e.frame);
      num(e.ok);
      num(e.link_up);
      num(e.level);
      break;
    case RecordKind::kSpi:
      num(e.ok);
      num(e.words);
      for (int i = 0; i < e.words; ++i) (s += ' '), append_hex(s, e.spi_tx[i], 4);
      for (int i = 0; i < e.words; ++i) (s += ' '), append_hex(s, e.spi_rx[i], 4);
      break;
    case RecordKind::kCommand:
      num(e.command);
      num(e.controller);
      break;
    case RecordKind::kEstop:
      break;
  }
  return s;
}

void write_companion_header(std::ostream& out, const RecordingHeader& h) {
  out << kRecordingMagic << '\n'
      << "clock " << h.clock << '\n'
      << "interface " << h.interface << '\n'
      << "controller " << h.controller << '\n'
      << "commands " << (h.commands ? 1 : 0) << '\n'
      << "config " << h.config_yaml.size() << '\n'
      << h.config_yaml << '\n';
}

Recording read_recording(const std::string& path) {
  const std::string companion =
      path.ends_with(kCompanionSuffix) ? path : path + std::string(kCompanionSuffix);
  std::ifstream in(companion);
  if (!in) throw std::runtime_error(companion + ": cannot read the recording's companion file");
  Recording r;
  std::string line;
  int line_no = 1;
  if (!std::getline(in, line) || line != kRecordingMagic)
    throw std::runtime_error(companion + ":1: not a recording (expected '" +
                             std::string(kRecordingMagic) + "')");
  r.header.clock = header_value(in, "clock", companion, line_no);
  r.header.interface = header_value(in, "interface", companion, line_no);
  r.header.controller = header_value(in, "controller", companion, line_no);
  r.header.commands = header_value(in, "commands", companion, line_no) == "1";
  const std::string size = header_value(in, "config", companion, line_no);
  std::size_t bytes = 0;
  if (std::from_chars(size.data(), size.data() + size.size(), bytes).ec != std::errc())
    throw std::runtime_error(companion + ":" + std::to_string(line_no) + ": bad config size");
  r.header.config_yaml.resize(bytes);
  in.read(r.header.config_yaml.data(), static_cast<std::streamsize>(bytes));
  if (static_cast<std::size_t>(in.gcount()) != bytes || in.get() != '\n')
    throw std::runtime_error(companion + ": the configuration is cut short");
  for (char c : r.header.config_yaml) line_no += c == '\n' ? 1 : 0;
  ++line_no;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.rfind("lost ", 0) == 0) {
      if (r.lost == 0) r.complete_entries = r.entries.size();
      r.lost = std::stoull(line.substr(5));
      continue;
    }
    r.entries.push_back(parse_entry(line, companion + ":" + std::to_string(line_no)));
  }
  if (r.lost == 0) r.complete_entries = r.entries.size();
  return r;
}

}  // namespace balancer
