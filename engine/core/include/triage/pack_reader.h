// Loads and validates a pack (docs/pack-format.md). open() checks everything before any
// use: header, version, every checksum, every size and offset, zero padding, and that
// the directory fits the arena and the engine description. Mip data stays in storage and
// is streamed per level by read_level(), verified again against its own checksum.
#pragma once

#include <cstddef>
#include <cstdint>

#include "triage/arena.h"
#include "triage/byte_source.h"
#include "triage/camera_path.h"
#include "triage/engine_desc.h"
#include "triage/error.h"
#include "triage/mesh.h"
#include "triage/pack_format.h"
#include "triage/shading.h"

struct ZSTD_DCtx_s;

namespace triage {

class PackReader {
 public:
  // Validates the pack in `source` (kept by reference: it must outlive the reader) and
  // places its directory and a decompression workspace in `arena`. Temporary read buffers
  // are taken from `arena` and rewound before returning. On error nothing stays open.
  [[nodiscard]] Error open(ByteSource& source, LinearArena& arena, const EngineDesc& desc);
  void close();
  bool is_open() const { return source_ != nullptr; }

  uint32_t version() const { return version_; }
  uint64_t file_bytes() const { return file_bytes_; }
  uint32_t texture_count() const { return texture_count_; }
  const pack::TextureRecord& texture(uint32_t index) const;
  // A texture's formats are indexed 0..format_count-1 (texture(i).formats[f] is the code,
  // ascending: format 0 is the best the pack holds). The overloads without a format index
  // mean format 0.
  const pack::LevelRecord& level(uint32_t texture_index, uint32_t format, uint32_t level) const;
  const pack::LevelRecord& level(uint32_t texture_index, uint32_t level) const {
    return this->level(texture_index, 0, level);
  }
  // Index of the texture with this name, or -1.
  int32_t find_texture(const char* name) const;
  // Index of the texture's format with this code (pack::TextureFormat), or -1.
  int32_t find_format(uint32_t texture_index, uint32_t code) const;
  // Bytes of levels [first_level, last level] as stored in the format (compressed blocks for
  // ASTC): the cost of keeping that sub-pyramid resident (METHOD.md §2, c_i(f, j)).
  uint64_t subpyramid_bytes(uint32_t texture_index, uint32_t format, uint32_t first_level) const;
  uint64_t subpyramid_bytes(uint32_t texture_index, uint32_t first_level) const {
    return subpyramid_bytes(texture_index, 0, first_level);
  }

  // Spatial contribution S_f(m, j) of the texture's precomputed table (METHOD.md §2): the
  // error of pixels sampled at level m when level j of format f is the finest resident,
  // against the original level m. For m >= j it is S_f(m, m), the format's own error at
  // level m (0 for RGBA8, which shows a level as stored).
  float spatial(uint32_t texture_index, uint32_t format, uint32_t m, uint32_t j) const;
  float spatial(uint32_t texture_index, uint32_t m, uint32_t j) const {
    return spatial(texture_index, 0, m, j);
  }
  // The exponent p the tables pool texels with, S = (mean e^p)^(1/p) (the SPOL section; 1,
  // the mean, for a pack without one): the decision pools pixels over the frame with it.
  float spatial_pooling() const { return spatial_pooling_; }

  // The radiosity mesh (optional): polygons, their element quadtrees with radiosity, and the
  // two collapse orders (0 photometric, 1 perceptual) with their keys.
  bool has_radiosity() const { return radiosity_.element_count != 0; }
  const pack::RadiosityHeader& radiosity_header() const { return radiosity_; }
  const mesh::InputPolygon* radiosity_polygons() const { return rad_polygons_; }
  const mesh::Element* radiosity_elements() const { return rad_elements_; }
  const uint32_t* collapse_order(uint32_t criterion) const {
    return rad_order_ + size_t(criterion) * radiosity_.internal_count;
  }
  const float* collapse_keys(uint32_t criterion) const {
    return rad_keys_ + size_t(criterion) * radiosity_.internal_count;
  }
  uint32_t object_count() const { return object_count_; }
  const char* object_name(uint32_t i) const { return rad_objects_ + size_t(i) * pack::kNameBytes; }
  // The default mesh as cooked (default_elements displayed elements, ascending), with the
  // vertex radiosities the display interpolates: 4 corners each (the 4th unused for
  // triangles), T-vertices already on their coarse neighbours' edges.
  const uint32_t* default_mesh_elements() const { return rad_default_; }
  const glm::vec3* default_mesh_corners() const { return rad_corners_; }
  // Per polygon: rd, rs, Phong exponent and corner normals (section RSHD). nullptr for a
  // pack cooked without it: every polygon is then diffuse (rd = 1, rs = 0).
  const SurfaceShading* polygon_shading() const { return rad_shading_; }

  // Camera paths (optional): names and keys, validated (times strictly increasing).
  uint32_t path_count() const { return path_count_; }
  const char* path_name(uint32_t i) const { return path_names_ + size_t(i) * pack::kNameBytes; }
  const CameraKey* path_keys(uint32_t i) const { return path_keys_ + path_first_[i]; }
  uint32_t path_key_count(uint32_t i) const { return path_count_keys_[i]; }
  int32_t find_path(const char* name) const;

  // Streams one level into `dst` (at least raw_bytes): reads its zstd frame into
  // `scratch` (rewound after), checks its checksum, decompresses. No heap allocation.
  [[nodiscard]] Error read_level(uint32_t texture_index, uint32_t format, uint32_t level, void* dst,
                                 size_t dst_bytes, LinearArena& scratch);
  [[nodiscard]] Error read_level(uint32_t texture_index, uint32_t level, void* dst, size_t dst_bytes,
                                 LinearArena& scratch) {
    return read_level(texture_index, 0, level, dst, dst_bytes, scratch);
  }

  // A decompression context and a compressed-bytes buffer for one thread: read_level_with
  // may run on several threads at once, one decoder each (the streaming's I/O workers; the
  // source must allow concurrent reads, as FileSource's pread and MemorySource do).
  struct LevelDecoder {
    ZSTD_DCtx_s* dctx = nullptr;
    uint8_t* compressed = nullptr;
    size_t compressed_bytes = 0;
  };
  // Workspace from `arena`, the buffer sized to the largest stored level (of every texture
  // when `used` is null, else of those with used[t]).
  [[nodiscard]] Error make_decoder(LinearArena& arena, const uint8_t* used, LevelDecoder* out) const;
  // The zstd workspace a decoder takes from its arena (beside the compressed buffer).
  static size_t decoder_workspace_bytes();
  // read_level through `d`: no shared state is written. PackTruncated when the file has been
  // cut short since it was opened; FileReadFailed for another read error (EIO).
  [[nodiscard]] Error read_level_with(LevelDecoder& d, uint32_t texture_index, uint32_t format,
                                      uint32_t level, void* dst, size_t dst_bytes) const;

 private:
  Error validate_and_load(LinearArena& arena, const EngineDesc& desc);
  Error load_radiosity(LinearArena& arena, const pack::SectionEntry* const* sec);
  Error load_paths(LinearArena& arena, const pack::SectionEntry* paths, const pack::SectionEntry* keys);
  Error load_shading(LinearArena& arena, const pack::SectionEntry* shading);

  ByteSource* source_ = nullptr;
  ZSTD_DCtx_s* dctx_ = nullptr;
  uint32_t version_ = 0;
  uint64_t file_bytes_ = 0;
  uint64_t mip_data_offset_ = 0;
  uint64_t mip_data_bytes_ = 0;
  pack::TextureRecord* textures_ = nullptr;
  pack::LevelRecord* levels_ = nullptr;
  float spatial_pooling_ = 1.0f;
  float* spatial_ = nullptr;            // all textures' triangles, in texture then format order
  uint64_t* spatial_offset_ = nullptr;  // per texture x kMaxFormats: index of its first S value
  uint32_t texture_count_ = 0;
  pack::RadiosityHeader radiosity_{};
  mesh::InputPolygon* rad_polygons_ = nullptr;
  mesh::Element* rad_elements_ = nullptr;
  uint32_t* rad_order_ = nullptr;
  float* rad_keys_ = nullptr;
  char* rad_objects_ = nullptr;
  uint32_t* rad_default_ = nullptr;
  uint32_t path_count_ = 0;
  char* path_names_ = nullptr;
  uint32_t* path_first_ = nullptr;
  uint32_t* path_count_keys_ = nullptr;
  CameraKey* path_keys_ = nullptr;
  glm::vec3* rad_corners_ = nullptr;
  SurfaceShading* rad_shading_ = nullptr;
  uint32_t object_count_ = 0;
  uint32_t level_count_ = 0;
};

// XXH3-64 of a byte range: the pack's checksum function.
uint64_t pack_checksum(const void* data, size_t bytes);

}  // namespace triage
