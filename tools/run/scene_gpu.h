// A pack's radiosity mesh on the GPU: the displayed elements at N (capped by the element
// budget), one vertex buffer sorted by object then texture, every texture streamed fully
// resident (the gold standard's residency; the texture manager will choose sub-pyramids),
// and per-object bounding boxes in a BVH for frustum culling. C = exposure · B · T / mean(T):
// the Gouraud-interpolated radiosity carries the texture's mean, the texture its detail.
#pragma once

#include <GLES3/gl3.h>

#include <cstdint>
#include <string>
#include <vector>

#include "triage/camera_path.h"
#include "triage/culling.h"
#include "triage/engine_core.h"
#include "triage/error.h"
#include "triage/pack_reader.h"

namespace triage::run {

struct SceneStats {
  uint32_t triangles = 0;
  uint32_t objects_drawn = 0;
  uint32_t objects_culled = 0;
};

class SceneGpu {
 public:
  ~SceneGpu();
  // elements 0 = the pack's default count; criterion -1 = the pack's. Every texture starts
  // with levels drop_levels..L resident (0: the gold standard, every level).
  Error load(EngineCore& engine, PackReader& pack, uint32_t elements, int criterion, std::string* detail,
             uint32_t drop_levels = 0);
  // Makes levels first_level..L of texture t the resident sub-pyramid: new immutable storage
  // of exactly those levels is allocated and streamed from the pack (read, decompress,
  // upload), then the old storage is deleted; the texture pool is charged the new size and
  // given back the old. TexturePoolFull leaves the old sub-pyramid in place.
  Error set_resident(PackReader& pack, uint32_t t, uint32_t first_level);
  uint32_t resident_first_level(uint32_t t) const { return resident_first_[t]; }
  void release();

  // Draws into the bound framebuffer (clears it). With culling, objects whose box is outside
  // the frustum are skipped (hierarchically).
  SceneStats draw(const glm::mat4& view_projection, bool culling, bool edges);

  // Bounds of the whole scene, for framing and clip planes.
  const Aabb& bounds() const { return bounds_; }
  uint32_t elements_shown() const { return elements_shown_; }
  uint32_t elements_full() const { return elements_full_; }
  uint32_t object_count() const { return uint32_t(object_ranges_.size()); }
  uint64_t vertex_buffer_bytes() const { return vertex_buffer_bytes_; }

 private:
  struct Range {
    uint32_t texture;  // index, or kNoIndex
    uint32_t first, count;
  };
  EngineCore* engine_ = nullptr;
  GLuint program_ = 0, vao_ = 0, vbo_ = 0;
  std::vector<GLuint> textures_;
  std::vector<uint32_t> resident_first_;
  std::vector<uint64_t> resident_bytes_;
  std::vector<glm::vec3> inv_mean_;
  std::vector<std::vector<Range>> object_ranges_;  // per object
  std::vector<Aabb> object_boxes_;
  std::vector<BvhNode> bvh_nodes_;
  std::vector<uint32_t> bvh_order_, visible_;
  ObjectBvh bvh_;
  Aabb bounds_;
  uint64_t pool_taken_ = 0, elements_taken_ = 0, vertex_buffer_bytes_ = 0;
  uint32_t elements_shown_ = 0, elements_full_ = 0;
  GLint u_mvp_ = -1, u_tex_ = -1, u_inv_mean_ = -1, u_textured_ = -1, u_edges_ = -1;
};

// A view that frames the scene from its open +z side (the Cornell box's own camera).
glm::mat4 framing_view_projection(const Aabb& bounds, float aspect);
// The projection for a path pose: 60° vertical field of view, clip planes from the scene size.
glm::mat4 path_view_projection(const CameraPose& pose, const Aabb& bounds, float aspect);

}  // namespace triage::run
