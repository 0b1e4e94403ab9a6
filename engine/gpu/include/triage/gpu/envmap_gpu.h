// Environment maps on the GPU (METHOD.md §3): cube-map storage, the normalised Phong-lobe
// prefilter as a render pass, and read-back for the quality estimate and for tests. The
// prefilter integrates (n+1)/(2π)·max(0, R·ω)^n by filtered importance sampling: a fixed
// number of directions drawn from the lobe, each read from the source's mip level that
// matches the solid angle it stands for — a constant cost per texel whatever the lobe, a
// uniform environment kept exactly uniform, and within a few per cent of the brute-force sum
// (envmap::prefilter_phong, the CPU reference; tests/test_envmap_gl.cpp).
#pragma once

#include <GLES3/gl3.h>

#include <cstdint>
#include <vector>

#include <glm/glm.hpp>

#include "triage/engine_core.h"
#include "triage/envmap.h"
#include "triage/error.h"

namespace triage::gpu {

// RGBA16F where the context can render to it (EXT_color_buffer_half_float or
// EXT_color_buffer_float), else sRGB8 — the colour format of every cube map here.
GLenum cube_format();
// Levels of a full mip chain of a cube `size` texels a side (size, size/2, …, 1).
uint32_t cube_level_count(uint32_t size);
// A cube map of `size` texels a side with `levels` levels (trilinear when more than one),
// edges clamped. `gpu` (optional): charged to its envmaps budget; 0 (and *error =
// GpuMemoryFull) when it does not fit.
// `budget`: which of gpu's budgets pays (the joint decision's maps are the texture pool's; the
// error is then that budget's, TexturePoolFull).
GLuint create_cube(uint32_t size, uint32_t levels = 1, GpuMemory* gpu = nullptr, Error* error = nullptr,
                   GpuBudget budget = GpuBudget::EnvMaps);
// Bytes of such a cube map: 6 faces of every level at cube_format().
uint64_t cube_bytes(uint32_t size, uint32_t levels);
// Deletes a cube map and credits what create_cube charged (gpu the same, or null); cube = 0.
void delete_cube(GLuint& cube, GpuMemory* gpu);
// Uploads a CPU cube map (linear RGB) into level 0 of `cube` (created by create_cube). This
// and read_cube stage through the heap: load time, tests.
void upload_cube(GLuint cube, const envmap::CubeMap& map);
// Reads every face of level `level` (`size` texels a side) of `cube` back (linear RGB).
Error read_cube(GLuint cube, uint32_t size, envmap::CubeMap& out, uint32_t level = 0);

// Read-back of cube maps up to a size fixed at init, through a pixel-pack buffer allocated
// there: start() queues the six faces' glReadPixels into it with a fence, poll() maps it once
// the fence has signalled (never waiting unless asked), so the frame loop reads each refreshed
// map for its quality estimate without stalling and without allocating.
class CubeReader {
 public:
  ~CubeReader() { release(); }
  // `gpu` (optional): the buffer is charged to its buffers budget (GpuMemoryFull).
  [[nodiscard]] Error init(uint32_t max_size, GpuMemory* gpu = nullptr);
  void release();
  [[nodiscard]] Error start(GLuint cube, uint32_t level, uint32_t size);
  // True once the read-back started last has arrived (map() then holds it); `wait`: blocks
  // until it has. False with nothing started.
  bool poll(bool wait = false);
  bool pending() const { return fence_ != nullptr; }
  // start() and poll(true): load time, tests.
  [[nodiscard]] Error read(GLuint cube, uint32_t level, uint32_t size);
  const envmap::CubeMap& map() const { return map_; }

 private:
  GLuint fbo_ = 0, pbo_ = 0;
  GpuMemory* gpu_ = nullptr;
  GLsync fence_ = nullptr;
  uint32_t capacity_ = 0, size_ = 0;
  bool half_ = false;
  envmap::CubeMap map_;
};

class SceneGpu;

// Rendering the scene into a cube map from a point (the object's centre), the six faces with
// 90° views in GL's face orientation, into one capture cube with its own depth buffer.
class CubeCapture {
 public:
  ~CubeCapture() { release(); }
  // `gpu` (optional): the capture cube (envmaps) and its depth (render_targets) are charged.
  [[nodiscard]] Error init(uint32_t size, GpuMemory* gpu = nullptr);
  void release();
  uint32_t size() const { return size_; }
  GLuint cube() const { return cube_; }
  // near/far: clip distances from the centre. Binds framebuffer 0 when done. The capture
  // shows the scene's diffuse solution (no specular term); after the last face the cube's
  // mip chain is rebuilt for the prefilter.
  [[nodiscard]] Error capture(SceneGpu& scene, const glm::vec3& centre, float near, float far,
                              uint32_t skip_object);
  // One face of it: the renderer's time-sliced refresh does a face per step.
  [[nodiscard]] Error capture_face(SceneGpu& scene, const glm::vec3& centre, float near, float far,
                                   uint32_t skip_object, uint32_t face);

 private:
  uint32_t size_ = 0;
  GLuint cube_ = 0, fbo_ = 0, depth_ = 0;
  GpuMemory* gpu_ = nullptr;
};

// The environment-map slots: EngineDesc::envmap_slots cube maps created once at init, each
// with a full mip chain (a map filtered for a wide lobe lives in the coarser level that lobe
// needs, envmap::face_size_for_lobe). The hard budget is the engine's envmap_slots Budget,
// checked on every take. No GL object is created after init.
class EnvMapSlots {
 public:
  static constexpr uint32_t kMaxSlots = EngineLimits::kMaxEnvmapSlots;
  ~EnvMapSlots() { release(); }
  // min(the budget's limit, wanted) cubes: a scene with fewer glossy objects than slots
  // creates only what it can use.
  [[nodiscard]] Error init(EngineCore& engine, uint32_t face_size, uint32_t wanted = kMaxSlots);
  void release();
  // A free slot, or EnvmapSlotsFull when every slot is taken.
  [[nodiscard]] Error acquire(uint32_t* slot);
  void give_back(uint32_t slot);
  GLuint cube(uint32_t slot) const { return cubes_[slot]; }
  uint32_t capacity() const { return count_; }
  uint32_t face_size() const { return size_; }

 private:
  EngineCore* engine_ = nullptr;
  GLuint cubes_[kMaxSlots] = {};
  bool taken_[kMaxSlots] = {};
  uint32_t count_ = 0, size_ = 0;
};

class CubePrefilter {
 public:
  ~CubePrefilter() { release(); }
  [[nodiscard]] Error init();
  void release();
  // Level target_level (face size target_size) of target = source (face size source_size at
  // level 0, its mip chain read where the lobe is wide) filtered with exponent n. Binds
  // framebuffer 0 when done.
  [[nodiscard]] Error run(GLuint source, uint32_t source_size, GLuint target, uint32_t target_size, float n,
                          uint32_t target_level = 0);
  // One face of it (the time-sliced refresh).
  [[nodiscard]] Error run_face(GLuint source, uint32_t source_size, GLuint target, uint32_t target_size,
                               uint32_t target_level, float n, uint32_t face);

 private:
  GLuint program_ = 0, fbo_ = 0, vao_ = 0;
  GLint u_src_ = -1, u_face_ = -1, u_n_ = -1, u_src_size_ = -1, u_dst_size_ = -1;
};

}  // namespace triage::gpu
