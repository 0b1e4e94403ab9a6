// The TextureIDMap pass (METHOD.md §4, paper §5.2.4.1): a low-resolution render of the scene
// with depth test into an RGBA32UI target holding, per pixel, object id, draw-pair id, the
// mip level λ the gold standard's sampler computes, and the illumination I (the pixel
// layout is TextureManager's, triage/texture_manager.h). The level is computed in the
// shader from the texture's size and the screen derivatives of its coordinates, as the
// GLES 3 specification defines the trilinear sampler's level (kSamplerLevelGlsl): the value
// the paper's level texture (level m holds m, sampled with the gold standard's sampler)
// returned, with no texture to hold; a bias of -log2(scale) makes the low-resolution pass
// report the level of the full-resolution frame. Read back asynchronously: glReadPixels into one of two
// pixel-buffer objects with a fence, mapped a frame later only once the fence has signalled,
// so the pass never stalls a frame.
#pragma once

#include <GLES3/gl3.h>

#include <cstdint>
#include <vector>

#include <glm/glm.hpp>

#include "triage/error.h"
#include "triage/gpu_memory.h"
#include "triage/pack_reader.h"

namespace triage::gpu {

class SceneGpu;

// GLSL (after the #version and precision lines): float sampler_level(vec2 uv, vec2 size,
// float bias, float max_level), the level λ a trilinear, mip-mapped sampler uses at `uv` for
// a texture of size.x × size.y texels and max_level + 1 levels (GLES 3.0 §3.8.10:
// ρ = max(|∂(u,v)/∂x|, |∂(u,v)/∂y|) in texels, λ = log2 ρ + bias, clamped to [0, max_level]).
// The ID pass records it; the mip debug view compares it with the resident level.
extern const char* const kSamplerLevelGlsl;

class IdMapPass {
 public:
  ~IdMapPass() { release(); }
  // width x height: the ID map; full_width: the frame it stands for; fov_scale: the ID map's
  // tan(fov/2) over the frame's (the prediction camera's guard band, >= 1). Together they set
  // the level bias, -log2(fov_scale · full_width / width): the level the frame's own sampler
  // computes. `gpu` (optional): the account charged with the target (render_targets) and the
  // two read-back buffers (buffers); GpuMemoryFull when they do not fit.
  [[nodiscard]] Error init(uint32_t width, uint32_t height, uint32_t full_width, GpuMemory* gpu = nullptr,
                           float fov_scale = 1.0f);
  void release();
  uint32_t width() const { return width_; }
  uint32_t height() const { return height_; }
  float level_bias() const { return bias_; }

  // Jitter [ours]: each pass is offset by a quarter of an ID-map pixel each way, in a 2 x 2
  // pattern (four passes sample as one map of twice the resolution), so that a surface
  // smaller than one pixel is sampled by some pass; the texture manager keeps the
  // coverage of the last passes (TextureManagerOptions::coverage_history). Off by default.
  static constexpr uint32_t kJitterPositions = 4;
  void set_jitter(bool on) { jitter_ = on; }
  // The offset of the next pass in ID-map pixels (0, 0 without jitter).
  glm::vec2 next_jitter() const;
  // Renders the scene from `view_projection` and starts the asynchronous read-back. Leaves
  // the ID map's frame buffer bound; the caller rebinds its own. `stamp` (the caller's frame
  // number) comes back with the pixels: mapped_stamp(). Skipped (nothing rendered) while both
  // read-backs are unconsumed or a render waits for its read-back.
  // With `read_back_now` false the read-back waits for read_back(): on llvmpipe glReadPixels
  // first finishes every draw submitted, so a caller starts it where the frame waits anyway.
  void render(SceneGpu& scene, const glm::mat4& view_projection, bool culling, uint64_t stamp = 0,
              bool read_back_now = true);
  // Starts the read-back of the last render (none: nothing). Leaves the read frame buffer bound.
  void read_back();
  bool unread() const { return unread_; }
  // Nothing rendered and not read back, nothing under way: a render now is not skipped.
  bool idle() const { return !unread_ && pending_ == 0; }
  // The oldest pending read-back if its fence has signalled (never waits): pixels, 4 words
  // each, valid until release_pixels(). nullptr when nothing is ready.
  const uint32_t* poll();
  // poll() would return pixels (the oldest read-back's fence has signalled; maps nothing).
  bool ready() const;
  void release_pixels();
  // The stamp the mapped pixels were rendered with (valid between poll() and release_pixels()).
  uint64_t mapped_stamp() const { return mapped_ < 2 ? stamp_[mapped_] : 0; }
  // The stamp of the oldest read-back under way, the next poll()'s (0 when none).
  uint64_t pending_stamp() const { return pending_ ? stamp_[(next_ + 2 - pending_) % 2] : 0; }
  // At init (it allocates): each pass records which of the scene's `objects` it drew (the
  // objects inside its frustum), for TextureManager::treat's `drawn`.
  void set_object_count(uint32_t objects);
  // The mapped pass's drawn objects, one byte each (nullptr without set_object_count; valid
  // between poll() and release_pixels()).
  const uint8_t* mapped_drawn() const {
    return mapped_ < 2 && !drawn_[mapped_].empty() ? drawn_[mapped_].data() : nullptr;
  }
  // Renders and reads back synchronously (tests, debug views).
  const uint32_t* render_now(SceneGpu& scene, const glm::mat4& vp, bool culling);
  uint32_t frames_behind() const { return pending_; }
  GLuint framebuffer() const { return fbo_; }

 private:
  // The oldest pending read-back's slot, and whether its fence has signalled (none mapped now).
  bool oldest_signalled(uint32_t* slot) const;
  uint32_t width_ = 0, height_ = 0;
  float bias_ = 0;
  GLuint fbo_ = 0, color_ = 0, depth_ = 0, program_ = 0;
  GLint u_mvp_ = -1, u_size_ = -1, u_max_level_ = -1, u_bias_ = -1, u_object_ = -1, u_pair_ = -1,
        u_textured_ = -1;
  GLuint pbo_[2] = {0, 0};
  GpuMemory* gpu_ = nullptr;
  GLsync fence_[2] = {nullptr, nullptr};
  uint64_t stamp_[2] = {0, 0};
  std::vector<uint8_t> drawn_[2];  // per read-back slot: the objects its pass drew
  uint32_t next_ = 0, pending_ = 0, mapped_ = 2;
  bool jitter_ = false;
  bool unread_ = false;  // rendered, its read-back not started
  uint32_t passes_ = 0;
};

}  // namespace triage::gpu
