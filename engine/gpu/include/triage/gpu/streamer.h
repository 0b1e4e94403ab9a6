// Texture residency on the GPU (METHOD.md §2, docs/budgets.md): each used texture is one
// immutable GL texture (glTexStorage2D) sized to its resident sub-pyramid j..L in one of its
// pack formats (RGBA8 or an ASTC block size): the storage the driver holds is exactly what
// the texture pool is charged. Its state is the approximation (format, first level), see
// texture_manager.h's approx().
//
// Changing the state makes new storage and frees the old:
//   - finer or coarser in the same format: new storage for the new sub-pyramid, the kept
//     levels copied GPU-side (glCopyImageSubData, GLES 3.2; re-read from the pack without
//     it), the old storage deleted at once; new finer levels then stream in, coarsest first,
//     each sampled once complete (GL_TEXTURE_BASE_LEVEL). For that instant both storages are
//     held and charged: the transient the manager plans room for.
//   - another format: pending storage in the new format fills from the pack, coarsest level
//     first, while the old one is still sampled; when complete it replaces the old. Both are
//     charged meanwhile.
// Uploads stream the way a console pays for them: read the zstd frame, check it, decompress
// into a staging buffer, upload (glTexSubImage2D, or glCompressedTexSubImage2D by rows of
// blocks) in chunks that fit the per-frame upload budget. Memory: one staging buffer (the
// largest level) from the persistent arena; no heap use after init().
#pragma once

#include <GLES3/gl3.h>

#include <cstdint>

#include "triage/engine_core.h"
#include "triage/error.h"
#include "triage/pack_reader.h"

namespace triage::gpu {

struct StreamStats {
  uint64_t uploaded_bytes = 0;  // texel or block bytes sent to GL
  uint64_t read_bytes = 0;      // compressed bytes read from the pack
  uint64_t copied_bytes = 0;    // bytes copied GPU-side from old storage into new
  uint32_t levels_completed = 0;
  uint32_t levels_freed = 0;
};

class TextureStreamer {
 public:
  static constexpr uint32_t kNone = 0xffffffffu;
  ~TextureStreamer() { release(); }

  // used[t]: the scene shows texture t. Each used texture starts resident as initial[t]
  // (an approx(): format index and first level, clamped to its chain), loaded now, charged
  // to the pool. `stats` (optional) receives what the initial loads read and uploaded.
  // FormatUnsupported when initial[t] names a format the texture does not have.
  [[nodiscard]] Error init(EngineCore& engine, PackReader& pack, const uint8_t* used, const uint32_t* initial,
                           StreamStats* stats = nullptr);
  void release();

  GLuint texture(uint32_t t) const { return cur_[t].gl; }
  // The sampled state: approx(format, finest complete level); kNone for an unused texture.
  uint32_t resident(uint32_t t) const { return state_[t]; }
  const uint32_t* resident_states() const { return state_; }
  // The finest level the sampler uses, and its format index (kNone: unused texture).
  uint32_t resident_first(uint32_t t) const { return state_[t] == kNone ? kNone : state_[t] & 0xffffu; }
  uint32_t resident_format(uint32_t t) const { return state_[t] == kNone ? kNone : state_[t] >> 16; }
  // Every byte of texture storage held: sampled storages, levels still streaming into them,
  // a pending storage in another format.
  uint64_t resident_bytes() const { return resident_bytes_; }
  bool used(uint32_t t) const { return state_[t] != kNone; }
  bool in_flight() const { return flight_texture_ != kNone; }
  // The storage of another format filling for in_flight_texture() (0: none).
  GLuint pending_storage() const { return pending_.gl; }
  uint32_t in_flight_texture() const { return flight_texture_; }

  // Coarser in the current format, now (no upload when the GPU copies): new storage for
  // levels first..L, the old freed. Where the pool cannot hold both for the instant of the
  // copy, the old is freed first and the kept levels are re-read from the pack; `budgeted`:
  // those uploads are taken from the frame's upload budget, and when it cannot hold them the
  // shrink waits (false; stream() tries again).
  bool evict_to(uint32_t t, uint32_t first, StreamStats* stats, bool budgeted = false);
  // Streams toward target[t] (approx() states wanted) for textures order[0..n) in that
  // order, within the engine's per-frame upload budget (every chunk is a checked take);
  // what does not fit waits for the next frame. New storage needs room in the pool; when
  // there is none the texture waits. Returns Ok or a pack/GL error.
  [[nodiscard]] Error stream(const uint32_t* target, const uint32_t* order, uint32_t n, StreamStats* stats);
  // Brings t to `state` now, ignoring the upload budget (the classical scheme, the steady
  // mode's atomic change, priming). TexturePoolFull when the new storage does not fit.
  [[nodiscard]] Error load_now(uint32_t t, uint32_t state, StreamStats* stats);

 private:
  struct Storage {
    GLuint gl = 0;
    uint32_t format = 0;  // index into the texture's pack formats
    uint32_t base = 0;    // pack level held as storage level 0
    uint32_t first = 0;   // finest complete pack level (levels first..L hold data)
  };
  uint64_t storage_bytes(uint32_t t, uint32_t format, uint32_t base) const;
  // New storage (format, levels base..L), charged; 0 storage on error.
  Error make_storage(uint32_t t, uint32_t format, uint32_t base, Storage* out);
  void free_storage(Storage& s);
  // t's sampled storage replaced by one from `base` in the same format, kept levels copied.
  Error restorage(uint32_t t, uint32_t base, bool budgeted, StreamStats* stats);
  // Reads level s.first - 1 of t from the pack into the staging buffer.
  Error stage_level(uint32_t t, const Storage& s, StreamStats* stats);
  // Uploads block rows *rows_done.. of the staged level s.first - 1, as many as `limit`
  // bytes allow (~0: all); when the level is complete it becomes sampled (s.first - 1).
  Error upload_rows(uint32_t t, Storage& s, uint32_t* rows_done, uint64_t limit, bool* done,
                    StreamStats* stats);
  // Every missing level of s now (outside the upload budget).
  Error fill_now(uint32_t t, Storage& s, uint32_t down_to, StreamStats* stats);
  uint64_t row_bytes(uint32_t t, uint32_t format, uint32_t level) const;
  uint32_t block_rows(uint32_t t, uint32_t format, uint32_t level) const;
  void sync_state(uint32_t t);
  void abandon_pending();
  // One step toward target within the upload budget; false when t must wait.
  Error advance(uint32_t t, uint32_t target, bool unlimited, bool* waiting, StreamStats* stats);

  EngineCore* engine_ = nullptr;
  PackReader* pack_ = nullptr;
  uint32_t count_ = 0;
  uint32_t* state_ = nullptr;  // [textures]
  Storage* cur_ = nullptr;     // [textures]
  Storage pending_{};          // another format filling for flight_texture_ (gl = 0: none)
  uint8_t* staging_ = nullptr;
  uint64_t staging_bytes_ = 0;
  uint64_t resident_bytes_ = 0;
  uint32_t flight_texture_ = kNone, flight_rows_ = 0;
  bool flight_staged_ = false;  // the staging buffer holds the level in flight
  bool copy_image_ = false;
};

}  // namespace triage::gpu
