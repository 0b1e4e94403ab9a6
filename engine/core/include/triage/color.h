// sRGB transfer functions (IEC 61966-2-1). Textures are stored sRGB-encoded; every
// computation on them (filtering, means, perception) happens in linear light.
#pragma once

#include <cmath>
#include <cstdint>

namespace triage {

inline float srgb_to_linear(float v) {
  return v <= 0.04045f ? v / 12.92f : std::pow((v + 0.055f) / 1.055f, 2.4f);
}

inline float linear_to_srgb(float v) {
  if (!(v > 0.0f)) return 0.0f;  // also maps NaN to 0
  if (v >= 1.0f) return 1.0f;
  return v <= 0.0031308f ? v * 12.92f : 1.055f * std::pow(v, 1.0f / 2.4f) - 0.055f;
}

// 8-bit code value -> linear light, exact table.
const float* srgb8_to_linear_table();

// Linear light -> nearest 8-bit sRGB code (round to nearest).
inline uint8_t linear_to_srgb8(float v) { return uint8_t(std::lround(linear_to_srgb(v) * 255.0f)); }

}  // namespace triage
