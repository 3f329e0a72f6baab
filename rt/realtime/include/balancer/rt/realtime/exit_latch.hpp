#pragma once
// The abnormal-exit latch (rt.latch_file): a file that exists while balancerd runs and stays after
// any exit that was not clean (a crash, a signal it could not handle, a watchdog kill), so that
// the next start, systemd's automatic restart included, comes up disarmed until an operator arms
// the robot or clears the latch (balancerd --config FILE --clear-latch).

#include <string>

namespace balancer {

class ExitLatch {
 public:
  /// Set-up: notes whether a previous run left the file, then (re)writes it with this process's
  /// id, creating its folder. Throws std::runtime_error naming the path if it cannot.
  explicit ExitLatch(std::string path);
  ExitLatch(const ExitLatch&) = delete;
  ExitLatch& operator=(const ExitLatch&) = delete;

  /// The previous run did not end cleanly.
  [[nodiscard]] bool was_left() const noexcept { return was_left_; }
  /// A clean end: the file goes. Without it the file stays, whatever ends the process.
  void release() noexcept;
  [[nodiscard]] const std::string& path() const noexcept { return path_; }

  /// The operator's command: removes the file; whether there was one. Throws if it cannot.
  static bool clear(const std::string& path);

 private:
  std::string path_;
  bool was_left_ = false;
};

}  // namespace balancer
