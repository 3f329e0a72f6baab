#pragma once
// balancerd --record's writer: a thread of its own (never the loop's) that drains the recorder's
// ring into FILE (can-utils' log format: the frames the bus took) and its companion
// (recording_file.hpp), flushed every drain, and notes in the companion every loss the ring
// counted. A recording already at FILE is kept: it becomes FILE.1 (or the first free FILE.N), so
// that a restart after a crash does not erase the crash's recording.

#include <atomic>
#include <cstdint>
#include <fstream>
#include <stdexcept>
#include <string>
#include <thread>

#include "balancer/rt/recording/recording.hpp"
#include "balancer/rt/recording/recording_file.hpp"

namespace balancer {

/// FILE cannot be made a recording (not a regular file, no folder, no permission): a mistake in
/// rt.record or --record for a person to fix.
class RecordFileError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class RecordWriter {
 public:
  /// Set-up: moves an earlier recording aside, creates both files and writes the companion's
  /// header; throws RecordFileError naming a file it cannot write.
  RecordWriter(Recorder& r, const std::string& path, const RecordingHeader& header);
  /// Drains what is left and closes both files (at once if finish() has not).
  ~RecordWriter();
  /// Set-up: after the loop's last entry, drains what is left, ends the companion ("end" line:
  /// a complete recording) and closes both files.
  void finish();
  RecordWriter(const RecordWriter&) = delete;
  RecordWriter& operator=(const RecordWriter&) = delete;
  /// Frames flushed to FILE so far (received, and sent that the bus took).
  [[nodiscard]] std::uint64_t frames() const noexcept {
    return frames_.load(std::memory_order_relaxed);
  }
  /// A write to either file failed (a full disk): what was written since the last good flush,
  /// and from there everything the writer takes, is counted lost (Recorder::dropped).
  [[nodiscard]] bool write_failed() const noexcept {
    return write_failed_.load(std::memory_order_relaxed);
  }

 private:
  void drain();
  void write(const RecordEntry& e);
  void fail() noexcept;

  Recorder& r_;
  std::string interface_;
  std::ofstream log_;
  std::ofstream companion_;
  std::uint64_t lost_written_ = 0;
  std::uint64_t unflushed_ = 0;         ///< entries written since the last good flush
  std::uint64_t unflushed_frames_ = 0;  ///< of them, FILE's lines
  std::atomic<std::uint64_t> frames_{0};
  std::atomic<bool> write_failed_{false};
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

}  // namespace balancer
