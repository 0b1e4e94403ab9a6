#include "triage/gpu/id_map.h"

#include <algorithm>
#include <cmath>
#include <string>

#include <glm/gtc/type_ptr.hpp>

#include "triage/gpu/scene_gpu.h"
#include "triage/platform/gl.h"

namespace triage::gpu {

namespace {

const char* kVertex = R"(#version 300 es
layout(location = 0) in vec3 a_pos;
layout(location = 1) in vec2 a_uv;
layout(location = 2) in vec3 a_light;
uniform mat4 u_mvp;
out vec2 v_uv;
out vec3 v_light;
void main() { v_uv = a_uv; v_light = a_light; gl_Position = u_mvp * vec4(a_pos, 1.0); }
)";

const char* kFragmentHead = R"(#version 300 es
precision highp float;
precision highp int;
)";

const char* kFragmentBody = R"(
uniform vec2 u_size;
uniform float u_max_level;
uniform float u_bias;
uniform uint u_object;
uniform uint u_pair;
uniform int u_textured;
in vec2 v_uv;
in vec3 v_light;
layout(location = 0) out uvec4 o_id;
void main() {
  float level = 0.0;
  if (u_textured == 1) level = sampler_level(v_uv, u_size, u_bias, u_max_level);
  float light = dot(v_light, vec3(0.2126, 0.7152, 0.0722));
  o_id = uvec4(u_object + 1u, u_textured == 1 ? u_pair + 1u : 0u, floatBitsToUint(level), floatBitsToUint(light));
}
)";

}  // namespace

const char* const kSamplerLevelGlsl = R"(
float sampler_level(vec2 uv, vec2 size, float bias, float max_level) {
  vec2 dx = dFdx(uv * size), dy = dFdy(uv * size);
  float rho2 = max(dot(dx, dx), dot(dy, dy));
  return clamp(0.5 * log2(rho2) + bias, 0.0, max_level);
}
)";

void IdMapPass::release() {
  if (mapped_ < 2) release_pixels();
  for (GLsync& f : fence_)
    if (f) {
      glDeleteSync(f);
      f = nullptr;
    }
  if (gpu_) {
    gpu_->release(GpuKind::Renderbuffer, color_);
    gpu_->release(GpuKind::Renderbuffer, depth_);
    for (GLuint b : pbo_) gpu_->release(GpuKind::Buffer, b);
    gpu_ = nullptr;
  }
  if (pbo_[0]) glDeleteBuffers(2, pbo_);
  if (fbo_) glDeleteFramebuffers(1, &fbo_);
  if (color_) glDeleteRenderbuffers(1, &color_);
  if (depth_) glDeleteRenderbuffers(1, &depth_);
  if (program_) glDeleteProgram(program_);
  pbo_[0] = pbo_[1] = fbo_ = color_ = depth_ = program_ = 0;
  pending_ = next_ = passes_ = 0;
  mapped_ = 2;
  unread_ = false;
}

Error IdMapPass::init(uint32_t width, uint32_t height, uint32_t full_width, GpuMemory* gpu, float fov_scale) {
  release();
  if (width == 0 || height == 0 || !(fov_scale >= 1.0f && fov_scale <= 4.0f) ||
      float(full_width) * fov_scale < float(width))
    return Error::InvalidArgument;
  const uint64_t pixels = uint64_t(width) * height;
  const uint64_t color_bytes = pixels * platform::gl_format_bytes(GL_RGBA32UI);
  const uint64_t depth_bytes = pixels * platform::gl_format_bytes(GL_DEPTH_COMPONENT24);
  const uint64_t pbo_bytes = pixels * 16;
  if (gpu && (!gpu->fits(GpuBudget::RenderTargets, color_bytes + depth_bytes) ||
              !gpu->fits(GpuBudget::Buffers, 2 * pbo_bytes)))
    return Error::GpuMemoryFull;
  width_ = width;
  height_ = height;
  bias_ = -std::log2(fov_scale * float(full_width) / float(width));
  std::string log;
  const std::string fragment = std::string(kFragmentHead) + kSamplerLevelGlsl + kFragmentBody;
  program_ = platform::build_program(kVertex, fragment.c_str(), &log);
  if (!program_) return Error::GlError;
  u_mvp_ = glGetUniformLocation(program_, "u_mvp");
  u_size_ = glGetUniformLocation(program_, "u_size");
  u_max_level_ = glGetUniformLocation(program_, "u_max_level");
  u_bias_ = glGetUniformLocation(program_, "u_bias");
  u_object_ = glGetUniformLocation(program_, "u_object");
  u_pair_ = glGetUniformLocation(program_, "u_pair");
  u_textured_ = glGetUniformLocation(program_, "u_textured");
  GL_CHECK(glGenRenderbuffers(1, &color_));
  GL_CHECK(glBindRenderbuffer(GL_RENDERBUFFER, color_));
  GL_CHECK(glRenderbufferStorage(GL_RENDERBUFFER, GL_RGBA32UI, GLsizei(width), GLsizei(height)));
  GL_CHECK(glGenRenderbuffers(1, &depth_));
  GL_CHECK(glBindRenderbuffer(GL_RENDERBUFFER, depth_));
  GL_CHECK(glRenderbufferStorage(GL_RENDERBUFFER, GL_DEPTH_COMPONENT24, GLsizei(width), GLsizei(height)));
  GL_CHECK(glGenFramebuffers(1, &fbo_));
  GL_CHECK(glBindFramebuffer(GL_FRAMEBUFFER, fbo_));
  GL_CHECK(glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, color_));
  GL_CHECK(glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, depth_));
  if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE) return Error::GlError;
  GL_CHECK(glGenBuffers(2, pbo_));
  for (GLuint b : pbo_) {
    GL_CHECK(glBindBuffer(GL_PIXEL_PACK_BUFFER, b));
    GL_CHECK(glBufferData(GL_PIXEL_PACK_BUFFER, GLsizeiptr(pbo_bytes), nullptr, GL_STREAM_READ));
  }
  if (gpu) {  // fits: checked above
    gpu_ = gpu;
    (void)gpu->charge(GpuKind::Renderbuffer, color_, GpuBudget::RenderTargets, color_bytes);
    (void)gpu->charge(GpuKind::Renderbuffer, depth_, GpuBudget::RenderTargets, depth_bytes);
    for (GLuint b : pbo_) (void)gpu->charge(GpuKind::Buffer, b, GpuBudget::Buffers, pbo_bytes);
  }
  GL_CHECK(glBindBuffer(GL_PIXEL_PACK_BUFFER, 0));
  if (!platform::gl_check_error("IdMapPass::init", __FILE__, __LINE__)) return Error::GlError;
  return Error::Ok;
}

glm::vec2 IdMapPass::next_jitter() const {
  // A 2 x 2 grid at half-pixel spacing: the four maps sample as one of twice the resolution
  // (a rotated grid would leave a third of a pixel around each corner unsampled).
  static constexpr float kOffsets[kJitterPositions][2] = {
      {-0.25f, -0.25f}, {0.25f, 0.25f}, {0.25f, -0.25f}, {-0.25f, 0.25f}};
  if (!jitter_) return glm::vec2(0.0f);
  const float* o = kOffsets[passes_ % kJitterPositions];
  return glm::vec2(o[0], o[1]);
}

void IdMapPass::render(SceneGpu& scene, const glm::mat4& view_projection, bool culling, uint64_t stamp,
                       bool read_back_now) {
  if (pending_ == 2 || unread_)
    return;  // both read-backs still unconsumed (or one not started): skip, never stall
  // The jitter moves the image, in clip space (NDC offset 2 · pixels / size).
  const glm::vec2 j = next_jitter();
  glm::mat4 shift(1.0f);
  shift[3][0] = 2.0f * j.x / float(width_);
  shift[3][1] = 2.0f * j.y / float(height_);
  const glm::mat4 vp = shift * view_projection;
  ++passes_;
  GL_CHECK(glBindFramebuffer(GL_FRAMEBUFFER, fbo_));
  GL_CHECK(glViewport(0, 0, GLsizei(width_), GLsizei(height_)));
  GL_CHECK(glEnable(GL_DEPTH_TEST));
  const GLuint zero[4] = {0, 0, 0, 0};
  GL_CHECK(glClearBufferuiv(GL_COLOR, 0, zero));
  GL_CHECK(glClearBufferfi(GL_DEPTH_STENCIL, 0, 1.0f, 0));
  GL_CHECK(glUseProgram(program_));
  GL_CHECK(glUniformMatrix4fv(u_mvp_, 1, GL_FALSE, glm::value_ptr(vp)));
  GL_CHECK(glUniform1f(u_bias_, bias_));
  const uint32_t slot = next_;
  uint8_t* drawn = drawn_[slot].data();
  std::fill(drawn_[slot].begin(), drawn_[slot].end(), uint8_t(0));
  scene.for_each_range(vp, culling, [&](uint32_t object, const SceneGpu::Range& r) {
    if (object < drawn_[slot].size()) drawn[object] = 1;
    const bool textured = r.texture != pack::kNoIndex;
    GL_CHECK(glUniform1ui(u_object_, object));
    GL_CHECK(glUniform1ui(u_pair_, textured ? r.pair : 0u));
    GL_CHECK(glUniform1i(u_textured_, textured ? 1 : 0));
    if (textured) {
      const glm::vec3 size = scene.texture_size(r.texture);
      GL_CHECK(glUniform2f(u_size_, size.x, size.y));
      GL_CHECK(glUniform1f(u_max_level_, size.z));
    }
    GL_CHECK(glDrawArrays(GL_TRIANGLES, GLint(r.first), GLsizei(r.count)));
  });
  stamp_[slot] = stamp;
  unread_ = true;
  if (read_back_now) read_back();
}

void IdMapPass::read_back() {
  if (!unread_) return;
  const uint32_t slot = next_;
  GL_CHECK(glBindFramebuffer(GL_READ_FRAMEBUFFER, fbo_));
  GL_CHECK(glBindBuffer(GL_PIXEL_PACK_BUFFER, pbo_[slot]));
  GL_CHECK(glReadPixels(0, 0, GLsizei(width_), GLsizei(height_), GL_RGBA_INTEGER, GL_UNSIGNED_INT, nullptr));
  GL_CHECK(glBindBuffer(GL_PIXEL_PACK_BUFFER, 0));
  fence_[slot] = glFenceSync(GL_SYNC_GPU_COMMANDS_COMPLETE, 0);
  GL_CHECK(glFlush());  // the fence reaches the GPU: poll() never waits on one that was not sent
  unread_ = false;
  next_ = 1 - next_;
  ++pending_;
}

void IdMapPass::set_object_count(uint32_t objects) {
  for (std::vector<uint8_t>& d : drawn_) d.assign(objects, 1);
}

bool IdMapPass::oldest_signalled(uint32_t* slot) const {
  if (pending_ == 0 || mapped_ < 2) return false;
  *slot = (next_ + 2 - pending_) % 2;
  const GLenum status = glClientWaitSync(fence_[*slot], 0, 0);
  return status == GL_ALREADY_SIGNALED || status == GL_CONDITION_SATISFIED;
}

bool IdMapPass::ready() const {
  uint32_t slot = 0;
  return oldest_signalled(&slot);
}

const uint32_t* IdMapPass::poll() {
  uint32_t slot = 0;
  if (!oldest_signalled(&slot)) return nullptr;
  GL_CHECK(glBindBuffer(GL_PIXEL_PACK_BUFFER, pbo_[slot]));
  const void* p =
      glMapBufferRange(GL_PIXEL_PACK_BUFFER, 0, GLsizeiptr(size_t(width_) * height_ * 16), GL_MAP_READ_BIT);
  GL_CHECK(glBindBuffer(GL_PIXEL_PACK_BUFFER, 0));
  if (!p) return nullptr;
  mapped_ = slot;
  return static_cast<const uint32_t*>(p);
}

void IdMapPass::release_pixels() {
  if (mapped_ >= 2) return;
  GL_CHECK(glBindBuffer(GL_PIXEL_PACK_BUFFER, pbo_[mapped_]));
  GL_CHECK(glUnmapBuffer(GL_PIXEL_PACK_BUFFER));
  GL_CHECK(glBindBuffer(GL_PIXEL_PACK_BUFFER, 0));
  glDeleteSync(fence_[mapped_]);
  fence_[mapped_] = nullptr;
  mapped_ = 2;
  --pending_;
}

const uint32_t* IdMapPass::render_now(SceneGpu& scene, const glm::mat4& vp, bool culling) {
  read_back();
  while (pending_ > 0) {  // drain what is in flight, oldest first
    GL_CHECK(glFinish());
    if (!poll()) return nullptr;
    release_pixels();
  }
  render(scene, vp, culling);
  GL_CHECK(glFinish());
  const GLsync f = fence_[(next_ + 1) % 2];
  glClientWaitSync(f, GL_SYNC_FLUSH_COMMANDS_BIT, 1000000000ull);
  return poll();
}

}  // namespace triage::gpu
