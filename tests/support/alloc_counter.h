// Counts heap allocations made by this process between start() and stop(): operator new
// in every build, and malloc/calloc/realloc/aligned allocations where no sanitizer already
// interposes them. Used to prove the frame loop allocates nothing (STYLE.md §4, §11).
#pragma once

#include <cstdint>

namespace triage::test {

struct AllocCounter {
  static void start();
  static uint64_t stop();  // allocations counted since start()
  // Of those, the C++ operator new calls (C libraries such as the GL driver never make
  // them: a count of 0 clears C++ code of allocating even where a driver mallocs).
  static uint64_t new_count();
  static bool counts_malloc();  // false under ASan (operator new is still counted)
};

}  // namespace triage::test
