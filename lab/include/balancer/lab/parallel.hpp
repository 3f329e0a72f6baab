#pragma once
// The lab's runs are independent: spread them over the machine's cores.

#include <cstddef>
#include <functional>
#include <iosfwd>

namespace balancer {

/// Calls body(i) for i in [0, count) on `jobs` threads (0: one per core). The first exception a
/// body throws stops the others from starting new items and is rethrown here. Progress ("what: k
/// of count") goes to `progress` every 10 items if given.
void parallel_for(std::size_t count, unsigned jobs, const std::function<void(std::size_t)>& body,
                  std::ostream* progress = nullptr, const char* what = "runs");

}  // namespace balancer
