// Monotonic clock for the engine core's injected Clock.
#pragma once

#include <cstdint>

#include "triage/clock.h"

namespace triage::platform {

uint64_t monotonic_ns();
Clock monotonic_clock();
// The calling thread's CPU time (CLOCK_THREAD_CPUTIME_ID): what the thread itself ran, not the
// time other threads (a driver's rasterizer, the upload thread) took the core from it.
uint64_t thread_cpu_ns();
// Sleeps until monotonic_ns() reaches `t` (an absolute time on that clock; returns at once
// when it has passed): a loop at a set rate waits for its next frame without drift.
void sleep_until_ns(uint64_t t);

}  // namespace triage::platform
