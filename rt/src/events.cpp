#include "balancer/rt/events.hpp"

#include <spdlog/spdlog.h>

#include <chrono>

namespace balancer {

LogThread::LogThread(LogRing& ring, spdlog::logger& logger) : ring_(ring), logger_(logger) {
  thread_ = std::thread([this] {
    while (running_.load(std::memory_order_relaxed)) {
      drain();
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  });
}

LogThread::~LogThread() {
  running_ = false;
  thread_.join();
  drain();
}

void LogThread::drain() noexcept {
  LogRecord r;
  while (ring_.pop(r)) {
    const double t = r.time_ns * 1e-9;
    switch (r.event) {
      case LoopEvent::kSensorsFresh:
        logger_.info("[{:.3f}] all devices fresh: estimator warm-up, motors held at zero duty", t);
        break;
      case LoopEvent::kBalancing:
        logger_.info("[{:.3f}] balancing", t);
        break;
      case LoopEvent::kResumed:
        logger_.info("[{:.3f}] devices fresh again after {} us: balancing resumed", t, r.a);
        break;
      case LoopEvent::kImuStale:
        logger_.warn("[{:.3f}] IMU stale ({} us since the last angular rate): stop commands", t,
                     r.a);
        break;
      case LoopEvent::kEncoderStale:
        logger_.warn("[{:.3f}] encoder stale ({} failed reads in a row): stop commands", t, r.a);
        break;
      case LoopEvent::kMotorStale:
        logger_.warn("[{:.3f}] {} motor status stale ({:.3f} s): stop commands", t,
                     r.a == 0 ? "left" : "right", r.x);
        break;
      case LoopEvent::kFell:
        logger_.error("[{:.3f}] fell: tilt {:.3f} rad; motors stopped", t, r.x);
        break;
      case LoopEvent::kOverrun:
        logger_.warn("[{:.3f}] overruns: {} cycle(s) missed since the last report", t, r.a);
        break;
      case LoopEvent::kCanErrorLevel:
        logger_.warn("[{:.3f}] CAN controller state changed to level {}", t, r.a);
        break;
      case LoopEvent::kStopSent:
        logger_.info("[{:.3f}] stop commands sent ({} frames)", t, r.a);
        break;
    }
  }
}

}  // namespace balancer
