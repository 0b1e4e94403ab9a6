// Built-in procedural textures: deterministic from (kind, size, seed), no files, no
// downloads. They stand in for the paper's scene textures (tiles, marble, wood, ...), with
// the same qualitative contrast structure: sharp high-contrast grout on tiles, soft veins
// on marble, faint grain on plain wood (paper Figures 6 and 7).
#pragma once

#include <cstdint>
#include <optional>
#include <string_view>

#include "triage/content/image.h"

namespace triage::content {

enum class TextureKind : uint8_t {
  Tiles,      // square tiles with grout
  Marble,     // veined marble
  WoodTiles,  // parquet: planks in a basket-weave
  PlainWood,  // light wood, faint grain
  Wallpaper,  // damask-like repeating motif
  Carpet,     // fine fibres and a woven border pattern
  Brick,      // running bond with mortar
  Fabric,     // plain-weave threads
  Painting,   // a detailed "painting": landscape, figures, frame
};

inline constexpr TextureKind kAllTextureKinds[] = {
    TextureKind::Tiles,     TextureKind::Marble,    TextureKind::WoodTiles,
    TextureKind::PlainWood, TextureKind::Wallpaper, TextureKind::Carpet,
    TextureKind::Brick,     TextureKind::Fabric,    TextureKind::Painting};

const char* texture_kind_name(TextureKind kind);  // "tiles", "marble", ...
std::optional<TextureKind> texture_kind_from_name(std::string_view name);

// A linear-light RGBA image, alpha 1. `seed` varies layout and palette within the kind.
ImageF make_texture(TextureKind kind, uint32_t size, uint64_t seed);

// A texture of known spectrum (the judge's test set, docs/perception.md): a size × size tile
// whose sRGB-encoded value is `mean` plus a sum of sinusoids at every
// octave from 1 cycle per tile to the Nyquist limit, 24 per octave at random integer
// frequency vectors (so the tile repeats) and phases, amplitude ∝ f^(−beta / 2) per octave:
// an isotropic power spectrum ∝ 1 / f^beta (beta 2: natural images). `contrast` is the
// standard deviation of the encoded value; `chroma` scales a second, independent field of the
// same spectrum along a red–green / blue–yellow axis (0: grey). Deterministic from its
// arguments; values are clamped to [0, 1].
ImageF make_spectrum_texture(uint32_t size, float beta, float contrast, float mean, float chroma,
                             uint64_t seed);

}  // namespace triage::content
