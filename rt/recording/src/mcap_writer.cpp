#include "balancer/rt/recording/mcap_writer.hpp"

#include <array>
#include <cerrno>
#include <cstring>
#include <stdexcept>

namespace balancer::mcap {
namespace {

// Opcodes (spec, "Records").
enum Op : std::uint8_t {
  kHeader = 0x01,
  kFooter = 0x02,
  kSchema = 0x03,
  kChannel = 0x04,
  kMessage = 0x05,
  kChunk = 0x06,
  kMessageIndex = 0x07,
  kChunkIndex = 0x08,
  kStatistics = 0x0B,
  kSummaryOffset = 0x0E,
  kDataEnd = 0x0F,
};
constexpr std::string_view kMagic{"\x89MCAP0\r\n", 8};

// The spec's serialization: little-endian integers, String = u32 byte length + bytes, and
// Array/Map = u32 byte length + elements; no padding anywhere.
template <typename U>
void put(std::string& out, U v) {
  for (std::size_t i = 0; i < sizeof(U); ++i)
    out.push_back(static_cast<char>((static_cast<std::uint64_t>(v) >> (8 * i)) & 0xFF));
}
void put_string(std::string& out, std::string_view s) {
  put(out, static_cast<std::uint32_t>(s.size()));
  out.append(s);
}
void put_record(std::string& out, Op op, const std::string& content) {
  put(out, static_cast<std::uint8_t>(op));
  put(out, static_cast<std::uint64_t>(content.size()));
  out.append(content);
}
std::span<const std::uint8_t> bytes_of(const std::string& s) {
  return {reinterpret_cast<const std::uint8_t*>(s.data()), s.size()};
}

constexpr std::array<std::uint32_t, 256> kCrcTable = [] {
  std::array<std::uint32_t, 256> t{};
  for (std::uint32_t i = 0; i < 256; ++i) {
    std::uint32_t c = i;
    for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
    t[i] = c;
  }
  return t;
}();

}  // namespace

std::uint32_t crc32(std::span<const std::uint8_t> bytes, std::uint32_t crc) noexcept {
  crc = ~crc;
  for (const std::uint8_t b : bytes) crc = kCrcTable[(crc ^ b) & 0xFF] ^ (crc >> 8);
  return ~crc;
}

McapWriter::McapWriter(const std::string& path, std::string_view profile, std::string_view library,
                       std::size_t chunk_bytes)
    : path_(path),
      buffer_(std::make_unique<char[]>(kBufferBytes)),
      file_(std::fopen(path.c_str(), "wb")),
      chunk_bytes_(chunk_bytes) {
  if (file_ == nullptr)
    throw std::runtime_error(path + ": cannot write an MCAP file: " + std::strerror(errno));
  // The schemas and channels (about 7 KB for the recorders') go out with the first chunk.
  // (glibc takes a size only with a buffer of the caller's.)
  (void)std::setvbuf(file_, buffer_.get(), _IOFBF, kBufferBytes);
  std::string head(kMagic);
  std::string header;
  put_string(header, profile);
  put_string(header, library);
  put_record(head, kHeader, header);
  try {
    put_file(head);
  } catch (...) {
    std::fclose(file_);
    throw;
  }
}

McapWriter::~McapWriter() {
  try {
    if (!failed_) finish();
  } catch (...) {  // NOLINT(bugprone-empty-catch): documented; finish() reports it to a caller
  }
  if (file_ != nullptr) std::fclose(file_);
}

void McapWriter::check_open() const {
  if (failed_)
    throw std::runtime_error(path_ + ": the MCAP file failed to write earlier; it ends there");
  if (finished_) throw std::runtime_error(path_ + ": the MCAP file is already finished");
}

void McapWriter::put_file(const std::string& bytes) {
  errno = 0;
  if (std::fwrite(bytes.data(), 1, bytes.size(), file_) != bytes.size()) {
    // What went out is unknown: no later offset would be right, so nothing more is written (the
    // file is then one cut short, which readers that scan take as such).
    failed_ = true;
    throw std::runtime_error(path_ + ": writing the MCAP file failed: " +
                             (errno != 0 ? std::strerror(errno) : "short write"));
  }
  if (in_data_) data_crc_ = crc32(bytes_of(bytes), data_crc_);
  offset_ += bytes.size();
}

std::uint16_t McapWriter::add_schema(std::string_view name, std::string_view encoding,
                                     std::string_view data) {
  check_open();
  if (schemas_.size() >= 0xFFFF) throw std::runtime_error(path_ + ": 65535 schemas already");
  const auto id = static_cast<std::uint16_t>(schemas_.size() + 1);
  std::string content;
  put(content, id);
  put_string(content, name);
  put_string(content, encoding);
  put_string(content, data);  // bytes with a u32 length: the same encoding as a String
  std::string record;
  put_record(record, kSchema, content);
  schemas_.push_back(record);
  close_chunk();  // in the data section, before any channel or message that needs it
  put_file(record);
  return id;
}

std::uint16_t McapWriter::add_channel(
    std::uint16_t schema_id, std::string_view topic, std::string_view message_encoding,
    const std::vector<std::pair<std::string, std::string>>& metadata) {
  check_open();
  if (channels_.size() >= 0xFFFF) throw std::runtime_error(path_ + ": 65535 channels already");
  if (schema_id > schemas_.size())
    throw std::invalid_argument(path_ + ": a channel names schema " + std::to_string(schema_id) +
                                ", which was not added");
  const auto id = static_cast<std::uint16_t>(channels_.size() + 1);
  std::string content;
  put(content, id);
  put(content, schema_id);
  put_string(content, topic);
  put_string(content, message_encoding);
  std::string map;
  for (const auto& [k, v] : metadata) {
    put_string(map, k);
    put_string(map, v);
  }
  put_string(content, map);
  std::string record;
  put_record(record, kChannel, content);
  channels_.push_back(record);
  close_chunk();
  put_file(record);
  channel_counts_[id] = 0;
  return id;
}

void McapWriter::write(std::uint16_t channel_id, std::uint32_t sequence, std::uint64_t log_time_ns,
                       std::uint64_t publish_time_ns, std::span<const std::uint8_t> data) {
  check_open();
  if (channel_id == 0 || channel_id > channels_.size())
    throw std::invalid_argument(path_ + ": a message on channel " + std::to_string(channel_id) +
                                ", which was not added");
  if (chunk_index_.empty()) chunk_start_ = chunk_end_ = log_time_ns;
  chunk_start_ = std::min(chunk_start_, log_time_ns);
  chunk_end_ = std::max(chunk_end_, log_time_ns);
  chunk_index_[channel_id].emplace_back(log_time_ns, chunk_.size());
  std::string content;
  put(content, channel_id);
  put(content, sequence);
  put(content, log_time_ns);
  put(content, publish_time_ns);
  content.append(reinterpret_cast<const char*>(data.data()), data.size());
  put_record(chunk_, kMessage, content);
  if (message_count_ == 0) first_time_ = last_time_ = log_time_ns;
  first_time_ = std::min(first_time_, log_time_ns);
  last_time_ = std::max(last_time_, log_time_ns);
  ++message_count_;
  ++channel_counts_[channel_id];
  if (chunk_.size() >= chunk_bytes_) close_chunk();
}

void McapWriter::close_chunk() {
  check_open();
  if (chunk_.empty()) return;
  const std::uint64_t start = chunk_start_;
  const std::uint64_t end = chunk_end_;
  std::string content;
  put(content, start);
  put(content, end);
  put(content, static_cast<std::uint64_t>(chunk_.size()));  // uncompressed_size
  put(content, crc32(bytes_of(chunk_)));                    // uncompressed_crc
  put_string(content, "");                                  // compression: none
  put(content, static_cast<std::uint64_t>(chunk_.size()));  // records: a u64 length here
  content += chunk_;
  std::string out;
  put_record(out, kChunk, content);
  ChunkIndex index{start, end, offset_, out.size(), 0, chunk_.size(), {}};
  for (const auto& [channel, entries] : chunk_index_) {  // one MessageIndex per channel
    std::string m;
    put(m, channel);
    put(m, static_cast<std::uint32_t>(entries.size() * 16));
    for (const auto& [time, at] : entries) {
      put(m, time);
      put(m, at);
    }
    index.index_offsets[channel] = offset_ + out.size();
    const std::size_t before = out.size();
    put_record(out, kMessageIndex, m);
    index.index_length += out.size() - before;
  }
  put_file(out);
  if (std::fflush(file_) != 0) {
    failed_ = true;
    throw std::runtime_error(path_ + ": writing the MCAP file failed: " + std::strerror(errno));
  }
  chunk_indexes_.push_back(index);
  chunk_.clear();
  chunk_index_.clear();
}

void McapWriter::put_statistics(std::string& summary) const {
  std::string s;
  put(s, message_count_);
  put(s, static_cast<std::uint16_t>(schemas_.size()));
  put(s, static_cast<std::uint32_t>(channels_.size()));
  put(s, std::uint32_t{0});  // attachments
  put(s, std::uint32_t{0});  // metadata
  put(s, static_cast<std::uint32_t>(chunk_indexes_.size()));
  put(s, first_time_);
  put(s, last_time_);
  put(s, static_cast<std::uint32_t>(channel_counts_.size() * 10));
  for (const auto& [channel, n] : channel_counts_) {
    put(s, channel);
    put(s, n);
  }
  put_record(summary, kStatistics, s);
}

void McapWriter::put_chunk_index(std::string& summary, const ChunkIndex& c) {
  std::string s;
  put(s, c.start);
  put(s, c.end);
  put(s, c.offset);
  put(s, c.length);
  put(s, static_cast<std::uint32_t>(c.index_offsets.size() * 10));
  for (const auto& [channel, at] : c.index_offsets) {
    put(s, channel);
    put(s, at);
  }
  put(s, c.index_length);
  put_string(s, "");
  put(s, c.records_size);  // compressed_size: the same, uncompressed
  put(s, c.records_size);
  put_record(summary, kChunkIndex, s);
}

void McapWriter::finish() {
  if (failed_) check_open();  // throws: a failed file stays cut
  if (finished_) return;
  close_chunk();
  finished_ = true;
  // The data section's CRC covers every byte before DataEnd, the magic and Header included, as
  // the reference writer computes it.
  in_data_ = false;
  std::string data_end;
  {
    std::string content;
    put(content, data_crc_);
    put_record(data_end, kDataEnd, content);
  }
  put_file(data_end);

  const std::uint64_t summary_start = offset_;
  std::string summary;
  std::vector<std::pair<Op, std::pair<std::uint64_t, std::uint64_t>>> groups;
  const auto group = [&](Op op, const auto& emit) {
    const std::size_t before = summary.size();
    emit();
    if (summary.size() > before)
      groups.push_back({op, {summary_start + before, summary.size() - before}});
  };
  group(kSchema, [&] {
    for (const auto& s : schemas_) summary += s;
  });
  group(kChannel, [&] {
    for (const auto& c : channels_) summary += c;
  });
  group(kStatistics, [&] { put_statistics(summary); });
  group(kChunkIndex, [&] {
    for (const ChunkIndex& c : chunk_indexes_) put_chunk_index(summary, c);
  });
  const std::uint64_t summary_offset_start = summary_start + summary.size();
  for (const auto& [op, where] : groups) {
    std::string s;
    put(s, static_cast<std::uint8_t>(op));
    put(s, where.first);
    put(s, where.second);
    put_record(summary, kSummaryOffset, s);
  }
  // Footer: its first 25 bytes (opcode, length, the two offsets) are in the summary's CRC.
  std::string footer;
  put(footer, static_cast<std::uint8_t>(kFooter));
  put(footer, std::uint64_t{20});
  put(footer, summary_start);
  put(footer, summary_offset_start);
  const std::uint32_t summary_crc = crc32(bytes_of(footer), crc32(bytes_of(summary)));
  put(footer, summary_crc);
  put_file(summary + footer + std::string(kMagic));
  const int closed = std::fclose(file_);
  file_ = nullptr;
  if (closed != 0)
    throw std::runtime_error(path_ + ": closing the MCAP file failed: " + std::strerror(errno));
}

}  // namespace balancer::mcap
