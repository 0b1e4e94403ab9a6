// Strict parsing of the values command lines and scene files give as text: a number is all of
// the text or nothing. Shared by the tools (tools/cli.h), the runtime's options
// (triage/options.h) and the content pipeline.
#pragma once

#include <cerrno>
#include <cstdint>
#include <cstdlib>
#include <string>

namespace triage::text {

// A non-negative integer; false for anything else (sign, junk, overflow).
inline bool parse_u64(const char* s, uint64_t* out) {
  if (!s || *s < '0' || *s > '9') return false;  // (no sign, no leading space)
  char* end = nullptr;
  errno = 0;
  const unsigned long long v = std::strtoull(s, &end, 10);
  if (errno != 0 || *end != '\0') return false;
  *out = v;
  return true;
}

// A finite number in [lo, hi]; false for anything else (junk, NaN, out of range).
inline bool parse_number(const char* s, double lo, double hi, double* out) {
  if (!s || !*s) return false;
  char* end = nullptr;
  const double v = std::strtod(s, &end);
  if (*end != '\0' || !(v >= lo && v <= hi)) return false;
  *out = v;
  return true;
}

}  // namespace triage::text
