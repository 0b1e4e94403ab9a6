#include "triage/gpu/envmap_gpu.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <vector>

#include <glm/gtc/matrix_transform.hpp>

#include "triage/color.h"
#include "triage/gpu/scene_gpu.h"
#include "triage/platform/gl.h"

namespace triage::gpu {

namespace {

const char* const kVertex = platform::kFullscreenTriangleVertexShader;

// The normalised Phong lobe by filtered importance sampling: kRings × kSegments directions
// drawn from the lobe's own distribution (cos θ = u^(1/(n+1)), stratified in u and in φ), each
// read from the source's mip level whose texels match the solid angle the sample stands for,
// so the cost does not grow with the source's size and a mirror lobe reads level 0 in the
// reflection direction. Equal weights: a uniform environment stays exactly uniform.
const char* kPrefilter = R"(#version 300 es
precision highp float;
precision highp int;
uniform samplerCube u_src;
uniform int u_face;
uniform float u_n;
uniform int u_src_size;
uniform int u_dst_size;
out vec4 o;
const int kRings = 8;
const int kSegments = 16;
const float kPi = 3.14159265358979;
vec3 face_dir(int f, vec2 uv) {
  vec2 sc = 2.0 * uv - 1.0;
  if (f == 0) return vec3(1.0, -sc.y, -sc.x);
  if (f == 1) return vec3(-1.0, -sc.y, sc.x);
  if (f == 2) return vec3(sc.x, 1.0, sc.y);
  if (f == 3) return vec3(sc.x, -1.0, -sc.y);
  if (f == 4) return vec3(sc.x, -sc.y, 1.0);
  return vec3(-sc.x, -sc.y, -1.0);
}
void main() {
  vec3 r = normalize(face_dir(u_face, gl_FragCoord.xy / float(u_dst_size)));
  vec3 up = abs(r.y) < 0.999 ? vec3(0.0, 1.0, 0.0) : vec3(1.0, 0.0, 0.0);
  vec3 t = normalize(cross(up, r));
  vec3 b = cross(r, t);
  float src = float(u_src_size);
  float texel = 4.0 * kPi / (6.0 * src * src);  // mean solid angle of a level-0 texel
  float max_lod = log2(src);
  vec3 acc = vec3(0.0);
  for (int i = 0; i < kRings; ++i) {
    float u = (float(i) + 0.5) / float(kRings);
    float c = pow(u, 1.0 / (u_n + 1.0));
    float s = sqrt(max(0.0, 1.0 - c * c));
    float pdf = (u_n + 1.0) / (2.0 * kPi) * pow(c, u_n);
    float omega = 1.0 / (float(kRings * kSegments) * pdf);
    float lod = clamp(0.5 * log2(omega / texel) + 1.0, 0.0, max_lod);
    for (int j = 0; j < kSegments; ++j) {
      float phi = (float(j) + 0.5 * float(1 + (i & 1))) * (2.0 * kPi / float(kSegments));
      vec3 d = c * r + s * (cos(phi) * t + sin(phi) * b);
      acc += textureLod(u_src, d, lod).rgb;
    }
  }
  o = vec4(acc / float(kRings * kSegments), 1.0);
}
)";

}  // namespace

GLenum cube_format() {
  static const GLenum format = platform::gl_has_extension("GL_EXT_color_buffer_half_float") ||
                                       platform::gl_has_extension("GL_EXT_color_buffer_float")
                                   ? GL_RGBA16F
                                   : GL_SRGB8_ALPHA8;
  return format;
}

uint32_t cube_level_count(uint32_t size) {
  uint32_t n = 1;
  while (size > 1) {
    size /= 2;
    ++n;
  }
  return n;
}

uint64_t cube_bytes(uint32_t size, uint32_t levels) {
  uint64_t texels = 0;
  for (uint32_t l = 0; l < levels; ++l) {
    const uint64_t s = std::max(1u, size >> l);
    texels += s * s;
  }
  return 6 * texels * platform::gl_format_bytes(cube_format());
}

void delete_cube(GLuint& cube, GpuMemory* gpu) {
  if (!cube) return;
  if (gpu) gpu->release(GpuKind::Texture, cube);
  glDeleteTextures(1, &cube);
  cube = 0;
}

GLuint create_cube(uint32_t size, uint32_t levels, GpuMemory* gpu, Error* error, GpuBudget budget) {
  GLuint t = 0;
  levels = std::clamp(levels, 1u, cube_level_count(size));
  const uint64_t bytes = cube_bytes(size, levels);
  if (gpu && !gpu->fits(budget, bytes)) {
    if (error) *error = budget == GpuBudget::Textures ? Error::TexturePoolFull : Error::GpuMemoryFull;
    return 0;
  }
  GL_CHECK(glGenTextures(1, &t));
  GL_CHECK(glBindTexture(GL_TEXTURE_CUBE_MAP, t));
  GL_CHECK(glTexStorage2D(GL_TEXTURE_CUBE_MAP, GLsizei(levels), cube_format(), GLsizei(size), GLsizei(size)));
  GL_CHECK(glTexParameteri(GL_TEXTURE_CUBE_MAP, GL_TEXTURE_MIN_FILTER,
                           levels > 1 ? GL_LINEAR_MIPMAP_LINEAR : GL_LINEAR));
  GL_CHECK(glTexParameteri(GL_TEXTURE_CUBE_MAP, GL_TEXTURE_MAG_FILTER, GL_LINEAR));
  for (GLenum w : {GL_TEXTURE_WRAP_S, GL_TEXTURE_WRAP_T, GL_TEXTURE_WRAP_R})
    GL_CHECK(glTexParameteri(GL_TEXTURE_CUBE_MAP, w, GL_CLAMP_TO_EDGE));
  if (gpu) (void)gpu->charge(GpuKind::Texture, t, budget, bytes);  // fits: checked above
  return t;
}

void upload_cube(GLuint cube, const envmap::CubeMap& m) {
  GL_CHECK(glBindTexture(GL_TEXTURE_CUBE_MAP, cube));
  GL_CHECK(glPixelStorei(GL_UNPACK_ALIGNMENT, 1));
  const bool half = cube_format() == GL_RGBA16F;
  std::vector<float> f32;
  std::vector<uint8_t> u8;
  for (uint32_t f = 0; f < 6; ++f) {
    const GLenum face = GL_TEXTURE_CUBE_MAP_POSITIVE_X + f;
    if (half) {
      f32.clear();
      for (const glm::vec3& c : m.faces[f]) f32.insert(f32.end(), {c.r, c.g, c.b, 1.0f});
      GL_CHECK(
          glTexSubImage2D(face, 0, 0, 0, GLsizei(m.size), GLsizei(m.size), GL_RGBA, GL_FLOAT, f32.data()));
    } else {
      u8.clear();
      for (const glm::vec3& c : m.faces[f]) {
        for (float v : {c.r, c.g, c.b}) u8.push_back(linear_to_srgb8(v));
        u8.push_back(255);
      }
      GL_CHECK(glTexSubImage2D(face, 0, 0, 0, GLsizei(m.size), GLsizei(m.size), GL_RGBA, GL_UNSIGNED_BYTE,
                               u8.data()));
    }
  }
}

void CubeReader::release() {
  if (fence_) glDeleteSync(fence_);
  fence_ = nullptr;
  if (pbo_) {
    if (gpu_) gpu_->release(GpuKind::Buffer, pbo_);
    glDeleteBuffers(1, &pbo_);
  }
  if (fbo_) glDeleteFramebuffers(1, &fbo_);
  pbo_ = fbo_ = 0;
  gpu_ = nullptr;
  capacity_ = 0;
}

Error CubeReader::init(uint32_t max_size, GpuMemory* gpu) {
  release();
  if (max_size == 0) return Error::InvalidArgument;
  half_ = cube_format() == GL_RGBA16F;
  const uint64_t bytes = 6ull * max_size * max_size * (half_ ? 16 : 4);
  if (gpu && !gpu->fits(GpuBudget::Buffers, bytes)) return Error::GpuMemoryFull;
  capacity_ = max_size;
  map_ = envmap::CubeMap(max_size);
  GL_CHECK(glGenFramebuffers(1, &fbo_));
  GL_CHECK(glGenBuffers(1, &pbo_));
  GL_CHECK(glBindBuffer(GL_PIXEL_PACK_BUFFER, pbo_));
  GL_CHECK(glBufferData(GL_PIXEL_PACK_BUFFER, GLsizeiptr(bytes), nullptr, GL_STREAM_READ));
  GL_CHECK(glBindBuffer(GL_PIXEL_PACK_BUFFER, 0));
  if (gpu) {
    if (Error e = gpu->charge(GpuKind::Buffer, pbo_, GpuBudget::Buffers, bytes); e != Error::Ok) return e;
    gpu_ = gpu;
  }
  return platform::gl_check_error("CubeReader::init", __FILE__, __LINE__) ? Error::Ok : Error::GlError;
}

Error CubeReader::start(GLuint cube, uint32_t level, uint32_t size) {
  if (!fbo_ || size == 0 || size > capacity_) return Error::InvalidArgument;
  if (fence_) glDeleteSync(fence_);  // a read-back not consumed is replaced
  fence_ = nullptr;
  size_ = size;
  const size_t face_bytes = size_t(size) * size * (half_ ? 16 : 4);
  GL_CHECK(glBindFramebuffer(GL_FRAMEBUFFER, fbo_));
  GL_CHECK(glBindBuffer(GL_PIXEL_PACK_BUFFER, pbo_));
  Error status = Error::Ok;
  for (uint32_t f = 0; f < 6; ++f) {
    GL_CHECK(glFramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_CUBE_MAP_POSITIVE_X + f,
                                    cube, GLint(level)));
    if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE) {
      status = Error::GlError;
      break;
    }
    GL_CHECK(glReadPixels(0, 0, GLsizei(size), GLsizei(size), GL_RGBA, half_ ? GL_FLOAT : GL_UNSIGNED_BYTE,
                          reinterpret_cast<void*>(uintptr_t(f * face_bytes))));
  }
  GL_CHECK(glBindBuffer(GL_PIXEL_PACK_BUFFER, 0));
  GL_CHECK(glBindFramebuffer(GL_FRAMEBUFFER, 0));
  if (status != Error::Ok) return status;
  fence_ = glFenceSync(GL_SYNC_GPU_COMMANDS_COMPLETE, 0);
  GL_CHECK(glFlush());
  return platform::gl_check_error("CubeReader::start", __FILE__, __LINE__) ? Error::Ok : Error::GlError;
}

bool CubeReader::poll(bool wait) {
  if (!fence_) return false;
  const GLenum r =
      glClientWaitSync(fence_, wait ? GL_SYNC_FLUSH_COMMANDS_BIT : 0, wait ? 10'000'000'000ull : 0);
  if (r != GL_ALREADY_SIGNALED && r != GL_CONDITION_SATISFIED) return false;
  glDeleteSync(fence_);
  fence_ = nullptr;
  const size_t n = size_t(size_) * size_;
  const size_t bytes = 6 * n * (half_ ? 16 : 4);
  map_.size = size_;
  for (auto& face : map_.faces) face.resize(n);  // within the capacity: no allocation
  GL_CHECK(glBindBuffer(GL_PIXEL_PACK_BUFFER, pbo_));
  const void* p = glMapBufferRange(GL_PIXEL_PACK_BUFFER, 0, GLsizeiptr(bytes), GL_MAP_READ_BIT);
  if (p) {
    const float* lut = srgb8_to_linear_table();
    for (uint32_t f = 0; f < 6; ++f) {
      if (half_) {
        const float* src = static_cast<const float*>(p) + size_t(f) * n * 4;
        for (size_t i = 0; i < n; ++i)
          map_.faces[f][i] = glm::vec3(src[i * 4], src[i * 4 + 1], src[i * 4 + 2]);
      } else {
        const uint8_t* src = static_cast<const uint8_t*>(p) + size_t(f) * n * 4;
        for (size_t i = 0; i < n; ++i)
          map_.faces[f][i] = glm::vec3(lut[src[i * 4]], lut[src[i * 4 + 1]], lut[src[i * 4 + 2]]);
      }
    }
    GL_CHECK(glUnmapBuffer(GL_PIXEL_PACK_BUFFER));
  }
  GL_CHECK(glBindBuffer(GL_PIXEL_PACK_BUFFER, 0));
  return p != nullptr;
}

Error CubeReader::read(GLuint cube, uint32_t level, uint32_t size) {
  if (Error e = start(cube, level, size); e != Error::Ok) return e;
  if (!poll(true)) return Error::GlError;
  return platform::gl_check_error("CubeReader::read", __FILE__, __LINE__) ? Error::Ok : Error::GlError;
}

Error read_cube(GLuint cube, uint32_t size, envmap::CubeMap& out, uint32_t level) {
  CubeReader reader;
  if (Error e = reader.init(size); e != Error::Ok) return e;
  if (Error e = reader.read(cube, level, size); e != Error::Ok) return e;
  out = reader.map();
  return Error::Ok;
}

void CubeCapture::release() {
  delete_cube(cube_, gpu_);
  if (fbo_) glDeleteFramebuffers(1, &fbo_);
  if (gpu_ && depth_) gpu_->release(GpuKind::Renderbuffer, depth_);
  if (depth_) glDeleteRenderbuffers(1, &depth_);
  gpu_ = nullptr;
  cube_ = fbo_ = depth_ = 0;
  size_ = 0;
}

Error CubeCapture::init(uint32_t size, GpuMemory* gpu) {
  release();
  if (size == 0) return Error::InvalidArgument;
  const uint64_t depth_bytes = uint64_t(size) * size * platform::gl_format_bytes(GL_DEPTH_COMPONENT24);
  if (gpu && !gpu->fits(GpuBudget::RenderTargets, depth_bytes)) return Error::GpuMemoryFull;
  Error e = Error::Ok;
  cube_ = create_cube(size, cube_level_count(size), gpu, &e);  // mips for the prefilter's sampling
  if (!cube_) return e;
  gpu_ = gpu;
  size_ = size;
  GL_CHECK(glGenRenderbuffers(1, &depth_));
  GL_CHECK(glBindRenderbuffer(GL_RENDERBUFFER, depth_));
  GL_CHECK(glRenderbufferStorage(GL_RENDERBUFFER, GL_DEPTH_COMPONENT24, GLsizei(size), GLsizei(size)));
  if (gpu) (void)gpu->charge(GpuKind::Renderbuffer, depth_, GpuBudget::RenderTargets, depth_bytes);
  GL_CHECK(glGenFramebuffers(1, &fbo_));
  return platform::gl_check_error("CubeCapture::init", __FILE__, __LINE__) ? Error::Ok : Error::GlError;
}

Error CubeCapture::capture_face(SceneGpu& scene, const glm::vec3& c, float near, float far,
                                uint32_t skip_object, uint32_t f) {
  if (!cube_ || !(near > 0) || !(far > near) || f >= 6) return Error::InvalidArgument;
  // GL's cube faces: the view down each axis with the up vector the face table implies.
  static const glm::vec3 axis[6] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
  static const glm::vec3 up[6] = {{0, -1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}, {0, -1, 0}, {0, -1, 0}};
  const glm::mat4 proj = glm::perspective(glm::radians(90.0f), 1.0f, near, far);
  GL_CHECK(glBindFramebuffer(GL_FRAMEBUFFER, fbo_));
  GL_CHECK(glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, depth_));
  GL_CHECK(glViewport(0, 0, GLsizei(size_), GLsizei(size_)));
  GL_CHECK(glFramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_CUBE_MAP_POSITIVE_X + f,
                                  cube_, 0));
  Error status = Error::Ok;
  if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE) {
    status = Error::GlError;
  } else {
    // The capture shows the diffuse solution only (one bounce of specular: reflections of
    // reflections are left out, and no map depends on the order maps were made in).
    scene.draw(proj * glm::lookAt(c, c + axis[f], up[f]), true, false, DebugView::None, skip_object, false);
    if (f == 5) {
      GL_CHECK(glBindTexture(GL_TEXTURE_CUBE_MAP, cube_));
      GL_CHECK(glGenerateMipmap(GL_TEXTURE_CUBE_MAP));
    }
  }
  GL_CHECK(glBindFramebuffer(GL_FRAMEBUFFER, 0));
  if (status == Error::Ok && !platform::gl_check_error("CubeCapture::capture", __FILE__, __LINE__))
    status = Error::GlError;
  return status;
}

Error CubeCapture::capture(SceneGpu& scene, const glm::vec3& c, float near, float far, uint32_t skip_object) {
  for (uint32_t f = 0; f < 6; ++f)
    if (Error e = capture_face(scene, c, near, far, skip_object, f); e != Error::Ok) return e;
  return Error::Ok;
}

void EnvMapSlots::release() {
  for (uint32_t i = 0; i < count_; ++i) {
    delete_cube(cubes_[i], engine_ ? &engine_->gpu() : nullptr);
    if (taken_[i] && engine_) engine_->envmap_slots().give(1);
    cubes_[i] = 0;
    taken_[i] = false;
  }
  count_ = 0;
  engine_ = nullptr;
}

Error EnvMapSlots::init(EngineCore& engine, uint32_t face_size, uint32_t wanted) {
  release();
  const uint64_t n = std::min<uint64_t>(engine.envmap_slots().limit(), wanted);
  if (face_size == 0 || n > kMaxSlots) return Error::InvalidArgument;
  engine_ = &engine;
  size_ = face_size;
  for (uint32_t i = 0; i < n; ++i) {
    Error e = Error::Ok;
    cubes_[i] = create_cube(face_size, cube_level_count(face_size), &engine.gpu(), &e);
    count_ = i + 1;
    if (!cubes_[i]) return e;
  }
  count_ = uint32_t(n);
  return platform::gl_check_error("EnvMapSlots::init", __FILE__, __LINE__) ? Error::Ok : Error::GlError;
}

Error EnvMapSlots::acquire(uint32_t* slot) {
  if (Error e = engine_->envmap_slots().take(1); e != Error::Ok) return e;
  for (uint32_t i = 0; i < count_; ++i)
    if (!taken_[i]) {
      taken_[i] = true;
      *slot = i;
      return Error::Ok;
    }
  engine_->envmap_slots().give(1);  // the budget and the slots disagree: cannot happen
  return Error::EnvmapSlotsFull;
}

void EnvMapSlots::give_back(uint32_t slot) {
  if (slot >= count_ || !taken_[slot]) return;
  taken_[slot] = false;
  engine_->envmap_slots().give(1);
}

void CubePrefilter::release() {
  if (program_) glDeleteProgram(program_);
  if (fbo_) glDeleteFramebuffers(1, &fbo_);
  if (vao_) glDeleteVertexArrays(1, &vao_);
  program_ = fbo_ = vao_ = 0;
}

Error CubePrefilter::init() {
  release();
  std::string log;
  program_ = platform::build_program(kVertex, kPrefilter, &log);
  if (!program_) return Error::GlError;
  u_src_ = glGetUniformLocation(program_, "u_src");
  u_face_ = glGetUniformLocation(program_, "u_face");
  u_n_ = glGetUniformLocation(program_, "u_n");
  u_src_size_ = glGetUniformLocation(program_, "u_src_size");
  u_dst_size_ = glGetUniformLocation(program_, "u_dst_size");
  GL_CHECK(glGenFramebuffers(1, &fbo_));
  GL_CHECK(glGenVertexArrays(1, &vao_));
  return platform::gl_check_error("CubePrefilter::init", __FILE__, __LINE__) ? Error::Ok : Error::GlError;
}

Error CubePrefilter::run_face(GLuint source, uint32_t source_size, GLuint target, uint32_t target_size,
                              uint32_t target_level, float n, uint32_t face) {
  if (!program_ || !(n > 0) || source_size == 0 || target_size == 0 || face >= 6)
    return Error::InvalidArgument;
  GL_CHECK(glBindFramebuffer(GL_FRAMEBUFFER, fbo_));
  GL_CHECK(glViewport(0, 0, GLsizei(target_size), GLsizei(target_size)));
  GL_CHECK(glDisable(GL_DEPTH_TEST));
  GL_CHECK(glUseProgram(program_));
  GL_CHECK(glBindVertexArray(vao_));
  GL_CHECK(glActiveTexture(GL_TEXTURE0));
  GL_CHECK(glBindTexture(GL_TEXTURE_CUBE_MAP, source));
  GL_CHECK(glUniform1i(u_src_, 0));
  GL_CHECK(glUniform1f(u_n_, n));
  GL_CHECK(glUniform1i(u_src_size_, GLint(source_size)));
  GL_CHECK(glUniform1i(u_dst_size_, GLint(target_size)));
  Error status = Error::Ok;
  GL_CHECK(glFramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_CUBE_MAP_POSITIVE_X + face,
                                  target, GLint(target_level)));
  if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE) {
    status = Error::GlError;
  } else {
    GL_CHECK(glUniform1i(u_face_, GLint(face)));
    GL_CHECK(glDrawArrays(GL_TRIANGLES, 0, 3));
  }
  GL_CHECK(glBindFramebuffer(GL_FRAMEBUFFER, 0));
  GL_CHECK(glEnable(GL_DEPTH_TEST));
  if (status == Error::Ok && !platform::gl_check_error("CubePrefilter::run", __FILE__, __LINE__))
    status = Error::GlError;
  return status;
}

Error CubePrefilter::run(GLuint source, uint32_t source_size, GLuint target, uint32_t target_size, float n,
                         uint32_t target_level) {
  for (uint32_t f = 0; f < 6; ++f)
    if (Error e = run_face(source, source_size, target, target_size, target_level, n, f); e != Error::Ok)
      return e;
  return Error::Ok;
}

}  // namespace triage::gpu
