// GL's own count of the GPU memory its live objects hold, independent of the engine's
// bookkeeping: every texture, renderbuffer and buffer name that GL says is live (glIs*),
// sized by GL's own queries (texture level sizes and formats, ES 3.1, whole blocks for ASTC; renderbuffer
// sizes and formats; buffer sizes). Needs a current context.
#pragma once

#include <gtest/gtest.h>

#include <GLES3/gl31.h>

#include <algorithm>
#include <cstdint>
#include <string>
#include <vector>

#include "triage/gpu_memory.h"
#include "triage/platform/gl.h"

namespace triage::test {

struct GlObject {
  GpuKind kind;
  uint32_t name;
  uint64_t bytes;
};

inline uint64_t gl_texture_bytes(GLuint tex) {
  while (glGetError() != GL_NO_ERROR) {
  }
  GLenum target = GL_TEXTURE_2D;
  glBindTexture(GL_TEXTURE_2D, tex);
  if (glGetError() != GL_NO_ERROR) {  // not a 2D texture: a cube map
    target = GL_TEXTURE_CUBE_MAP;
    glBindTexture(GL_TEXTURE_CUBE_MAP, tex);
  }
  GLint max_size = 0;
  glGetIntegerv(GL_MAX_TEXTURE_SIZE, &max_size);
  uint32_t levels = 1;
  while ((1 << levels) <= max_size) ++levels;
  uint64_t bytes = 0;
  const uint32_t faces = target == GL_TEXTURE_CUBE_MAP ? 6 : 1;
  for (uint32_t f = 0; f < faces; ++f) {
    const GLenum face = target == GL_TEXTURE_CUBE_MAP ? GLenum(GL_TEXTURE_CUBE_MAP_POSITIVE_X + f) : target;
    for (uint32_t l = 0; l < levels; ++l) {
      GLint w = 0, h = 0, format = 0;
      glGetTexLevelParameteriv(face, GLint(l), GL_TEXTURE_WIDTH, &w);
      glGetTexLevelParameteriv(face, GLint(l), GL_TEXTURE_HEIGHT, &h);
      glGetTexLevelParameteriv(face, GLint(l), GL_TEXTURE_INTERNAL_FORMAT, &format);
      if (w > 0 && h > 0) bytes += platform::gl_level_bytes(GLenum(format), uint32_t(w), uint32_t(h));
    }
  }
  glBindTexture(target, 0);
  return bytes;
}

inline uint64_t gl_renderbuffer_bytes(GLuint rb) {
  glBindRenderbuffer(GL_RENDERBUFFER, rb);
  GLint w = 0, h = 0, format = 0;
  glGetRenderbufferParameteriv(GL_RENDERBUFFER, GL_RENDERBUFFER_WIDTH, &w);
  glGetRenderbufferParameteriv(GL_RENDERBUFFER, GL_RENDERBUFFER_HEIGHT, &h);
  glGetRenderbufferParameteriv(GL_RENDERBUFFER, GL_RENDERBUFFER_INTERNAL_FORMAT, &format);
  glBindRenderbuffer(GL_RENDERBUFFER, 0);
  return uint64_t(w) * uint64_t(h) * platform::gl_format_bytes(GLenum(format));
}

inline uint64_t gl_buffer_bytes(GLuint b) {
  glBindBuffer(GL_COPY_READ_BUFFER, b);
  GLint64 size = 0;
  glGetBufferParameteri64v(GL_COPY_READ_BUFFER, GL_BUFFER_SIZE, &size);
  glBindBuffer(GL_COPY_READ_BUFFER, 0);
  return uint64_t(size);
}

// Every live texture, renderbuffer and buffer with a name up to `max_name`, as GL sizes it.
inline std::vector<GlObject> gl_live_objects(uint32_t max_name) {
  std::vector<GlObject> out;
  for (GLuint n = 1; n <= max_name; ++n) {
    if (glIsTexture(n)) out.push_back({GpuKind::Texture, n, gl_texture_bytes(n)});
    if (glIsRenderbuffer(n)) out.push_back({GpuKind::Renderbuffer, n, gl_renderbuffer_bytes(n)});
    if (glIsBuffer(n)) out.push_back({GpuKind::Buffer, n, gl_buffer_bytes(n)});
  }
  return out;
}

// While the upload thread has commands to run, the account is charged for storage GL does not
// hold yet: every live object is charged at least its GL size, and the account at least GL's sum.
inline void expect_gpu_account_covers_gl(const GpuMemory& gpu, const std::string& where) {
  uint32_t max_name = 4096;
  for (uint32_t i = 0; i < gpu.object_count(); ++i) max_name = std::max(max_name, 2 * gpu.object(i).name);
  uint64_t total = 0;
  for (const GlObject& o : gl_live_objects(max_name)) {
    total += o.bytes;
    EXPECT_LE(o.bytes, gpu.bytes_of(o.kind, o.name))
        << where << ": GL object " << o.name << " (kind " << int(o.kind) << ") holds " << o.bytes << " B";
  }
  EXPECT_LE(total, gpu.used()) << where;
  EXPECT_LE(gpu.peak(), gpu.limit()) << where;
}

// GL's sum over every live object equals the account, object by object; the peak of the
// account never exceeds the sum of its budgets. Returns GL's total.
inline uint64_t expect_gpu_account_is_gl(const GpuMemory& gpu, const std::string& where) {
  uint32_t max_name = 4096;
  for (uint32_t i = 0; i < gpu.object_count(); ++i) max_name = std::max(max_name, 2 * gpu.object(i).name);
  const std::vector<GlObject> live = gl_live_objects(max_name);
  uint64_t total = 0;
  for (const GlObject& o : live) {
    total += o.bytes;
    EXPECT_EQ(o.bytes, gpu.bytes_of(o.kind, o.name))
        << where << ": GL object " << o.name << " (kind " << int(o.kind) << ") holds " << o.bytes << " B";
  }
  uint32_t recorded_live = 0;
  for (uint32_t i = 0; i < gpu.object_count(); ++i)
    for (const GlObject& o : live)
      if (o.name == gpu.object(i).name && o.kind == gpu.object(i).kind) ++recorded_live;
  EXPECT_EQ(recorded_live, gpu.object_count()) << where << ": the account records objects GL has deleted";
  EXPECT_EQ(total, gpu.used()) << where;
  EXPECT_LE(gpu.peak(), gpu.limit()) << where;
  return total;
}

}  // namespace triage::test
