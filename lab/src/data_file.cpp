#include "balancer/lab/data_file.hpp"

#include <filesystem>
#include <system_error>

namespace balancer {

std::string data_file(const std::string& relative) {
  std::error_code e;
  const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", e);
  if (!e) {
    const std::filesystem::path installed =
        exe.parent_path().parent_path() / "share" / "balancer" / relative;
    if (std::filesystem::exists(installed, e)) return installed.string();
  }
  return (std::filesystem::path(BALANCER_SOURCE_DIR) / relative).string();
}

}  // namespace balancer
