#include "mesh_view.h"

#include <algorithm>
#include <cmath>

#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/type_ptr.hpp>

#include "stream.h"
#include "triage/platform/clock.h"
#include "triage/platform/gl.h"
#include "triage/simplify.h"

namespace triage::run {

namespace {

const char* kVertex = R"(#version 300 es
layout(location = 0) in vec3 a_pos;
layout(location = 1) in vec2 a_uv;
layout(location = 2) in vec3 a_light;   // exposure x radiosity, per vertex (Gouraud)
layout(location = 3) in vec3 a_bary;
uniform mat4 u_mvp;
out vec2 v_uv;
out vec3 v_light;
out vec3 v_bary;
void main() { v_uv = a_uv; v_light = a_light; v_bary = a_bary; gl_Position = u_mvp * vec4(a_pos, 1.0); }
)";

// C = B x T / mean(T): the texture's detail around the radiosity (whose reflectance already
// holds the texture's mean), clamped by the sRGB frame buffer as the display model says.
const char* kFragment = R"(#version 300 es
precision highp float;
uniform sampler2D u_tex;
uniform vec3 u_inv_mean;
uniform int u_textured;
uniform int u_edges;
in vec2 v_uv;
in vec3 v_light;
in vec3 v_bary;
out vec4 o_color;
void main() {
  vec3 t = u_textured == 1 ? texture(u_tex, v_uv).rgb * u_inv_mean : vec3(1.0);
  vec3 c = v_light * t;
  if (u_edges == 1 && min(v_bary.x, v_bary.y) < 0.03) c = mix(c, vec3(0.0), 0.85);
  o_color = vec4(c, 1.0);
}
)";

struct Vertex {
  float pos[3], uv[2], light[3], bary[3];
};

glm::vec2 uv_at(const radiosity::InputPolygon& p, glm::vec2 st) {
  if (p.vertex_count == 3) return p.uv[0] + st.x * (p.uv[1] - p.uv[0]) + st.y * (p.uv[2] - p.uv[0]);
  return (1 - st.x) * (1 - st.y) * p.uv[0] + st.x * (1 - st.y) * p.uv[1] + st.x * st.y * p.uv[2] +
         (1 - st.x) * st.y * p.uv[3];
}

}  // namespace

Error render_mesh_view(EngineCore& engine, PackReader& pack, const MeshViewOptions& opt, MeshViewResult& out,
                       std::string* detail) {
  if (!pack.has_radiosity()) {
    if (detail) *detail = "the pack has no radiosity mesh";
    return Error::InvalidArgument;
  }
  const pack::RadiosityHeader& h = pack.radiosity_header();
  const std::vector<radiosity::Element> els(pack.radiosity_elements(),
                                            pack.radiosity_elements() + h.element_count);
  const std::vector<radiosity::InputPolygon> polys(pack.radiosity_polygons(),
                                                   pack.radiosity_polygons() + h.polygon_count);
  const uint32_t crit = opt.criterion >= 0 ? uint32_t(opt.criterion) : (h.criterion == 1 ? 1u : 0u);
  const std::vector<uint32_t> order(pack.collapse_order(crit), pack.collapse_order(crit) + h.internal_count);
  // The element budget is a hard cap on what is loaded.
  uint32_t n = opt.elements ? std::min(opt.elements, h.leaf_count) : h.default_elements;
  n = uint32_t(std::min<uint64_t>(n, engine.elements().remaining()));
  // The cooked default mesh comes with its vertex radiosities; any other N is simplified here.
  const uint32_t default_crit = h.criterion == 1 ? 1u : 0u;
  simplify::DisplayedMesh mesh;
  if (n == h.default_elements && crit == default_crit) {
    mesh.elements.assign(pack.default_mesh_elements(), pack.default_mesh_elements() + n);
    mesh.corner_radiosity.assign(pack.default_mesh_corners(), pack.default_mesh_corners() + size_t(n) * 4);
  } else {
    const size_t k = simplify::collapses_for(h.leaf_count, n);
    mesh = simplify::vertex_radiosity(els, polys, simplify::displayed_elements(els, order, k));
  }
  const std::vector<uint32_t>& shown = mesh.elements;
  if (Error e = engine.elements().take(shown.size()); e != Error::Ok) return e;
  out.elements_shown = uint32_t(shown.size());
  out.elements_full = h.leaf_count;

  // Vertices grouped by texture (one draw per texture).
  const uint32_t nt = pack.texture_count();
  std::vector<std::vector<Vertex>> groups(nt + 1);
  glm::vec3 lo(1e30f), hi(-1e30f);
  for (size_t i = 0; i < shown.size(); ++i) {
    const radiosity::Element& e = els[shown[i]];
    const radiosity::InputPolygon& p = polys[e.polygon];
    std::vector<Vertex>& g = groups[p.texture == pack::kNoIndex ? nt : p.texture];
    Vertex corner[4] = {};
    for (uint32_t c = 0; c < p.vertex_count; ++c) {
      const glm::vec3 pos = radiosity::polygon_point(p, e.st[c]);
      const glm::vec2 uv = uv_at(p, e.st[c]);
      const glm::vec3 light = h.exposure * mesh.corner_radiosity[i * 4 + c];
      corner[c] = Vertex{{pos.x, pos.y, pos.z}, {uv.x, uv.y}, {light.x, light.y, light.z}, {0, 0, 0}};
      lo = glm::min(lo, pos);
      hi = glm::max(hi, pos);
    }
    auto tri = [&](int a, int b, int c) {
      Vertex v[3] = {corner[a], corner[b], corner[c]};
      // Barycentrics for the outline: only the element's outer edges are darkened.
      v[0].bary[0] = 1;
      v[1].bary[1] = 1;
      v[2].bary[2] = 1;
      if (p.vertex_count == 4) {  // the diagonal (a-c) is not an element edge
        v[0].bary[1] = v[2].bary[1] = 1;
      }
      g.insert(g.end(), v, v + 3);
    };
    tri(0, 1, 2);
    if (p.vertex_count == 4) tri(0, 2, 3);
  }

  // Textures, fully resident, under the pool budget.
  std::vector<GLuint> textures(nt, 0);
  std::vector<glm::vec3> inv_mean(nt, glm::vec3(1.0f));
  uint64_t taken = 0;
  auto cleanup = [&] {
    for (GLuint t : textures)
      if (t) glDeleteTextures(1, &t);
    engine.texture_pool().give(taken);
    engine.elements().give(shown.size());
  };
  for (uint32_t t = 0; t < nt; ++t) {
    if (groups[t].empty()) continue;
    const uint64_t bytes = pack.subpyramid_bytes(t, 0);
    if (Error e = engine.texture_pool().take(bytes); e != Error::Ok) {
      cleanup();
      return e;
    }
    taken += bytes;
    if (Error e = stream_texture(pack, t, 0, engine.persistent_arena(), &textures[t]); e != Error::Ok) {
      cleanup();
      return e;
    }
    const float* m = pack.level(t, 0).mean_linear;
    inv_mean[t] =
        glm::vec3(1.0f / std::max(m[0], 1e-3f), 1.0f / std::max(m[1], 1e-3f), 1.0f / std::max(m[2], 1e-3f));
  }

  std::string log;
  const GLuint prog = platform::build_program(kVertex, kFragment, &log);
  if (!prog) {
    if (detail) *detail = log;
    cleanup();
    return Error::GlError;
  }
  platform::RenderTarget target;
  if (Error e = target.create(opt.width, opt.height); e != Error::Ok) {
    glDeleteProgram(prog);
    cleanup();
    return e;
  }
  // Camera: in front of the scene's open +z side, framing its bounding box (the Cornell
  // box's own camera looks down -z through the missing wall).
  const glm::vec3 centre = 0.5f * (lo + hi), ext = hi - lo;
  const float fov = glm::radians(40.0f), aspect = float(opt.width) / float(opt.height);
  const float dist = 0.5f * std::max(ext.y, ext.x / aspect) / std::tan(fov * 0.5f) + 0.5f * ext.z;
  const glm::vec3 eye = centre + glm::vec3(0, 0, dist * 1.02f);
  const float scene_size = glm::length(ext);
  const glm::mat4 mvp = opt.use_camera ? glm::perspective(glm::radians(opt.fov_y_deg), aspect,
                                                          0.001f * scene_size, 2.0f * scene_size) *
                                             opt.camera.view()
                                       : glm::perspective(fov, aspect, 0.05f * dist, 4.0f * dist) *
                                             glm::lookAt(eye, centre, glm::vec3(0, 1, 0));

  GLuint vao = 0, vbo = 0;
  GL_CHECK(glGenVertexArrays(1, &vao));
  GL_CHECK(glBindVertexArray(vao));
  GL_CHECK(glGenBuffers(1, &vbo));
  GL_CHECK(glBindBuffer(GL_ARRAY_BUFFER, vbo));
  const uint64_t t0 = platform::monotonic_ns();
  target.bind();
  GL_CHECK(glEnable(GL_DEPTH_TEST));
  GL_CHECK(glClearColor(0, 0, 0, 1));
  GL_CHECK(glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT));
  GL_CHECK(glUseProgram(prog));
  GL_CHECK(glUniformMatrix4fv(glGetUniformLocation(prog, "u_mvp"), 1, GL_FALSE, glm::value_ptr(mvp)));
  GL_CHECK(glUniform1i(glGetUniformLocation(prog, "u_tex"), 0));
  GL_CHECK(glUniform1i(glGetUniformLocation(prog, "u_edges"), opt.edges ? 1 : 0));
  GL_CHECK(glActiveTexture(GL_TEXTURE0));
  for (uint32_t gi = 0; gi <= nt; ++gi) {
    const std::vector<Vertex>& g = groups[gi];
    if (g.empty()) continue;
    GL_CHECK(glBufferData(GL_ARRAY_BUFFER, GLsizeiptr(g.size() * sizeof(Vertex)), g.data(), GL_STREAM_DRAW));
    for (GLuint a = 0; a < 4; ++a) GL_CHECK(glEnableVertexAttribArray(a));
    GL_CHECK(glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, sizeof(Vertex),
                                   reinterpret_cast<void*>(offsetof(Vertex, pos))));
    GL_CHECK(glVertexAttribPointer(1, 2, GL_FLOAT, GL_FALSE, sizeof(Vertex),
                                   reinterpret_cast<void*>(offsetof(Vertex, uv))));
    GL_CHECK(glVertexAttribPointer(2, 3, GL_FLOAT, GL_FALSE, sizeof(Vertex),
                                   reinterpret_cast<void*>(offsetof(Vertex, light))));
    GL_CHECK(glVertexAttribPointer(3, 3, GL_FLOAT, GL_FALSE, sizeof(Vertex),
                                   reinterpret_cast<void*>(offsetof(Vertex, bary))));
    const bool textured = gi < nt;
    GL_CHECK(glUniform1i(glGetUniformLocation(prog, "u_textured"), textured ? 1 : 0));
    if (textured) {
      GL_CHECK(glBindTexture(GL_TEXTURE_2D, textures[gi]));
      GL_CHECK(glUniform3fv(glGetUniformLocation(prog, "u_inv_mean"), 1, glm::value_ptr(inv_mean[gi])));
    }
    GL_CHECK(glDrawArrays(GL_TRIANGLES, 0, GLsizei(g.size())));
    out.triangles += uint32_t(g.size() / 3);
  }
  Error e = target.read_rgba(out.rgba);
  out.render_ms = double(platform::monotonic_ns() - t0) / 1e6;
  glDeleteBuffers(1, &vbo);
  glDeleteVertexArrays(1, &vao);
  glDeleteProgram(prog);
  cleanup();
  if (e == Error::Ok && !platform::gl_check_error("mesh view", __FILE__, __LINE__)) e = Error::GlError;
  return e;
}

}  // namespace triage::run
