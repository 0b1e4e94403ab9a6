#include "envmap_gpu.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <vector>

#include <glm/gtc/matrix_transform.hpp>

#include "scene_gpu.h"
#include "triage/color.h"
#include "triage/platform/gl.h"

namespace triage::run {

namespace {

const char* kVertex = R"(#version 300 es
const vec2 p[3] = vec2[3](vec2(-1.0, -1.0), vec2(3.0, -1.0), vec2(-1.0, 3.0));
void main() { gl_Position = vec4(p[gl_VertexID], 0.0, 1.0); }
)";

// Same face table and texel solid angles as engine/src/envmap.cpp.
const char* kPrefilter = R"(#version 300 es
precision highp float;
precision highp int;
uniform samplerCube u_src;
uniform int u_face;
uniform float u_n;
uniform int u_src_size;
uniform int u_dst_size;
out vec4 o;
vec3 face_dir(int f, vec2 uv) {
  vec2 sc = 2.0 * uv - 1.0;
  if (f == 0) return vec3(1.0, -sc.y, -sc.x);
  if (f == 1) return vec3(-1.0, -sc.y, sc.x);
  if (f == 2) return vec3(sc.x, 1.0, sc.y);
  if (f == 3) return vec3(sc.x, -1.0, -sc.y);
  if (f == 4) return vec3(sc.x, -sc.y, 1.0);
  return vec3(-sc.x, -sc.y, -1.0);
}
float area(float a, float b) { return atan(a * b, sqrt(a * a + b * b + 1.0)); }
void main() {
  vec3 r = normalize(face_dir(u_face, gl_FragCoord.xy / float(u_dst_size)));
  float inv = 2.0 / float(u_src_size);
  vec3 acc = vec3(0.0);
  float wsum = 0.0;
  for (int f = 0; f < 6; ++f)
    for (int y = 0; y < u_src_size; ++y)
      for (int x = 0; x < u_src_size; ++x) {
        vec3 d = normalize(face_dir(f, (vec2(float(x), float(y)) + 0.5) / float(u_src_size)));
        float c = dot(r, d);
        if (c <= 0.0) continue;
        float a0 = float(x) * inv - 1.0, b0 = float(y) * inv - 1.0, a1 = a0 + inv, b1 = b0 + inv;
        float dw = area(a1, b1) - area(a0, b1) - area(a1, b0) + area(a0, b0);
        float w = pow(c, u_n) * dw;
        acc += textureLod(u_src, d, 0.0).rgb * w;
        wsum += w;
      }
  o = vec4(acc / max(wsum, 1e-30), 1.0);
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

GLuint create_cube(uint32_t size) {
  GLuint t = 0;
  GL_CHECK(glGenTextures(1, &t));
  GL_CHECK(glBindTexture(GL_TEXTURE_CUBE_MAP, t));
  GL_CHECK(glTexStorage2D(GL_TEXTURE_CUBE_MAP, 1, cube_format(), GLsizei(size), GLsizei(size)));
  GL_CHECK(glTexParameteri(GL_TEXTURE_CUBE_MAP, GL_TEXTURE_MIN_FILTER, GL_LINEAR));
  GL_CHECK(glTexParameteri(GL_TEXTURE_CUBE_MAP, GL_TEXTURE_MAG_FILTER, GL_LINEAR));
  for (GLenum w : {GL_TEXTURE_WRAP_S, GL_TEXTURE_WRAP_T, GL_TEXTURE_WRAP_R})
    GL_CHECK(glTexParameteri(GL_TEXTURE_CUBE_MAP, w, GL_CLAMP_TO_EDGE));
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

Error read_cube(GLuint cube, uint32_t size, envmap::CubeMap& out) {
  out = envmap::CubeMap(size);
  GLuint fbo = 0;
  GL_CHECK(glGenFramebuffers(1, &fbo));
  GL_CHECK(glBindFramebuffer(GL_FRAMEBUFFER, fbo));
  const bool half = cube_format() == GL_RGBA16F;
  std::vector<float> f32(size_t(size) * size * 4);
  std::vector<uint8_t> u8(size_t(size) * size * 4);
  const float* lut = srgb8_to_linear_table();
  Error status = Error::Ok;
  for (uint32_t f = 0; f < 6 && status == Error::Ok; ++f) {
    GL_CHECK(glFramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_CUBE_MAP_POSITIVE_X + f,
                                    cube, 0));
    if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE) {
      status = Error::GlError;
      break;
    }
    if (half) {
      GL_CHECK(glReadPixels(0, 0, GLsizei(size), GLsizei(size), GL_RGBA, GL_FLOAT, f32.data()));
      for (size_t i = 0; i < size_t(size) * size; ++i)
        out.faces[f][i] = glm::vec3(f32[i * 4], f32[i * 4 + 1], f32[i * 4 + 2]);
    } else {
      GL_CHECK(glReadPixels(0, 0, GLsizei(size), GLsizei(size), GL_RGBA, GL_UNSIGNED_BYTE, u8.data()));
      for (size_t i = 0; i < size_t(size) * size; ++i)
        out.faces[f][i] = glm::vec3(lut[u8[i * 4]], lut[u8[i * 4 + 1]], lut[u8[i * 4 + 2]]);
    }
  }
  GL_CHECK(glBindFramebuffer(GL_FRAMEBUFFER, 0));
  glDeleteFramebuffers(1, &fbo);
  if (status == Error::Ok && !platform::gl_check_error("read_cube", __FILE__, __LINE__))
    status = Error::GlError;
  return status;
}

void CubeCapture::release() {
  if (cube_) glDeleteTextures(1, &cube_);
  if (fbo_) glDeleteFramebuffers(1, &fbo_);
  if (depth_) glDeleteRenderbuffers(1, &depth_);
  cube_ = fbo_ = depth_ = 0;
  size_ = 0;
}

Error CubeCapture::init(uint32_t size) {
  release();
  if (size == 0) return Error::InvalidArgument;
  size_ = size;
  cube_ = create_cube(size);
  GL_CHECK(glGenRenderbuffers(1, &depth_));
  GL_CHECK(glBindRenderbuffer(GL_RENDERBUFFER, depth_));
  GL_CHECK(glRenderbufferStorage(GL_RENDERBUFFER, GL_DEPTH_COMPONENT24, GLsizei(size), GLsizei(size)));
  GL_CHECK(glGenFramebuffers(1, &fbo_));
  return platform::gl_check_error("CubeCapture::init", __FILE__, __LINE__) ? Error::Ok : Error::GlError;
}

Error CubeCapture::capture(SceneGpu& scene, const glm::vec3& c, float near, float far, uint32_t skip_object) {
  if (!cube_ || !(near > 0) || !(far > near)) return Error::InvalidArgument;
  // GL's cube faces: the view down each axis with the up vector the face table implies.
  static const glm::vec3 axis[6] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
  static const glm::vec3 up[6] = {{0, -1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}, {0, -1, 0}, {0, -1, 0}};
  const glm::mat4 proj = glm::perspective(glm::radians(90.0f), 1.0f, near, far);
  GL_CHECK(glBindFramebuffer(GL_FRAMEBUFFER, fbo_));
  GL_CHECK(glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, depth_));
  GL_CHECK(glViewport(0, 0, GLsizei(size_), GLsizei(size_)));
  Error status = Error::Ok;
  for (uint32_t f = 0; f < 6; ++f) {
    GL_CHECK(glFramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_CUBE_MAP_POSITIVE_X + f,
                                    cube_, 0));
    if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE) {
      status = Error::GlError;
      break;
    }
    scene.draw(proj * glm::lookAt(c, c + axis[f], up[f]), true, false, DebugView::None, nullptr, skip_object);
  }
  GL_CHECK(glBindFramebuffer(GL_FRAMEBUFFER, 0));
  if (status == Error::Ok && !platform::gl_check_error("CubeCapture::capture", __FILE__, __LINE__))
    status = Error::GlError;
  return status;
}

void EnvMapSlots::release() {
  for (uint32_t i = 0; i < count_; ++i) {
    if (cubes_[i]) glDeleteTextures(1, &cubes_[i]);
    if (taken_[i] && engine_) engine_->envmap_slots().give(1);
    cubes_[i] = 0;
    taken_[i] = false;
  }
  count_ = 0;
  engine_ = nullptr;
}

Error EnvMapSlots::init(EngineCore& engine, uint32_t face_size) {
  release();
  const uint64_t n = engine.envmap_slots().limit();
  if (face_size == 0 || n > kMaxSlots) return Error::InvalidArgument;
  engine_ = &engine;
  size_ = face_size;
  for (uint32_t i = 0; i < n; ++i) cubes_[i] = create_cube(face_size);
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

Error CubePrefilter::run(GLuint source, uint32_t source_size, GLuint target, uint32_t target_size, float n) {
  if (!program_ || !(n > 0) || source_size == 0 || target_size == 0) return Error::InvalidArgument;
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
  for (uint32_t f = 0; f < 6; ++f) {
    GL_CHECK(glFramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_CUBE_MAP_POSITIVE_X + f,
                                    target, 0));
    if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE) {
      status = Error::GlError;
      break;
    }
    GL_CHECK(glUniform1i(u_face_, GLint(f)));
    GL_CHECK(glDrawArrays(GL_TRIANGLES, 0, 3));
  }
  GL_CHECK(glBindFramebuffer(GL_FRAMEBUFFER, 0));
  GL_CHECK(glEnable(GL_DEPTH_TEST));
  if (status == Error::Ok && !platform::gl_check_error("CubePrefilter::run", __FILE__, __LINE__))
    status = Error::GlError;
  return status;
}

}  // namespace triage::run
