// The engine's memory and budgets, created once from an EngineDesc. init() allocates the
// arenas (one block, split into the persistent and frame arenas); the other parts allocate
// what they hold at load (the scene, the residency controller and its threads, the renderer),
// and a steady frame makes no C++ allocation (counted in the real loop: test_residency's
// SteadyFramesAllocateNothing…, mallocs printed; test_alloc counts a synthetic loop).
#pragma once

#include <cstdint>

#include "triage/arena.h"
#include "triage/budget.h"
#include "triage/clock.h"
#include "triage/engine_desc.h"
#include "triage/error.h"
#include "triage/gpu_memory.h"

namespace triage {

class EngineCore {
 public:
  EngineCore() = default;
  ~EngineCore();
  EngineCore(const EngineCore&) = delete;
  EngineCore& operator=(const EngineCore&) = delete;

  // Resolves the description, allocates the arenas and sets every budget's limit.
  [[nodiscard]] Error init(const EngineDesc& desc, Clock clock);
  void shutdown();
  bool initialized() const { return block_ != nullptr; }

  // Start of a frame: the frame arena is reset, and the per-frame upload budget restarts unless
  // the wait before the frame has already started it (start_upload_period).
  void begin_frame();
  // The next frame's upload budget, started after this frame's draw: the loop's wait for its
  // display streams in it (ResidencyController::idle), so that what the wait uploads is drawn by
  // the next frame and counted in its budget; begin_frame() then keeps it. Once per frame.
  void start_upload_period();
  // End of a frame: the frame index advances. (The frame's time-sliced work is the residency
  // controller's, on its one TimeSliceScheduler: docs/architecture.md#time-slicing.)
  void end_frame();

  const EngineDesc& desc() const { return desc_; }
  LinearArena& persistent_arena() { return persistent_; }
  LinearArena& frame_arena() { return frame_; }
  const Clock& clock() const { return clock_; }
  uint64_t frame_index() const { return frame_index_; }

  Budget& texture_pool() { return texture_pool_; }
  Budget& upload() { return upload_; }
  Budget& envmap_slots() { return envmap_slots_; }
  Budget& elements() { return elements_; }
  // Every GL object's bytes (the texture pool among them): triage/gpu_memory.h.
  GpuMemory& gpu() { return gpu_; }
  const GpuMemory& gpu() const { return gpu_; }

 private:
  EngineDesc desc_{};
  Clock clock_{};
  void* block_ = nullptr;
  LinearArena persistent_;
  LinearArena frame_;
  Budget texture_pool_;
  Budget upload_;
  Budget envmap_slots_;
  Budget elements_;
  GpuMemory gpu_;
  uint64_t frame_index_ = 0;
  bool upload_period_started_ = false;  // by the wait before the next frame
};

}  // namespace triage
