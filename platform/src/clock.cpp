#include "triage/platform/clock.h"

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

namespace {
uint64_t clock_fn(void*) { return monotonic_ns(); }
}  // namespace

Clock monotonic_clock() { return Clock{&clock_fn, nullptr}; }

}  // namespace triage::platform
