// A long test that stops making progress, or crashes, made visible: when tick() has not been
// called for `stall_seconds`, a thread prints what was last reached and every thread's stack
// (gdb -p, where gdb is installed), the main thread's first: a CI log that keeps only the start
// and the end of a long output once lost it among the others. Then it aborts. On SIGSEGV,
// SIGBUS or SIGFPE the stacks are printed the same way before the signal takes its default
// course. So a run that stalls or crashes only on CI shows where, instead of ctest's bare
// timeout or "SEGFAULT". The thread is created by the constructor and waits on a condition
// variable with a timeout: nothing is allocated while it watches.
#pragma once

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <mutex>
#include <thread>

namespace triage::test {

class Watchdog {
 public:
  Watchdog(const char* what, int stall_seconds) : what_(what), stall_s_(stall_seconds) {
    std::snprintf(cmd(), kCmdBytes,
                  "command -v gdb >/dev/null && gdb -p %d -batch -ex 'thread 1' -ex bt "
                  "-ex 'thread apply all bt' 1>&2 "
                  "|| echo 'gdb is not installed: no stacks' 1>&2",
                  static_cast<int>(::getpid()));
    struct sigaction sa = {};
    sa.sa_handler = &Watchdog::on_crash;
    sa.sa_flags = SA_RESETHAND;  // the default action once the stacks are out
    for (int sig : {SIGSEGV, SIGBUS, SIGFPE}) sigaction(sig, &sa, nullptr);
    thread_ = std::thread([this] { watch(); });
  }
  ~Watchdog() {
    struct sigaction sa = {};
    sa.sa_handler = SIG_DFL;
    for (int sig : {SIGSEGV, SIGBUS, SIGFPE}) sigaction(sig, &sa, nullptr);
    {
      std::lock_guard<std::mutex> lk(mutex_);
      stop_ = true;
    }
    cv_.notify_all();
    thread_.join();
  }
  Watchdog(const Watchdog&) = delete;
  Watchdog& operator=(const Watchdog&) = delete;

  // Progress: `at` is what was reached (a frame index), printed if the run stalls after it.
  void tick(uint64_t at) {
    at_.store(at, std::memory_order_relaxed);
    ticks_.fetch_add(1, std::memory_order_release);
  }

 private:
  void watch() {
    std::unique_lock<std::mutex> lk(mutex_);
    uint64_t seen = ~0ull;
    int still = 0;
    while (!stop_) {
      cv_.wait_for(lk, std::chrono::seconds(1));
      if (stop_) return;
      const uint64_t t = ticks_.load(std::memory_order_acquire);
      still = t == seen ? still + 1 : 0;
      seen = t;
      if (still < stall_s_) continue;
      if (t == 0)
        std::fprintf(stderr, "\n[%s] no progress for %d s from the start: every thread's stack follows\n",
                     what_, stall_s_);
      else
        std::fprintf(stderr, "\n[%s] no progress for %d s after %llu: every thread's stack follows\n", what_,
                     stall_s_, static_cast<unsigned long long>(at_.load(std::memory_order_relaxed)));
      std::fflush(stderr);
      dump_stacks();
      std::abort();
    }
  }
  static constexpr size_t kCmdBytes = 200;
  static char* cmd() {
    static char c[kCmdBytes];
    return c;
  }
  // fork, exec and waitpid only: callable from a signal handler.
  static void dump_stacks() {
    const pid_t child = ::fork();
    if (child == 0) {
      ::execl("/bin/sh", "sh", "-c", cmd(), static_cast<char*>(nullptr));
      ::_exit(127);
    }
    if (child > 0) {
      int status = 0;
      (void)::waitpid(child, &status, 0);
    }
  }
  static void on_crash(int sig) {
    static const char msg[] = "\n[watchdog] fatal signal: every thread's stack follows\n";
    (void)!::write(2, msg, sizeof msg - 1);
    dump_stacks();
    ::raise(sig);
  }

  const char* what_;
  const int stall_s_;
  std::atomic<uint64_t> at_{0}, ticks_{0};
  std::mutex mutex_;
  std::condition_variable cv_;
  bool stop_ = false;
  std::thread thread_;
};

}  // namespace triage::test
