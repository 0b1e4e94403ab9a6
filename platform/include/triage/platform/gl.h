// Thin, checked GLES 3 helpers: shader programs, an offscreen render target (FBO) with
// read-back, and texture storage for pack mip levels.
#pragma once

#include <GLES3/gl3.h>

#include <cstdint>
#include <string>
#include <vector>

#include "triage/error.h"
#include "triage/gpu_memory.h"
#include "triage/platform/gl_check.h"

namespace triage::platform {

// Compiles and links; 0 with the driver's log in `log` on failure.
GLuint build_program(const char* vertex_src, const char* fragment_src, std::string* log);
// A vertex shader drawing one triangle that covers the viewport (glDrawArrays(GL_TRIANGLES,
// 0, 3) with any vertex array bound): the full-screen passes' vertex stage.
extern const char* const kFullscreenTriangleVertexShader;
// Whether the current context lists the GL extension `name` (glGetStringi).
bool gl_has_extension(const char* name);
// Bytes one texel or pixel of an uncompressed sized internal format holds (what the engine
// charges its GPU memory account, triage/gpu_memory.h); 0 for a format it does not create.
uint32_t gl_format_bytes(GLenum internal_format);
// Bytes a w x h level of a sized internal format holds: whole 16-byte blocks for the KHR ASTC
// sRGB formats (4x4, 6x6, 8x8), texels x gl_format_bytes otherwise.
uint64_t gl_level_bytes(GLenum internal_format, uint32_t width, uint32_t height);
// Whether the current context samples ASTC LDR (GL_KHR_texture_compression_astc_ldr). In a
// build with the tests (TRIAGE_TEST_HOOKS), TRIAGE_GL_NO_ASTC=1 in the environment says no,
// as a context without it would (the fallback's test). The pack's formats on GL are the
// engine's (triage/gpu/gl_formats.h).
bool gl_has_astc_ldr();
// Whether the current context copies between textures (glCopyImageSubData: GLES 3.2). In a
// build with the tests, TRIAGE_GL_NO_COPY_IMAGE=1 says no, as a GLES 3.0 or 3.1 context would.
bool gl_has_copy_image();

// RGBA8 colour (sRGB-encoded when `srgb`) + 24-bit depth.
class RenderTarget {
 public:
  ~RenderTarget() { destroy(); }
  // `gpu` (optional): the account charged with both renderbuffers (render_targets budget),
  // credited by destroy(); GpuMemoryFull, creating nothing, when they do not fit.
  Error create(int width, int height, bool srgb = true, GpuMemory* gpu = nullptr);
  void destroy();
  void bind() const;
  // Pixels as RGBA8, rows top-down (image order, as PNG wants).
  Error read_rgba(std::vector<uint8_t>& out) const;
  // The same into caller storage (`bytes` >= width·height·4): no allocation.
  Error read_rgba_into(uint8_t* out, size_t bytes) const;
  // Copies the colour into `framebuffer` (0: the default one) scaled to width × height, and
  // leaves that framebuffer bound with its viewport set. sRGB: the blit decodes this target's
  // sRGB values and encodes them again only into an sRGB-capable framebuffer.
  Error blit_to(GLuint framebuffer, int width, int height) const;
  int width() const { return width_; }
  int height() const { return height_; }

 private:
  GLuint fbo_ = 0, color_ = 0, depth_ = 0;
  int width_ = 0, height_ = 0;
  GpuMemory* gpu_ = nullptr;
};

}  // namespace triage::platform

namespace triage::platform {

// Immutable sRGB8_ALPHA8 storage for a resident sub-pyramid: `levels` levels whose finest
// is width x height (METHOD.md §2: levels j..L of a texture). Trilinear, repeat. The GL
// storage it allocates is exactly sum over levels of w*h*4 bytes.
GLuint create_texture_storage(uint32_t width, uint32_t height, uint32_t levels);
// Uploads one level (index within the storage, 0 = its finest) of RGBA8 texels.
void upload_texture_level(GLuint texture, uint32_t level, uint32_t width, uint32_t height, const void* rgba);

}  // namespace triage::platform
