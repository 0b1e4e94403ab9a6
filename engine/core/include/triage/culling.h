// Hierarchical frustum culling: a BVH over object bounding boxes (median split on the
// longest axis), tested against the six planes of the view frustum. Built once at load into
// caller-provided storage; a query writes the visible object indices and makes no
// allocation.
#pragma once

#include <cstdint>

#include <glm/glm.hpp>

namespace triage {

struct Aabb {
  glm::vec3 lo{1e30f}, hi{-1e30f};
  void add(const glm::vec3& p) {
    lo = glm::min(lo, p);
    hi = glm::max(hi, p);
  }
  void add(const Aabb& b) {
    lo = glm::min(lo, b.lo);
    hi = glm::max(hi, b.hi);
  }
  bool empty() const { return lo.x > hi.x; }
};

// Planes (a, b, c, d) with inside where a x + b y + c z + d >= 0, from a clip matrix
// (Gribb & Hartmann).
struct Frustum {
  glm::vec4 planes[6];
  static Frustum from_matrix(const glm::mat4& view_projection);
  bool intersects(const Aabb& box) const;  // conservative: true may still be outside
};

struct BvhNode {
  Aabb box;
  uint32_t first = 0;  // leaf: first index into the object order; inner: the left child
  uint32_t count = 0;  // leaf: number of objects (1 or 2); inner: 0
  uint32_t right = 0;  // inner: the right child
};

class ObjectBvh {
 public:
  // Nodes needed for `objects` boxes: at most 2 n - 1.
  static uint32_t node_capacity(uint32_t objects) { return objects ? 2 * objects - 1 : 1; }
  // `nodes` holds node_capacity(n), `order` n entries; `boxes`, `nodes` and `order` are owned
  // by the caller and must outlive the BVH.
  void build(const Aabb* boxes, uint32_t n, BvhNode* nodes, uint32_t* order);
  // Writes visible object indices to `out` (capacity n); returns how many. `tested` (optional)
  // receives the number of nodes visited.
  uint32_t query(const Frustum& f, uint32_t* out, uint32_t* tested = nullptr) const;
  uint32_t object_count() const { return n_; }

 private:
  uint32_t build_node(const Aabb* boxes, uint32_t first, uint32_t count);
  const Aabb* boxes_ = nullptr;
  BvhNode* nodes_ = nullptr;
  uint32_t* order_ = nullptr;
  uint32_t n_ = 0, used_ = 0;
};

}  // namespace triage
