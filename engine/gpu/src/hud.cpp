#include "triage/gpu/hud.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>

#include "triage/platform/gl.h"
#include "triage/platform/gl_check.h"

// stb_easy_font is all static functions: one translation unit includes it.
#if defined(__GNUC__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wsign-compare"
#pragma GCC diagnostic ignored "-Wshadow"
#pragma GCC diagnostic ignored "-Wcast-align"
#pragma GCC diagnostic ignored "-Wunused-function"
#endif
#include <stb_easy_font.h>
#if defined(__GNUC__)
#pragma GCC diagnostic pop
#endif

namespace triage::gpu {

namespace {

const char* kVertex = R"(#version 300 es
layout(location = 0) in vec2 a_pos;
layout(location = 1) in vec4 a_rgba;
uniform vec2 u_size;
out vec4 v_rgba;
void main() {
  v_rgba = a_rgba;
  gl_Position = vec4(a_pos.x / u_size.x * 2.0 - 1.0, 1.0 - a_pos.y / u_size.y * 2.0, 0.0, 1.0);
}
)";
const char* kFragment = R"(#version 300 es
precision mediump float;
in vec4 v_rgba;
out vec4 o_color;
void main() { o_color = v_rgba; }
)";

// stb_easy_font's vertex: x, y, z, then RGBA8.
struct EasyVertex {
  float x, y, z;
  uint8_t rgba[4];
};
constexpr size_t kScratchQuads = 4096;  // one text() call: about 400 characters

uint8_t to8(float v) { return uint8_t(std::lround(std::clamp(v, 0.0f, 1.0f) * 255.0f)); }

}  // namespace

Hud::~Hud() { release(); }

Error Hud::init(GpuMemory* gpu) {
  release();
  std::string log;
  program_ = platform::build_program(kVertex, kFragment, &log);
  if (!program_) return Error::GlError;
  u_size_ = glGetUniformLocation(program_, "u_size");
  vertices_.reset(new Vertex[size_t(kMaxQuads) * 4]);
  scratch_.reset(new char[kScratchQuads * 4 * sizeof(EasyVertex)]);
  GL_CHECK(glGenVertexArrays(1, &vao_));
  GL_CHECK(glGenBuffers(1, &vbo_));
  GL_CHECK(glGenBuffers(1, &ibo_));
  GL_CHECK(glBindVertexArray(vao_));
  GL_CHECK(glBindBuffer(GL_ARRAY_BUFFER, vbo_));
  const size_t vbytes = size_t(kMaxQuads) * 4 * sizeof(Vertex),
               ibytes = size_t(kMaxQuads) * 6 * sizeof(uint16_t);
  GL_CHECK(glBufferData(GL_ARRAY_BUFFER, GLsizeiptr(vbytes), nullptr, GL_DYNAMIC_DRAW));
  GL_CHECK(glVertexAttribPointer(0, 2, GL_FLOAT, GL_FALSE, sizeof(Vertex), nullptr));
  GL_CHECK(glVertexAttribPointer(1, 4, GL_UNSIGNED_BYTE, GL_TRUE, sizeof(Vertex),
                                 reinterpret_cast<const void*>(offsetof(Vertex, rgba))));
  GL_CHECK(glEnableVertexAttribArray(0));
  GL_CHECK(glEnableVertexAttribArray(1));
  // Two triangles a quad; 16-bit indices cover kMaxQuads × 4 vertices.
  static_assert(size_t(kMaxQuads) * 4 <= 65536, "16-bit HUD indices");
  std::unique_ptr<uint16_t[]> idx(new uint16_t[size_t(kMaxQuads) * 6]);
  for (uint32_t q = 0; q < kMaxQuads; ++q) {
    const uint16_t b = uint16_t(q * 4);
    const uint16_t tri[6] = {b, uint16_t(b + 1), uint16_t(b + 2), b, uint16_t(b + 2), uint16_t(b + 3)};
    std::memcpy(&idx[size_t(q) * 6], tri, sizeof tri);
  }
  GL_CHECK(glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, ibo_));
  GL_CHECK(glBufferData(GL_ELEMENT_ARRAY_BUFFER, GLsizeiptr(ibytes), idx.get(), GL_STATIC_DRAW));
  GL_CHECK(glBindVertexArray(0));
  gpu_ = gpu;
  if (gpu_) {
    if (Error e = gpu_->charge(GpuKind::Buffer, vbo_, GpuBudget::Buffers, vbytes); e != Error::Ok) return e;
    if (Error e = gpu_->charge(GpuKind::Buffer, ibo_, GpuBudget::Buffers, ibytes); e != Error::Ok) return e;
  }
  return platform::gl_check_error("Hud::init", __FILE__, __LINE__) ? Error::Ok : Error::GlError;
}

void Hud::release() {
  if (gpu_) {
    if (vbo_) gpu_->release(GpuKind::Buffer, vbo_);
    if (ibo_) gpu_->release(GpuKind::Buffer, ibo_);
  }
  gpu_ = nullptr;
  if (vbo_) glDeleteBuffers(1, &vbo_);
  if (ibo_) glDeleteBuffers(1, &ibo_);
  if (vao_) glDeleteVertexArrays(1, &vao_);
  if (program_) glDeleteProgram(program_);
  vbo_ = ibo_ = vao_ = program_ = 0;
  vertices_.reset();
  scratch_.reset();
  quads_ = 0;
}

void Hud::begin(uint32_t width, uint32_t height) {
  width_ = std::max(1u, width);
  height_ = std::max(1u, height);
  quads_ = 0;
}

void Hud::quad(float x0, float y0, float x1, float y1, const uint8_t rgba[4]) {
  if (!vertices_ || quads_ >= kMaxQuads) {
    ++dropped_;
    return;
  }
  Vertex* v = &vertices_[size_t(quads_++) * 4];
  const float xy[4][2] = {{x0, y0}, {x1, y0}, {x1, y1}, {x0, y1}};
  for (int k = 0; k < 4; ++k) {
    v[k].x = xy[k][0];
    v[k].y = xy[k][1];
    std::memcpy(v[k].rgba, rgba, 4);
  }
}

void Hud::rect(float x, float y, float w, float h, const float c[4]) {
  const uint8_t rgba[4] = {to8(c[0]), to8(c[1]), to8(c[2]), to8(c[3])};
  quad(x, y, x + w, y + h, rgba);
}

float Hud::text(float x, float y, const char* s, const float c[4], float scale) {
  if (!s || !scratch_) return 0.0f;
  const uint8_t rgba[4] = {to8(c[0]), to8(c[1]), to8(c[2]), to8(c[3])};
  unsigned char colour[4] = {rgba[0], rgba[1], rgba[2], rgba[3]};
  char* text = const_cast<char*>(s);  // stb_easy_font does not write through it
  const int n =
      stb_easy_font_print(0, 0, text, colour, scratch_.get(), int(kScratchQuads * 4 * sizeof(EasyVertex)));
  const auto* ev = reinterpret_cast<const EasyVertex*>(scratch_.get());
  for (int q = 0; q < n; ++q) {
    const EasyVertex* v = ev + size_t(q) * 4;
    quad(x + v[0].x * scale, y + v[0].y * scale, x + v[2].x * scale, y + v[2].y * scale, rgba);
  }
  return float(stb_easy_font_width(text)) * scale;
}

void Hud::bar(float x, float y, float w, float h, uint64_t used, uint64_t peak, uint64_t limit,
              const float fill[4]) {
  const float frame[4] = {0.0f, 0.0f, 0.0f, 0.55f}, edge[4] = {0.85f, 0.85f, 0.85f, 0.9f},
              tick[4] = {1.0f, 1.0f, 1.0f, 1.0f};
  rect(x, y, w, h, frame);
  rect(x, y, w, 1, edge);
  rect(x, y + h - 1, w, 1, edge);
  rect(x, y, 1, h, edge);
  rect(x + w - 1, y, 1, h, edge);
  if (limit == 0) return;
  const float u = std::min(1.0f, float(double(used) / double(limit)));
  const float p = std::min(1.0f, float(double(peak) / double(limit)));
  if (u > 0) rect(x + 1, y + 1, (w - 2) * u, h - 2, fill);
  if (p > 0) rect(x + 1 + (w - 2) * p - 1, y, 2, h, tick);
}

Error Hud::end() {
  if (!program_) return Error::InvalidState;
  if (quads_ == 0) return Error::Ok;
  GL_CHECK(glDisable(GL_DEPTH_TEST));
  GL_CHECK(glEnable(GL_BLEND));
  GL_CHECK(glBlendFunc(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA));
  GL_CHECK(glUseProgram(program_));
  GL_CHECK(glUniform2f(u_size_, float(width_), float(height_)));
  GL_CHECK(glBindVertexArray(vao_));
  GL_CHECK(glBindBuffer(GL_ARRAY_BUFFER, vbo_));
  GL_CHECK(
      glBufferSubData(GL_ARRAY_BUFFER, 0, GLsizeiptr(size_t(quads_) * 4 * sizeof(Vertex)), vertices_.get()));
  GL_CHECK(glDrawElements(GL_TRIANGLES, GLsizei(quads_ * 6), GL_UNSIGNED_SHORT, nullptr));
  GL_CHECK(glBindVertexArray(0));
  GL_CHECK(glDisable(GL_BLEND));
  return platform::gl_check_error("Hud::end", __FILE__, __LINE__) ? Error::Ok : Error::GlError;
}

}  // namespace triage::gpu
