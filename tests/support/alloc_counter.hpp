#pragma once
// Counts calls to malloc, calloc, realloc and the aligned allocators (operator new and Eigen's
// aligned_malloc both end in them) made by this thread while a CountAllocations is alive.

#include <cstddef>

namespace balancer::test {

class CountAllocations {
 public:
  CountAllocations();
  ~CountAllocations();
  CountAllocations(const CountAllocations&) = delete;
  CountAllocations& operator=(const CountAllocations&) = delete;
  [[nodiscard]] std::size_t count() const;
};

}  // namespace balancer::test
