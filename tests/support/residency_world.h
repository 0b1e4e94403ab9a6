// A scene pack opened on the GPU with the texture manager's pieces, for the GL tests:
// engine, pack, scene, render target, and a random-camera budget check over policies.
#pragma once

#include <gtest/gtest.h>

#include <GLES3/gl31.h>

#include <random>
#include <string>

#include "support/gl_memory.h"
#include "triage/engine_core.h"
#include "triage/gpu/residency.h"
#include "triage/gpu/scene_gpu.h"
#include "triage/pack_reader.h"
#include "triage/platform/clock.h"
#include "triage/platform/file.h"
#include "triage/platform/gl.h"

namespace triage::test {

// Smooth random motion inside `box`: every `every` frames the eye and the point it looks at get
// new random targets, and each frame they move `rate` of the way there.
struct RandomGlide {
  RandomGlide(const Aabb& box, uint32_t seed, uint32_t every, float rate)
      : box_(box), rng_(seed), every_(every), rate_(rate) {
    eye = inside();
    at = inside();
    eye_to_ = inside();
    at_to_ = inside();
  }
  // The pose of frame `frame` (frames in order from 0).
  void step(uint32_t frame) {
    if (frame % every_ == 0) {
      eye_to_ = inside();
      at_to_ = inside();
    }
    eye += rate_ * (eye_to_ - eye);
    at += rate_ * (at_to_ - at);
    if (glm::length(at - eye) < 1e-3f) at = eye + glm::vec3(0, 0, -1);
  }
  glm::vec3 eye, at;

 private:
  glm::vec3 inside() { return box_.lo + (box_.hi - box_.lo) * glm::vec3(u_(rng_), u_(rng_), u_(rng_)); }
  Aabb box_;
  std::mt19937 rng_;
  std::uniform_real_distribution<float> u_{0.0f, 1.0f};
  uint32_t every_;
  float rate_;
  glm::vec3 eye_to_, at_to_;
};

struct ResidencyWorld {
  EngineCore engine;
  platform::FileSource source;
  PackReader pack;
  gpu::SceneGpu scene;
  platform::RenderTarget target;
  uint32_t width = 0, height = 0;
  uint64_t staging_bytes = 0;  // EngineDesc::staging_bytes for open() (0: the default)
  uint32_t slice_us = 0;       // EngineDesc::allocator_slice_us for open() (0: the default)

  // gold: every level resident at load; else the coarsest levels (the controller adds tails).
  void open(const std::string& path, uint64_t pool, uint64_t upload, bool gold, uint32_t w, uint32_t h,
            uint32_t envmap_slots = 0) {
    EngineDesc d;
    d.texture_pool_bytes = pool;
    d.upload_bytes_per_frame = upload;
    d.envmap_slots = envmap_slots;
    d.staging_bytes = staging_bytes;
    d.allocator_slice_us = slice_us;
    ASSERT_EQ(engine.init(d, platform::monotonic_clock()), Error::Ok);
    ASSERT_EQ(source.open(path), Error::Ok);
    ASSERT_EQ(pack.open(source, engine.persistent_arena(), engine.desc()), Error::Ok);
    std::string detail;
    ASSERT_EQ(scene.load(engine, pack, 0, -1, &detail, gold ? 0 : 64), Error::Ok) << detail;
    ASSERT_EQ(target.create(int(w), int(h), true, &engine.gpu()), Error::Ok);
    width = w;
    height = h;
  }
  glm::mat4 view(glm::vec3 eye, glm::vec3 at) const {
    CameraPose pose;
    pose.position = eye;
    pose.look_at = at;
    return gpu::path_view_projection(pose, scene.bounds(), float(width) / float(height));
  }
  // One frame as the engine runs it: manager, draw, ID pass (from the same camera), finish.
  gpu::ResidencyFrame frame(gpu::ResidencyController& rc, const glm::mat4& vp) {
    gpu::ResidencyFrame rf;
    EXPECT_EQ(rc.run_frame(target, vp, vp, gpu::ResidencyController::Draw{}, &rf), Error::Ok);
    return rf;
  }
  uint64_t full_texture_bytes() const {
    uint64_t b = 0;
    for (uint32_t t = 0; t < pack.texture_count(); ++t)
      if (scene.textures_used()[t]) b += pack.subpyramid_bytes(t, 0);
    return b;
  }
};

// Random cameras inside the scene's bounds (a new one every 4 frames), random pools between
// pool_lo and pool_hi and random upload budgets, cycling the three budgeted policies and both
// modes: after every frame the resident bytes (and GL's own storage) stay within the pool,
// and in frame-rate mode the uploads within the per-frame budget; random environment-map slot
// budgets (1..4, perceptual or largest-first ranking): never more slots taken, nor maps shown,
// than the budget; every 4 frames GL's own sizes of every live texture, renderbuffer and buffer
// add up to the engine's GPU account, object by object. Returns frames checked.
inline int check_budgets_over_random_cameras(const std::string& pack_path, uint32_t trials, uint32_t frames,
                                             double pool_lo, double pool_hi, uint32_t seed, uint32_t w = 320,
                                             uint32_t h = 240) {
  std::mt19937 rng(seed);
  uint64_t full = 0;
  Aabb box;
  {
    ResidencyWorld probe;
    probe.open(pack_path, 1ull << 32, 0, false, 16, 16);
    full = probe.full_texture_bytes();
    box = probe.scene.bounds();
  }
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  auto inside = [&] { return box.lo + (box.hi - box.lo) * glm::vec3(u(rng), u(rng), u(rng)); };
  int checked = 0;
  for (uint32_t trial = 0; trial < trials; ++trial) {
    const TexturePolicy policy = trial % 3 == 0   ? TexturePolicy::VisibleLru
                                 : trial % 3 == 1 ? TexturePolicy::ScreenSize
                                                  : TexturePolicy::Perceptual;
    const uint64_t pool = uint64_t((pool_lo + (pool_hi - pool_lo) * double(u(rng))) * double(full));
    const uint64_t upload = std::uniform_int_distribution<uint64_t>(8 << 10, 4 << 20)(rng);
    const uint32_t slots = std::uniform_int_distribution<uint32_t>(1, 4)(rng);
    ResidencyWorld world;
    world.open(pack_path, pool, upload, false, w, h, slots);
    gpu::ResidencyController rc;
    gpu::ResidencyOptions o;
    o.id_map_interval = 1;  // the ID pass every frame (the engine's default too)
    o.policy = policy;
    o.mode = (trial / 3) % 2 ? ResidencyMode::Steady : ResidencyMode::FrameRate;
    o.pool_bytes = pool;
    o.frame_width = w;
    o.frame_height = h;
    o.envmap.policy = trial % 2 ? gpu::EnvMapPolicy::LargestFirst : gpu::EnvMapPolicy::Perceptual;
    o.envmap.max_steps_per_frame = 4;  // a map every few frames: ranking and refresh interleave
    std::string detail;
    if (rc.init(world.engine, world.pack, world.scene, o, &detail) != Error::Ok) {
      ADD_FAILURE() << detail;
      return checked;
    }
    glm::vec3 eye{}, at{};
    for (uint32_t f = 0; f < frames; ++f) {
      if (f % 4 == 0) {
        eye = inside();
        at = inside();
      }
      const gpu::ResidencyFrame rf = world.frame(rc, world.view(eye, at));
      const std::string where = std::string(policy_name(policy)) + "/" + mode_name(o.mode) + " trial " +
                                std::to_string(trial) + " frame " + std::to_string(f);
      EXPECT_LE(rf.resident_bytes, pool) << where;
      EXPECT_FALSE(rf.over_pool) << where;
      if (o.mode == ResidencyMode::FrameRate) {  // every policy streams (visible-lru too, since issue 20)
        EXPECT_LE(rf.stream.uploaded_bytes, upload) << where;
      }
      // GL's own sizes of every storage held, once the upload thread has run what was issued.
      gpu::StreamStats settled;
      world.scene.streamer().finish_uploads(&settled);
      uint64_t gl_bytes = 0;
      world.scene.streamer().for_each_storage([&](GLuint g) { gl_bytes += gl_texture_bytes(g); });
      EXPECT_EQ(gl_bytes, world.scene.streamer().resident_bytes()) << where;
      EXPECT_LE(world.scene.streamer().resident_bytes(), pool) << where;
      // Every GL object the engine holds is in its GPU account, at GL's own size.
      if (f % 4 == 3) expect_gpu_account_is_gl(world.engine.gpu(), where);
      EXPECT_LE(world.engine.envmap_slots().used(), slots) << where;
      EXPECT_LE(rf.env.slots_used, slots) << where;
      EXPECT_LE(rf.env.maps_shown, rf.env.slots_used) << where;
      // No GL error anywhere in the frame (release builds do not check each call).
      EXPECT_TRUE(platform::gl_check_error("frame", __FILE__, __LINE__)) << where;
      ++checked;
    }
    EXPECT_LE(world.engine.envmap_slots().peak(), slots);
  }
  return checked;
}

}  // namespace triage::test
