// Camera paths for walkthroughs: timed keyframes of position and look-at point, interpolated
// smoothly (C1) by cubic Hermite segments whose tangents are time-weighted central
// differences (Catmull–Rom for uneven key spacing), zero at the ends so the camera eases in
// and out. Orientation follows the interpolated view direction with +Y up. No heap.
#pragma once

#include <cstdint>

#include <glm/glm.hpp>
#include <glm/gtc/quaternion.hpp>

namespace triage {

struct CameraKey {
  float t = 0;  // seconds of path time, strictly increasing
  glm::vec3 position{0.0f};
  glm::vec3 look_at{0.0f, 0.0f, -1.0f};
};

struct CameraPose {
  glm::vec3 position{0.0f};
  glm::vec3 look_at{0.0f, 0.0f, -1.0f};
  glm::quat orientation{1.0f, 0.0f, 0.0f, 0.0f};  // camera to world; the camera looks down -Z
  glm::mat4 view() const;                         // world to camera
};

// Pose at time t (clamped to the path's span). count >= 1.
CameraPose evaluate_path(const CameraKey* keys, uint32_t count, float t);
inline float path_duration(const CameraKey* keys, uint32_t count) {
  return count ? keys[count - 1].t - keys[0].t : 0.0f;
}

}  // namespace triage
