#include "alloc_counter.h"

#include <dlfcn.h>
#include <execinfo.h>

#include <atomic>
#include <cstdlib>
#include <cstring>
#include <new>

#if defined(__SANITIZE_ADDRESS__)
#define TRIAGE_TEST_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define TRIAGE_TEST_ASAN 1
#endif
#endif
// ThreadSanitizer's runtime defines operator new and malloc itself (strongly): nothing is
// interposed or counted there (counts_new() says so; the tests that count skip).
#if defined(__SANITIZE_THREAD__)
#define TRIAGE_TEST_TSAN 1
#elif defined(__has_feature)
#if __has_feature(thread_sanitizer)
#define TRIAGE_TEST_TSAN 1
#endif
#endif

namespace {
std::atomic<bool> g_counting{false};
std::atomic<uint64_t> g_count{0};
std::atomic<uint64_t> g_new_count{0};
std::atomic<uint64_t> g_own_malloc_count{0};
std::atomic<uint64_t> g_driver_new_count{0};
thread_local bool t_in_note = false;
bool from_driver();
// A malloc-family call: counted, and counted as our own unless the GL driver is on its stack.
inline void note() {
  if (!g_counting.load(std::memory_order_relaxed)) return;
  g_count.fetch_add(1, std::memory_order_relaxed);
  if (t_in_note) return;  // (the classification's own calls)
  t_in_note = true;
  if (!from_driver()) g_own_malloc_count.fetch_add(1, std::memory_order_relaxed);
  t_in_note = false;
}
// The GL driver's own C++ (llvmpipe compiles shader variants with LLVM when it first meets a
// state): an operator new with libLLVM or a DRI/gallium driver on its call stack is the
// driver's, counted apart. The stack is read with backtrace() (warmed up in start(), so that
// it allocates nothing itself) and each frame's library named by dladdr.
bool from_driver() {
  void* frames[48];
  const int n = backtrace(frames, 48);
  for (int i = 2; i < n; ++i) {
    Dl_info info;
    if (!dladdr(frames[i], &info) || !info.dli_fname) continue;
    const char* f = info.dli_fname;
    if (std::strstr(f, "libLLVM") || std::strstr(f, "_dri.so") || std::strstr(f, "libgallium") ||
        std::strstr(f, "libEGL") || std::strstr(f, "libGLES") || std::strstr(f, "libglapi"))
      return true;
  }
  return false;
}
inline void note_new() {
  if (!g_counting.load(std::memory_order_relaxed) || t_in_note) return;
  t_in_note = true;
  (from_driver() ? g_driver_new_count : g_new_count).fetch_add(1, std::memory_order_relaxed);
  t_in_note = false;
}
}  // namespace

namespace triage::test {
void AllocCounter::start() {
  void* warm[4];
  (void)backtrace(warm, 4);  // the first call loads the unwinder: not during counting
  g_count = 0;
  g_new_count = 0;
  g_driver_new_count = 0;
  g_own_malloc_count = 0;
  g_counting = true;
}
uint64_t AllocCounter::stop() {
  g_counting = false;
  return g_count.load();
}
uint64_t AllocCounter::new_count() { return g_new_count.load(); }
uint64_t AllocCounter::driver_new_count() { return g_driver_new_count.load(); }
uint64_t AllocCounter::own_malloc_count() { return g_own_malloc_count.load(); }
bool AllocCounter::counts_malloc() {
#if defined(TRIAGE_TEST_ASAN) || defined(TRIAGE_TEST_TSAN)
  return false;
#else
  return true;
#endif
}
bool AllocCounter::counts_new() {
#ifdef TRIAGE_TEST_TSAN
  return false;
#else
  return true;
#endif
}
}  // namespace triage::test

#if !defined(TRIAGE_TEST_ASAN) && !defined(TRIAGE_TEST_TSAN)
// glibc's own entry points, so the interposed functions can forward to them.
extern "C" {
void* __libc_malloc(size_t);
void* __libc_calloc(size_t, size_t);
void* __libc_realloc(void*, size_t);
void* __libc_memalign(size_t, size_t);
void __libc_free(void*);

void* malloc(size_t n) {
  note();
  return __libc_malloc(n);
}
void* calloc(size_t a, size_t b) {
  note();
  return __libc_calloc(a, b);
}
void* realloc(void* p, size_t n) {
  note();
  return __libc_realloc(p, n);
}
void free(void* p) { __libc_free(p); }
void* aligned_alloc(size_t al, size_t n) {
  note();
  return __libc_memalign(al, n);
}
void* memalign(size_t al, size_t n) {
  note();
  return __libc_memalign(al, n);
}
int posix_memalign(void** out, size_t al, size_t n) {
  note();
  void* p = __libc_memalign(al, n);
  if (!p) return 12;  // ENOMEM
  *out = p;
  return 0;
}
}
#endif

#ifndef TRIAGE_TEST_TSAN
// operator new in all its forms (counted in every build but ThreadSanitizer's).
void* operator new(size_t n) {
  note();
  note_new();
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void* operator new[](size_t n) { return operator new(n); }
void* operator new(size_t n, const std::nothrow_t&) noexcept {
  note();
  note_new();
  return std::malloc(n ? n : 1);
}
void* operator new[](size_t n, const std::nothrow_t&) noexcept { return operator new(n, std::nothrow); }
void* operator new(size_t n, std::align_val_t al) {
  note();
  note_new();
  void* p = nullptr;
  if (posix_memalign(&p, static_cast<size_t>(al), n ? n : 1) != 0) throw std::bad_alloc();
  return p;
}
void* operator new[](size_t n, std::align_val_t al) { return operator new(n, al); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, size_t) noexcept { std::free(p); }
void operator delete[](void* p, size_t) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, size_t, std::align_val_t) noexcept { std::free(p); }
#endif
