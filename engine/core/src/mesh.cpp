#include "triage/mesh.h"

#include <algorithm>
#include <cmath>
#include <unordered_map>

namespace triage::mesh {

using glm::vec2;
using glm::vec3;

vec3 polygon_point(const InputPolygon& poly, vec2 st) {
  return interpolate_corners(poly.vertex_count, poly.p, st);
}

vec2 polygon_uv(const InputPolygon& poly, vec2 st) {
  return interpolate_corners(poly.vertex_count, poly.uv, st);
}

void element_uv_bounds(const InputPolygon& poly, const Element& e, vec2* lo, vec2* hi) {
  *lo = vec2(1e30f);
  *hi = vec2(-1e30f);
  for (uint32_t k = 0; k < poly.vertex_count; ++k) {
    const vec2 uv = polygon_uv(poly, e.st[k]);
    *lo = glm::min(*lo, uv);
    *hi = glm::max(*hi, uv);
  }
}

vec3 polygon_normal(const InputPolygon& poly) {
  // Newell's method: robust for slightly non-planar quads (the real Cornell box has some).
  vec3 n(0.0f);
  for (uint32_t i = 0; i < poly.vertex_count; ++i) {
    const vec3& a = poly.p[i];
    const vec3& b = poly.p[(i + 1) % poly.vertex_count];
    n.x += (a.y - b.y) * (a.z + b.z);
    n.y += (a.z - b.z) * (a.x + b.x);
    n.z += (a.x - b.x) * (a.y + b.y);
  }
  const float len = glm::length(n);
  return len > 0 ? n / len : vec3(0, 0, 1);
}

namespace {
float tri_area(const vec3& a, const vec3& b, const vec3& c) {
  return 0.5f * glm::length(glm::cross(b - a, c - a));
}
}  // namespace

float polygon_area(const InputPolygon& poly) {
  if (poly.vertex_count == 3) return tri_area(poly.p[0], poly.p[1], poly.p[2]);
  return tri_area(poly.p[0], poly.p[1], poly.p[2]) + tri_area(poly.p[0], poly.p[2], poly.p[3]);
}

size_t leaf_count(const std::vector<Element>& els) {
  return size_t(std::count_if(els.begin(), els.end(), [](const Element& e) { return e.leaf(); }));
}

size_t collapses_for(size_t leaves, size_t target) {
  if (target >= leaves) return 0;
  return (leaves - target + 2) / 3;
}

std::vector<uint32_t> displayed_elements(const std::vector<Element>& els, const std::vector<uint32_t>& order,
                                         size_t collapses) {
  std::vector<uint8_t> collapsed(els.size(), 0);
  for (size_t k = 0; k < std::min(collapses, order.size()); ++k) collapsed[order[k]] = 1;
  std::vector<uint32_t> out;
  // Roots first, then children in creation order: parents precede children, so "hidden"
  // propagates in one forward pass.
  std::vector<uint8_t> hidden(els.size(), 0);
  for (uint32_t i = 0; i < els.size(); ++i) {
    const Element& e = els[i];
    if (e.parent != kNone && (hidden[e.parent] || collapsed[e.parent])) hidden[i] = 1;
    if (hidden[i]) continue;
    if (e.leaf() || collapsed[i]) out.push_back(i);
  }
  return out;
}

namespace {
// Corners are dyadic in parametric space: exact integers on a 2^kGrid lattice.
constexpr int kGrid = 24;
struct Key {
  uint32_t polygon;
  int32_t s, t;
  bool operator==(const Key& o) const { return polygon == o.polygon && s == o.s && t == o.t; }
};
struct KeyHash {
  size_t operator()(const Key& k) const {
    uint64_t h =
        uint64_t(k.polygon) * 0x9E3779B97F4A7C15ull ^ (uint64_t(uint32_t(k.s)) << 32 | uint32_t(k.t));
    h ^= h >> 29;
    h *= 0xBF58476D1CE4E5B9ull;
    return size_t(h ^ (h >> 32));
  }
};
Key key_of(uint32_t polygon, glm::vec2 st) {
  const double scale = double(1 << kGrid);
  return Key{polygon, int32_t(std::lround(double(st.x) * scale)), int32_t(std::lround(double(st.y) * scale))};
}
struct Accum {
  glm::vec3 sum{0.0f};
  float weight = 0;
  glm::vec3 value{0.0f};
};
}  // namespace

DisplayedMesh vertex_radiosity(const std::vector<Element>& els, const std::vector<InputPolygon>& polys,
                               const std::vector<uint32_t>& displayed) {
  std::unordered_map<Key, Accum, KeyHash> verts;
  verts.reserve(displayed.size() * 3);
  for (uint32_t i : displayed) {
    const Element& e = els[i];
    const uint32_t nc = polys[e.polygon].vertex_count;
    for (uint32_t k = 0; k < nc; ++k) {
      Accum& a = verts[key_of(e.polygon, e.st[k])];
      a.sum += e.area * e.radiosity;
      a.weight += e.area;
    }
  }
  for (auto& [k, a] : verts) a.value = a.weight > 0 ? a.sum / a.weight : glm::vec3(0.0f);

  // T-vertices, coarse to fine.
  std::vector<uint32_t> by_depth = displayed;
  std::stable_sort(by_depth.begin(), by_depth.end(),
                   [&](uint32_t a, uint32_t b) { return els[a].depth < els[b].depth; });
  uint32_t max_depth = 0;
  for (uint32_t i : displayed) max_depth = std::max(max_depth, els[i].depth);
  for (uint32_t i : by_depth) {
    const Element& e = els[i];
    const uint32_t nc = polys[e.polygon].vertex_count;
    const uint32_t steps = 1u << std::min<uint32_t>(max_depth - e.depth, 20);
    if (steps < 2) continue;
    for (uint32_t k = 0; k < nc; ++k) {
      const glm::vec2 p = e.st[k], q = e.st[(k + 1) % nc];
      const glm::vec3 vp = verts[key_of(e.polygon, p)].value, vq = verts[key_of(e.polygon, q)].value;
      for (uint32_t j = 1; j < steps; ++j) {
        const float t = float(j) / float(steps);
        auto it = verts.find(key_of(e.polygon, p + t * (q - p)));
        if (it != verts.end()) it->second.value = vp + t * (vq - vp);
      }
    }
  }
  DisplayedMesh out;
  out.elements = displayed;
  out.corner_radiosity.resize(displayed.size() * 4, glm::vec3(0.0f));
  for (size_t n = 0; n < displayed.size(); ++n) {
    const Element& e = els[displayed[n]];
    for (uint32_t k = 0; k < polys[e.polygon].vertex_count; ++k)
      out.corner_radiosity[n * 4 + k] = verts[key_of(e.polygon, e.st[k])].value;
  }
  return out;
}

}  // namespace triage::mesh
