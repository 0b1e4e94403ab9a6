// Radiosity test scenes with known answers, shared by the tests and the benchmarks.
#pragma once

#include <cstdint>

#include "triage/content/radiosity.h"

namespace triage::test {

using namespace triage::content;

// The inside of the unit cube, every face cut into k x k quads facing in (6 k² polygons,
// `object` = the face: 0 z=0, 1 z=1, 2 y=0 the floor, 3 y=1 the ceiling, 4 x=0, 5 x=1); the
// ceiling's tiles emit `ceiling_emission`, the faces reflect six different colours.
inline radiosity::Scene tiled_box(uint32_t k, glm::vec3 ceiling_emission) {
  using glm::vec3;
  radiosity::Scene s;
  const vec3 rho[6] = {
      vec3(0.7f), vec3(0.3f), vec3(0.6f), vec3(0.5f), vec3(0.7f, 0.3f, 0.3f), vec3(0.3f, 0.7f, 0.3f)};
  // Each face: origin, two edge vectors (counter-clockwise seen from inside).
  const vec3 o[6] = {{0, 0, 0}, {0, 0, 1}, {0, 0, 0}, {0, 1, 0}, {0, 0, 0}, {1, 0, 0}};
  const vec3 u[6] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  const vec3 v[6] = {{0, 1, 0}, {1, 0, 0}, {1, 0, 0}, {0, 0, 1}, {0, 0, 1}, {0, 1, 0}};
  for (uint32_t f = 0; f < 6; ++f)
    for (uint32_t j = 0; j < k; ++j)
      for (uint32_t i = 0; i < k; ++i) {
        radiosity::InputPolygon p;
        const float a = float(i) / float(k), b = float(j) / float(k), d = 1.0f / float(k);
        p.p[0] = o[f] + a * u[f] + b * v[f];
        p.p[1] = o[f] + (a + d) * u[f] + b * v[f];
        p.p[2] = o[f] + (a + d) * u[f] + (b + d) * v[f];
        p.p[3] = o[f] + a * u[f] + (b + d) * v[f];
        p.reflectance = rho[f];
        p.emission = f == 3 ? ceiling_emission : vec3(0.0f);
        p.object = f;
        s.polygons.push_back(p);
      }
  return s;
}

// Channel c's power emitted and absorbed over the solution's leaves: equal in a closed scene.
struct PowerBalance {
  double emitted = 0, absorbed = 0;
};
inline PowerBalance power_balance(const radiosity::Scene& scene, const radiosity::Solution& s, int c) {
  PowerBalance b;
  for (size_t i = 0; i < s.elements.size(); ++i) {
    const radiosity::Element& el = s.elements[i];
    if (!el.leaf()) continue;
    const radiosity::InputPolygon& p = scene.polygons[el.polygon];
    b.emitted += double(p.emission[c]) * el.area;
    b.absorbed += double(1.0f - p.reflectance[c]) * s.irradiance[i][c] * el.area;
  }
  return b;
}

}  // namespace triage::test
