// Threads for the core's ParallelFor: a fixed set of std::threads started per call, taking
// small contiguous chunks of the range in turn. Used by content-time work (the cook's
// textures and radiosity); the frame loop never calls it.
#pragma once

#include "triage/parallel.h"

namespace triage::platform {

// Number of hardware threads (at least 1); TRIAGE_THREADS overrides it, and
// set_worker_count() (a tool's --jobs) overrides both.
unsigned worker_count();
// 0 goes back to the default. Call before any parallel work starts.
void set_worker_count(unsigned n);
// A ParallelFor over worker_count() threads.
ParallelFor parallel_for();
// Called on a worker thread that serves the frame thread (the streamer's I/O and upload
// threads): it yields the CPU to the frame thread rather than preempting it when it wakes
// (Linux: SCHED_BATCH, nice 10). False when the system refuses (it then runs as it was).
bool make_background_thread();

}  // namespace triage::platform
