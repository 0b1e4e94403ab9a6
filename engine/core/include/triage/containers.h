// Fixed-capacity containers over arena memory (STYLE.md §4, §6). Capacity is set once at
// init; a full container reports ContainerFull instead of growing. Element types must be
// trivially destructible, since arenas never run destructors.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <functional>
#include <type_traits>
#include <utility>

#include "triage/arena.h"
#include "triage/assert.h"
#include "triage/error.h"

namespace triage {

template <class T>
class FixedArray {
  static_assert(std::is_trivially_destructible_v<T>);

 public:
  Error init(LinearArena& arena, size_t capacity) {
    data_ = arena.allocate_array<T>(capacity);
    if (!data_ && capacity) return Error::ArenaFull;
    capacity_ = capacity;
    size_ = 0;
    return Error::Ok;
  }

  [[nodiscard]] Error push_back(const T& v) {
    if (size_ == capacity_) return Error::ContainerFull;
    data_[size_++] = v;
    return Error::Ok;
  }
  void pop_back() {
    TRIAGE_ASSERT(size_ > 0, "pop_back on an empty array");
    --size_;
  }
  // Order is not kept: the last element takes the removed one's place. O(1).
  void swap_remove(size_t i) {
    TRIAGE_ASSERT(i < size_, "swap_remove out of range");
    data_[i] = data_[size_ - 1];
    --size_;
  }
  void clear() { size_ = 0; }

  T& operator[](size_t i) {
    TRIAGE_ASSERT(i < size_, "index out of range");
    return data_[i];
  }
  const T& operator[](size_t i) const {
    TRIAGE_ASSERT(i < size_, "index out of range");
    return data_[i];
  }
  T* begin() { return data_; }
  T* end() { return data_ + size_; }
  const T* begin() const { return data_; }
  const T* end() const { return data_ + size_; }
  T* data() { return data_; }
  size_t size() const { return size_; }
  size_t capacity() const { return capacity_; }
  bool empty() const { return size_ == 0; }
  bool full() const { return size_ == capacity_; }

 private:
  T* data_ = nullptr;
  size_t capacity_ = 0;
  size_t size_ = 0;
};

// Binary max-heap by `Less` (std::less gives the largest on top, like std::priority_queue).
template <class T, class Less = std::less<T>>
class BinaryHeap {
  static_assert(std::is_trivially_destructible_v<T>);

 public:
  Error init(LinearArena& arena, size_t capacity, Less less = Less()) {
    less_ = less;
    return items_.init(arena, capacity);
  }

  [[nodiscard]] Error push(const T& v) {
    if (Error e = items_.push_back(v); e != Error::Ok) return e;
    sift_up(items_.size() - 1);
    return Error::Ok;
  }
  const T& top() const {
    TRIAGE_ASSERT(!items_.empty(), "top of an empty heap");
    return items_[0];
  }
  T pop() {
    TRIAGE_ASSERT(!items_.empty(), "pop from an empty heap");
    T out = items_[0];
    items_[0] = items_[items_.size() - 1];
    items_.pop_back();
    if (!items_.empty()) sift_down(0);
    return out;
  }
  void clear() { items_.clear(); }
  size_t size() const { return items_.size(); }
  size_t capacity() const { return items_.capacity(); }
  bool empty() const { return items_.empty(); }

  // Bulk building in O(n): append without ordering, then make_heap() once before use.
  [[nodiscard]] Error push_unordered(const T& v) { return items_.push_back(v); }
  void make_heap() {
    for (size_t i = items_.size() / 2; i-- > 0;) sift_down(i);
  }

 private:
  void sift_up(size_t i) {
    while (i > 0) {
      const size_t parent = (i - 1) / 2;
      if (!less_(items_[parent], items_[i])) break;
      std::swap(items_[parent], items_[i]);
      i = parent;
    }
  }
  void sift_down(size_t i) {
    const size_t n = items_.size();
    for (;;) {
      const size_t l = 2 * i + 1, r = l + 1;
      size_t best = i;
      if (l < n && less_(items_[best], items_[l])) best = l;
      if (r < n && less_(items_[best], items_[r])) best = r;
      if (best == i) return;
      std::swap(items_[i], items_[best]);
      i = best;
    }
  }
  FixedArray<T> items_;
  Less less_{};
};

// 64-bit mix (splitmix64 finaliser) as the default hash for integer keys.
struct IntHash {
  uint64_t operator()(uint64_t x) const {
    x ^= x >> 30;
    x *= 0xbf58476d1ce4e5b9ull;
    x ^= x >> 27;
    x *= 0x94d049bb133111ebull;
    x ^= x >> 31;
    return x;
  }
};

// Open-addressing hash map, linear probing, backward-shift deletion (no tombstones, so
// probe lengths stay short under churn). Capacity is rounded up to a power of two and
// the map refuses inserts past 7/8 load, so a probe always terminates.
template <class K, class V, class Hash = IntHash>
class HashMap {
  static_assert(std::is_trivially_destructible_v<K> && std::is_trivially_destructible_v<V>);

 public:
  Error init(LinearArena& arena, size_t max_items) {
    size_t cap = 8;
    while (cap - cap / 8 < max_items) cap <<= 1;
    keys_ = arena.allocate_array<K>(cap);
    values_ = arena.allocate_array<V>(cap);
    used_ = arena.allocate_array<uint8_t>(cap);
    if (!keys_ || !values_ || !used_) return Error::ArenaFull;
    mask_ = cap - 1;
    size_ = 0;
    max_items_ = cap - cap / 8;
    return Error::Ok;
  }

  // Inserts or overwrites.
  [[nodiscard]] Error insert(const K& key, const V& value) {
    size_t i = hash_(key) & mask_;
    while (used_[i]) {
      if (keys_[i] == key) {
        values_[i] = value;
        return Error::Ok;
      }
      i = (i + 1) & mask_;
    }
    if (size_ >= max_items_) return Error::ContainerFull;
    used_[i] = 1;
    keys_[i] = key;
    values_[i] = value;
    ++size_;
    return Error::Ok;
  }

  V* find(const K& key) {
    size_t i = hash_(key) & mask_;
    while (used_[i]) {
      if (keys_[i] == key) return &values_[i];
      i = (i + 1) & mask_;
    }
    return nullptr;
  }
  const V* find(const K& key) const { return const_cast<HashMap*>(this)->find(key); }

  bool erase(const K& key) {
    size_t i = hash_(key) & mask_;
    while (used_[i] && !(keys_[i] == key)) i = (i + 1) & mask_;
    if (!used_[i]) return false;
    // Backward shift: pull later members of the probe run into the hole.
    size_t hole = i;
    size_t j = i;
    for (;;) {
      j = (j + 1) & mask_;
      if (!used_[j]) break;
      const size_t home = hash_(keys_[j]) & mask_;
      // Move j into the hole unless its home lies cyclically in (hole, j].
      const bool home_between = hole <= j ? (hole < home && home <= j) : (hole < home || home <= j);
      if (!home_between) {
        keys_[hole] = keys_[j];
        values_[hole] = values_[j];
        hole = j;
      }
    }
    used_[hole] = 0;
    --size_;
    return true;
  }

  void clear() {
    std::memset(used_, 0, mask_ + 1);
    size_ = 0;
  }
  size_t size() const { return size_; }
  size_t max_items() const { return max_items_; }

  template <class F>
  void for_each(F&& f) const {
    for (size_t i = 0; i <= mask_; ++i)
      if (used_[i]) f(keys_[i], values_[i]);
  }

 private:
  K* keys_ = nullptr;
  V* values_ = nullptr;
  uint8_t* used_ = nullptr;
  size_t mask_ = 0;
  size_t size_ = 0;
  size_t max_items_ = 0;
  Hash hash_{};
};

}  // namespace triage
