// The TextureIDMap pass (METHOD.md §4, paper §5.2.4.1): a low-resolution render of the scene
// with depth test into an RGBA32UI target holding, per pixel, object id, draw-pair id, the
// mip level λ the gold standard's sampler computes, and the illumination I (the pixel
// layout is TextureManager's, triage/texture_manager.h). The level is recorded the paper's
// way: a level texture of the same size as the scene texture, whose level m holds m, is
// sampled trilinearly with the gold standard's sampler state, so the value is the sampler's
// own level choice; a bias of -log2(scale) makes the low-resolution pass report the level
// of the full-resolution frame. Read back asynchronously: glReadPixels into one of two
// pixel-buffer objects with a fence, mapped a frame later only once the fence has signalled,
// so the pass never stalls a frame.
#pragma once

#include <GLES3/gl3.h>

#include <cstdint>
#include <vector>

#include <glm/glm.hpp>

#include "triage/error.h"
#include "triage/pack_reader.h"

namespace triage::gpu {

class SceneGpu;

// One R8 level texture per distinct texture size used by the scene: level m holds m·16.
class LevelTextures {
 public:
  ~LevelTextures() { release(); }
  [[nodiscard]] Error init(const PackReader& pack, const uint8_t* used);
  void release();
  GLuint for_texture(uint32_t t) const { return t < per_texture_.size() ? per_texture_[t] : 0; }
  uint64_t bytes() const { return bytes_; }
  // The level a sampled value stands for (inverse of the m·16 encoding).
  static constexpr float kLevelScale = 255.0f / 16.0f;

 private:
  std::vector<GLuint> textures_, per_texture_;
  uint64_t bytes_ = 0;
};

class IdMapPass {
 public:
  ~IdMapPass() { release(); }
  // width x height: the ID map; full_width: the frame it stands for (sets the level bias).
  [[nodiscard]] Error init(uint32_t width, uint32_t height, uint32_t full_width);
  void release();
  uint32_t width() const { return width_; }
  uint32_t height() const { return height_; }
  float level_bias() const { return bias_; }

  // Renders the scene from `view_projection` and starts the asynchronous read-back. Leaves
  // the ID map's frame buffer bound; the caller rebinds its own.
  void render(SceneGpu& scene, const LevelTextures& levels, const glm::mat4& view_projection, bool culling);
  // The oldest pending read-back if its fence has signalled (never waits): pixels, 4 words
  // each, valid until release_pixels(). nullptr when nothing is ready.
  const uint32_t* poll();
  void release_pixels();
  // Renders and reads back synchronously (tests, debug views).
  const uint32_t* render_now(SceneGpu& scene, const LevelTextures& levels, const glm::mat4& vp, bool culling);
  uint32_t frames_behind() const { return pending_; }
  GLuint framebuffer() const { return fbo_; }

 private:
  uint32_t width_ = 0, height_ = 0;
  float bias_ = 0;
  GLuint fbo_ = 0, color_ = 0, depth_ = 0, program_ = 0;
  GLint u_mvp_ = -1, u_levels_ = -1, u_bias_ = -1, u_object_ = -1, u_pair_ = -1, u_textured_ = -1;
  GLuint pbo_[2] = {0, 0};
  GLsync fence_[2] = {nullptr, nullptr};
  uint32_t next_ = 0, pending_ = 0, mapped_ = 2;
};

}  // namespace triage::gpu
