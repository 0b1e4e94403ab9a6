// Checked GL calls (STYLE.md §7, after bgfx): in debug builds every GL_CHECK(call) is
// followed by glGetError, and an error is printed with the call's own text and location.
// Release builds check at frame boundaries with gl_check_frame().
#pragma once

#include <GLES3/gl3.h>

#include <cstdint>

namespace triage::platform {

const char* gl_error_name(GLenum err);
// Drains glGetError; prints each error with `what`; returns true when there was none.
bool gl_check_error(const char* what, const char* file, int line);
// Number of GL errors reported since start (tests assert it stays 0).
uint64_t gl_error_count();

}  // namespace triage::platform

#ifndef NDEBUG
#define GL_CHECK(call)                                             \
  do {                                                             \
    call;                                                          \
    ::triage::platform::gl_check_error(#call, __FILE__, __LINE__); \
  } while (0)
#else
#define GL_CHECK(call) \
  do {                 \
    call;              \
  } while (0)
#endif
