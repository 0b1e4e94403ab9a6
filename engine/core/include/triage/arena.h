// Linear (bump) arena over memory the caller owns (STYLE.md §4). Per-frame memory is one
// of these, reset every frame; temporaries use ArenaScope to rewind on scope exit. A full
// arena returns nullptr: it never falls back to the heap.
#pragma once

#include <cstddef>
#include <cstdint>
#include <new>
#include <type_traits>

#include "triage/assert.h"

namespace triage {

class LinearArena {
 public:
  LinearArena() = default;
  LinearArena(void* memory, size_t capacity) { reset_memory(memory, capacity); }

  void reset_memory(void* memory, size_t capacity) {
    base_ = static_cast<uint8_t*>(memory);
    capacity_ = memory ? capacity : 0;
    offset_ = 0;
    peak_ = 0;
  }

  // Returns nullptr when the request does not fit; the arena is then unchanged.
  void* allocate(size_t bytes, size_t alignment = alignof(std::max_align_t)) {
    TRIAGE_ASSERT(alignment != 0 && (alignment & (alignment - 1)) == 0, "alignment must be a power of two");
    const uintptr_t base = reinterpret_cast<uintptr_t>(base_);
    const uintptr_t cur = base + offset_;
    const uintptr_t aligned = (cur + (alignment - 1)) & ~(uintptr_t(alignment) - 1);
    const size_t pad = size_t(aligned - cur);
    if (base_ == nullptr || pad > capacity_ - offset_ || bytes > capacity_ - offset_ - pad) {
      return nullptr;
    }
    offset_ += pad + bytes;
    if (offset_ > peak_) peak_ = offset_;
    return reinterpret_cast<void*>(aligned);
  }

  // Value-initialised array of trivially destructible T (arenas never run destructors).
  template <class T>
  T* allocate_array(size_t count) {
    static_assert(std::is_trivially_destructible_v<T>, "arena memory is never destructed");
    if (count > (SIZE_MAX / sizeof(T))) return nullptr;
    void* p = allocate(sizeof(T) * count, alignof(T));
    if (!p) return nullptr;
    T* out = static_cast<T*>(p);
    for (size_t i = 0; i < count; ++i) new (out + i) T();
    return out;
  }

  void reset() { offset_ = 0; }
  size_t used() const { return offset_; }
  size_t capacity() const { return capacity_; }
  size_t peak() const { return peak_; }
  size_t remaining() const { return capacity_ - offset_; }

  // Rewind point for temporaries.
  size_t mark() const { return offset_; }
  void rewind(size_t mark) {
    TRIAGE_ASSERT(mark <= offset_, "rewind past the current offset");
    offset_ = mark;
  }

 private:
  uint8_t* base_ = nullptr;
  size_t capacity_ = 0;
  size_t offset_ = 0;
  size_t peak_ = 0;
};

// Rewinds the arena to where it was when the scope opened.
class ArenaScope {
 public:
  explicit ArenaScope(LinearArena& arena) : arena_(arena), mark_(arena.mark()) {}
  ~ArenaScope() { arena_.rewind(mark_); }
  ArenaScope(const ArenaScope&) = delete;
  ArenaScope& operator=(const ArenaScope&) = delete;

 private:
  LinearArena& arena_;
  size_t mark_;
};

}  // namespace triage
