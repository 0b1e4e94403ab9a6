// Environment maps on the GPU (METHOD.md §3): cube-map storage, the normalised Phong-lobe
// prefilter as a render pass, and read-back for the quality estimate and for tests. The
// prefilter sums every source texel weighted by (n+1)/(2π)·max(0, R·ω)^n·Δω and divides by
// the summed weights, exactly as envmap::prefilter_phong (the CPU reference) does, so a
// uniform environment stays uniform. Source maps are small (a face size chosen from the
// lobe, envmap::face_size_for_lobe), which keeps the brute-force sum cheap.
#pragma once

#include <GLES3/gl3.h>

#include <cstdint>

#include <glm/glm.hpp>

#include "triage/engine_core.h"
#include "triage/envmap.h"
#include "triage/error.h"

namespace triage::run {

// RGBA16F where the context can render to it (EXT_color_buffer_half_float or
// EXT_color_buffer_float), else sRGB8 — the colour format of every cube map here.
GLenum cube_format();
// A cube map of `size` texels a side with one level, linear filtering, edges clamped.
GLuint create_cube(uint32_t size);
// Uploads a CPU cube map (linear RGB) into `cube` (created by create_cube). This and
// read_cube stage through the heap: load time, quality estimates off the frame loop, tests.
void upload_cube(GLuint cube, const envmap::CubeMap& map);
// Reads every face of `cube` back (linear RGB).
Error read_cube(GLuint cube, uint32_t size, envmap::CubeMap& out);

class SceneGpu;

// Rendering the scene into a cube map from a point (the object's centre), the six faces with
// 90° views in GL's face orientation, into one capture cube with its own depth buffer.
class CubeCapture {
 public:
  ~CubeCapture() { release(); }
  [[nodiscard]] Error init(uint32_t size);
  void release();
  uint32_t size() const { return size_; }
  GLuint cube() const { return cube_; }
  // near/far: clip distances from the centre. Binds framebuffer 0 when done.
  [[nodiscard]] Error capture(SceneGpu& scene, const glm::vec3& centre, float near, float far,
                              uint32_t skip_object);

 private:
  uint32_t size_ = 0;
  GLuint cube_ = 0, fbo_ = 0, depth_ = 0;
};

// The environment-map slots: EngineDesc::envmap_slots cube maps created once at init (the
// hard budget is the engine's envmap_slots Budget, checked on every take). No GL object is
// created after init.
class EnvMapSlots {
 public:
  static constexpr uint32_t kMaxSlots = EngineLimits::kMaxEnvmapSlots;
  ~EnvMapSlots() { release(); }
  [[nodiscard]] Error init(EngineCore& engine, uint32_t face_size);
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
  // target (face size target_size) = source (face size source_size) filtered with exponent n.
  // Binds framebuffer 0 when done.
  [[nodiscard]] Error run(GLuint source, uint32_t source_size, GLuint target, uint32_t target_size, float n);

 private:
  GLuint program_ = 0, fbo_ = 0, vao_ = 0;
  GLint u_src_ = -1, u_face_ = -1, u_n_ = -1, u_src_size_ = -1, u_dst_size_ = -1;
};

}  // namespace triage::run
