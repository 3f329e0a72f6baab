#pragma once
// The programs a test starts (balancerd, balancer-sim, balancer-echo): children that die with the
// test, waited for with a bound, and the files they leave.
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace balancer::test {

// A child that dies with the test (ctest's timeout kills the test, not what it started), its
// stdout and stderr to the files named ("": the test's own).
inline pid_t spawn(const std::vector<std::string>& argv, const std::string& stdout_file,
                   const std::string& stderr_file = "") {
  const pid_t pid = fork();
  if (pid == 0) {
    prctl(PR_SET_PDEATHSIG, SIGKILL);
    // A test run under systemd (a CI unit) must not lend the programs it starts its service
    // manager or journal.
    for (const char* v : {"NOTIFY_SOCKET", "WATCHDOG_USEC", "WATCHDOG_PID", "JOURNAL_STREAM"})
      ::unsetenv(v);
    std::vector<char*> args;
    for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    if (!stdout_file.empty() && !freopen(stdout_file.c_str(), "w", stdout)) _exit(126);
    if (!stderr_file.empty() && !freopen(stderr_file.c_str(), "w", stderr)) _exit(126);
    execvp(args[0], args.data());
    _exit(127);
  }
  return pid;
}

// The exit status (128 + the signal if one ended it), or -1 if the process had not ended within
// `limit` (then it is killed) or was not this process's child to wait for. The limit only bounds
// a hung run: lockstep makes no result depend on how fast the machine is, and the slowest run
// seen (22 s of world time under a CPU hog beside the emulator) took 182 s. Give a test whose
// ctest TIMEOUT is shorter (tests/CMakeLists.txt) a limit of its own.
inline int wait_exit(pid_t pid, std::chrono::seconds limit = std::chrono::seconds(1200)) {
  const auto end = std::chrono::steady_clock::now() + limit;
  int status = 0;
  pid_t r = 0;
  while ((r = waitpid(pid, &status, WNOHANG)) == 0) {
    if (std::chrono::steady_clock::now() > end) {
      kill(pid, SIGKILL);
      waitpid(pid, &status, 0);
      return -1;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  if (r < 0) return -1;
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

/// Whether the child has not ended yet; one that has is left to wait_exit, status and all.
inline bool still_running(pid_t pid) {
  siginfo_t info{};
  return waitid(P_PID, static_cast<id_t>(pid), &info, WEXITED | WNOHANG | WNOWAIT) == 0 &&
         info.si_pid == 0;
}

inline std::string read_file(const std::string& file) {
  std::ifstream in(file);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

}  // namespace balancer::test
