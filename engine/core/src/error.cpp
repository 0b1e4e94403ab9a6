#include "triage/error.h"

#include <cstdio>
#include <cstdlib>

#include "triage/assert.h"

namespace triage {

const char* error_name(Error e) {
  switch (e) {
#define TRIAGE_ERROR_NAME(name, msg) \
  case Error::name: return #name;
    TRIAGE_ERRORS(TRIAGE_ERROR_NAME)
#undef TRIAGE_ERROR_NAME
  }
  return "UnknownError";
}

const char* error_message(Error e) {
  switch (e) {
#define TRIAGE_ERROR_MSG(name, msg) \
  case Error::name: return msg;
    TRIAGE_ERRORS(TRIAGE_ERROR_MSG)
#undef TRIAGE_ERROR_MSG
  }
  return "unknown error";
}

namespace detail {
void assert_fail(const char* expr, const char* file, int line, const char* msg) {
  std::fprintf(stderr, "%s:%d: invariant failed: %s (%s)\n", file, line, expr, msg);
  std::abort();
}
}  // namespace detail

}  // namespace triage
