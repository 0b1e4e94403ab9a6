// A polygon's material as the display shades it (METHOD.md §3): the diffuse and specular
// shares (rd + rs <= 1), the Phong exponent of the specular lobe, and the interpolated
// normals at its corners. The radiosity step sees only the diffuse reflectance; this is what
// the renderer and the environment-map metric need besides. Stored per polygon in the pack
// (section RSHD, docs/pack-format.md).
#pragma once

#include <glm/glm.hpp>

namespace triage {

struct SurfaceShading {
  float rd = 1.0f;
  float rs = 0.0f;
  float phong = 1.0f;     // > 0
  glm::vec3 normal[4]{};  // unit, one per corner (the 4th unused for triangles)
};

}  // namespace triage
