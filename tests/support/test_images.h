// Small deterministic images and packs for tests.
#pragma once

#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "triage/content/image.h"
#include "triage/content/pack_writer.h"

namespace triage::test {

using namespace triage::content;

// Random opaque linear image.
inline ImageF random_image(uint32_t w, uint32_t h, uint32_t seed) {
  ImageF img(w, h);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  for (size_t i = 0; i < img.texel_count(); ++i) {
    for (int c = 0; c < 3; ++c) img.texels[i * 4 + c] = u(rng);
    img.texels[i * 4 + 3] = 1.0f;
  }
  return img;
}

// A pack of textures with the given sizes (random content), built in memory.
inline std::vector<uint8_t> make_pack(const std::vector<std::pair<uint32_t, uint32_t>>& sizes,
                                      uint32_t seed = 1) {
  content::PackBuilder b;
  for (size_t i = 0; i < sizes.size(); ++i) {
    content::CookedTexture t;
    if (content::cook_texture("tex" + std::to_string(i),
                              random_image(sizes[i].first, sizes[i].second, seed + uint32_t(i)),
                              t) != Error::Ok)
      return {};
    if (b.add_texture(std::move(t)) != Error::Ok) return {};
  }
  return b.build();
}

}  // namespace triage::test
