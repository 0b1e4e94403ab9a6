#include "eval/contact_sheet.h"

#include <algorithm>
#include <cmath>

#include "triage/gpu/streamer.h"
#include "triage/platform/clock.h"
#include "triage/platform/gl.h"

namespace triage::eval {

using namespace triage::gpu;  // the harness drives the engine's GPU side

namespace {

const char* kVertex = R"(#version 300 es
layout(location = 0) in vec2 a_pos;
layout(location = 1) in vec2 a_uv;
out vec2 v_uv;
void main() { v_uv = a_uv; gl_Position = vec4(a_pos, 0.0, 1.0); }
)";

const char* kFragment = R"(#version 300 es
precision highp float;
uniform sampler2D u_tex;
in vec2 v_uv;
out vec4 o_color;
void main() { o_color = vec4(texture(u_tex, v_uv).rgb, 1.0); }
)";

double ms_since(uint64_t t0) { return double(platform::monotonic_ns() - t0) / 1e6; }

}  // namespace

Error render_contact_sheet(EngineCore& engine, PackReader& pack, int width, int height,
                           ContactSheetResult& out, std::string* detail) {
  const uint32_t n = pack.texture_count();
  // Every level of every texture, streamed and charged to the pool by the same streamer the
  // scenes use; its arena room and its pool bytes go back on every exit.
  ArenaScope scope(engine.persistent_arena());
  TextureStreamer textures;
  auto release = [&] { textures.release(); };
  const std::vector<uint8_t> used(n, 1);
  const std::vector<uint32_t> first(n, 0);
  const uint64_t t_stream = platform::monotonic_ns();
  StreamStats streamed;
  if (Error e = textures.init(engine, pack, used.data(), first.data(), &streamed); e != Error::Ok) {
    if (detail && e == Error::TexturePoolFull) {
      uint64_t need = 0;
      for (uint32_t i = 0; i < n; ++i) need += pack.subpyramid_bytes(i, 0);
      *detail = "the textures need " + std::to_string(need) + " B, the pool holds " +
                std::to_string(engine.texture_pool().limit()) + " B";
    }
    release();
    return e;
  }
  out.resident_bytes = textures.resident_bytes();
  out.streamed_bytes = streamed.read_bytes;
  glFinish();
  out.stream_ms = ms_since(t_stream);

  std::string log;
  const GLuint prog = platform::build_program(kVertex, kFragment, &log);
  if (!prog) {
    if (detail) *detail = log;
    release();
    return Error::GlError;
  }
  platform::RenderTarget target;
  if (Error e = target.create(width, height); e != Error::Ok) {
    release();
    glDeleteProgram(prog);
    return e;
  }

  // Layout: a grid of cells; in each, one large quad and three smaller ones (1/2, 1/4,
  // 1/8 of its side) so that coarser mip levels are sampled too.
  // Laid out in pixels (square quads), converted to clip space.
  const uint32_t cols = std::max(1u, uint32_t(std::ceil(std::sqrt(double(n) * width / height))));
  const uint32_t rows = std::max(1u, (n + cols - 1) / cols);
  const float cw = float(width) / float(cols), ch = float(height) / float(rows);
  std::vector<float> verts;
  auto quad = [&](float x0, float y0, float side) {  // top-left corner in pixels
    const float l = 2 * x0 / float(width) - 1, r = 2 * (x0 + side) / float(width) - 1;
    const float t = 1 - 2 * y0 / float(height), b = 1 - 2 * (y0 + side) / float(height);
    const float v[] = {l, b, 0, 1, r, b, 1, 1, r, t, 1, 0, l, b, 0, 1, r, t, 1, 0, l, t, 0, 0};
    verts.insert(verts.end(), std::begin(v), std::end(v));
  };
  for (uint32_t i = 0; i < n; ++i) {
    const uint32_t col = i % cols, row = i / cols;
    const float pad = 0.04f * std::min(cw, ch), side = std::min(cw * 0.62f, ch) - 2 * pad;
    const float x = cw * float(col) + pad, y = ch * float(row) + pad;
    quad(x, y, side);
    float s = side * 0.5f, yy = y;
    for (int k = 0; k < 3; ++k) {
      quad(x + side + pad, yy, s);
      yy += s + pad * 0.5f;
      s *= 0.5f;
    }
  }
  GLuint vao = 0, vbo = 0;
  GL_CHECK(glGenVertexArrays(1, &vao));
  GL_CHECK(glBindVertexArray(vao));
  GL_CHECK(glGenBuffers(1, &vbo));
  GL_CHECK(glBindBuffer(GL_ARRAY_BUFFER, vbo));
  GL_CHECK(
      glBufferData(GL_ARRAY_BUFFER, GLsizeiptr(verts.size() * sizeof(float)), verts.data(), GL_STATIC_DRAW));
  GL_CHECK(glEnableVertexAttribArray(0));
  GL_CHECK(glVertexAttribPointer(0, 2, GL_FLOAT, GL_FALSE, 16, nullptr));
  GL_CHECK(glEnableVertexAttribArray(1));
  GL_CHECK(glVertexAttribPointer(1, 2, GL_FLOAT, GL_FALSE, 16, reinterpret_cast<void*>(8)));

  const uint64_t t_render = platform::monotonic_ns();
  target.bind();
  GL_CHECK(glClearColor(0.08f, 0.08f, 0.09f, 1.0f));
  GL_CHECK(glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT));
  GL_CHECK(glUseProgram(prog));
  GL_CHECK(glUniform1i(glGetUniformLocation(prog, "u_tex"), 0));
  GL_CHECK(glActiveTexture(GL_TEXTURE0));
  for (uint32_t i = 0; i < n; ++i) {
    GL_CHECK(glBindTexture(GL_TEXTURE_2D, textures.texture(i)));
    GL_CHECK(glDrawArrays(GL_TRIANGLES, GLint(i * 24), 24));
  }
  Error e = target.read_rgba(out.rgba);
  out.render_ms = ms_since(t_render);
  out.textures_drawn = n;

  glDeleteBuffers(1, &vbo);
  glDeleteVertexArrays(1, &vao);
  glDeleteProgram(prog);
  release();
  if (e == Error::Ok && !platform::gl_check_error("contact sheet", __FILE__, __LINE__)) e = Error::GlError;
  return e;
}

}  // namespace triage::eval
