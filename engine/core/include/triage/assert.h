// Internal invariants (STYLE.md §5): checked in debug builds, compiled out in release.
// A failed invariant is a bug in Triage, never a caller mistake; those return an Error.
#pragma once

namespace triage::detail {
[[noreturn]] void assert_fail(const char* expr, const char* file, int line, const char* msg);
}

#ifndef NDEBUG
#define TRIAGE_ASSERT(expr, msg) \
  ((expr) ? static_cast<void>(0) : ::triage::detail::assert_fail(#expr, __FILE__, __LINE__, msg))
#else
#define TRIAGE_ASSERT(expr, msg) static_cast<void>(0)
#endif
