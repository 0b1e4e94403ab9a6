// One account of the GPU memory the engine's GL objects hold (docs/budgets.md). Every texture,
// renderbuffer and buffer the engine creates is charged, when created or grown, to one of
// four budgets, and credited when shrunk or deleted:
//   textures       the texture pool: the diffuse textures' resident levels (EngineCore's pool)
//   envmaps        cube maps: the environment-map slots, the fallback, the capture cube
//   render_targets render targets and renderbuffers: the frame, the ID map, capture depth
//   buffers        buffer objects: vertices, the ID map's read-back
// Each take is checked against its budget; used() and peak() are all four together, so the
// peak never exceeds the sum of the limits. Objects are recorded by (kind, GL name) in a
// fixed-capacity table from the persistent arena, found through a HashMap (no heap, O(1): the
// streamer charges every level it streams), so a test can set GL's own sizes of every live
// object against the account. No GL here: names and sizes are plain integers.
#pragma once

#include <cstdint>

#include "triage/arena.h"
#include "triage/budget.h"
#include "triage/containers.h"
#include "triage/error.h"

namespace triage {

enum class GpuBudget : uint8_t { Textures = 0, EnvMaps, RenderTargets, Buffers, kCount };
enum class GpuKind : uint8_t { Texture = 0, Renderbuffer, Buffer };

// "textures", "envmaps", "render_targets", "buffers".
const char* gpu_budget_name(GpuBudget b);

struct GpuObject {
  uint32_t name = 0;  // the GL name
  GpuKind kind = GpuKind::Texture;
  GpuBudget budget = GpuBudget::Textures;
  uint64_t bytes = 0;
};

class GpuMemory {
 public:
  static constexpr uint32_t kBudgets = uint32_t(GpuBudget::kCount);

  // `textures` is the engine's texture pool (its own limit and error); the other three budgets
  // get the limits given. Room for `capacity` live objects.
  [[nodiscard]] Error init(LinearArena& arena, uint32_t capacity, Budget* textures, uint64_t envmap_bytes,
                           uint64_t render_target_bytes, uint64_t buffer_bytes);

  // Charges `bytes` more to the object (kind, name), recording it if new. The budget's own
  // error (TexturePoolFull, GpuMemoryFull) when it does not fit, ContainerFull when the table
  // is; nothing changes then. An object stays in the budget it was first charged to.
  [[nodiscard]] Error charge(GpuKind kind, uint32_t name, GpuBudget budget, uint64_t bytes);
  // Whether `bytes` more fit in `budget`.
  bool fits(GpuBudget budget, uint64_t bytes) const { return pool(budget).fits(bytes); }
  // Gives `bytes` of the object back (at most what it holds); it stays recorded.
  void credit(GpuKind kind, uint32_t name, uint64_t bytes);
  // The object was deleted: all it holds goes back and its record is dropped.
  void release(GpuKind kind, uint32_t name);

  const Budget& pool(GpuBudget b) const { return b == GpuBudget::Textures ? *textures_ : own_[uint32_t(b)]; }
  uint64_t used() const { return used_; }  // all budgets together
  uint64_t peak() const { return peak_; }
  uint64_t limit() const;  // the sum of the budgets' limits
  uint64_t bytes_of(GpuKind kind, uint32_t name) const;
  uint32_t object_count() const { return count_; }
  const GpuObject& object(uint32_t i) const { return objects_[i]; }

 private:
  Budget& pool_mut(GpuBudget b) { return b == GpuBudget::Textures ? *textures_ : own_[uint32_t(b)]; }
  static uint64_t key(GpuKind kind, uint32_t name) { return uint64_t(kind) << 32 | name; }
  int32_t find(GpuKind kind, uint32_t name) const;

  Budget* textures_ = nullptr;
  Budget own_[kBudgets];  // [0] unused: the textures are the engine's pool
  GpuObject* objects_ = nullptr;
  HashMap<uint64_t, uint32_t> index_;  // key(kind, name) -> its place in objects_
  uint32_t count_ = 0, capacity_ = 0;
  uint64_t used_ = 0, peak_ = 0;
};

}  // namespace triage
