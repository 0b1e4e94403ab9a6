#include "triage/culling.h"

#include <algorithm>

#include "triage/assert.h"

namespace triage {

Frustum Frustum::from_matrix(const glm::mat4& m) {
  // glm is column-major: row i of the matrix is (m[0][i], m[1][i], m[2][i], m[3][i]).
  auto row = [&](int i) { return glm::vec4(m[0][i], m[1][i], m[2][i], m[3][i]); };
  Frustum f;
  f.planes[0] = row(3) + row(0);  // left
  f.planes[1] = row(3) - row(0);  // right
  f.planes[2] = row(3) + row(1);  // bottom
  f.planes[3] = row(3) - row(1);  // top
  f.planes[4] = row(3) + row(2);  // near
  f.planes[5] = row(3) - row(2);  // far
  for (glm::vec4& p : f.planes) p /= glm::length(glm::vec3(p));
  return f;
}

bool Frustum::intersects(const Aabb& b) const {
  for (const glm::vec4& p : planes) {
    // The box corner furthest along the plane normal.
    const glm::vec3 v(p.x >= 0 ? b.hi.x : b.lo.x, p.y >= 0 ? b.hi.y : b.lo.y, p.z >= 0 ? b.hi.z : b.lo.z);
    if (p.x * v.x + p.y * v.y + p.z * v.z + p.w < 0) return false;
  }
  return true;
}

void ObjectBvh::build(const Aabb* boxes, uint32_t n, BvhNode* nodes, uint32_t* order) {
  boxes_ = boxes;
  nodes_ = nodes;
  order_ = order;
  n_ = n;
  used_ = 0;
  for (uint32_t i = 0; i < n; ++i) order_[i] = i;
  if (n) build_node(boxes, 0, n);
}

uint32_t ObjectBvh::build_node(const Aabb* boxes, uint32_t first, uint32_t count) {
  const uint32_t idx = used_++;
  TRIAGE_ASSERT(idx < node_capacity(n_), "BVH node storage exhausted");
  BvhNode& node = nodes_[idx];
  node = BvhNode{};
  Aabb centres;
  for (uint32_t i = first; i < first + count; ++i) {
    node.box.add(boxes[order_[i]]);
    centres.add(0.5f * (boxes[order_[i]].lo + boxes[order_[i]].hi));
  }
  if (count <= 2) {
    node.first = first;
    node.count = count;
    return idx;
  }
  const glm::vec3 ext = centres.hi - centres.lo;
  const int axis = ext.x >= ext.y && ext.x >= ext.z ? 0 : (ext.y >= ext.z ? 1 : 2);
  const uint32_t mid = first + count / 2;
  std::nth_element(order_ + first, order_ + mid, order_ + first + count, [&](uint32_t a, uint32_t b) {
    return boxes[a].lo[axis] + boxes[a].hi[axis] < boxes[b].lo[axis] + boxes[b].hi[axis];
  });
  const uint32_t l = build_node(boxes, first, mid - first);
  const uint32_t r = build_node(boxes, mid, first + count - mid);
  nodes_[idx].first = l;
  nodes_[idx].right = r;
  nodes_[idx].count = 0;
  return idx;
}

uint32_t ObjectBvh::query(const Frustum& f, uint32_t* out, uint32_t* tested) const {
  if (n_ == 0) return 0;
  uint32_t stack[64];
  uint32_t sp = 0, visible = 0, visits = 0;
  stack[sp++] = 0;
  while (sp) {
    const BvhNode& node = nodes_[stack[--sp]];
    ++visits;
    if (!f.intersects(node.box)) continue;
    if (node.count) {
      // A leaf holds one or two objects: each is tested on its own box.
      for (uint32_t i = node.first; i < node.first + node.count; ++i)
        if (node.count == 1 || f.intersects(boxes_[order_[i]])) out[visible++] = order_[i];
    } else {
      TRIAGE_ASSERT(sp + 2 <= 64, "BVH deeper than the query stack");
      stack[sp++] = node.first;
      stack[sp++] = node.right;
    }
  }
  if (tested) *tested = visits;
  return visible;
}

}  // namespace triage
