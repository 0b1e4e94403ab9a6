#include "triage/platform/gl.h"

#include <GLES3/gl32.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>

namespace triage::platform {

const char* const kFullscreenTriangleVertexShader = R"(#version 300 es
const vec2 p[3] = vec2[3](vec2(-1.0, -1.0), vec2(3.0, -1.0), vec2(-1.0, 3.0));
void main() { gl_Position = vec4(p[gl_VertexID], 0.0, 1.0); }
)";

namespace {
uint64_t g_gl_errors = 0;

GLuint compile(GLenum type, const char* src, std::string* log) {
  GLuint s = glCreateShader(type);
  GL_CHECK(glShaderSource(s, 1, &src, nullptr));
  GL_CHECK(glCompileShader(s));
  GLint ok = 0;
  glGetShaderiv(s, GL_COMPILE_STATUS, &ok);
  if (!ok) {
    char buf[2048];
    GLsizei n = 0;
    glGetShaderInfoLog(s, sizeof buf, &n, buf);
    if (log)
      *log = std::string(type == GL_VERTEX_SHADER ? "vertex: " : "fragment: ") + std::string(buf, size_t(n));
    glDeleteShader(s);
    return 0;
  }
  return s;
}
}  // namespace

const char* gl_error_name(GLenum err) {
  switch (err) {
    case GL_NO_ERROR: return "GL_NO_ERROR";
    case GL_INVALID_ENUM: return "GL_INVALID_ENUM";
    case GL_INVALID_VALUE: return "GL_INVALID_VALUE";
    case GL_INVALID_OPERATION: return "GL_INVALID_OPERATION";
    case GL_INVALID_FRAMEBUFFER_OPERATION: return "GL_INVALID_FRAMEBUFFER_OPERATION";
    case GL_OUT_OF_MEMORY: return "GL_OUT_OF_MEMORY";
    default: return "GL_UNKNOWN_ERROR";
  }
}

bool gl_check_error(const char* what, const char* file, int line) {
  bool clean = true;
  for (GLenum e; (e = glGetError()) != GL_NO_ERROR;) {
    std::fprintf(stderr, "%s:%d: %s (0x%04x) after %s\n", file, line, gl_error_name(e), unsigned(e), what);
    ++g_gl_errors;
    clean = false;
  }
  return clean;
}

uint64_t gl_error_count() { return g_gl_errors; }

uint32_t gl_format_bytes(GLenum f) {
  switch (f) {
    case GL_R8: return 1;
    case GL_RGBA8:
    case GL_SRGB8_ALPHA8:
    case GL_R32F:
    case GL_R32UI:
    case GL_DEPTH_COMPONENT24:  // stored as 32 bits (D24X8)
    case GL_DEPTH24_STENCIL8:
    case GL_DEPTH_COMPONENT32F: return 4;
    case GL_RGBA16F:
    case GL_RG32F: return 8;
    case GL_RGBA32F:
    case GL_RGBA32UI: return 16;
    default: return 0;
  }
}

uint64_t gl_level_bytes(GLenum f, uint32_t w, uint32_t h) {
  uint32_t bw = 0, bh = 0;  // the KHR ASTC sRGB formats' blocks, 16 bytes each
  switch (f) {
    case GL_COMPRESSED_SRGB8_ALPHA8_ASTC_4x4: bw = bh = 4; break;
    case GL_COMPRESSED_SRGB8_ALPHA8_ASTC_6x6: bw = bh = 6; break;
    case GL_COMPRESSED_SRGB8_ALPHA8_ASTC_8x8: bw = bh = 8; break;
    default: return uint64_t(w) * h * gl_format_bytes(f);
  }
  return uint64_t((w + bw - 1) / bw) * ((h + bh - 1) / bh) * 16;
}

// A test hook's switch: the variable set, not empty, not "0". Only in TRIAGE_TEST_HOOKS builds;
// elsewhere false, and the variable's name is not in the library at all (tests/no_test_hooks.sh).
#if TRIAGE_TEST_HOOKS
namespace {
bool hook_set(const char* name) {
  const char* v = std::getenv(name);
  return v && v[0] && std::strcmp(v, "0") != 0;
}
}  // namespace
#define TRIAGE_HOOK_SET(name) hook_set(name)
#else
#define TRIAGE_HOOK_SET(name) false
#endif

bool gl_has_astc_ldr() {
  return !TRIAGE_HOOK_SET("TRIAGE_GL_NO_ASTC") && gl_has_extension("GL_KHR_texture_compression_astc_ldr");
}

bool gl_has_copy_image() {
  if (TRIAGE_HOOK_SET("TRIAGE_GL_NO_COPY_IMAGE")) return false;
  GLint major = 0, minor = 0;
  glGetIntegerv(GL_MAJOR_VERSION, &major);
  glGetIntegerv(GL_MINOR_VERSION, &minor);
  return major > 3 || (major == 3 && minor >= 2);
}

bool gl_has_extension(const char* name) {
  GLint n = 0;
  glGetIntegerv(GL_NUM_EXTENSIONS, &n);
  for (GLint i = 0; i < n; ++i) {
    const char* e = reinterpret_cast<const char*>(glGetStringi(GL_EXTENSIONS, GLuint(i)));
    if (e && std::strcmp(e, name) == 0) return true;
  }
  return false;
}

GLuint build_program(const char* vertex_src, const char* fragment_src, std::string* log) {
  GLuint vs = compile(GL_VERTEX_SHADER, vertex_src, log);
  if (!vs) return 0;
  GLuint fs = compile(GL_FRAGMENT_SHADER, fragment_src, log);
  if (!fs) {
    glDeleteShader(vs);
    return 0;
  }
  GLuint p = glCreateProgram();
  GL_CHECK(glAttachShader(p, vs));
  GL_CHECK(glAttachShader(p, fs));
  GL_CHECK(glLinkProgram(p));
  glDeleteShader(vs);
  glDeleteShader(fs);
  GLint ok = 0;
  glGetProgramiv(p, GL_LINK_STATUS, &ok);
  if (!ok) {
    char buf[2048];
    GLsizei n = 0;
    glGetProgramInfoLog(p, sizeof buf, &n, buf);
    if (log) *log = "link: " + std::string(buf, size_t(n));
    glDeleteProgram(p);
    return 0;
  }
  return p;
}

Error RenderTarget::create(int width, int height, bool srgb, GpuMemory* gpu) {
  destroy();
  if (width <= 0 || height <= 0) return Error::InvalidArgument;
  const uint64_t pixels = uint64_t(width) * uint64_t(height);
  const GLenum color_format = srgb ? GL_SRGB8_ALPHA8 : GL_RGBA8;
  const uint64_t color_bytes = pixels * gl_format_bytes(color_format);
  const uint64_t depth_bytes = pixels * gl_format_bytes(GL_DEPTH_COMPONENT24);
  if (gpu && !gpu->fits(GpuBudget::RenderTargets, color_bytes + depth_bytes)) return Error::GpuMemoryFull;
  width_ = width;
  height_ = height;
  GL_CHECK(glGenFramebuffers(1, &fbo_));
  GL_CHECK(glGenRenderbuffers(1, &color_));
  GL_CHECK(glGenRenderbuffers(1, &depth_));
  GL_CHECK(glBindRenderbuffer(GL_RENDERBUFFER, color_));
  GL_CHECK(glRenderbufferStorage(GL_RENDERBUFFER, color_format, width, height));
  GL_CHECK(glBindRenderbuffer(GL_RENDERBUFFER, depth_));
  GL_CHECK(glRenderbufferStorage(GL_RENDERBUFFER, GL_DEPTH_COMPONENT24, width, height));
  if (gpu) {  // fits: checked above, so neither charge can fail
    gpu_ = gpu;
    (void)gpu->charge(GpuKind::Renderbuffer, color_, GpuBudget::RenderTargets, color_bytes);
    (void)gpu->charge(GpuKind::Renderbuffer, depth_, GpuBudget::RenderTargets, depth_bytes);
  }
  GL_CHECK(glBindFramebuffer(GL_FRAMEBUFFER, fbo_));
  GL_CHECK(glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, color_));
  GL_CHECK(glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, depth_));
  const GLenum status = glCheckFramebufferStatus(GL_FRAMEBUFFER);
  if (status != GL_FRAMEBUFFER_COMPLETE || !gl_check_error("RenderTarget::create", __FILE__, __LINE__)) {
    destroy();
    return Error::GlError;
  }
  GL_CHECK(glViewport(0, 0, width, height));
  return Error::Ok;
}

void RenderTarget::destroy() {
  if (gpu_) {
    gpu_->release(GpuKind::Renderbuffer, color_);
    gpu_->release(GpuKind::Renderbuffer, depth_);
    gpu_ = nullptr;
  }
  if (fbo_) glDeleteFramebuffers(1, &fbo_);
  if (color_) glDeleteRenderbuffers(1, &color_);
  if (depth_) glDeleteRenderbuffers(1, &depth_);
  fbo_ = color_ = depth_ = 0;
  width_ = height_ = 0;
}

void RenderTarget::bind() const {
  GL_CHECK(glBindFramebuffer(GL_FRAMEBUFFER, fbo_));
  GL_CHECK(glViewport(0, 0, width_, height_));
}

Error RenderTarget::read_rgba_into(uint8_t* out, size_t bytes) const {
  const size_t row = size_t(width_) * 4;
  if (!fbo_ || !out || bytes < row * size_t(height_)) return Error::InvalidArgument;
  GL_CHECK(glBindFramebuffer(GL_READ_FRAMEBUFFER, fbo_));
  GL_CHECK(glPixelStorei(GL_PACK_ALIGNMENT, 1));
  GL_CHECK(glReadPixels(0, 0, width_, height_, GL_RGBA, GL_UNSIGNED_BYTE, out));
  if (!gl_check_error("glReadPixels", __FILE__, __LINE__)) return Error::GlError;
  for (int y = 0; y < height_ / 2; ++y)  // GL rows are bottom-up: flip in place
    std::swap_ranges(out + size_t(y) * row, out + size_t(y + 1) * row, out + size_t(height_ - 1 - y) * row);
  return Error::Ok;
}

Error RenderTarget::blit_to(GLuint framebuffer, int width, int height) const {
  if (!fbo_ || width <= 0 || height <= 0) return Error::InvalidArgument;
  GL_CHECK(glBindFramebuffer(GL_READ_FRAMEBUFFER, fbo_));
  GL_CHECK(glBindFramebuffer(GL_DRAW_FRAMEBUFFER, framebuffer));
  const bool same = width == width_ && height == height_;
  GL_CHECK(glBlitFramebuffer(0, 0, width_, height_, 0, 0, width, height, GL_COLOR_BUFFER_BIT,
                             same ? GL_NEAREST : GL_LINEAR));
  GL_CHECK(glBindFramebuffer(GL_FRAMEBUFFER, framebuffer));
  GL_CHECK(glViewport(0, 0, width, height));
  return gl_check_error("glBlitFramebuffer", __FILE__, __LINE__) ? Error::Ok : Error::GlError;
}

Error RenderTarget::read_rgba(std::vector<uint8_t>& out) const {
  if (!fbo_) return Error::InvalidArgument;
  out.resize(size_t(width_) * 4 * size_t(height_));
  return read_rgba_into(out.data(), out.size());
}

}  // namespace triage::platform

namespace triage::platform {

GLuint create_texture_storage(uint32_t width, uint32_t height, uint32_t levels) {
  GLuint tex = 0;
  GL_CHECK(glGenTextures(1, &tex));
  GL_CHECK(glBindTexture(GL_TEXTURE_2D, tex));
  GL_CHECK(glTexStorage2D(GL_TEXTURE_2D, GLsizei(levels), GL_SRGB8_ALPHA8, GLsizei(width), GLsizei(height)));
  GL_CHECK(glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR_MIPMAP_LINEAR));
  GL_CHECK(glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR));
  GL_CHECK(glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_REPEAT));
  GL_CHECK(glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_REPEAT));
  GL_CHECK(glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAX_LEVEL, GLint(levels - 1)));
  return tex;
}

void upload_texture_level(GLuint texture, uint32_t level, uint32_t width, uint32_t height, const void* rgba) {
  GL_CHECK(glBindTexture(GL_TEXTURE_2D, texture));
  GL_CHECK(glPixelStorei(GL_UNPACK_ALIGNMENT, 1));
  GL_CHECK(glTexSubImage2D(GL_TEXTURE_2D, GLint(level), 0, 0, GLsizei(width), GLsizei(height), GL_RGBA,
                           GL_UNSIGNED_BYTE, rgba));
}

}  // namespace triage::platform
