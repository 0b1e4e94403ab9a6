#pragma once
// The radiosity cook's ray queries on Intel Embree 3 (libembree-dev): the occluding polygons
// of a scene (quads as two triangles) in one Embree scene, robust traversal, and a filter that
// skips the polygons a query names (the sender's and receiver's own). Content-time code,
// private to triage::content. Queries are thread-safe once built (the scene is committed in
// the constructor and never changed).
#include <cstdint>
#include <string>
#include <vector>

#include <glm/vec3.hpp>

#include "triage/content/radiosity.h"

namespace triage::content::radiosity {

class RayScene {
 public:
  explicit RayScene(const Scene& scene);
  ~RayScene();
  RayScene(const RayScene&) = delete;
  RayScene& operator=(const RayScene&) = delete;

  // Empty when the scene was built; otherwise why Embree could not start or build it.
  const std::string& error() const { return error_; }

  // True when the open segment (from, to) hits a polygon other than skip_a and skip_b
  // (segment parameter in [1e-4, 1 − 1e-4]).
  bool occluded(const glm::vec3& from, const glm::vec3& to, uint32_t skip_a, uint32_t skip_b) const;

  // The nearest polygon other than `skip` hit by the ray o + t d, t in [t_min, t_max], or
  // kNone; `*front` tells whether the ray met the polygon's front (lit) side.
  uint32_t nearest(const glm::vec3& o, const glm::vec3& d, float t_min, float t_max, uint32_t skip,
                   bool* front) const;

 private:
  void* device_ = nullptr;         // RTCDevice
  void* scene_ = nullptr;          // RTCScene (null: no occluding polygon, or an error)
  std::vector<uint32_t> polygon_;  // [triangle]: the input polygon
  std::vector<glm::vec3> normal_;  // [triangle]: cross(p1 − p0, p2 − p0), the front side
  std::string error_;
};

}  // namespace triage::content::radiosity
