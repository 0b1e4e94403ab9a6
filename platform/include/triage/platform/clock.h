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

}  // namespace triage::platform
