// The texture manager on the GPU (METHOD.md §2, §4): the ID map against analytic levels and
// against the level the sampler really uses at full resolution, occlusion, and the hard
// budgets (texture pool, uploads per frame) over random cameras, pools and policies.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>

#include "support/alloc_counter.h"
#include "support/residency_world.h"
#include "support/test_scene.h"
#include "triage/engine_core.h"
#include "triage/gpu/residency.h"
#include "triage/gpu/scene_gpu.h"
#include "triage/pack_reader.h"
#include "triage/platform/clock.h"
#include "triage/platform/egl_context.h"
#include "triage/platform/file.h"
#include "triage/platform/gl.h"

namespace fs = std::filesystem;
using namespace triage;

namespace {
using test::cooked_pack;
constexpr uint32_t kW = 640, kH = 480;

class Residency : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    gl_ = new platform::HeadlessGl();
    std::string detail;
    error_ = gl_->create(&detail);
    pack_path_ = cooked_pack();
  }
  static void TearDownTestSuite() {
    delete gl_;
    gl_ = nullptr;
  }
  void SetUp() override {
    ASSERT_EQ(error_, Error::Ok) << "no headless GLES 3 context";
    ASSERT_FALSE(pack_path_.empty()) << "the test scene did not cook";
  }
  using World = test::ResidencyWorld;
  static void open(World& w, uint64_t pool, uint64_t upload, bool gold) {
    w.open(pack_path_, pool, upload, gold, kW, kH);
  }
  static glm::mat4 view(const World& w, glm::vec3 eye, glm::vec3 at) { return w.view(eye, at); }
  static int32_t texture(const World& w, const char* name) { return w.pack.find_texture(name); }
  static float level_of(const uint32_t* px) {
    float l;
    std::memcpy(&l, px + 2, 4);
    return l;
  }
  static platform::HeadlessGl* gl_;
  static Error error_;
  static std::string pack_path_;
};
platform::HeadlessGl* Residency::gl_ = nullptr;
Error Residency::error_ = Error::Ok;
std::string Residency::pack_path_;

}  // namespace

TEST_F(Residency, IdMapLevelsMatchTheAnalyticLevelOfAFrontoParallelWall) {
  World w;
  open(w, 1ull << 30, 0, true);
  gpu::LevelTextures levels;
  ASSERT_EQ(levels.init(w.pack, w.scene.textures_used().data()), Error::Ok);
  gpu::IdMapPass pass;
  ASSERT_EQ(pass.init(kW / 4, kH / 4, kW), Error::Ok);
  const int32_t wall = texture(w, "wall");
  ASSERT_GE(wall, 0);
  for (float d : {3.0f, 4.5f, 7.0f, 11.0f}) {
    // 1024 texels over 4 m; a pixel at distance d spans 2 d tan(30°) / H metres.
    const float analytic = std::log2(256.0f * 2.0f * d * std::tan(glm::radians(30.0f)) / float(kH));
    const uint32_t* px = pass.render_now(w.scene, levels, view(w, {0, 0, d}, {0, 0, 0}), true);
    ASSERT_NE(px, nullptr);
    // The centre pixel shows the wall; its recorded level is the analytic one.
    const uint32_t* c = px + (size_t(pass.height() / 2) * pass.width() + pass.width() / 2) * 4;
    ASSERT_EQ(w.scene.pairs()[c[1] - 1].texture, uint32_t(wall));
    EXPECT_NEAR(level_of(c), std::max(0.0f, analytic), 0.1f) << "at " << d << " m";
    pass.release_pixels();
  }
}

TEST_F(Residency, RecordedLevelIsTheLevelTheSamplerUsesAtFullResolution) {
  World w;
  open(w, 1ull << 30, 0, true);
  gpu::LevelTextures levels;
  ASSERT_EQ(levels.init(w.pack, w.scene.textures_used().data()), Error::Ok);
  gpu::IdMapPass low, full;
  ASSERT_EQ(low.init(kW / 4, kH / 4, kW), Error::Ok);
  ASSERT_EQ(full.init(kW, kH, kW), Error::Ok);  // bias 0: what the frame's sampler computes
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> ux(-1.6f, 1.6f), uz(1.0f, 15.0f), uy(-1.7f, 1.7f);
  uint64_t agree = 0, compared = 0;
  for (int view_i = 0; view_i < 12; ++view_i) {
    const glm::vec3 eye(ux(rng), uy(rng), uz(rng));
    const glm::vec3 at(ux(rng), uy(rng) - 1.0f, uz(rng) - 6.0f);
    const glm::mat4 vp = view(w, eye, at);
    const uint32_t* f = full.render_now(w.scene, levels, vp, true);
    ASSERT_NE(f, nullptr);
    std::vector<uint32_t> truth(f, f + size_t(kW) * kH * 4);
    full.release_pixels();
    const uint32_t* l = low.render_now(w.scene, levels, vp, true);
    ASSERT_NE(l, nullptr);
    for (uint32_t y = 0; y < low.height(); ++y)
      for (uint32_t x = 0; x < low.width(); ++x) {
        const uint32_t* a = l + (size_t(y) * low.width() + x) * 4;
        const uint32_t* b = truth.data() + (size_t(4 * y + 2) * kW + 4 * x + 2) * 4;
        if (a[1] == 0 || a[1] != b[1]) continue;  // background, untextured, or an edge
        ++compared;
        agree += uint32_t(level_of(a) + 1.0f / 64) == uint32_t(level_of(b) + 1.0f / 64);
      }
    low.release_pixels();
  }
  ASSERT_GT(compared, 20000u);
  const double share = double(agree) / double(compared);
  std::printf("recorded level = full-resolution sampler level on %.2f %% of %llu pixels\n", 100.0 * share,
              static_cast<unsigned long long>(compared));
  EXPECT_GE(share, 0.95);
}

TEST_F(Residency, AnOccludedTextureGetsNoCoverage) {
  World w;
  open(w, 1ull << 30, 0, true);
  gpu::LevelTextures levels;
  ASSERT_EQ(levels.init(w.pack, w.scene.textures_used().data()), Error::Ok);
  gpu::IdMapPass pass;
  ASSERT_EQ(pass.init(kW / 4, kH / 4, kW), Error::Ok);
  TextureManager m;
  ASSERT_EQ(m.init(w.engine.persistent_arena(), w.pack, w.scene.pairs().data(),
                   uint32_t(w.scene.pairs().size()), w.scene.object_count(), TextureManagerOptions{}),
            Error::Ok);
  const uint32_t hidden = uint32_t(texture(w, "hidden")), wall = uint32_t(texture(w, "wall"));
  // In front of the wall, the panel behind it is in the frustum but occluded.
  const uint32_t* px = pass.render_now(w.scene, levels, view(w, {0, 0, 6}, {0, 0, 0}), true);
  ASSERT_NE(px, nullptr);
  ASSERT_EQ(m.treat(px, pass.width() * pass.height()), Error::Ok);
  pass.release_pixels();
  EXPECT_EQ(m.view(hidden).pixels, 0u);
  EXPECT_GT(m.view(wall).pixels, 1000u);
  // Between the two, facing the panel: it is seen.
  px = pass.render_now(w.scene, levels, view(w, {0, 0, -0.2f}, {0, 0, -1}), true);
  ASSERT_NE(px, nullptr);
  ASSERT_EQ(m.treat(px, pass.width() * pass.height()), Error::Ok);
  pass.release_pixels();
  EXPECT_GT(m.view(hidden).pixels, 1000u);
}

TEST_F(Residency, PoolAndUploadBudgetsHoldOverRandomCamerasPoolsAndPolicies) {
  // Pools from 2.5 % to 50 % of the scene's texture bytes, 12 trials of 40 frames.
  EXPECT_EQ(test::check_budgets_over_random_cameras(pack_path_, 12, 40, 0.025, 0.5, 17, kW, kH), 12 * 40);
}

TEST_F(Residency, WalkingUpToTheWallGivesItLevelZeroWhileOthersGiveWay) {
  World w;
  uint64_t wall0 = 0;
  {
    World probe;
    open(probe, 1ull << 30, 0, true);
    wall0 = probe.pack.subpyramid_bytes(uint32_t(texture(probe, "wall")), 0);
  }
  const uint64_t pool = wall0 + (1 << 20);  // the wall's full chain and a little more
  open(w, pool, 2 << 20, false);
  gpu::ResidencyController rc;
  gpu::ResidencyOptions o;
  o.pool_bytes = pool;
  o.frame_width = kW;
  o.frame_height = kH;
  std::string detail;
  ASSERT_EQ(rc.init(w.engine, w.pack, w.scene, o, &detail), Error::Ok) << detail;
  const uint32_t wall = uint32_t(texture(w, "wall"));
  uint32_t far_level = 0;
  for (int f = 0; f <= 120; ++f) {
    const float z = 14.0f - 12.8f * float(f) / 120.0f;  // from 14 m to 1.2 m
    w.frame(rc, view(w, {0, 0, z}, {0, -0.3f, 0}));
    if (f == 10) far_level = w.scene.streamer().resident_first(wall);
  }
  EXPECT_GE(far_level, 2u);
  EXPECT_EQ(w.scene.streamer().resident_first(wall), 0u);
  // The floor and side walls, still in view, gave way.
  uint32_t coarser = 0;
  for (uint32_t t = 0; t < w.pack.texture_count(); ++t)
    if (t != wall && w.scene.streamer().used(t) && w.scene.streamer().resident_first(t) > 0) ++coarser;
  EXPECT_GE(coarser, 3u);
}

TEST_F(Residency, SteadyFramesAllocateNothingWithTheManagerRunning) {
  World w;
  open(w, 8 << 20, 1 << 20, false);
  gpu::ResidencyController rc;
  gpu::ResidencyOptions o;
  o.pool_bytes = 8 << 20;
  o.frame_width = kW;
  o.frame_height = kH;
  std::string detail;
  ASSERT_EQ(rc.init(w.engine, w.pack, w.scene, o, &detail), Error::Ok) << detail;
  auto frame = [&](float z) { return w.frame(rc, view(w, {0.3f, 0, z}, {0, -0.5f, 0})); };
  for (int f = 0; f < 60; ++f) frame(6.0f);  // warm-up: the state settles
  ASSERT_EQ(rc.envmaps().glossy_count(), 2u);
  uint32_t env_steps = 0;
  // The manager keeps treating, estimating and deciding every frame. Triage's code makes
  // no allocation; Mesa's llvmpipe mallocs inside its own draw calls (C code: counted as
  // malloc, never as operator new), which is the driver's business and is reported.
  uint32_t decisions = 0;
  test::AllocCounter::start();
  for (int f = 0; f < 100; ++f) {
    const gpu::ResidencyFrame rf = frame(6.0f);
    decisions += rf.decided ? 1 : 0;
    env_steps += rf.env.steps;  // environment maps ranked, captured, filtered, read back
  }
  const uint64_t all = test::AllocCounter::stop();
  const uint64_t cxx = test::AllocCounter::new_count();
  std::printf("100 frames with the manager: %llu C++ allocations, %llu mallocs (all inside the GL driver)\n",
              static_cast<unsigned long long>(cxx), static_cast<unsigned long long>(all));
  EXPECT_GT(decisions, 50u);
  EXPECT_EQ(env_steps, 1300u) << "a whole map refreshed every frame";
  EXPECT_EQ(cxx, 0u);
  // (test_texture_manager proves the treatment, estimate and decision make no allocation
  // of any kind, malloc included.)
}
