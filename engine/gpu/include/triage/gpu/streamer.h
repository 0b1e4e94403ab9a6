// Texture residency on the GPU, level by level (METHOD.md §2): each texture is a mutable GL
// texture whose defined levels are exactly its resident sub-pyramid j..L (GL_TEXTURE_BASE_LEVEL
// = j), so the GL storage really allocated is Σ w·h·4 over the defined levels and is what
// the engine's texture pool is charged. Making a texture finer streams one level at a time
// from the pack the way a console pays for it: read the zstd frame, check it, decompress
// into a staging buffer, upload, in row chunks that fit the per-frame upload budget; the
// level is sampled only once complete. Making it coarser frees levels at once.
// Memory: one staging buffer (the largest level) from the persistent arena; no heap use
// after init().
#pragma once

#include <GLES3/gl3.h>

#include <cstdint>

#include "triage/engine_core.h"
#include "triage/error.h"
#include "triage/pack_reader.h"

namespace triage::gpu {

struct StreamStats {
  uint64_t uploaded_bytes = 0;  // texel bytes sent to GL
  uint64_t read_bytes = 0;      // compressed bytes read from the pack
  uint32_t levels_completed = 0;
  uint32_t levels_freed = 0;
};

class TextureStreamer {
 public:
  static constexpr uint32_t kNone = 0xffffffffu;
  ~TextureStreamer() { release(); }

  // used[t]: the scene shows texture t. Each used texture starts with levels
  // first_level(t)..L resident (clamped to its chain), loaded now, charged to the pool.
  // `stats` (optional) receives what the initial loads read and uploaded.
  [[nodiscard]] Error init(EngineCore& engine, PackReader& pack, const uint8_t* used,
                           const uint32_t* first_level, StreamStats* stats = nullptr);
  void release();

  GLuint texture(uint32_t t) const { return gl_[t]; }
  // Finest level the sampler uses (complete and uploaded); kNone for an unused texture.
  uint32_t resident_first(uint32_t t) const { return first_[t]; }
  const uint32_t* resident_first_levels() const { return first_; }
  uint64_t resident_bytes() const { return resident_bytes_; }  // including a level in flight
  bool used(uint32_t t) const { return first_[t] != kNone; }
  bool in_flight() const { return flight_texture_ != kNone; }
  uint32_t in_flight_texture() const { return flight_texture_; }

  // Frees the levels finer than `first` at once (no upload): the pool gets them back.
  void evict_to(uint32_t t, uint32_t first, StreamStats* stats);
  // Streams toward target[t] (first levels wanted) for textures order[0..n) in that order,
  // within the engine's per-frame upload budget (every chunk is a checked take); what does
  // not fit waits for the next frame. Levels need room in the pool; when there is none the
  // texture waits. Returns Ok or a pack/GL error.
  [[nodiscard]] Error stream(const uint32_t* target, const uint32_t* order, uint32_t n, StreamStats* stats);
  // Loads levels first..resident-1 of t now, ignoring the upload budget (the classical
  // scheme, and the steady mode's atomic change). TexturePoolFull when they do not fit.
  [[nodiscard]] Error load_now(uint32_t t, uint32_t first, StreamStats* stats);

 private:
  Error begin_level(uint32_t t, uint32_t level, StreamStats* stats);
  void finish_level(StreamStats* stats);
  void abandon_flight();
  void define_level(uint32_t t, uint32_t level, bool allocate);
  void set_base(uint32_t t);

  EngineCore* engine_ = nullptr;
  PackReader* pack_ = nullptr;
  uint32_t count_ = 0;
  GLuint* gl_ = nullptr;
  uint32_t* first_ = nullptr;
  uint8_t* staging_ = nullptr;
  uint64_t staging_bytes_ = 0;
  uint64_t resident_bytes_ = 0;
  uint32_t flight_texture_ = kNone, flight_level_ = 0, flight_rows_ = 0;
};

}  // namespace triage::gpu
