// A parallel loop injected into the core (which makes no OS calls): the platform supplies
// threads (platform/threads.h); a default-constructed ParallelFor runs serially.
#pragma once

#include <cstddef>

namespace triage {

struct ParallelFor {
  // Calls fn(ctx, begin, end) over [0, n) in chunks, possibly concurrently; returns when all
  // chunks are done.
  void (*run)(void* self, size_t n, void (*fn)(void* ctx, size_t begin, size_t end), void* ctx) = nullptr;
  void* self = nullptr;

  void operator()(size_t n, void (*fn)(void*, size_t, size_t), void* ctx) const {
    if (run) {
      run(self, n, fn, ctx);
    } else {
      fn(ctx, 0, n);
    }
  }
};

}  // namespace triage
