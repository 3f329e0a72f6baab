#include "balancer/rt/recording/recording_file.hpp"

#include <gnu/libc-version.h>

#include <algorithm>
#include <charconv>
#include <cinttypes>
#include <cstdio>
#include <fstream>
#include <istream>
#include <ostream>
#include <stdexcept>
#include <utility>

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
  Fields(std::string_view line, std::string where) : rest_(line), where_(std::move(where)) {}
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
  std::uint8_t level() {
    const auto v = number<unsigned>();
    if (v > static_cast<unsigned>(CanErrorState::Level::kBusOff)) fail("no such CAN error level");
    return static_cast<std::uint8_t>(v);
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
  std::string where_;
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
      e.level = in.level();
      break;
    case RecordKind::kSent:
      e.t_ns = in.number<std::int64_t>();
      e.frame = in.frame();
      e.ok = in.flag();
      e.link_up = in.flag();
      e.level = in.level();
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
  return s + can_frame_text(f);
}

std::string can_frame_text(const can_frame& f) {
  std::string s;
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

std::string RecordingHeader::this_build() {
#if defined(__x86_64__)
  std::string b = "x86_64";
#elif defined(__aarch64__)
  std::string b = "aarch64";
#elif defined(__arm__)
  std::string b = "arm";
#else
  std::string b = "other";
#endif
  b += std::string(" gcc ") + __VERSION__ + " glibc " + gnu_get_libc_version();
#if defined(__FMA__) || defined(__ARM_FEATURE_FMA)
  b += " fma";
#endif
#if defined(__FAST_MATH__)
  b += " fast-math";
#endif
#if !defined(__OPTIMIZE__)
  b += " -O0";
#endif
  return b;
}

void write_companion_header(std::ostream& out, const RecordingHeader& h) {
  out << kRecordingMagic << '\n'
      << "clock " << h.clock << '\n'
      << "interface " << h.interface << '\n'
      << "controller " << h.controller << '\n'
      << "commands " << (h.commands ? 1 : 0) << '\n'
      << "build " << h.build << '\n'
      << "config " << h.config_yaml.size() << '\n'
      << h.config_yaml << '\n';
}

Recording read_recording(const std::string& path) {
  const std::string companion =
      path.ends_with(kCompanionSuffix) ? path : path + std::string(kCompanionSuffix);
  std::ifstream in(companion, std::ios::binary);
  if (!in) throw std::runtime_error(companion + ": cannot read the recording's companion file");
  in.seekg(0, std::ios::end);
  const auto file_bytes = static_cast<std::size_t>(in.tellg());
  in.seekg(0);
  Recording r;
  r.companion = companion;
  std::string line;
  int line_no = 1;
  const auto fail = [&](const std::string& what) -> void {
    throw std::runtime_error(companion + ":" + std::to_string(line_no) + ": " + what);
  };
  if (!std::getline(in, line) || line != kRecordingMagic)
    fail("not a recording (expected '" + std::string(kRecordingMagic) + "')");
  r.header.clock = header_value(in, "clock", companion, line_no);
  if (r.header.clock != "wall" && r.header.clock != "simulation") fail("clock: wall or simulation");
  r.header.interface = header_value(in, "interface", companion, line_no);
  r.header.controller = header_value(in, "controller", companion, line_no);
  {
    const std::vector<std::string> names = controller_names();
    if (std::find(names.begin(), names.end(), r.header.controller) == names.end())
      fail("controller: no such controller '" + r.header.controller + "'");
  }
  const std::string commands = header_value(in, "commands", companion, line_no);
  if (commands != "0" && commands != "1") fail("commands: 0 or 1");
  r.header.commands = commands == "1";
  r.header.build = header_value(in, "build", companion, line_no);
  const std::string size = header_value(in, "config", companion, line_no);
  std::size_t bytes = 0;
  const auto [end, ec] = std::from_chars(size.data(), size.data() + size.size(), bytes);
  if (ec != std::errc() || end != size.data() + size.size() || bytes > file_bytes)
    fail("config: '" + size + "' is not the size of the configuration that follows");
  r.header.config_yaml.resize(bytes);
  in.read(r.header.config_yaml.data(), static_cast<std::streamsize>(bytes));
  if (static_cast<std::size_t>(in.gcount()) != bytes || in.get() != '\n')
    fail("the configuration is cut short");
  for (const char c : r.header.config_yaml) line_no += c == '\n' ? 1 : 0;
  ++line_no;
  std::int64_t received = 0;  // rx lines since the last rx-end
  while (std::getline(in, line)) {
    ++line_no;
    if (in.eof()) break;  // a last line without its newline: cut off as it was written
    if (r.ended) fail("an entry after the end line");
    if (line.rfind("lost ", 0) == 0 || line.rfind("end ", 0) == 0) {
      // "lost N": N entries lost so far, from here; "end N": the recording's end, N lost in all.
      Fields f(line, companion + ":" + std::to_string(line_no));
      const bool end_line = f.word() == "end";
      const auto lost = f.number<std::uint64_t>();
      f.end();
      if (lost < r.lost || (!end_line && lost == r.lost))
        fail("the count of entries lost only grows");
      if (lost > r.lost) {
        if (r.lost == 0) r.complete_entries = r.entries.size();
        r.lost = lost;
      }
      r.ended = end_line;
      continue;
    }
    const RecordEntry e = parse_entry(line, companion + ":" + std::to_string(line_no));
    if (e.kind == RecordKind::kReceived) ++received;
    if (e.kind == RecordKind::kReceiveEnd) {
      if (e.n != received && r.lost == 0)
        fail("rx-end counts frames the rx lines before it do not");
      received = 0;
    }
    const bool entry_point = is_entry_point(e.kind);
    if (entry_point && received != 0 && r.lost == 0) fail("rx lines without their rx-end");
    if (entry_point) received = 0;
    r.entries.push_back(e);
  }
  if (in.bad()) fail("a read failed");
  if (r.lost == 0) r.complete_entries = r.entries.size();
  return r;
}

}  // namespace balancer
