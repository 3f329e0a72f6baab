#include "balancer/rt/telemetry/mcap_record_thread.hpp"

#include <pthread.h>
#include <sched.h>

#include <chrono>

namespace balancer {

McapRecordThread::McapRecordThread(TelemetryPublisher& publisher, const std::string& path,
                                   bool lossless_state)
    : publisher_(publisher),
      recorder_(std::make_unique<dds::McapRecorder>(
          publisher.participant(), path, "balancerd",
          dds::McapRecorder::Options{
              .state_qos = lossless_state ? dds::kStateRecorderQos : dds::kStateQos,
              .state_numbered_from = 0})) {  // subscribed before the loop's first state
  thread_ = std::thread([this] { run(); });
}

McapRecordThread::~McapRecordThread() {
  finish();
}

void McapRecordThread::note_lost() noexcept {
  std::uint64_t lost = 0;
  for (const auto& t : recorder_->topics()) lost += t.lost + t.unwritten;
  publisher_.set_mcap_lost(lost);
}

void McapRecordThread::run() noexcept {
  // Whatever the process was started with (a unit's CPUSchedulingPolicy=): an ordinary thread.
  pthread_setname_np(pthread_self(), "balancerd-mcap");
  const sched_param ordinary{};
  (void)pthread_setschedparam(pthread_self(), SCHED_OTHER, &ordinary);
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
  } catch (const std::exception& e) {  // DDS refused a take: the recording ends there
    take_error_ = e.what();
  }
}

void McapRecordThread::finish() noexcept {
  if (finished_) return;
  finished_ = true;
  running_ = false;
  thread_.join();
  if (!take_error_.empty()) {
    recorder_->close();  // what it took is in the file, with its summary
  } else {
    try {
      recorder_->finish();
    } catch (const std::exception& e) {  // DDS refused the last takes
      take_error_ = e.what();
      recorder_->close();
    }
  }
  note_lost();
}

std::string McapRecordThread::error() const {
  return !take_error_.empty() ? take_error_ : recorder_->error();
}

}  // namespace balancer
