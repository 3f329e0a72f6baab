#include "balancer/rt/realtime_setup.hpp"

#include <malloc.h>
#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>

namespace balancer {
namespace {

[[noreturn]] void fail(const std::string& step, int err, const std::string& fix) {
  throw std::runtime_error("real-time set-up: " + step + " failed (" + std::strerror(err) +
                           "): " + fix);
}

// Touch the stack we will use so that no page fault happens in the loop.
__attribute__((noinline)) void prefault_stack(std::size_t bytes) {
  volatile unsigned char* p = static_cast<volatile unsigned char*>(alloca(bytes));
  for (std::size_t i = 0; i < bytes; i += 4096) p[i] = 0;
}

}  // namespace

void enter_realtime(const RtConfig& c, const std::string& thread_name,
                    const std::function<void(const std::string&)>& report) {
  if (c.lock_memory) {
    if (::mlockall(MCL_CURRENT | MCL_FUTURE) != 0) {
      fail("mlockall", errno,
           "run as root, or raise LimitMEMLOCK (systemd) / memlock (limits.conf)");
    }
    // Freed memory stays with the process and large blocks come from the locked heap.
    if (::mallopt(M_TRIM_THRESHOLD, -1) == 0 || ::mallopt(M_MMAP_MAX, 0) == 0) {
      fail("mallopt", EINVAL, "this C library refuses M_TRIM_THRESHOLD / M_MMAP_MAX");
    }
    report("memory locked (mlockall), heap trimming and mmap allocations off");
  }
  if (c.stack_prefault_bytes > 0) {
    prefault_stack(c.stack_prefault_bytes);
    report("stack prefaulted: " + std::to_string(c.stack_prefault_bytes) + " bytes");
  }
  if (c.scheduling == "fifo") {
    sched_param sp{};
    sp.sched_priority = c.priority;
    if (const int rc = ::pthread_setschedparam(::pthread_self(), SCHED_FIFO, &sp); rc != 0) {
      fail("SCHED_FIFO priority " + std::to_string(c.priority), rc,
           "needs CAP_SYS_NICE or LimitRTPRIO (systemd) / rtprio (limits.conf); or set "
           "rt.scheduling: other "
           "on a development machine");
    }
    report("SCHED_FIFO priority " + std::to_string(c.priority));
  } else {
    report("rt.scheduling is 'other': no real-time priority (development mode)");
  }
  if (c.cpu >= 0) {
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(c.cpu, &set);
    if (const int rc = ::pthread_setaffinity_np(::pthread_self(), sizeof set, &set); rc != 0) {
      fail("affinity to CPU " + std::to_string(c.cpu), rc,
           "choose an online CPU for rt.cpu (nproc), or -1");
    }
    report("pinned to CPU " + std::to_string(c.cpu));
  }
  const std::string name = thread_name.substr(0, 15);
  if (const int rc = ::pthread_setname_np(::pthread_self(), name.c_str()); rc != 0) {
    fail("thread name", rc, "a name of at most 15 characters");
  }
  report("thread named '" + name + "'");
}

}  // namespace balancer
