#include "balancer/rt/realtime/exit_latch.hpp"

#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <system_error>

namespace balancer {

ExitLatch::ExitLatch(std::string path) : path_(std::move(path)) {
  std::error_code ec;
  // An error (no permission to look, say) counts as a latch left: fail safe, start disarmed.
  was_left_ = std::filesystem::exists(path_, ec) || ec;
  ec.clear();
  const std::filesystem::path dir = std::filesystem::path(path_).parent_path();
  std::filesystem::create_directories(dir, ec);
  if (ec) {
    throw std::runtime_error("rt.latch_file " + path_ + ": cannot create its folder " +
                             dir.string() + ": " + ec.message());
  }
  std::ofstream out(path_, std::ios::trunc);
  out << "balancerd pid " << getpid() << " running; this file stays if it ends abnormally\n";
  out.flush();
  if (!out) {
    throw std::runtime_error("rt.latch_file " + path_ +
                             ": cannot write it: " + std::strerror(errno));
  }
}

void ExitLatch::release() noexcept {
  std::error_code ec;
  std::filesystem::remove(path_, ec);
}

bool ExitLatch::clear(const std::string& path) {
  std::error_code ec;
  const bool removed = std::filesystem::remove(path, ec);
  if (ec) throw std::runtime_error("rt.latch_file " + path + ": cannot remove it: " + ec.message());
  return removed;
}

}  // namespace balancer
