// Builds a pack (docs/pack-format.md) in memory and writes it atomically. Output is a
// pure function of the inputs and their order: no timestamps, fixed zstd level, so the
// same inputs give a byte-identical pack.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "triage/camera_path.h"
#include "triage/content/astc.h"
#include "triage/content/elevation.h"
#include "triage/content/image.h"
#include "triage/error.h"
#include "triage/pack_format.h"

namespace triage::content {

struct CookedLevel {
  uint32_t width = 0, height = 0;
  std::vector<uint8_t> compressed;  // one zstd frame of the level's bytes in its format
  uint32_t raw_bytes = 0;           // pack::format_level_bytes
  float mean_linear[4] = {};        // of the stored texels, as decoded
};

// One stored format of a texture: its whole chain of levels and its perception table.
struct CookedFormat {
  uint32_t format = pack::kFormatRgba8Srgb;
  std::vector<CookedLevel> levels;
  std::vector<float> luminance_mean;       // [levels], relative Y of the decoded texels
  std::vector<float> luminance_quartiles;  // [levels][4], quarter means over the mean
  std::vector<float> spatial;              // S_f(m, j) for m <= j (ApproximationTable::index)
};

struct CookedTexture {
  std::string name;
  uint32_t width = 0, height = 0;
  bool has_alpha = false;
  // Perception precomputation over the reference (the 8-bit levels, METHOD.md §2): per-level
  // elevation and luminance means, S(m, j) for every m < j.
  SpatialTable table;
  std::vector<CookedFormat> formats;  // ascending codes
  uint32_t level_count() const { return table.levels; }
};

// zstd level for mip data: a cook-time cost only; decompression speed barely depends on it.
inline constexpr int kZstdLevel = 9;

struct TextureCookOptions {
  std::vector<uint32_t> formats{pack::kFormatRgba8Srgb};  // codes, ascending (parse_texture_formats)
  AstcEffort effort = AstcEffort::Fast;
  ElevationParams params{};
};

// Builds the mip chain of `level0`, stores every level in each format (zstd frames; ASTC
// encoded first), and computes the perception tables: the reference's on the 8-bit levels,
// each compressed format's on its decoded levels against the reference. `elevation_maps`,
// when given, receives each level's elevation map. InvalidArgument for a bad name (empty,
// or longer than 39 bytes) or format list; ImageTooLarge beyond the pack's limits;
// TextureEncodeFailed when the ASTC encoder refuses.
Error cook_texture(const std::string& name, const ImageF& level0, CookedTexture& out,
                   const TextureCookOptions& options = {}, std::vector<GreyImage>* elevation_maps = nullptr);

struct CookedRadiosity;

class PackBuilder {
 public:
  // The radiosity mesh and its collapse orders (optional; at most one per pack).
  void set_radiosity(const CookedRadiosity* radiosity) { radiosity_ = radiosity; }
  // A named camera path; InvalidArgument for a bad or duplicate name, no keys, or times
  // that do not increase.
  Error add_path(const std::string& name, const std::vector<CameraKey>& keys);
  // InvalidArgument when the name is already taken, or its table's pooling is outside [1, 16]
  // or differs from the textures' already added (one exponent per pack, the SPOL section).
  Error add_texture(CookedTexture texture);
  size_t texture_count() const { return textures_.size(); }
  // The whole pack's bytes.
  std::vector<uint8_t> build() const;
  // build() then an atomic write: the destination is never left half-written.
  Error write(const std::string& path, std::string* detail = nullptr) const;

 private:
  std::vector<CookedTexture> textures_;
  const CookedRadiosity* radiosity_ = nullptr;
  std::vector<std::pair<std::string, std::vector<CameraKey>>> paths_;
};

}  // namespace triage::content
