// Shared command-line helpers for the tools: argument reading and error reporting in one
// format, "<tool>: error: <what>: <ErrorName>: <message> (<detail>)", exit status 1.
#pragma once

#include <cstdio>
#include <cstdlib>
#include <string>

#include "triage/error.h"

namespace triage::cli {

inline int fail(const char* tool, const std::string& what, Error e, const std::string& detail = "") {
  std::fprintf(stderr, "%s: error: %s: %s: %s%s%s%s\n", tool, what.c_str(), error_name(e), error_message(e),
               detail.empty() ? "" : " (", detail.c_str(), detail.empty() ? "" : ")");
  return 1;
}

inline int usage_error(const char* tool, const std::string& msg) {
  std::fprintf(stderr, "%s: error: %s (see %s --help)\n", tool, msg.c_str(), tool);
  return 2;
}

// Parses a non-negative integer; false for anything else (sign, junk, overflow).
inline bool parse_u64(const char* s, uint64_t* out) {
  if (!s || !*s || *s == '-' || *s == '+') return false;
  char* end = nullptr;
  errno = 0;
  const unsigned long long v = std::strtoull(s, &end, 10);
  if (errno != 0 || *end != '\0') return false;
  *out = v;
  return true;
}

// Parses a finite number in [lo, hi]; false for anything else (junk, NaN, out of range).
inline bool parse_number(const char* s, double lo, double hi, double* out) {
  if (!s || !*s) return false;
  char* end = nullptr;
  const double v = std::strtod(s, &end);
  if (*end != '\0' || !(v >= lo && v <= hi)) return false;
  *out = v;
  return true;
}

}  // namespace triage::cli
