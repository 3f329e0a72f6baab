#pragma once
// balancerd --record-mcap FILE: the telemetry balancerd publishes (state, diagnostics, events),
// read back by readers in its own participant and written as MCAP (dds::McapRecorder) by a
// thread of its own, "balancerd-mcap": never the loop's, and off the loop's CPU when created after
// keep_off_cpu. It takes what its readers hold every 10 ms and puts a chunk on disk every second,
// so a run cut short by a kill keeps all but its last second (without the summary, which only
// finish() writes). What it misses (gaps in the sequence numbers, which also count the states the
// publisher itself dropped) and what a write error kept out of the file go to Diagnostics'
// mcap_lost.

#include <atomic>
#include <memory>
#include <string>
#include <thread>

#include "balancer/rt/telemetry/mcap_recorder.hpp"
#include "balancer/rt/telemetry/telemetry_publisher.hpp"

namespace balancer {

class McapRecordThread {
 public:
  /// Set-up: subscribes, creates FILE (throws naming it) and starts the thread. lossless_state:
  /// the state writer is a lockstep run's (reliable, keep-all); otherwise best effort.
  McapRecordThread(TelemetryPublisher& publisher, const std::string& path, bool lossless_state);
  ~McapRecordThread();  ///< finish()
  McapRecordThread(const McapRecordThread&) = delete;
  McapRecordThread& operator=(const McapRecordThread&) = delete;

  /// After the last publication (TelemetryPublisher::stop): takes the rest, writes the summary,
  /// closes the file, ends the thread. Idempotent.
  void finish() noexcept;
  /// After finish(): what was written and missed per topic, and the error that ended the
  /// recording early ("" if none).
  [[nodiscard]] const dds::McapRecorder& recorder() const noexcept { return *recorder_; }
  [[nodiscard]] std::string error() const;

 private:
  void run() noexcept;
  void note_lost() noexcept;

  TelemetryPublisher& publisher_;
  std::unique_ptr<dds::McapRecorder> recorder_;
  std::atomic<bool> running_{true};
  bool finished_ = false;
  std::string take_error_;  // the thread's, read after it was joined
  std::thread thread_;
};

}  // namespace balancer
