// Fixed pool with generation-checked handles (STYLE.md §1, after sokol_gfx): a handle is
// `slot | generation << 16`, 0 is invalid. Releasing a slot bumps its generation, so a
// stale handle is detected and never dereferenced. Storage comes from an arena, once.
#pragma once

#include <cstdint>

#include "triage/arena.h"
#include "triage/assert.h"
#include "triage/error.h"

namespace triage {

template <class Tag>
struct Handle {
  uint32_t id = 0;  // slot | generation << 16; 0 = invalid
  bool valid() const { return id != 0; }
  uint32_t slot() const { return id & 0xFFFFu; }
  uint32_t generation() const { return id >> 16; }
  friend bool operator==(Handle a, Handle b) { return a.id == b.id; }
  friend bool operator!=(Handle a, Handle b) { return a.id != b.id; }
};

template <class T, class Tag>
class Pool {
 public:
  using HandleType = Handle<Tag>;
  static constexpr uint32_t kMaxCapacity = 0xFFFFu;

  // Carves slots out of the arena; returns ArenaFull or InvalidArgument on failure.
  Error init(LinearArena& arena, uint32_t capacity) {
    if (capacity == 0 || capacity > kMaxCapacity) return Error::InvalidArgument;
    items_ = arena.allocate_array<T>(capacity);
    generation_ = arena.allocate_array<uint16_t>(capacity);
    next_free_ = arena.allocate_array<uint32_t>(capacity);
    if (!items_ || !generation_ || !next_free_) return Error::ArenaFull;
    capacity_ = capacity;
    live_ = 0;
    for (uint32_t i = 0; i < capacity; ++i) {
      generation_[i] = 1;  // generation 0 never appears, so handle 0 stays invalid
      next_free_[i] = i + 1;
    }
    free_head_ = 0;
    return Error::Ok;
  }

  // A full pool returns an invalid handle and `PoolFull`.
  Result<HandleType> acquire() {
    if (free_head_ >= capacity_) return Error::PoolFull;
    const uint32_t slot = free_head_;
    free_head_ = next_free_[slot];
    next_free_[slot] = kInUse;
    items_[slot] = T();
    ++live_;
    return HandleType{slot | (uint32_t(generation_[slot]) << 16)};
  }

  Error release(HandleType h) {
    if (!is_live(h)) return Error::StaleHandle;
    const uint32_t slot = h.slot();
    generation_[slot] = uint16_t(generation_[slot] == 0xFFFFu ? 1 : generation_[slot] + 1);
    next_free_[slot] = free_head_;
    free_head_ = slot;
    --live_;
    return Error::Ok;
  }

  bool is_live(HandleType h) const {
    if (!h.valid()) return false;
    const uint32_t slot = h.slot();
    return slot < capacity_ && next_free_[slot] == kInUse && generation_[slot] == h.generation();
  }

  // nullptr for a stale or invalid handle.
  T* get(HandleType h) { return is_live(h) ? &items_[h.slot()] : nullptr; }
  const T* get(HandleType h) const { return is_live(h) ? &items_[h.slot()] : nullptr; }

  uint32_t capacity() const { return capacity_; }
  uint32_t live() const { return live_; }

 private:
  static constexpr uint32_t kInUse = 0xFFFFFFFFu;
  T* items_ = nullptr;
  uint16_t* generation_ = nullptr;
  uint32_t* next_free_ = nullptr;
  uint32_t capacity_ = 0;
  uint32_t free_head_ = 0;
  uint32_t live_ = 0;
};

}  // namespace triage
