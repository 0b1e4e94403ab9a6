// Monotonic clock for the engine core's injected Clock.
#pragma once

#include <cstdint>

#include "triage/clock.h"

namespace triage::platform {

uint64_t monotonic_ns();
Clock monotonic_clock();

}  // namespace triage::platform
