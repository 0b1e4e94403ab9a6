#include "triage/platform/clock.h"

#include <cerrno>
#include <ctime>

namespace triage::platform {

namespace {
uint64_t clock_ns(clockid_t id) {
  timespec ts{};
  clock_gettime(id, &ts);
  return uint64_t(ts.tv_sec) * 1000000000ull + uint64_t(ts.tv_nsec);
}
}  // namespace

uint64_t monotonic_ns() { return clock_ns(CLOCK_MONOTONIC); }
uint64_t thread_cpu_ns() { return clock_ns(CLOCK_THREAD_CPUTIME_ID); }

void sleep_until_ns(uint64_t t) {
  timespec ts{};
  ts.tv_sec = time_t(t / 1000000000ull);
  ts.tv_nsec = long(t % 1000000000ull);
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
}

namespace {
uint64_t clock_fn(void*) { return monotonic_ns(); }
}  // namespace

Clock monotonic_clock() { return Clock{&clock_fn, nullptr}; }

}  // namespace triage::platform
