#include "balancer/rt/recording/record_writer.hpp"

#include <pthread.h>

#include <chrono>
#include <exception>
#include <filesystem>
#include <stdexcept>
#include <system_error>

namespace balancer {
namespace {

bool exists(const std::string& path) {
  std::error_code ignored;
  return std::filesystem::exists(std::filesystem::symlink_status(path, ignored));
}

// An earlier recording at `path` (after a crash, the one worth keeping) becomes path.N.
void keep_earlier(const std::string& path) {
  const std::string companion(kCompanionSuffix);
  if (!exists(path) && !exists(path + companion)) return;
  for (int n = 1;; ++n) {
    const std::string to = path + "." + std::to_string(n);
    if (exists(to) || exists(to + companion)) continue;
    for (const std::string& suffix : {std::string(), companion}) {
      std::error_code ec;
      if (exists(path + suffix)) std::filesystem::rename(path + suffix, to + suffix, ec);
      if (ec)
        throw std::runtime_error(path + suffix + ": cannot move the earlier recording to " + to +
                                 suffix + ": " + ec.message());
    }
    return;
  }
}

}  // namespace

RecordWriter::RecordWriter(Recorder& r, const std::string& path, const RecordingHeader& header)
    : r_(r), interface_(header.interface) {
  keep_earlier(path);
  const std::string companion = path + std::string(kCompanionSuffix);
  log_.open(path, std::ios::trunc);
  if (!log_) throw RecordFileError(path + ": cannot write the recording (--record / rt.record)");
  companion_.open(companion, std::ios::trunc);
  if (!companion_) throw RecordFileError(companion + ": cannot write the recording's companion");
  write_companion_header(companion_, header);
  thread_ = std::thread([this] {
    pthread_setname_np(pthread_self(), "balancerd-rec");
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
  if (!write_failed()) companion_ << "end " << r_.dropped() << '\n';
  log_.close();
  companion_.close();
  if (!log_ || !companion_) write_failed_.store(true, std::memory_order_relaxed);
}

void RecordWriter::write(const RecordEntry& e) {
  // A loss is noted where it is found: before the first entry that follows it.
  if (const std::uint64_t lost = r_.dropped(); lost != lost_written_) {
    companion_ << "lost " << lost << '\n';
    lost_written_ = lost;
  }
  companion_ << companion_line(e) << '\n';
  ++unflushed_;
  // FILE holds what was on the bus: a send the bus refused was not.
  if (e.kind == RecordKind::kReceived || (e.kind == RecordKind::kSent && e.ok)) {
    log_ << can_log_line(e.frame, e.t_ns, interface_) << '\n';
    ++unflushed_frames_;
  }
}

void RecordWriter::fail() noexcept {
  // What is not known to be on disk is lost, and counted once: from here nothing is written.
  write_failed_.store(true, std::memory_order_relaxed);
  r_.lose(unflushed_);
  unflushed_ = unflushed_frames_ = 0;
}

void RecordWriter::drain() {
  for (RecordEntry e; r_.pop(e);) {
    if (write_failed()) {
      r_.lose(1);
      continue;
    }
    try {
      write(e);
    } catch (const std::exception&) {  // never std::terminate: that would stop the robot
      ++unflushed_;                    // this one, whatever part of it was written
      fail();
    }
    if (!write_failed() && (!log_ || !companion_)) fail();
  }
  if (write_failed()) return;
  if (const std::uint64_t lost = r_.dropped(); lost != lost_written_) {
    companion_ << "lost " << lost << '\n';
    lost_written_ = lost;
  }
  log_.flush();
  companion_.flush();  // a crash loses the ring and what was drained since the last flush
  if (!log_ || !companion_) {
    fail();
    return;
  }
  frames_.fetch_add(unflushed_frames_, std::memory_order_relaxed);
  unflushed_ = unflushed_frames_ = 0;
}

}  // namespace balancer
