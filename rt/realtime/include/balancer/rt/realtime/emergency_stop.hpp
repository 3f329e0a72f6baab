#pragma once
// The last resort: if the process dies (std::terminate, e.g. an exception escaping the noexcept
// cycle; SIGSEGV, SIGBUS, SIGFPE, SIGILL, SIGABRT), the motors' stop frames are written to the
// CAN socket first. Everything the handler does is async-signal-safe (send(2) of prebuilt frames).

#include <linux/can.h>

namespace balancer {

/// Set-up: remember the socket and the two stop frames, install the handlers.
void arm_emergency_stop(int can_fd, const can_frame& left_stop,
                        const can_frame& right_stop) noexcept;

/// The same two stop frames, now (async-signal-safe; nothing before arm_emergency_stop()).
void send_emergency_stops() noexcept;

/// The loop's drive commands and the handler's stops, never interleaved: the handler may run on
/// another thread than the loop's (the loop's thread blocks SIGABRT), so it first closes the gate,
/// waits (at most 100 ms) for a drive being sent to be on the bus, and only then sends the stops.
/// The loop sends a drive only through an open gate: DriveGate g; if (g.open()) send...
class DriveGate {
 public:
  DriveGate() noexcept;
  ~DriveGate();
  DriveGate(const DriveGate&) = delete;
  DriveGate& operator=(const DriveGate&) = delete;
  /// false once a fatal signal's handler has closed the gate: send no drive, only stops.
  [[nodiscard]] bool open() const noexcept { return open_; }

 private:
  bool open_;
};

}  // namespace balancer
