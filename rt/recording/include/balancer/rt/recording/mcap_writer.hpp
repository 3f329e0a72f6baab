#pragma once
// A small writer of MCAP files (https://mcap.dev/spec, version 0 of the format): chunked,
// uncompressed, with a message index after each chunk and a summary (schemas, channels,
// statistics, chunk indexes, their offsets) before the footer, so that readers that seek
// (Foxglove, @mcap/core's indexed reader) and readers that need statistics (PlotJuggler) open
// it. CRC-32 of every chunk, of the data section and of the summary are written.
// Not for the loop's thread: it allocates and writes to a file. Set-up and writes throw
// std::runtime_error naming the file; after a failed write, and after finish(), every call
// throws, and the file stays as it was (a file cut short, without its summary).

#include <cstdint>
#include <cstdio>
#include <map>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace balancer::mcap {

/// CRC-32 as zlib and MCAP compute it (reflected 0xEDB88320, init and final XOR 0xFFFFFFFF);
/// `crc` is a running value from an earlier call (0 to start).
std::uint32_t crc32(std::span<const std::uint8_t> bytes, std::uint32_t crc = 0) noexcept;

class McapWriter {
 public:
  /// Creates (truncates) `path` and writes the magic and the Header record.
  McapWriter(const std::string& path, std::string_view profile, std::string_view library,
             std::size_t chunk_bytes = 1 << 20);
  ~McapWriter();  ///< finish() if not done; an error there is lost (call finish() to see it)
  McapWriter(const McapWriter&) = delete;
  McapWriter& operator=(const McapWriter&) = delete;

  /// Ids count from 1 (0 means "no schema" to a channel).
  std::uint16_t add_schema(std::string_view name, std::string_view encoding, std::string_view data);
  std::uint16_t add_channel(std::uint16_t schema_id, std::string_view topic,
                            std::string_view message_encoding,
                            const std::vector<std::pair<std::string, std::string>>& metadata);
  /// Times in ns (the spec's Timestamp); a chunk closes by itself once it holds chunk_bytes
  /// or more.
  void write(std::uint16_t channel_id, std::uint32_t sequence, std::uint64_t log_time_ns,
             std::uint64_t publish_time_ns, std::span<const std::uint8_t> data);
  /// Writes the open chunk and its message indexes, and flushes the file: what was written so
  /// far is then on disk, readable by a reader that scans (the summary comes with finish()).
  void close_chunk();
  /// The last chunk, DataEnd, the summary, the footer and the closing magic; then closes.
  void finish();

  [[nodiscard]] std::uint64_t messages() const noexcept { return message_count_; }
  /// Messages of `channel_id` in the open chunk: not in the file yet.
  [[nodiscard]] std::uint64_t pending(std::uint16_t channel_id) const noexcept {
    const auto it = chunk_index_.find(channel_id);
    return it == chunk_index_.end() ? 0 : it->second.size();
  }
  [[nodiscard]] const std::string& path() const noexcept { return path_; }

 private:
  struct ChunkIndex {
    std::uint64_t start, end, offset, length, index_length, records_size;
    std::map<std::uint16_t, std::uint64_t> index_offsets;
  };
  void put_file(const std::string& bytes);
  void check_open() const;
  /// The summary section's Statistics record, and one chunk's ChunkIndex record (finish()).
  void put_statistics(std::string& summary) const;
  static void put_chunk_index(std::string& summary, const ChunkIndex& c);

  static constexpr std::size_t kBufferBytes = 1 << 16;
  std::string path_;
  std::unique_ptr<char[]> buffer_;  // the file's; fclose'd before it goes
  std::FILE* file_;
  std::size_t chunk_bytes_;
  std::uint64_t offset_ = 0;                     // bytes written to the file
  std::uint32_t data_crc_ = 0;                   // running CRC of the data section
  bool in_data_ = true;                          // still writing the data section
  std::vector<std::string> schemas_, channels_;  // their records, for the summary
  std::string chunk_;  // the open chunk's message records (schemas and channels go outside)
  std::map<std::uint16_t, std::vector<std::pair<std::uint64_t, std::uint64_t>>> chunk_index_;
  std::uint64_t chunk_start_ = 0, chunk_end_ = 0;
  std::vector<ChunkIndex> chunk_indexes_;
  std::map<std::uint16_t, std::uint64_t> channel_counts_;
  std::uint64_t message_count_ = 0, first_time_ = 0, last_time_ = 0;
  bool finished_ = false;
  bool failed_ = false;  ///< a write failed: nothing more goes to the file
};

}  // namespace balancer::mcap
