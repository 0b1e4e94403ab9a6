#include "triage/engine_desc.h"

namespace triage {

namespace {
template <class T>
void default_if_zero(T& v, T d) {
  if (v == 0) v = d;
}
}  // namespace

Result<EngineDesc> resolve_desc(const EngineDesc& in) {
  using L = EngineLimits;
  EngineDesc d = in;
  default_if_zero(d.texture_pool_bytes, L::kDefaultTexturePoolBytes);
  default_if_zero(d.upload_bytes_per_frame, L::kDefaultUploadBytesPerFrame);
  default_if_zero(d.envmap_slots, L::kDefaultEnvmapSlots);
  default_if_zero(d.max_elements, L::kDefaultMaxElements);
  default_if_zero(d.frame_arena_bytes, L::kDefaultFrameArenaBytes);
  default_if_zero(d.persistent_arena_bytes, L::kDefaultPersistentArenaBytes);
  default_if_zero(d.max_textures, L::kDefaultMaxTextures);
  default_if_zero(d.max_objects, L::kDefaultMaxObjects);
  default_if_zero(d.allocator_slice_us, L::kDefaultAllocatorSliceUs);
  default_if_zero(d.io_workers, L::kDefaultIoWorkers);
  // The GPU budgets' defaults follow what the fields above make the engine hold at most.
  default_if_zero(d.envmap_bytes, (uint64_t(d.envmap_slots) + 2) * L::kDefaultEnvmapBytesPerCube);
  default_if_zero(d.render_target_bytes, L::kDefaultRenderTargetBytes);
  default_if_zero(d.buffer_bytes,
                  uint64_t(d.max_elements) * L::kVertexBytesPerElement + L::kDefaultReadbackBufferBytes);

  if (d.texture_pool_bytes > L::kMaxTexturePoolBytes) return Error::InvalidDescription;
  if (d.upload_bytes_per_frame > L::kMaxUploadBytesPerFrame) return Error::InvalidDescription;
  if (d.envmap_slots > L::kMaxEnvmapSlots) return Error::InvalidDescription;
  if (d.max_elements > L::kMaxElements) return Error::InvalidDescription;
  if (d.frame_arena_bytes > L::kMaxArenaBytes || d.frame_arena_bytes < L::kMinFrameArenaBytes)
    return Error::InvalidDescription;
  if (d.persistent_arena_bytes > L::kMaxArenaBytes || d.persistent_arena_bytes < L::kMinPersistentArenaBytes)
    return Error::InvalidDescription;
  if (d.max_textures > L::kMaxTextures || d.max_objects > L::kMaxObjects) return Error::InvalidDescription;
  if (d.allocator_slice_us > L::kMaxAllocatorSliceUs) return Error::InvalidDescription;
  if (d.io_workers > L::kMaxIoWorkers || d.staging_bytes > L::kMaxArenaBytes)
    return Error::InvalidDescription;
  if (d.envmap_bytes > L::kMaxGpuBytes || d.render_target_bytes > L::kMaxGpuBytes ||
      d.buffer_bytes > L::kMaxGpuBytes)
    return Error::InvalidDescription;
  return d;
}

}  // namespace triage
