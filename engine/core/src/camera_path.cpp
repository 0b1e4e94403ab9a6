#include "triage/camera_path.h"

#include <algorithm>
#include <cmath>

#include <glm/gtc/matrix_transform.hpp>

namespace triage {

namespace {
// Time-weighted tangent at key i (units per second), zero at the ends.
glm::vec3 tangent(const CameraKey* k, uint32_t n, uint32_t i, bool look) {
  if (i == 0 || i + 1 >= n) return glm::vec3(0.0f);
  const glm::vec3 a = look ? k[i - 1].look_at : k[i - 1].position;
  const glm::vec3 c = look ? k[i + 1].look_at : k[i + 1].position;
  return (c - a) / (k[i + 1].t - k[i - 1].t);
}

glm::vec3 hermite(const glm::vec3& p0, const glm::vec3& m0, const glm::vec3& p1, const glm::vec3& m1,
                  float dt, float s) {
  const float s2 = s * s, s3 = s2 * s;
  return (2 * s3 - 3 * s2 + 1) * p0 + (s3 - 2 * s2 + s) * dt * m0 + (-2 * s3 + 3 * s2) * p1 +
         (s3 - s2) * dt * m1;
}
}  // namespace

glm::mat4 CameraPose::view() const { return glm::lookAt(position, look_at, glm::vec3(0, 1, 0)); }

CameraPose evaluate_path(const CameraKey* keys, uint32_t n, float t) {
  CameraPose pose;
  if (n == 0) return pose;
  t = std::clamp(t, keys[0].t, keys[n - 1].t);
  uint32_t i = 0;
  while (i + 2 < n && t > keys[i + 1].t) ++i;
  if (n == 1) {
    pose.position = keys[0].position;
    pose.look_at = keys[0].look_at;
  } else {
    const CameraKey& a = keys[i];
    const CameraKey& b = keys[i + 1];
    const float dt = b.t - a.t;
    const float s = dt > 0 ? (t - a.t) / dt : 0.0f;
    pose.position =
        hermite(a.position, tangent(keys, n, i, false), b.position, tangent(keys, n, i + 1, false), dt, s);
    pose.look_at =
        hermite(a.look_at, tangent(keys, n, i, true), b.look_at, tangent(keys, n, i + 1, true), dt, s);
  }
  glm::vec3 dir = pose.look_at - pose.position;
  if (glm::length(dir) < 1e-6f) dir = glm::vec3(0, 0, -1);
  // Camera-to-world rotation of a camera looking down -Z with +Y up.
  pose.orientation = glm::quat_cast(glm::inverse(glm::lookAt(glm::vec3(0.0f), dir, glm::vec3(0, 1, 0))));
  return pose;
}

}  // namespace triage
