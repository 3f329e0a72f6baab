#include "balancer/rt/realtime/realtime_setup.hpp"

#include <fcntl.h>
#include <malloc.h>
#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <sys/prctl.h>
#include <unistd.h>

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

RealtimeHold& RealtimeHold::operator=(RealtimeHold&& o) noexcept {
  if (this != &o) {
    if (fd_ >= 0) ::close(fd_);
    fd_ = o.fd_;
    o.fd_ = -1;
  }
  return *this;
}

RealtimeHold::~RealtimeHold() {
  if (fd_ >= 0) ::close(fd_);
}

RealtimeHold enter_realtime(const RtConfig& c, const std::string& thread_name,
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
  RealtimeHold hold;
  if (c.cpu_dma_latency_us >= 0) {
    // The kernel keeps the request while the file is open: the CPUs' idle states are limited to
    // those that wake within it (0: the shallowest). Without it a wake-up from a deep C-state
    // adds its exit latency to the loop's.
    const int fd = ::open("/dev/cpu_dma_latency", O_WRONLY | O_CLOEXEC);
    if (fd < 0) {
      const int err = errno;
      fail("open /dev/cpu_dma_latency", err,
           err == ENOENT ? "this system has no such device: set rt.cpu_dma_latency_us: -1"
                         : "give the service write access (the package's udev rule "
                           "60-balancer.rules and DeviceAllow=/dev/cpu_dma_latency w), run as "
                           "root, or set rt.cpu_dma_latency_us: -1");
    }
    hold = RealtimeHold(fd);
    const std::int32_t us = c.cpu_dma_latency_us;
    if (const ssize_t n = ::write(fd, &us, sizeof us); n != static_cast<ssize_t>(sizeof us)) {
      fail("write /dev/cpu_dma_latency", n < 0 ? errno : EIO,
           "a kernel whose /dev/cpu_dma_latency takes a 32-bit request; or set "
           "rt.cpu_dma_latency_us: -1");
    }
    report("CPU wake-up latency held at " + std::to_string(us) + " us (/dev/cpu_dma_latency)");
  }
  // Ignored by the kernel for SCHED_FIFO threads (their slack is 0); it holds for rt.scheduling
  // other, whose sleeps would otherwise end up to 50 us late.
  if (::prctl(PR_SET_TIMERSLACK, 1UL, 0UL, 0UL, 0UL) != 0) {
    fail("timer slack", errno, "a kernel with PR_SET_TIMERSLACK (2.6.28 and later)");
  }
  report("timer slack 1 ns");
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
  return hold;
}

bool keep_off_cpu(int cpu) noexcept {
  cpu_set_t cpus;
  if (cpu < 0 || ::sched_getaffinity(0, sizeof cpus, &cpus) != 0) return false;
  if (CPU_COUNT(&cpus) < 2 || !CPU_ISSET(cpu, &cpus)) return false;
  CPU_CLR(cpu, &cpus);
  return ::sched_setaffinity(0, sizeof cpus, &cpus) == 0;
}

}  // namespace balancer
