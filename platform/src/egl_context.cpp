#include "triage/platform/egl_context.h"
#include "triage/platform/shared_gl.h"

#include <EGL/egl.h>
#include <EGL/eglext.h>
#include <GLES3/gl3.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

namespace triage::platform {

namespace {

bool has_extension(const char* list, const char* name) {
  if (!list) return false;
  const size_t n = std::strlen(name);
  for (const char* p = list; (p = std::strstr(p, name)) != nullptr; p += n) {
    if ((p == list || p[-1] == ' ') && (p[n] == ' ' || p[n] == '\0')) return true;
  }
  return false;
}

std::string egl_error_text() {
  char buf[32];
  std::snprintf(buf, sizeof buf, "0x%04x", unsigned(eglGetError()));
  return buf;
}

}  // namespace

HeadlessGl::~HeadlessGl() { destroy(); }

void HeadlessGl::destroy() {
  if (display_) {
    EGLDisplay dpy = display_;
    eglMakeCurrent(dpy, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
    if (surface_) eglDestroySurface(dpy, surface_);
    if (context_) eglDestroyContext(dpy, context_);
    eglTerminate(dpy);
  }
  display_ = context_ = surface_ = nullptr;
}

Error HeadlessGl::create(std::string* detail) {
  destroy();
  std::string log;
  const char* client_ext = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
  auto get_platform_display =
      reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(eglGetProcAddress("eglGetPlatformDisplayEXT"));

  // Candidate displays, in order; TRIAGE_EGL_PLATFORM=surfaceless|device|default forces one.
  const char* forced = std::getenv("TRIAGE_EGL_PLATFORM");
  struct Candidate {
    const char* name;
    EGLDisplay dpy;
  };
  Candidate cands[8];
  int ncand = 0;
  auto want = [&](const char* name) { return !forced || std::strcmp(forced, name) == 0; };

  if (want("surfaceless") && get_platform_display &&
      has_extension(client_ext, "EGL_MESA_platform_surfaceless")) {
    EGLDisplay d = get_platform_display(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
    if (d != EGL_NO_DISPLAY) cands[ncand++] = {"surfaceless", d};
  }
  if (want("device") && get_platform_display && has_extension(client_ext, "EGL_EXT_platform_device")) {
    auto query_devices = reinterpret_cast<PFNEGLQUERYDEVICESEXTPROC>(eglGetProcAddress("eglQueryDevicesEXT"));
    EGLDeviceEXT devices[4];
    EGLint ndev = 0;
    if (query_devices && query_devices(4, devices, &ndev)) {
      for (EGLint i = 0; i < ndev && ncand < 7; ++i) {
        EGLDisplay d = get_platform_display(EGL_PLATFORM_DEVICE_EXT, devices[i], nullptr);
        if (d != EGL_NO_DISPLAY) cands[ncand++] = {"device", d};
      }
    }
  }
  if (want("default")) {
    EGLDisplay d = eglGetDisplay(EGL_DEFAULT_DISPLAY);
    if (d != EGL_NO_DISPLAY) cands[ncand++] = {"default", d};
  }

  bool any_display = false;
  for (int c = 0; c < ncand; ++c) {
    EGLDisplay dpy = cands[c].dpy;
    EGLint major = 0, minor = 0;
    if (!eglInitialize(dpy, &major, &minor)) {
      log += std::string(cands[c].name) + ": eglInitialize failed (" + egl_error_text() + "); ";
      continue;
    }
    any_display = true;
    const char* dpy_ext = eglQueryString(dpy, EGL_EXTENSIONS);
    const bool surfaceless_ctx = has_extension(dpy_ext, "EGL_KHR_surfaceless_context");
    if (!eglBindAPI(EGL_OPENGL_ES_API)) {
      log += std::string(cands[c].name) + ": no OpenGL ES API; ";
      eglTerminate(dpy);
      continue;
    }
    const EGLint cfg_attr[] = {EGL_RENDERABLE_TYPE,
                               EGL_OPENGL_ES3_BIT,
                               EGL_SURFACE_TYPE,
                               surfaceless_ctx ? 0 : EGL_PBUFFER_BIT,
                               EGL_RED_SIZE,
                               8,
                               EGL_GREEN_SIZE,
                               8,
                               EGL_BLUE_SIZE,
                               8,
                               EGL_NONE};
    EGLConfig cfg = nullptr;
    EGLint ncfg = 0;
    if (!eglChooseConfig(dpy, cfg_attr, &cfg, 1, &ncfg) || ncfg < 1) {
      log += std::string(cands[c].name) + ": no GLES 3 config; ";
      eglTerminate(dpy);
      continue;
    }
    EGLContext ctx = EGL_NO_CONTEXT;
    for (EGLint want_minor : {2, 1, 0}) {
      const EGLint ctx_attr[] = {EGL_CONTEXT_MAJOR_VERSION, 3, EGL_CONTEXT_MINOR_VERSION, want_minor,
                                 EGL_NONE};
      ctx = eglCreateContext(dpy, cfg, EGL_NO_CONTEXT, ctx_attr);
      if (ctx != EGL_NO_CONTEXT) break;
    }
    if (ctx == EGL_NO_CONTEXT) {
      log += std::string(cands[c].name) + ": eglCreateContext for GLES 3 failed (" + egl_error_text() + "); ";
      eglTerminate(dpy);
      continue;
    }
    EGLSurface surf = EGL_NO_SURFACE;
    if (!surfaceless_ctx) {
      const EGLint pb_attr[] = {EGL_WIDTH, 16, EGL_HEIGHT, 16, EGL_NONE};
      surf = eglCreatePbufferSurface(dpy, cfg, pb_attr);
    }
    if (!eglMakeCurrent(dpy, surf, surf, ctx)) {
      log += std::string(cands[c].name) + ": eglMakeCurrent failed (" + egl_error_text() + "); ";
      if (surf != EGL_NO_SURFACE) eglDestroySurface(dpy, surf);
      eglDestroyContext(dpy, ctx);
      eglTerminate(dpy);
      continue;
    }
    display_ = dpy;
    context_ = ctx;
    surface_ = surf == EGL_NO_SURFACE ? nullptr : surf;
    auto str = [](GLenum e) {
      const GLubyte* s = glGetString(e);
      return s ? std::string(reinterpret_cast<const char*>(s)) : std::string("?");
    };
    info_.vendor = str(GL_VENDOR);
    info_.renderer = str(GL_RENDERER);
    info_.version = str(GL_VERSION);
    info_.egl_platform = cands[c].name;
    return Error::Ok;
  }
  if (detail) *detail = ncand == 0 ? std::string("no EGL platform offered a display") : log;
  return any_display ? Error::GlNoContext : Error::GlNoDisplay;
}

// SharedGl (shared_gl.h): here, beside HeadlessGl, with the same extension test.

Error SharedGl::create_from_current(std::string* detail) {
  destroy();
  auto fail = [&](const char* what) {
    if (detail) *detail = std::string(what) + " (EGL error " + egl_error_text() + ")";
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
  if (!has_extension(eglQueryString(dpy, EGL_EXTENSIONS), "EGL_KHR_surfaceless_context")) {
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
