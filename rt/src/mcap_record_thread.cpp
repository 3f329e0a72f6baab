#include "balancer/rt/mcap_record_thread.hpp"

#include <pthread.h>

#include <chrono>

namespace balancer {

McapRecordThread::McapRecordThread(TelemetryPublisher& publisher, const std::string& path,
                                   bool lossless_state)
    : publisher_(publisher),
      recorder_(std::make_unique<dds::McapRecorder>(
          publisher.participant(), path, "balancerd",
          dds::McapRecorder::Options{.state_qos = lossless_state ? dds::kStateRecorderQos
                                                                 : dds::kStateQos})) {
  thread_ = std::thread([this] { run(); });
  pthread_setname_np(thread_.native_handle(), "balancer-mcap");
}

McapRecordThread::~McapRecordThread() {
  finish();
}

void McapRecordThread::note_lost() noexcept {
  std::uint64_t lost = 0;
  for (const auto& t : recorder_->topics()) lost += t.lost;
  publisher_.set_mcap_lost(lost);
}

void McapRecordThread::run() noexcept {
  using namespace std::chrono_literals;
  auto flushed = std::chrono::steady_clock::now();
  try {
    while (running_.load(std::memory_order_relaxed)) {
      if (recorder_->poll() == 0) std::this_thread::sleep_for(10ms);
      note_lost();
      if (const auto now = std::chrono::steady_clock::now(); now - flushed >= 1s) {
        recorder_->flush();
        flushed = now;
      }
    }
  } catch (const std::exception& e) {  // a full disk, an I/O error: the recording ends there
    const std::lock_guard lock(error_mutex_);
    error_ = e.what();
  }
}

void McapRecordThread::finish() noexcept {
  if (finished_) return;
  finished_ = true;
  running_ = false;
  thread_.join();
  if (!error().empty()) return;
  try {
    recorder_->finish();
    note_lost();
  } catch (const std::exception& e) {
    const std::lock_guard lock(error_mutex_);
    error_ = e.what();
  }
}

std::string McapRecordThread::error() const {
  const std::lock_guard lock(error_mutex_);
  return error_;
}

}  // namespace balancer
