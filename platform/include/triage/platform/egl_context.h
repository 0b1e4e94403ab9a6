// A headless OpenGL ES 3 context through EGL, with no window: the Mesa surfaceless
// platform (llvmpipe on a CPU-only machine), the EGL device platform (a GPU without a
// display server) or the default display with a pbuffer, whichever the driver offers.
// Rendering then goes to framebuffer objects (platform/gl.h).
#pragma once

#include <string>

#include "triage/error.h"

namespace triage::platform {

struct GlInfo {
  std::string vendor;
  std::string renderer;
  std::string version;
  std::string egl_platform;  // "surfaceless", "device", "default"
};

class HeadlessGl {
 public:
  HeadlessGl() = default;
  ~HeadlessGl();
  HeadlessGl(const HeadlessGl&) = delete;
  HeadlessGl& operator=(const HeadlessGl&) = delete;

  // GlNoDisplay when no EGL display initialises, GlNoContext when none offers GLES 3.
  // `detail` says which platforms were tried and why each failed.
  Error create(std::string* detail = nullptr);
  void destroy();
  bool valid() const { return context_ != nullptr; }
  const GlInfo& info() const { return info_; }

 private:
  void* display_ = nullptr;
  void* context_ = nullptr;
  void* surface_ = nullptr;
  GlInfo info_;
};

}  // namespace triage::platform
