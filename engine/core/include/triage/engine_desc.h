// One description sizes every pool and budget, once, at start-up (STYLE.md §2). A zero
// field means "use the default"; resolve_desc() is the single place defaults are chosen.
// Each field says what happens when it runs out. docs/budgets.md restates this table.
#pragma once

#include <cstdint>

#include "triage/error.h"

namespace triage {

struct EngineDesc {
  // Bytes of GPU texture storage for diffuse mip levels. Out: the allocator drops the
  // levels that lose least quality per byte (never the coarsest tail). Default 64 MiB.
  uint64_t texture_pool_bytes = 0;
  // Bytes streamed from the pack into the texture pool per frame (read + decompress +
  // upload). Out: remaining residency changes wait for the next frame. Default 4 MiB.
  uint64_t upload_bytes_per_frame = 0;
  // Environment-map cube slots, preallocated. Out: the lowest-quality maps fall back to a
  // shared static map. Default 8.
  uint32_t envmap_slots = 0;
  // Polygons / radiosity elements loaded. Out: the radiosity mesh is loaded at the element
  // count that fits (stored collapse order), never more. Default 262 144.
  uint32_t max_elements = 0;
  // Per-frame linear arena, reset each frame. Out: the frame's transient request fails
  // with ArenaFull (never the heap). Default 4 MiB.
  uint64_t frame_arena_bytes = 0;
  // Arena for everything loaded once: pack directories, tables, meshes, pools.
  // Out: loading fails with PackTooLarge. Default 32 MiB.
  uint64_t persistent_arena_bytes = 0;
  // Textures (and objects) the engine can track. Out: PackTooLarge. Default 4096.
  uint32_t max_textures = 0;
  uint32_t max_objects = 0;
  // GPU bytes, beside the texture pool, that the engine's GL objects may hold (docs/budgets.md):
  // cube maps of the environment maps (slots, fallback, capture); render targets and
  // renderbuffers (the frame, the ID map, the capture's depth); buffers (vertices, the ID
  // map's read-back). Every object is charged when created and credited when deleted
  // (triage/gpu_memory.h). Out: its creation fails with GpuMemoryFull. Defaults: what the
  // rest of the description needs at most: (envmap_slots + 2) cube maps of the largest face
  // (256², RGBA16F, full chain: 4 MiB each); 1 GiB of targets (an 8192² frame and its
  // quarter-resolution ID map); the vertex buffer at max_elements (6 vertices of 60 B per
  // element) and 64 MiB of read-back buffers.
  uint64_t envmap_bytes = 0;
  uint64_t render_target_bytes = 0;
  uint64_t buffer_bytes = 0;
  // Time the allocator's tasks may take per frame, in microseconds. Out: the work resumes
  // next frame. Default 2000 us (the paper: "a couple of ms per frame at most").
  uint32_t allocator_slice_us = 0;
  // I/O worker threads that read and decompress texture levels for the streamer, started
  // once at init. Out (all busy): requests wait in the streamer's queue. Default 1.
  uint32_t io_workers = 0;
  // Bytes of the staging ring the workers decompress levels into, allocated once when the
  // scene loads (with one compressed-frame buffer per worker). Out: reads wait until the frame
  // thread has uploaded what is staged. 0: twice the largest level the scene uses (only the
  // streamer knows the pack; it resolves this one). Smaller than that largest level:
  // StagingTooSmall at load.
  uint64_t staging_bytes = 0;
  // The streamer's GL work (storage creation, GPU copies, level uploads) runs on one upload
  // thread with a context shared with the frame's (started at init; docs/budgets.md). True:
  // on the frame thread instead, inside the allocator slice (also what happens where no
  // shared context can be made).
  bool upload_on_frame_thread = false;
};

// The frame loop's defaults, stated once (docs/api.md#command-line-options): the residency
// controller's, the prediction camera's, the runtime's and every program's options take them
// from here.
struct FrameLoopDefaults {
  static constexpr uint32_t kIdMapScale = 4;       // the ID map: 1/4 of the frame each way
  // The ID pass every frame. Rule: a texture that enters the predicted view is sampled at its
  // level by the frame the viewer's own view reaches it when the map's age (every N frames:
  // N - 1) and the streaming's depth in real time (2 frames: the read-back and decision, then
  // the uploads applied, when the reads are in by the pump after the decision's draw) add up
  // to no more than the prediction's lead: (N - 1) + 2 <= 2.
  // (docs/results.md, "The ID pass every frame".)
  static constexpr uint32_t kIdMapEvery = 1;
  static constexpr float kPredictFrames = 2.0f;    // the ID map's camera 2 frames ahead
  static constexpr float kGuardBand = 1.25f;       // its field of view 1.25 x the frame's
  static constexpr uint32_t kCoverageHistory = 4;  // coverage kept over the last 4 maps
};

// Defaults, and the limits above which a value is refused as absurd.
struct EngineLimits {
  static constexpr uint64_t kDefaultTexturePoolBytes = 64ull << 20;
  static constexpr uint64_t kDefaultUploadBytesPerFrame = 4ull << 20;
  static constexpr uint32_t kDefaultEnvmapSlots = 8;
  static constexpr uint32_t kDefaultMaxElements = 262144;
  static constexpr uint64_t kDefaultFrameArenaBytes = 4ull << 20;
  static constexpr uint64_t kDefaultPersistentArenaBytes = 32ull << 20;
  static constexpr uint32_t kDefaultMaxTextures = 4096;
  static constexpr uint32_t kDefaultMaxObjects = 4096;
  static constexpr uint32_t kDefaultAllocatorSliceUs = 2000;
  static constexpr uint32_t kDefaultIoWorkers = 1;
  // Defaults of the GPU budgets beside the pool (see EngineDesc): per env-map slot (and for
  // the fallback and the capture cube), the render targets, and the buffers beside the vertex
  // buffer, which is sized to the element budget at kVertexBytesPerElement (90 MiB at the
  // default 262 144 elements).
  static constexpr uint64_t kDefaultEnvmapBytesPerCube = 6ull * 87381 * 8;  // 256² + … + 1², RGBA16F
  static constexpr uint64_t kDefaultRenderTargetBytes = 1ull << 30;
  static constexpr uint64_t kVertexBytesPerElement = 6 * 60;
  static constexpr uint64_t kDefaultReadbackBufferBytes = 64ull << 20;

  static constexpr uint64_t kMaxTexturePoolBytes = 64ull << 30;    // 64 GiB
  static constexpr uint64_t kMaxUploadBytesPerFrame = 4ull << 30;  // 4 GiB
  static constexpr uint32_t kMaxEnvmapSlots = 256;
  static constexpr uint32_t kMaxElements = 1u << 26;
  static constexpr uint64_t kMaxArenaBytes = 16ull << 30;  // 16 GiB
  static constexpr uint32_t kMaxTextures = 65535;          // handle slot bits
  static constexpr uint32_t kMaxObjects = 65535;
  static constexpr uint32_t kMaxAllocatorSliceUs = 1000000;  // 1 s
  static constexpr uint32_t kMaxIoWorkers = 8;
  static constexpr uint64_t kMaxGpuBytes = 64ull << 30;  // each GPU budget: 64 GiB
  // Smallest arenas that can still hold the engine's own bookkeeping.
  static constexpr uint64_t kMinFrameArenaBytes = 64ull << 10;
  static constexpr uint64_t kMinPersistentArenaBytes = 1ull << 20;
};

// Fills zero fields with defaults and checks every field against EngineLimits.
// Returns InvalidDescription for a value that is absurd or too small to work.
Result<EngineDesc> resolve_desc(const EngineDesc& desc);

}  // namespace triage
