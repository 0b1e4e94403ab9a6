#include "triage/gpu_memory.h"

#include "triage/assert.h"

namespace triage {

const char* gpu_budget_name(GpuBudget b) {
  switch (b) {
    case GpuBudget::Textures: return "textures";
    case GpuBudget::EnvMaps: return "envmaps";
    case GpuBudget::RenderTargets: return "render_targets";
    case GpuBudget::Buffers: return "buffers";
    case GpuBudget::kCount: break;
  }
  return "unknown";
}

Error GpuMemory::init(LinearArena& arena, uint32_t capacity, Budget* textures, uint64_t envmap_bytes,
                      uint64_t render_target_bytes, uint64_t buffer_bytes) {
  if (!textures || capacity == 0) return Error::InvalidArgument;
  objects_ = arena.allocate_array<GpuObject>(capacity);
  if (!objects_) return Error::ArenaFull;
  if (Error e = index_.init(arena, capacity); e != Error::Ok) return e;
  capacity_ = capacity;
  count_ = 0;
  textures_ = textures;
  own_[uint32_t(GpuBudget::EnvMaps)] = Budget("envmap_bytes", envmap_bytes, Error::GpuMemoryFull);
  own_[uint32_t(GpuBudget::RenderTargets)] =
      Budget("render_target_bytes", render_target_bytes, Error::GpuMemoryFull);
  own_[uint32_t(GpuBudget::Buffers)] = Budget("buffer_bytes", buffer_bytes, Error::GpuMemoryFull);
  used_ = peak_ = 0;
  return Error::Ok;
}

int32_t GpuMemory::find(GpuKind kind, uint32_t name) const {
  const uint32_t* i = index_.find(key(kind, name));
  return i ? int32_t(*i) : -1;
}

Error GpuMemory::charge(GpuKind kind, uint32_t name, GpuBudget budget, uint64_t bytes) {
  if (!textures_ || name == 0 || budget == GpuBudget::kCount) return Error::InvalidArgument;
  const int32_t i = find(kind, name);
  if (i < 0 && count_ == capacity_) return Error::ContainerFull;
  const GpuBudget b = i >= 0 ? objects_[i].budget : budget;
  if (Error e = pool_mut(b).take(bytes); e != Error::Ok) return e;
  uint32_t at = uint32_t(i);
  if (i < 0) {  // room checked above: count_ < capacity_ <= the map's items
    at = count_++;
    objects_[at] = GpuObject{name, kind, b, 0};
    (void)index_.insert(key(kind, name), at);
  }
  objects_[at].bytes += bytes;
  used_ += bytes;
  if (used_ > peak_) peak_ = used_;
  return Error::Ok;
}

void GpuMemory::credit(GpuKind kind, uint32_t name, uint64_t bytes) {
  const int32_t i = find(kind, name);
  TRIAGE_ASSERT(i >= 0, "GPU memory credited for an object never charged");
  if (i < 0) return;
  GpuObject& o = objects_[i];
  TRIAGE_ASSERT(bytes <= o.bytes, "GPU object credited more than it holds");
  if (bytes > o.bytes) bytes = o.bytes;
  pool_mut(o.budget).give(bytes);
  o.bytes -= bytes;
  used_ -= bytes;
}

void GpuMemory::release(GpuKind kind, uint32_t name) {
  const int32_t i = find(kind, name);
  if (i < 0) return;  // never charged (creation failed before its storage)
  credit(kind, name, objects_[i].bytes);
  index_.erase(key(kind, name));
  objects_[i] = objects_[--count_];  // the last record takes its place
  if (uint32_t(i) < count_) (void)index_.insert(key(objects_[i].kind, objects_[i].name), uint32_t(i));
}

uint64_t GpuMemory::limit() const {
  uint64_t sum = 0;
  for (uint32_t b = 0; b < kBudgets; ++b) sum += pool(GpuBudget(b)).limit();
  return sum;
}

uint64_t GpuMemory::bytes_of(GpuKind kind, uint32_t name) const {
  const int32_t i = find(kind, name);
  return i < 0 ? 0 : objects_[i].bytes;
}

}  // namespace triage
