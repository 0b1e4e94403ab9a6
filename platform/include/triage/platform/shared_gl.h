// A second GLES context in the share group of the one current on the calling thread, for a
// worker thread (the texture streamer's upload thread, triage/gpu/gl_uploader.h): textures,
// buffers and fences are shared with the first; each thread makes its own context current.
// Made from whatever EGL context is current (platform::HeadlessGl, or a game's window
// context through EGL), surfaceless where EGL_KHR_surfaceless_context is offered and on a
// 1x1 pbuffer otherwise. Not EGL (GLX, WGL): GlNoContext, and the caller stays on one thread.
#pragma once

#include <string>

#include "triage/error.h"

namespace triage::platform {

class SharedGl {
 public:
  SharedGl() = default;
  ~SharedGl() { destroy(); }
  SharedGl(const SharedGl&) = delete;
  SharedGl& operator=(const SharedGl&) = delete;

  // On the thread whose context it shares with. GlNoContext (with `detail`) when no EGL
  // context is current or the driver refuses a shared one.
  Error create_from_current(std::string* detail = nullptr);
  // On the worker thread: makes it current there (false on failure), and releases it.
  bool make_current();
  void release_current();
  // Any thread, once no thread has it current.
  void destroy();
  bool valid() const { return context_ != nullptr; }

 private:
  void* display_ = nullptr;
  void* context_ = nullptr;
  void* surface_ = nullptr;
};

}  // namespace triage::platform
