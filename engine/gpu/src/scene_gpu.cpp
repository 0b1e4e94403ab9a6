#include "triage/gpu/scene_gpu.h"

#include <algorithm>
#include <cmath>
#include <string>

#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/type_ptr.hpp>

#include "triage/envmap.h"
#include "triage/gpu/gl_formats.h"
#include "triage/gpu/id_map.h"
#include "triage/mesh.h"
#include "triage/platform/gl.h"
#include "triage/renderer.h"
#include "triage/shading.h"
#include "triage/texture_manager.h"

namespace triage::gpu {

namespace {

const char* kVertex = R"(#version 300 es
layout(location = 0) in vec3 a_pos;
layout(location = 1) in vec2 a_uv;
layout(location = 2) in vec3 a_light;   // exposure x radiosity, per vertex (Gouraud)
layout(location = 3) in vec3 a_bary;
layout(location = 4) in vec3 a_normal;  // interpolated shading normal (the pack's RSHD)
layout(location = 5) in float a_rs;     // specular share rs of the material
uniform mat4 u_mvp;
out vec2 v_uv;
out vec3 v_light;
out vec3 v_bary;
out vec3 v_pos;
out vec3 v_normal;
out float v_rs;
void main() {
  v_uv = a_uv;
  v_light = a_light;
  v_bary = a_bary;
  v_pos = a_pos;
  v_normal = a_normal;
  v_rs = a_rs;
  gl_Position = u_mvp * vec4(a_pos, 1.0);
}
)";

// The sRGB frame buffer encodes (and clamps) as the display model says. L = rd·T·I + rs·F_e(R)
// in one pass (METHOD.md §3): the radiosity already carries rd, the environment map (the
// object's own, or the shared fallback) is read at the level filtered for the object's lobe.
const char* kFragmentHead = R"(#version 300 es
precision highp float;
)";

const char* kFragmentBody = R"(
uniform sampler2D u_tex;
uniform samplerCube u_env;
uniform float u_env_lod;
uniform int u_specular;   // 1: add rs·F_e(R)
uniform vec3 u_eye;
uniform vec3 u_inv_mean;
uniform int u_textured;
uniform int u_edges;
uniform int u_debug;         // 0 shaded, 1 resident level vs wanted, 2 draw-pair ids, 3 accuracy
uniform vec3 u_accuracy[5];  // the accuracy view's colours, short to extra
uniform int u_env_state;     // the env-map view: 0 diffuse, 1 own map, 2 the fallback, 3 none
uniform vec3 u_env_colours[3];
uniform vec3 u_size;         // the texture's width, height and last level (sampler_level)
uniform float u_resident;    // finest resident level
uniform float u_block;       // its format's block edge in texels (1: RGBA8, 4/6/8: ASTC)
uniform int u_pair;
in vec2 v_uv;
in vec3 v_light;
in vec3 v_bary;
in vec3 v_pos;
in vec3 v_normal;
in float v_rs;
out vec4 o_color;
vec3 hash_colour(int i) {
  uint h = uint(i) * 2654435761u;
  return vec3(float((h >> 8) & 255u), float((h >> 16) & 255u), float((h >> 24) & 255u)) / 255.0 * 0.8 + 0.2;
}
void main() {
  vec3 t = u_textured == 1 ? texture(u_tex, v_uv).rgb * u_inv_mean : vec3(1.0);
  vec3 c = v_light * t;
  if (u_specular == 1 && v_rs > 0.0) {
    vec3 v = normalize(v_pos - u_eye);
    vec3 n = normalize(v_normal);
    if (dot(n, v) > 0.0) n = -n;  // the side facing the viewer
    c += v_rs * textureLod(u_env, reflect(v, n), u_env_lod).rgb;
  }
  if (u_debug == 1) {
    float y = dot(c, vec3(0.2126, 0.7152, 0.0722));
    float shade = 0.35 + 0.65 * clamp(y, 0.0, 1.0);
    if (u_textured == 1) {
      float wanted = floor(sampler_level(v_uv, u_size.xy, 0.0, u_size.z) + 1.0 / 64.0);
      float cut = u_resident - wanted;
      // green: as wanted (RGBA8), blue-green to blue as the ASTC blocks grow (4, 6, 8 texels);
      // red, brighter the more levels are cut (1, 2, 3+)
      float b = clamp((u_block - 2.0) / 6.0, 0.0, 1.0);
      c = cut <= 0.0 ? mix(vec3(0.1, 0.85, 0.1), vec3(0.1, 0.35, 0.95), b) * shade
                     : vec3(0.45 + 0.55 * clamp((cut - 1.0) / 2.0, 0.0, 1.0), 0.04, 0.04) * (0.5 + 0.5 * shade);
    } else {
      c = vec3(shade * 0.5);
    }
  } else if (u_debug == 2) {
    c = u_textured == 1 ? hash_colour(u_pair + 1) : vec3(0.15);
  } else if (u_debug == 4) {
    float y = dot(v_light, vec3(0.2126, 0.7152, 0.0722));
    float shade = 0.45 + 0.55 * clamp(y, 0.0, 1.0);
    c = u_env_state == 0 ? vec3(shade * 0.4) : u_env_colours[u_env_state - 1] * shade;
  } else if (u_debug == 3) {
    float y = dot(c, vec3(0.2126, 0.7152, 0.0722));
    float shade = 0.45 + 0.55 * clamp(y, 0.0, 1.0);
    if (u_textured == 1) {
      float wanted = floor(sampler_level(v_uv, u_size.xy, 0.0, u_size.z) + 1.0 / 64.0);
      float cut = u_resident - wanted;  // > 0: levels short of what gold samples; < 0: extra
      int k = cut >= 2.0 ? 0 : cut >= 1.0 ? 1 : cut > -1.0 ? 2 : cut > -2.0 ? 3 : 4;
      c = u_accuracy[k] * shade;
    } else {
      c = vec3(shade * 0.4);
    }
  }
  if (u_edges == 1 && min(v_bary.x, v_bary.y) < 0.03) c = mix(c, vec3(0.0), 0.85);
  o_color = vec4(c, 1.0);
}
)";

struct Vertex {
  float pos[3], uv[2], light[3], bary[3], normal[3], rs;
};

glm::vec3 corner_normal(const mesh::InputPolygon& p, const SurfaceShading& sh, glm::vec2 st) {
  const glm::vec3 n = mesh::interpolate_corners(p.vertex_count, sh.normal, st);
  const float len = glm::length(n);
  return len > 1e-6f ? n / len : mesh::polygon_normal(p);
}
}  // namespace

SceneGpu::~SceneGpu() { release(); }

void SceneGpu::release() {
  streamer_.release();
  if (vbo_ && engine_) engine_->gpu().release(GpuKind::Buffer, vbo_);
  if (vbo_) glDeleteBuffers(1, &vbo_);
  if (vao_) glDeleteVertexArrays(1, &vao_);
  if (program_) glDeleteProgram(program_);
  vbo_ = vao_ = program_ = 0;
  if (engine_) engine_->elements().give(elements_taken_);
  elements_taken_ = 0;
  engine_ = nullptr;
}

Error SceneGpu::load(EngineCore& engine, PackReader& pack, uint32_t elements, int criterion,
                     std::string* detail, uint32_t drop_levels, const uint32_t* initial_first,
                     uint32_t format_mask) {
  release();
  engine_ = &engine;
  pack_ = &pack;
  if (!pack.has_radiosity()) {
    if (detail) *detail = "the pack has no radiosity mesh";
    return Error::InvalidArgument;
  }
  const pack::RadiosityHeader& h = pack.radiosity_header();
  const std::vector<mesh::Element> els(pack.radiosity_elements(),
                                       pack.radiosity_elements() + h.element_count);
  const std::vector<mesh::InputPolygon> polys(pack.radiosity_polygons(),
                                              pack.radiosity_polygons() + h.polygon_count);
  const uint32_t crit = criterion >= 0 ? uint32_t(criterion) : (h.criterion == 1 ? 1u : 0u);
  // The element budget is a hard cap on what is loaded.
  uint32_t n = elements ? std::min(elements, h.leaf_count) : h.default_elements;
  n = uint32_t(std::min<uint64_t>(n, engine.elements().remaining()));
  mesh::DisplayedMesh shown;
  const uint32_t default_crit = h.criterion == 1 ? 1u : 0u;
  if (n == h.default_elements && crit == default_crit) {  // cooked with its vertex radiosities
    shown.elements.assign(pack.default_mesh_elements(), pack.default_mesh_elements() + n);
    shown.corner_radiosity.assign(pack.default_mesh_corners(), pack.default_mesh_corners() + size_t(n) * 4);
  } else {
    const std::vector<uint32_t> order(pack.collapse_order(crit),
                                      pack.collapse_order(crit) + h.internal_count);
    shown = mesh::vertex_radiosity(
        els, polys, mesh::displayed_elements(els, order, mesh::collapses_for(h.leaf_count, n)));
  }
  if (Error e = engine.elements().take(shown.elements.size()); e != Error::Ok) return e;
  elements_taken_ = shown.elements.size();
  elements_shown_ = uint32_t(shown.elements.size());
  elements_full_ = h.leaf_count;

  // Vertices sorted by object, then texture: one range per (object, texture).
  const uint32_t nobj = std::max(1u, pack.object_count());
  const uint32_t nt = pack.texture_count();
  std::vector<std::vector<std::vector<Vertex>>> buckets(nobj, std::vector<std::vector<Vertex>>(nt + 1));
  object_boxes_.assign(nobj, Aabb{});
  bounds_ = Aabb{};
  // Each object's material is the one most of its elements show (the scene formats give an
  // object one material; an OBJ group may mix them).
  const SurfaceShading* shading = pack.polygon_shading();
  std::vector<std::vector<std::pair<uint32_t, uint32_t>>> votes(nobj);  // (polygon, elements)
  materials_.assign(nobj, ObjectMaterial{});
  for (size_t i = 0; i < shown.elements.size(); ++i) {
    const mesh::Element& e = els[shown.elements[i]];
    const mesh::InputPolygon& p = polys[e.polygon];
    const uint32_t obj = std::min(p.object, nobj - 1);
    SurfaceShading sh;
    if (shading) {
      sh = shading[e.polygon];
      auto& v = votes[obj];
      auto it = std::find_if(v.begin(), v.end(), [&](const auto& pr) {
        const SurfaceShading& o = shading[pr.first];
        return o.rd == sh.rd && o.rs == sh.rs && o.phong == sh.phong && polys[pr.first].texture == p.texture;
      });
      if (it == v.end())
        v.emplace_back(e.polygon, 1u);
      else
        ++it->second;
    } else {
      for (glm::vec3& corner_n : sh.normal) corner_n = mesh::polygon_normal(p);
    }
    std::vector<Vertex>& g = buckets[obj][p.texture == pack::kNoIndex ? nt : p.texture];
    Vertex corner[4] = {};
    for (uint32_t c = 0; c < p.vertex_count; ++c) {
      const glm::vec3 pos = mesh::polygon_point(p, e.st[c]);
      const glm::vec2 uv = mesh::polygon_uv(p, e.st[c]);
      const glm::vec3 light = h.exposure * shown.corner_radiosity[i * 4 + c];
      const glm::vec3 nrm = corner_normal(p, sh, e.st[c]);
      corner[c] = Vertex{{pos.x, pos.y, pos.z}, {uv.x, uv.y}, {light.x, light.y, light.z}, {0, 0, 0},
                         {nrm.x, nrm.y, nrm.z}, sh.rs};
      object_boxes_[obj].add(pos);
      // A pure emitter (a sun, a sky: it reflects nothing) may lie far outside what the camera
      // walks through; counted in, it would push the near plane through nearby walls.
      if (p.reflectance != glm::vec3(0.0f) || p.emission == glm::vec3(0.0f)) bounds_.add(pos);
    }
    auto tri = [&](int a, int b, int c) {
      Vertex v[3] = {corner[a], corner[b], corner[c]};
      v[0].bary[0] = 1;  // outline only along the element's own edges, not a quad's diagonal
      v[1].bary[1] = 1;
      v[2].bary[2] = 1;
      if (p.vertex_count == 4) v[0].bary[1] = v[2].bary[1] = 1;
      g.insert(g.end(), v, v + 3);
    };
    tri(0, 1, 2);
    if (p.vertex_count == 4) tri(0, 2, 3);
  }
  for (uint32_t o = 0; o < nobj; ++o) {
    const auto& v = votes[o];
    auto best = std::max_element(v.begin(), v.end(),
                                 [](const auto& a, const auto& b) { return a.second < b.second; });
    if (best == v.end()) continue;
    const SurfaceShading& sh = shading[best->first];
    materials_[o] = ObjectMaterial{sh.rd, sh.rs, sh.phong, polys[best->first].texture};
  }
  env_cube_.assign(nobj, 0);
  env_lod_.assign(nobj, 0.0f);
  std::vector<Vertex> all;
  object_ranges_.assign(nobj, {});
  pairs_.clear();
  for (uint32_t o = 0; o < nobj; ++o)
    for (uint32_t t = 0; t <= nt; ++t) {
      const std::vector<Vertex>& g = buckets[o][t];
      if (g.empty()) continue;
      const bool textured = t != nt;
      object_ranges_[o].push_back(Range{textured ? t : pack::kNoIndex,
                                        textured ? uint32_t(pairs_.size()) : pack::kNoIndex,
                                        uint32_t(all.size()), uint32_t(g.size())});
      if (textured) pairs_.push_back(DrawPair{t, o});
      all.insert(all.end(), g.begin(), g.end());
    }
  for (Aabb& b : object_boxes_)
    if (b.empty()) b.add(glm::vec3(0.0f));
  bvh_nodes_.resize(ObjectBvh::node_capacity(nobj));
  bvh_order_.resize(nobj);
  visible_.resize(nobj);
  bvh_.build(object_boxes_.data(), nobj, bvh_nodes_.data(), bvh_order_.data());

  // Textures used by the mesh, resident from their first level down, under the pool budget.
  used_.assign(nt, 0);
  inv_mean_.assign(nt, glm::vec3(1.0f));
  tex_size_.assign(nt, glm::vec3(1.0f, 1.0f, 0.0f));
  std::vector<uint32_t> first(nt, drop_levels);
  const uint32_t context_mask = texture_format_mask();
  format_mask_ = format_mask & context_mask;
  for (uint32_t t = 0; t < nt; ++t) {
    for (uint32_t o = 0; o < nobj && !used_[t]; ++o) used_[t] = !buckets[o][t].empty();
    if (initial_first) first[t] = initial_first[t];
    if (used_[t]) {  // the best format allowed: the first stored one the mask lets through
      const pack::TextureRecord& tr = pack.texture(t);
      uint32_t f = 0;
      while (f < tr.format_count && !(tr.formats[f] < 32 && ((format_mask_ >> tr.formats[f]) & 1u))) ++f;
      if (f == tr.format_count) {
        if (detail) {
          std::string have;
          for (uint32_t k = 0; k < tr.format_count; ++k)
            have += std::string(k ? ", " : "") + pack::format_info(tr.formats[k])->name;
          *detail = std::string("texture '") + tr.name + "' is stored only as " + have +
                    ((context_mask >> pack::kFormatAstc4x4Srgb) & 1u
                         ? ", which this run does not allow (--texture-formats)"
                         : ", and this context cannot sample ASTC (no GL_KHR_texture_compression_astc_ldr)");
        }
        return Error::FormatUnsupported;
      }
      first[t] = approx(f, std::min(first[t], 0xffffu));
    }
    const pack::TextureRecord& tr = pack.texture(t);
    tex_size_[t] =
        glm::vec3(float(tr.width), float(tr.height), float(pack::mip_level_count(tr.width, tr.height) - 1));
    const float* m = pack.level(t, 0).mean_linear;
    inv_mean_[t] =
        glm::vec3(1.0f / std::max(m[0], 1e-3f), 1.0f / std::max(m[1], 1e-3f), 1.0f / std::max(m[2], 1e-3f));
  }
  if (Error e = streamer_.init(engine, pack, used_.data(), first.data()); e != Error::Ok) {
    if (detail && e == Error::TexturePoolFull) {
      uint64_t need = 0;
      for (uint32_t t = 0; t < nt; ++t)
        if (used_[t])
          need += pack.subpyramid_bytes(t, approx_format(first[t]),
                                        std::min(approx_level(first[t]), pack.texture(t).level_count - 1));
      *detail = "the textures need " + std::to_string(need) + " B at their first levels, the pool holds " +
                std::to_string(engine.texture_pool().limit()) + " B";
    }
    if (detail && e == Error::GpuMemoryFull)
      *detail = "the texture streamer's pixel-unpack buffers do not fit the buffers GPU budget";
    if (detail && e == Error::StagingTooSmall)
      *detail = "the staging ring (staging_bytes) is smaller than the pack's largest level";
    return e;
  }

  std::string log;
  const std::string fragment = std::string(kFragmentHead) + kSamplerLevelGlsl + kFragmentBody;
  program_ = platform::build_program(kVertex, fragment.c_str(), &log);
  if (!program_) {
    if (detail) *detail = log;
    return Error::GlError;
  }
  u_mvp_ = glGetUniformLocation(program_, "u_mvp");
  u_tex_ = glGetUniformLocation(program_, "u_tex");
  u_inv_mean_ = glGetUniformLocation(program_, "u_inv_mean");
  u_textured_ = glGetUniformLocation(program_, "u_textured");
  u_edges_ = glGetUniformLocation(program_, "u_edges");
  u_debug_ = glGetUniformLocation(program_, "u_debug");
  u_accuracy_ = glGetUniformLocation(program_, "u_accuracy");
  u_env_state_ = glGetUniformLocation(program_, "u_env_state");
  u_env_colours_ = glGetUniformLocation(program_, "u_env_colours");
  u_size_ = glGetUniformLocation(program_, "u_size");
  u_resident_ = glGetUniformLocation(program_, "u_resident");
  u_block_ = glGetUniformLocation(program_, "u_block");
  u_pair_ = glGetUniformLocation(program_, "u_pair");
  u_env_ = glGetUniformLocation(program_, "u_env");
  u_env_lod_ = glGetUniformLocation(program_, "u_env_lod");
  u_specular_ = glGetUniformLocation(program_, "u_specular");
  u_eye_ = glGetUniformLocation(program_, "u_eye");
  GL_CHECK(glGenVertexArrays(1, &vao_));
  GL_CHECK(glBindVertexArray(vao_));
  GL_CHECK(glGenBuffers(1, &vbo_));
  GL_CHECK(glBindBuffer(GL_ARRAY_BUFFER, vbo_));
  // The vertex buffer is sized from the engine description (2 triangles per element at the
  // element budget), allocated once; the mesh is uploaded into it.
  static_assert(6 * sizeof(Vertex) == EngineLimits::kVertexBytesPerElement, "the buffers budget's default");
  const uint64_t capacity = uint64_t(engine.elements().limit()) * 6;
  if (all.size() > capacity) return Error::ElementBudgetExceeded;
  if (Error e = engine.gpu().charge(GpuKind::Buffer, vbo_, GpuBudget::Buffers, capacity * sizeof(Vertex));
      e != Error::Ok) {
    if (detail)
      *detail = "the vertex buffer for " + std::to_string(engine.elements().limit()) +
                " elements does not fit the buffers GPU budget";
    return e;
  }
  GL_CHECK(glBufferData(GL_ARRAY_BUFFER, GLsizeiptr(capacity * sizeof(Vertex)), nullptr, GL_STATIC_DRAW));
  GL_CHECK(glBufferSubData(GL_ARRAY_BUFFER, 0, GLsizeiptr(all.size() * sizeof(Vertex)), all.data()));
  vertex_buffer_bytes_ = capacity * sizeof(Vertex);
  for (GLuint a = 0; a < 6; ++a) GL_CHECK(glEnableVertexAttribArray(a));
  GL_CHECK(glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, sizeof(Vertex),
                                 reinterpret_cast<void*>(offsetof(Vertex, pos))));
  GL_CHECK(glVertexAttribPointer(1, 2, GL_FLOAT, GL_FALSE, sizeof(Vertex),
                                 reinterpret_cast<void*>(offsetof(Vertex, uv))));
  GL_CHECK(glVertexAttribPointer(2, 3, GL_FLOAT, GL_FALSE, sizeof(Vertex),
                                 reinterpret_cast<void*>(offsetof(Vertex, light))));
  GL_CHECK(glVertexAttribPointer(3, 3, GL_FLOAT, GL_FALSE, sizeof(Vertex),
                                 reinterpret_cast<void*>(offsetof(Vertex, bary))));
  GL_CHECK(glVertexAttribPointer(4, 3, GL_FLOAT, GL_FALSE, sizeof(Vertex),
                                 reinterpret_cast<void*>(offsetof(Vertex, normal))));
  GL_CHECK(glVertexAttribPointer(5, 1, GL_FLOAT, GL_FALSE, sizeof(Vertex),
                                 reinterpret_cast<void*>(offsetof(Vertex, rs))));
  if (!platform::gl_check_error("SceneGpu::load", __FILE__, __LINE__)) return Error::GlError;
  return Error::Ok;
}

uint32_t SceneGpu::visible_objects(const glm::mat4& vp, bool culling) {
  const uint32_t nobj = uint32_t(object_ranges_.size());
  if (culling) return bvh_.query(Frustum::from_matrix(vp), visible_.data());
  for (uint32_t o = 0; o < nobj; ++o) visible_[o] = o;
  return nobj;
}

void SceneGpu::set_fallback_envmap(GLuint cube, uint32_t face_size) {
  fallback_cube_ = cube;
  fallback_size_ = face_size;
}

void SceneGpu::set_object_envmap(uint32_t o, GLuint cube, float lod) {
  if (o >= env_cube_.size()) return;
  env_cube_[o] = cube;
  env_lod_[o] = lod;
}

SceneStats SceneGpu::draw(const glm::mat4& vp, bool culling, bool edges, DebugView debug,
                          uint32_t skip_object, bool specular) {
  SceneStats st;
  GL_CHECK(glEnable(GL_DEPTH_TEST));
  GL_CHECK(glClearColor(0, 0, 0, 1));
  GL_CHECK(glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT));
  GL_CHECK(glUseProgram(program_));
  GL_CHECK(glUniformMatrix4fv(u_mvp_, 1, GL_FALSE, glm::value_ptr(vp)));
  GL_CHECK(glUniform1i(u_tex_, 0));
  GL_CHECK(glUniform1i(u_edges_, edges ? 1 : 0));
  const bool mip = debug == DebugView::Mip;
  GL_CHECK(glUniform1i(u_debug_, mip                            ? 1
                                 : debug == DebugView::Ids      ? 2
                                 : debug == DebugView::Accuracy ? 3
                                 : debug == DebugView::EnvMaps  ? 4
                                                                : 0));
  if (debug == DebugView::EnvMaps) GL_CHECK(glUniform3fv(u_env_colours_, 3, &kEnvMapViewColours[0][0]));
  if (debug == DebugView::Accuracy) GL_CHECK(glUniform3fv(u_accuracy_, 5, &kAccuracyViewColours[0][0]));
  GL_CHECK(glUniform1i(u_env_, 2));
  // The eye: the point the perspective maps to w = 0 at the centre, (VP)⁻¹·(0, 0, 1, 0).
  const glm::vec4 eye = glm::inverse(vp) * glm::vec4(0, 0, 1, 0);
  const glm::vec3 eye3 = std::fabs(eye.w) > 1e-12f ? glm::vec3(eye) / eye.w : glm::vec3(0.0f);
  GL_CHECK(glUniform3fv(u_eye_, 1, glm::value_ptr(eye3)));
  GL_CHECK(glActiveTexture(GL_TEXTURE2));
  uint32_t last_object = pack::kNoIndex;
  const uint32_t count = for_each_range(vp, culling, [&](uint32_t object, const Range& r) {
    if (object == skip_object) return;
    if (object != last_object) {
      last_object = object;
      const GLuint own = env_cube_[object];
      const GLuint cube = own ? own : fallback_cube_;
      const bool on = specular && cube && materials_[object].rs > 0.0f;
      GL_CHECK(glUniform1i(u_specular_, on ? 1 : 0));
      if (debug == DebugView::EnvMaps)
        GL_CHECK(glUniform1i(u_env_state_, materials_[object].rs <= 0.0f ? 0
                                           : own                         ? 1
                                           : fallback_cube_              ? 2
                                                                         : 3));
      if (on) {
        GL_CHECK(glActiveTexture(GL_TEXTURE2));
        GL_CHECK(glBindTexture(GL_TEXTURE_CUBE_MAP, cube));
        GL_CHECK(glUniform1f(u_env_lod_, own ? env_lod_[object] : fallback_lod(object)));
      }
    }
    const bool textured = r.texture != pack::kNoIndex;
    GL_CHECK(glUniform1i(u_textured_, textured ? 1 : 0));
    if (textured) {
      GL_CHECK(glActiveTexture(GL_TEXTURE0));
      GL_CHECK(glBindTexture(GL_TEXTURE_2D, streamer_.texture(r.texture)));
      GL_CHECK(glUniform3fv(u_inv_mean_, 1, glm::value_ptr(inv_mean_[r.texture])));
      GL_CHECK(glUniform1i(u_pair_, GLint(r.pair)));
      if (mip || debug == DebugView::Accuracy) {
        GL_CHECK(glUniform3fv(u_size_, 1, glm::value_ptr(tex_size_[r.texture])));
        GL_CHECK(glUniform1f(u_resident_, float(streamer_.resident_first(r.texture))));
        const uint32_t code = pack_->texture(r.texture).formats[streamer_.resident_format(r.texture)];
        GL_CHECK(glUniform1f(u_block_, float(pack::format_info(code)->block_width)));
      }
    }
    GL_CHECK(glDrawArrays(GL_TRIANGLES, GLint(r.first), GLsizei(r.count)));
    st.triangles += r.count / 3;
  });
  GL_CHECK(glActiveTexture(GL_TEXTURE0));
  st.objects_drawn = count;
  st.objects_culled = uint32_t(object_ranges_.size()) - count;
  return st;
}

float SceneGpu::fallback_lod(uint32_t o) const { return envmap_lod(materials_[o].phong, fallback_size_); }

float envmap_lod(float phong, uint32_t face_size) {
  if (face_size == 0) return 0.0f;
  const uint32_t need = envmap::face_size_for_lobe(phong, 1, face_size);
  return std::log2(float(face_size) / float(need));
}

CameraPose framing_pose(const Aabb& b, float aspect, float fovy) {
  const glm::vec3 centre = 0.5f * (b.lo + b.hi), ext = b.hi - b.lo;
  const float dist = 0.5f * std::max(ext.y, ext.x / aspect) / std::tan(fovy * 0.5f) + 0.5f * ext.z;
  CameraPose p;
  p.position = centre + glm::vec3(0, 0, dist * 1.02f);
  p.look_at = centre;
  return p;
}

glm::mat4 framing_view_projection(const Aabb& b, float aspect) {
  const float fov = glm::radians(40.0f);
  const CameraPose p = framing_pose(b, aspect, fov);
  const float dist = glm::length(p.position - p.look_at);
  return glm::perspective(fov, aspect, 0.05f * dist / 1.02f, 4.0f * dist / 1.02f) * p.view();
}

namespace {
constexpr float kPathFovDeg = 60.0f;
// A path pose's projection with vertical field of view `fovy` (radians), clip planes from the
// scene size.
glm::mat4 pose_projection(const CameraPose& pose, const Aabb& b, float aspect, float fovy) {
  const float size = std::max(glm::length(b.hi - b.lo), 1e-3f);
  return glm::perspective(fovy, aspect, 0.001f * size, 2.0f * size) * pose.view();
}
}  // namespace

glm::mat4 path_view_projection(const CameraPose& pose, const Aabb& b, float aspect) {
  return pose_projection(pose, b, aspect, glm::radians(kPathFovDeg));
}

glm::mat4 prediction_view_projection(const CameraPose& pose, float fov_scale, const Aabb& b, float aspect) {
  if (!(fov_scale > 1.0f)) return path_view_projection(pose, b, aspect);
  return pose_projection(pose, b, aspect,
                         2.0f * std::atan(fov_scale * std::tan(glm::radians(kPathFovDeg) * 0.5f)));
}

CameraPose PredictionCamera::predict(const CameraPose& pose, const Aabb& b) {
  CameraPose out = pose;
  const float size = std::max(glm::length(b.hi - b.lo), 1e-3f);
  if (have_last_ && options_.frames_ahead > 0.0f) {
    const glm::vec3 step = pose.position - last_.position;
    const glm::vec3 d0 = last_.look_at - last_.position, d1 = pose.look_at - pose.position;
    const float l0 = glm::length(d0), l1 = glm::length(d1);
    if (glm::length(step) <= options_.max_step * size && l0 > 0 && l1 > 0) {
      out.position = pose.position + step * options_.frames_ahead;
      // The view direction turns on as it turned (small angles: the unit vectors' difference).
      glm::vec3 dir = d1 / l1 + (d1 / l1 - d0 / l0) * options_.frames_ahead;
      const float ld = glm::length(dir);
      dir = ld > 1e-6f ? dir / ld : d1 / l1;
      out.look_at = out.position + dir * l1;
    }
  }
  last_ = pose;
  have_last_ = true;
  return out;
}

glm::mat4 PredictionCamera::view_projection(const CameraPose& pose, const Aabb& b, float aspect) {
  return prediction_view_projection(predict(pose, b), options_.fov_scale, b, aspect);
}

}  // namespace triage::gpu
