#pragma once
// The project's own files, as the tests that read the source tree walk it: every folder but the
// hidden ones, build trees (by their name, or by the cache CMake leaves in one of any name), the
// demo's output, node's packages and the fuzz inputs.

#include <algorithm>
#include <filesystem>
#include <string>
#include <vector>

namespace balancer::test {

inline bool skipped_folder(const std::filesystem::path& p) {
  const std::string name = p.filename().string();
  return name.starts_with(".") || name.starts_with("build") || name == "out" ||
         name == "node_modules" || name == "corpus" ||
         std::filesystem::exists(p / "CMakeCache.txt");
}

/// Every regular file under root but those of skipped folders, relative to root, in order.
inline std::vector<std::string> tree_files(const std::filesystem::path& root) {
  namespace fs = std::filesystem;
  std::vector<std::string> out;
  for (auto it = fs::recursive_directory_iterator(root); it != fs::recursive_directory_iterator();
       ++it) {
    if (it->is_directory() && skipped_folder(it->path())) {
      it.disable_recursion_pending();
      continue;
    }
    if (it->is_regular_file()) out.push_back(fs::relative(it->path(), root).generic_string());
  }
  std::sort(out.begin(), out.end());
  return out;
}

}  // namespace balancer::test
