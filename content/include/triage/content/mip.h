// Mip chain construction for the content tool (docs/pack-format.md, "Mip filter").
//
// Sizes follow GL: next = max(1, floor(n / 2)) per axis. Each level is made from the one
// above by an exact area-weighted box filter, separably, in linear light: destination
// texel i on an axis of source size s and destination size d covers the source interval
// [i*s/d, (i+1)*s/d) and every source texel is weighted by its overlap with it. For an even
// size that is the 2-tap box; for an odd size a 3-tap filter whose weights sum to 1, so no
// texel is dropped and the mean is preserved. Colour is filtered premultiplied by alpha (no
// colour bleeds in from transparent texels); where the filtered alpha is zero the plain
// colour average is kept.
#pragma once

#include <vector>

#include "triage/content/image.h"

namespace triage::content {

// One filtering step: level n -> level n+1.
ImageF downsample(const ImageF& src);
// Level 0 (the input) through the 1x1 level.
std::vector<ImageF> build_mip_chain(const ImageF& level0);
// `src` shown at width × height as the GPU's sampler magnifies a coarser level: bilinear at
// texel centres in normalised coordinates, REPEAT wrapping, on linear values (sRGB textures
// are decoded before filtering).
ImageF magnify_like_sampler(const ImageF& src, uint32_t width, uint32_t height);

}  // namespace triage::content
