#include "triage/content/image.h"

#include <cmath>

#include "triage/color.h"

namespace triage::content {

std::vector<uint8_t> encode_srgb8(const ImageF& image) {
  std::vector<uint8_t> out(image.texel_count() * 4);
  for (size_t i = 0; i < image.texel_count(); ++i) {
    const float* t = &image.texels[i * 4];
    for (int c = 0; c < 3; ++c) out[i * 4 + c] = linear_to_srgb8(t[c]);
    const float a = t[3] < 0.0f ? 0.0f : (t[3] > 1.0f ? 1.0f : t[3]);
    out[i * 4 + 3] = uint8_t(std::lround(a * 255.0f));
  }
  return out;
}

ImageF decode_srgb8(const uint8_t* rgba, uint32_t width, uint32_t height) {
  ImageF img(width, height);
  const float* lut = srgb8_to_linear_table();
  for (size_t i = 0; i < img.texel_count(); ++i) {
    for (int c = 0; c < 3; ++c) img.texels[i * 4 + c] = lut[rgba[i * 4 + c]];
    img.texels[i * 4 + 3] = float(rgba[i * 4 + 3]) / 255.0f;
  }
  return img;
}

void mean_rgba(const ImageF& image, float out[4]) {
  double sum[4] = {0, 0, 0, 0};
  for (size_t i = 0; i < image.texel_count(); ++i)
    for (int c = 0; c < 4; ++c) sum[c] += image.texels[i * 4 + c];
  const double n = image.texel_count() ? double(image.texel_count()) : 1.0;
  for (int c = 0; c < 4; ++c) out[c] = float(sum[c] / n);
}

}  // namespace triage::content
