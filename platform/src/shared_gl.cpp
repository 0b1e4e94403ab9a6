#include "triage/platform/shared_gl.h"

#include <EGL/egl.h>
#include <GLES3/gl3.h>

#include <cstdio>
#include <cstring>

namespace triage::platform {

namespace {
bool has_word(const char* list, const char* name) {
  if (!list) return false;
  const size_t n = std::strlen(name);
  for (const char* p = list; (p = std::strstr(p, name)) != nullptr; p += n)
    if ((p == list || p[-1] == ' ') && (p[n] == ' ' || p[n] == '\0')) return true;
  return false;
}
}  // namespace

Error SharedGl::create_from_current(std::string* detail) {
  destroy();
  auto fail = [&](const char* what) {
    if (detail) {
      char buf[160];
      std::snprintf(buf, sizeof buf, "%s (EGL error 0x%04x)", what, unsigned(eglGetError()));
      *detail = buf;
    }
    return Error::GlNoContext;
  };
  EGLDisplay dpy = eglGetCurrentDisplay();
  EGLContext cur = eglGetCurrentContext();
  if (dpy == EGL_NO_DISPLAY || cur == EGL_NO_CONTEXT) return fail("no EGL context is current");
  EGLint config_id = 0;
  if (!eglQueryContext(dpy, cur, EGL_CONFIG_ID, &config_id)) return fail("eglQueryContext failed");
  const EGLint cfg_attr[] = {EGL_CONFIG_ID, config_id, EGL_NONE};
  EGLConfig cfg = nullptr;
  EGLint n = 0;
  if (!eglChooseConfig(dpy, cfg_attr, &cfg, 1, &n) || n < 1) return fail("the current context's config");
  GLint major = 3, minor = 0;
  glGetIntegerv(GL_MAJOR_VERSION, &major);
  glGetIntegerv(GL_MINOR_VERSION, &minor);
  if (!eglBindAPI(EGL_OPENGL_ES_API)) return fail("eglBindAPI");
  const EGLint ctx_attr[] = {EGL_CONTEXT_MAJOR_VERSION, major, EGL_CONTEXT_MINOR_VERSION, minor, EGL_NONE};
  EGLContext ctx = eglCreateContext(dpy, cfg, cur, ctx_attr);
  if (ctx == EGL_NO_CONTEXT) return fail("eglCreateContext sharing the current context");
  EGLSurface surf = EGL_NO_SURFACE;
  if (!has_word(eglQueryString(dpy, EGL_EXTENSIONS), "EGL_KHR_surfaceless_context")) {
    const EGLint pb_attr[] = {EGL_WIDTH, 1, EGL_HEIGHT, 1, EGL_NONE};
    surf = eglCreatePbufferSurface(dpy, cfg, pb_attr);
    if (surf == EGL_NO_SURFACE) {
      eglDestroyContext(dpy, ctx);
      return fail("no surfaceless contexts and no pbuffer for the shared one");
    }
  }
  display_ = dpy;
  context_ = ctx;
  surface_ = surf == EGL_NO_SURFACE ? nullptr : surf;
  return Error::Ok;
}

bool SharedGl::make_current() {
  if (!context_) return false;
  EGLSurface s = surface_ ? static_cast<EGLSurface>(surface_) : EGL_NO_SURFACE;
  return eglBindAPI(EGL_OPENGL_ES_API) && eglMakeCurrent(display_, s, s, context_);
}

void SharedGl::release_current() {
  if (display_) eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
}

void SharedGl::destroy() {
  if (!context_) return;
  if (surface_) eglDestroySurface(display_, surface_);
  eglDestroyContext(display_, context_);
  display_ = context_ = surface_ = nullptr;
}

}  // namespace triage::platform
