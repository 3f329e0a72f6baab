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

}  // namespace balancer
