#include "alloc_counter.hpp"

#include <cstdlib>

namespace {
thread_local bool counting = false;
thread_local std::size_t allocations = 0;
void note() {
  if (counting) ++allocations;
}
}  // namespace

// gcc says a sanitizer is on with __SANITIZE_*__, clang (14) only through __has_feature.
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define BALANCER_SANITIZER_OWNS_MALLOC 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer)
#define BALANCER_SANITIZER_OWNS_MALLOC 1
#endif
#endif

#if defined(BALANCER_SANITIZER_OWNS_MALLOC)
// Under AddressSanitizer and ThreadSanitizer malloc belongs to the sanitizer; it calls this hook
// on every allocation.
extern "C" int __sanitizer_install_malloc_and_free_hooks(void (*malloc_hook)(const volatile void*,
                                                                             std::size_t),
                                                         void (*free_hook)(const volatile void*));
namespace {
void on_malloc(const volatile void*, std::size_t) {
  note();
}
void on_free(const volatile void*) {}
const int installed = __sanitizer_install_malloc_and_free_hooks(on_malloc, on_free);
}  // namespace
#else
// glibc's own entry points; the definitions below interpose the public names for the whole
// test executable (operator new and Eigen's aligned_malloc both end in them).
extern "C" {
void* __libc_malloc(std::size_t);
void* __libc_calloc(std::size_t, std::size_t);
void* __libc_realloc(void*, std::size_t);
void* __libc_memalign(std::size_t, std::size_t);

void* malloc(std::size_t n) {
  note();
  return __libc_malloc(n);
}
void* calloc(std::size_t n, std::size_t size) {
  note();
  return __libc_calloc(n, size);
}
void* realloc(void* p, std::size_t n) {
  note();
  return __libc_realloc(p, n);
}
void* aligned_alloc(std::size_t alignment, std::size_t n) {
  note();
  return __libc_memalign(alignment, n);
}
int posix_memalign(void** out, std::size_t alignment, std::size_t n) {
  note();
  *out = __libc_memalign(alignment, n);
  return *out ? 0 : 12;  // ENOMEM
}
}
#endif

namespace balancer::test {

CountAllocations::CountAllocations() {
  allocations = 0;
  counting = true;
}
CountAllocations::~CountAllocations() {
  counting = false;
}
std::size_t CountAllocations::count() const {
  return allocations;
}

}  // namespace balancer::test
