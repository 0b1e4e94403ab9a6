// Threads for the core's ParallelFor: a fixed set of std::threads started per call over
// contiguous chunks. Used by content-time work (radiosity); the frame loop never calls it.
#pragma once

#include "triage/parallel.h"

namespace triage::platform {

// Number of hardware threads (at least 1); TRIAGE_THREADS overrides it.
unsigned worker_count();
// A ParallelFor over worker_count() threads.
ParallelFor parallel_for();

}  // namespace triage::platform
