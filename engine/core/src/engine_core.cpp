#include "triage/engine_core.h"

#include <cstdlib>

namespace triage {

EngineCore::~EngineCore() { shutdown(); }

Error EngineCore::init(const EngineDesc& desc, Clock clock) {
  if (block_) return Error::InvalidArgument;  // initialise once
  Result<EngineDesc> resolved = resolve_desc(desc);
  if (!resolved) return resolved.error;
  desc_ = resolved.value;
  clock_ = clock;

  const uint64_t total = desc_.persistent_arena_bytes + desc_.frame_arena_bytes;
  // The one allocation: 64-byte aligned so arena data can be cache-line aligned.
  block_ = std::aligned_alloc(64, size_t((total + 63) & ~uint64_t(63)));
  if (!block_) return Error::ArenaFull;
  auto* bytes = static_cast<uint8_t*>(block_);
  persistent_.reset_memory(bytes, size_t(desc_.persistent_arena_bytes));
  frame_.reset_memory(bytes + desc_.persistent_arena_bytes, size_t(desc_.frame_arena_bytes));

  texture_pool_ = Budget("texture_pool_bytes", desc_.texture_pool_bytes, Error::TexturePoolFull);
  upload_ = Budget("upload_bytes_per_frame", desc_.upload_bytes_per_frame, Error::UploadBudgetExceeded);
  envmap_slots_ = Budget("envmap_slots", desc_.envmap_slots, Error::EnvmapSlotsFull);
  elements_ = Budget("max_elements", desc_.max_elements, Error::ElementBudgetExceeded);
  // Room for every texture and cube map the engine can track, and its targets and buffers.
  if (Error e = gpu_.init(persistent_, desc_.max_textures + 2 * desc_.envmap_slots + 64, &texture_pool_,
                          desc_.envmap_bytes, desc_.render_target_bytes, desc_.buffer_bytes);
      e != Error::Ok) {
    shutdown();
    return e;
  }
  frame_index_ = 0;
  return Error::Ok;
}

void EngineCore::shutdown() {
  std::free(block_);
  block_ = nullptr;
  persistent_.reset_memory(nullptr, 0);
  frame_.reset_memory(nullptr, 0);
}

void EngineCore::begin_frame() {
  frame_.reset();
  if (!upload_period_started_) upload_.reset_use();
  upload_period_started_ = false;
}

void EngineCore::start_upload_period() {
  if (upload_period_started_) return;
  upload_.reset_use();
  upload_period_started_ = true;
}

void EngineCore::end_frame() { ++frame_index_; }

}  // namespace triage
