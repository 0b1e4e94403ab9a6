#include "triage/platform/clock.h"

#include <ctime>

namespace triage::platform {

uint64_t monotonic_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return uint64_t(ts.tv_sec) * 1000000000ull + uint64_t(ts.tv_nsec);
}

uint64_t thread_cpu_ns() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return uint64_t(ts.tv_sec) * 1000000000ull + uint64_t(ts.tv_nsec);
}

namespace {
uint64_t clock_fn(void*) { return monotonic_ns(); }
}  // namespace

Clock monotonic_clock() { return Clock{&clock_fn, nullptr}; }

}  // namespace triage::platform
