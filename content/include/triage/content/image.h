// Linear-light RGBA float image: what the content tool filters, analyses and cooks.
// Content-time code (cook, perception precomputation) may use the heap; the frame loop
// never sees this type.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace triage::content {

struct ImageF {
  uint32_t width = 0;
  uint32_t height = 0;
  std::vector<float> texels;  // RGBA, row-major, top row first, linear light

  ImageF() = default;
  ImageF(uint32_t w, uint32_t h) : width(w), height(h), texels(size_t(w) * h * 4, 0.0f) {}
  float* at(uint32_t x, uint32_t y) { return &texels[(size_t(y) * width + x) * 4]; }
  const float* at(uint32_t x, uint32_t y) const { return &texels[(size_t(y) * width + x) * 4]; }
  size_t texel_count() const { return size_t(width) * height; }
};

// sRGB8 RGBA texels (what the pack stores and the GPU samples) from a linear image.
std::vector<uint8_t> encode_srgb8(const ImageF& image);
// Linear image from sRGB8 RGBA texels.
ImageF decode_srgb8(const uint8_t* rgba, uint32_t width, uint32_t height);
// Mean linear RGBA over all texels.
void mean_rgba(const ImageF& image, float out[4]);

}  // namespace triage::content
