// Counts heap allocations made by this process between start() and stop(): operator new
// in every build, and malloc/calloc/realloc/aligned allocations where no sanitizer already
// interposes them. Used to prove the frame loop allocates nothing (STYLE.md §4, §11).
#pragma once

#include <cstdint>

namespace triage::test {

struct AllocCounter {
  static void start();
  static uint64_t stop();  // allocations counted since start()
  // Of those, the C++ operator new calls of everything but the GL driver (a count of 0
  // clears the engine's C++ of allocating even where a driver mallocs).
  static uint64_t new_count();
  // operator new calls made by the GL driver's own C++ (libLLVM, the DRI driver on the call
  // stack: llvmpipe compiling a shader variant it meets for the first time), not in new_count.
  static uint64_t driver_new_count();
  // Malloc-family calls (operator new's among them) with no GL driver library (libLLVM, a
  // DRI/gallium driver, libEGL, libGLES, libglapi) on the call stack: the engine's own, on any
  // thread (the frame thread, the upload thread, the I/O workers). Only where counts_malloc().
  static uint64_t own_malloc_count();
  static bool counts_malloc();  // false under ASan (operator new is still counted) and TSan
  static bool counts_new();     // false under TSan (its runtime owns operator new)
};

}  // namespace triage::test
