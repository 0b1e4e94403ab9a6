// The radiosity mesh the engine displays (paper §4.3, §5.4; METHOD.md §5): the scene's input
// polygons, each with a quadtree of elements carrying radiosity, as the content tool's
// solver (triage/content/radiosity.h) makes it and the pack stores it; and the load-time
// element choice: the elements shown after the first k collapses of a simplification order,
// with the vertex radiosities Gouraud shading interpolates. Load-time code: it may use the
// heap (PackReader's own copy lives in its arena); the frame loop draws what it made.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include <glm/glm.hpp>

namespace triage::mesh {

inline constexpr uint32_t kNone = 0xFFFFFFFFu;

struct InputPolygon {
  uint32_t vertex_count = 4;  // 3 or 4, counter-clockwise seen from the lit side
  glm::vec3 p[4]{};
  glm::vec2 uv[4]{};            // texture coordinates (for the perceptual criterion)
  glm::vec3 reflectance{0.5f};  // diffuse, RGB: texture mean × material colour
  glm::vec3 emission{0.0f};     // radiosity emitted, RGB
  uint32_t object = 0;
  uint32_t texture = kNone;  // index into the pack's textures, or kNone
  // False for a polygon that casts no shadow: a sky stretched over an opening must let the
  // sun's light through. (A solver input only; the pack does not store it.)
  bool occludes = true;
};

// One node of a polygon's quadtree. Its corners are stored in the polygon's parametric
// space (s, t): quads map bilinearly, P = (1-s)(1-t)p0 + s(1-t)p1 + st p2 + (1-s)t p3;
// triangles affinely, P = p0 + s(p1-p0) + t(p2-p0). Children are 4 consecutive elements.
struct Element {
  uint32_t polygon = 0;
  uint32_t parent = kNone;
  uint32_t first_child = kNone;  // kNone for a leaf
  uint32_t depth = 0;
  glm::vec2 st[4]{};  // parametric corners (3 used for triangles)
  glm::vec3 centre{0.0f};
  float area = 0.0f;
  glm::vec3 radiosity{0.0f};  // B, RGB
  bool leaf() const { return first_child == kNone; }
};

// A per-corner value at parametric point (s, t) of a polygon with `vertex_count` corners:
// barycentric over corners 0, 1, 2 for a triangle, bilinear over 0..3 for a quad. Positions,
// texture coordinates and shading normals are all interpolated this way.
template <class T>
T interpolate_corners(uint32_t vertex_count, const T* v, glm::vec2 st) {
  if (vertex_count == 3) return v[0] + st.x * (v[1] - v[0]) + st.y * (v[2] - v[0]);
  const float s = st.x, t = st.y;
  return (1 - s) * (1 - t) * v[0] + s * (1 - t) * v[1] + s * t * v[2] + (1 - s) * t * v[3];
}
// World position of parametric point (s, t) on a polygon.
glm::vec3 polygon_point(const InputPolygon& poly, glm::vec2 st);
glm::vec3 polygon_normal(const InputPolygon& poly);
// Texture coordinates at parametric point (s, t), interpolated like positions.
glm::vec2 polygon_uv(const InputPolygon& poly, glm::vec2 st);
// The texture-space bounding box of an element's corners.
void element_uv_bounds(const InputPolygon& poly, const Element& e, glm::vec2* lo, glm::vec2* hi);
float polygon_area(const InputPolygon& poly);

// Leaf radiosity luminance helper (Rec. 709 Y).
inline float luma(const glm::vec3& c) { return 0.2126f * c.r + 0.7152f * c.g + 0.0722f * c.b; }

// Leaves of the hierarchy: the elements shown with no collapse.
size_t leaf_count(const std::vector<Element>& elements);
// How many nodes of the order to collapse for at most `target` elements: each collapse
// removes 3 (4 children become 1), so the result is the largest count <= target reachable,
// `leaves - 3k`, which is `target` itself whenever (leaves - target) is a multiple of 3.
size_t collapses_for(size_t leaves, size_t target);

// The displayed elements after collapsing the first `collapses` nodes of `order`: a node is
// shown when it is not collapsed away and none of its ancestors is collapsed. Sorted by index.
std::vector<uint32_t> displayed_elements(const std::vector<Element>& elements,
                                         const std::vector<uint32_t>& order, size_t collapses);

// Per displayed element, the radiosity at each corner (3 or 4): the area-weighted mean of the
// displayed elements sharing that corner, then at T-vertices (a corner lying inside a
// coarser neighbour's edge) replaced by the interpolation along that edge, so Gouraud
// shading shows no crack where a coarse element meets finer ones. Coarse to fine, so a
// T-vertex of a T-vertex is consistent too.
struct DisplayedMesh {
  std::vector<uint32_t> elements;           // displayed element indices
  std::vector<glm::vec3> corner_radiosity;  // 4 per displayed element (the 4th unused for triangles)
};
DisplayedMesh vertex_radiosity(const std::vector<Element>& elements,
                               const std::vector<InputPolygon>& polygons,
                               const std::vector<uint32_t>& displayed);

}  // namespace triage::mesh
