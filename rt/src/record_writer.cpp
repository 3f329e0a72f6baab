#include "balancer/rt/record_writer.hpp"

#include <chrono>
#include <stdexcept>

namespace balancer {

RecordWriter::RecordWriter(Recorder& r, const std::string& path, const RecordingHeader& header)
    : r_(r), interface_(header.interface) {
  const std::string companion = path + std::string(kCompanionSuffix);
  log_.open(path, std::ios::trunc);
  if (!log_) throw std::runtime_error(path + ": cannot write the recording (--record / rt.record)");
  companion_.open(companion, std::ios::trunc);
  if (!companion_) throw std::runtime_error(companion + ": cannot write the recording's companion");
  write_companion_header(companion_, header);
  thread_ = std::thread([this] {
    while (!stop_.load(std::memory_order_acquire)) {
      drain();
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    drain();
  });
}

RecordWriter::~RecordWriter() {
  finish();
}

void RecordWriter::finish() {
  if (!thread_.joinable()) return;
  stop_.store(true, std::memory_order_release);
  thread_.join();
  log_.close();
  companion_.close();
  if (!log_ || !companion_) write_failed_.store(true, std::memory_order_relaxed);
}

void RecordWriter::drain() {
  for (RecordEntry e; r_.pop(e);) {
    // A loss is noted where it is found: before the first entry that follows it.
    if (const std::uint64_t lost = r_.dropped(); lost != lost_written_) {
      companion_ << "lost " << lost << '\n';
      lost_written_ = lost;
    }
    companion_ << companion_line(e) << '\n';
    if (e.kind == RecordKind::kReceived || e.kind == RecordKind::kSent) {
      log_ << can_log_line(e.frame, e.t_ns, interface_) << '\n';
      frames_.fetch_add(1, std::memory_order_relaxed);
    }
  }
  if (const std::uint64_t lost = r_.dropped(); lost != lost_written_) {
    companion_ << "lost " << lost << '\n';
    lost_written_ = lost;
  }
  if (!log_ || !companion_) write_failed_.store(true, std::memory_order_relaxed);
}

}  // namespace balancer
