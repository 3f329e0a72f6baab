#include "balancer/lab/parallel.hpp"

#include <algorithm>
#include <atomic>
#include <exception>
#include <mutex>
#include <ostream>
#include <thread>
#include <vector>

namespace balancer {

void parallel_for(std::size_t count, unsigned jobs, const std::function<void(std::size_t)>& body,
                  std::ostream* progress, const char* what) {
  std::atomic<std::size_t> next{0};
  std::atomic<std::size_t> done{0};
  std::mutex lock;
  std::exception_ptr error;
  auto work = [&] {
    for (std::size_t i; (i = next++) < count;) {
      try {
        body(i);
      } catch (...) {
        const std::lock_guard<std::mutex> g(lock);
        if (!error) error = std::current_exception();
        next = count;
      }
      const std::size_t d = ++done;
      if (progress != nullptr && (d % 10 == 0 || d == count)) {
        const std::lock_guard<std::mutex> g(lock);
        *progress << what << ": " << d << " of " << count << '\n' << std::flush;
      }
    }
  };
  const unsigned threads = jobs ? jobs : std::max(1U, std::thread::hardware_concurrency());
  std::vector<std::thread> workers;
  for (unsigned i = 1; i < threads; ++i) workers.emplace_back(work);
  work();
  for (auto& w : workers) w.join();
  if (error) std::rethrow_exception(error);
}

}  // namespace balancer
