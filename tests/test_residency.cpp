// The texture manager on the GPU (METHOD.md §2, §4): the ID map against analytic levels and
// against the level the sampler really uses at full resolution, occlusion, and the hard
// budgets (texture pool, uploads per frame) over random cameras, pools and policies.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <mutex>
#include <optional>
#include <random>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "support/alloc_counter.h"
#include "support/gl_fetch.h"
#include "support/gl_memory.h"
#include "support/gl_suite.h"
#include "support/residency_world.h"
#include "support/test_scene.h"
#include "triage/content/astc.h"
#include "triage/content/pack_writer.h"
#include "triage/content/procedural.h"
#include "triage/engine_core.h"
#include "triage/gpu/envmap_gpu.h"
#include "triage/gpu/gl_formats.h"
#include "triage/gpu/gl_uploader.h"
#include "triage/gpu/id_map.h"
#include "triage/gpu/residency.h"
#include "triage/gpu/scene_gpu.h"
#include "triage/gpu/streamer.h"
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

class Residency : public test::GlSuite {
 protected:
  static void SetUpTestSuite() {
    GlSuite::SetUpTestSuite();
    pack_path_ = cooked_pack();
  }
  void SetUp() override {
    GlSuite::SetUp();
    ASSERT_FALSE(pack_path_.empty()) << "the test scene did not cook";
  }
  using World = test::ResidencyWorld;
  static void open(World& w, uint64_t pool, uint64_t upload, bool gold) {
    w.open(pack_path_, pool, upload, gold, kW, kH);
  }
  static glm::mat4 view(const World& w, glm::vec3 eye, glm::vec3 at) { return w.view(eye, at); }
  static int32_t texture(const World& w, const char* name) { return w.pack.find_texture(name); }
  // The controller's options of these tests: the ID pass every frame (the engine's default
  // too), the pool, the frame's size.
  static gpu::ResidencyOptions options(uint64_t pool) {
    gpu::ResidencyOptions o;
    o.id_map_interval = 1;
    o.pool_bytes = pool;
    o.frame_width = kW;
    o.frame_height = kH;
    return o;
  }
  // The full-resolution ID map of `vp` (pass at kW x kH), copied out: the level the frame's
  // own sampler uses at every pixel.
  static std::vector<uint32_t> truth_of(World& w, gpu::IdMapPass& full, const glm::mat4& vp) {
    const uint32_t* f = full.render_now(w.scene, vp, true);
    std::vector<uint32_t> truth;
    if (f) truth.assign(f, f + size_t(kW) * kH * 4);
    full.release_pixels();
    return truth;
  }
  // Frames back to back (no wait between them), the camera gliding between random points from
  // `seed`, at a 1 MiB pool (the scene has ~7 MiB of textures) and 256 KiB a frame, without
  // environment maps and at the largest slice (the mechanism, not this machine's speed): `each`
  // sees every frame.
  static void glide_back_to_back(bool deterministic, uint32_t seed, uint32_t frames,
                                 const std::function<void(const gpu::ResidencyFrame&)>& each) {
    World w;
    w.slice_us = EngineLimits::kMaxAllocatorSliceUs;
    constexpr uint64_t kPool = 1 << 20, kUpload = 256 << 10;
    open(w, kPool, kUpload, false);
    gpu::ResidencyController rc;
    gpu::ResidencyOptions o = options(kPool);
    o.envmaps = false;
    o.deterministic = deterministic;
    std::string detail;
    ASSERT_EQ(rc.init(w.engine, w.pack, w.scene, o, &detail), Error::Ok) << detail;
    test::RandomGlide glide(w.scene.bounds(), seed, 30, 0.1f);
    ASSERT_EQ(rc.prime(view(w, glide.eye, glide.at)), Error::Ok);
    for (uint32_t f = 0; f < frames; ++f) {
      glide.step(f);
      each(w.frame(rc, view(w, glide.eye, glide.at)));
    }
  }
  static float level_of(const uint32_t* px) {
    float l;
    std::memcpy(&l, px + 2, 4);
    return l;
  }
  static inline std::string pack_path_;
};

// The streamer's own cases: a GL context and packs made in memory, no scene (Residency's
// cooked scene is shared by its processes: support/test_scene.h).
class Streamer : public test::GlSuite {};

}  // namespace

TEST_F(Residency, IdMapLevelsMatchTheAnalyticLevelOfAFrontoParallelWall) {
  World w;
  open(w, 1ull << 30, 0, true);
  gpu::IdMapPass pass;
  ASSERT_EQ(pass.init(kW / 4, kH / 4, kW), Error::Ok);
  const int32_t wall = texture(w, "wall");
  ASSERT_GE(wall, 0);
  for (float d : {3.0f, 4.5f, 7.0f, 11.0f}) {
    // 1024 texels over 4 m; a pixel at distance d spans 2 d tan(30°) / H metres.
    const float analytic = std::log2(256.0f * 2.0f * d * std::tan(glm::radians(30.0f)) / float(kH));
    const uint32_t* px = pass.render_now(w.scene, view(w, {0, 0, d}, {0, 0, 0}), true);
    ASSERT_NE(px, nullptr);
    // The centre pixel shows the wall; its recorded level is the analytic one.
    const uint32_t* c = px + (size_t(pass.height() / 2) * pass.width() + pass.width() / 2) * 4;
    ASSERT_EQ(w.scene.pairs()[c[1] - 1].texture, uint32_t(wall));
    EXPECT_NEAR(level_of(c), std::max(0.0f, analytic), 0.1f) << "at " << d << " m";
    pass.release_pixels();
  }
}

// Each pass records the objects it drew (those inside its frustum), which the texture
// manager's coverage history needs: every object the map shows is among them, and the wall
// behind the camera is not.
TEST_F(Residency, TheIdMapRecordsTheObjectsItsPassDrew) {
  World w;
  open(w, 1ull << 30, 0, true);
  gpu::IdMapPass pass;
  ASSERT_EQ(pass.init(kW / 4, kH / 4, kW), Error::Ok);
  pass.set_object_count(w.scene.object_count());
  const int32_t wall = texture(w, "wall");
  ASSERT_GE(wall, 0);
  uint32_t wall_object = ~0u;
  for (const DrawPair& p : w.scene.pairs())
    if (p.texture == uint32_t(wall)) wall_object = p.object;
  ASSERT_LT(wall_object, w.scene.object_count());
  for (const bool toward : {true, false}) {
    const uint32_t* px = pass.render_now(w.scene, view(w, {0, 0, 3}, {0, 0, toward ? 0.0f : 20.0f}), true);
    ASSERT_NE(px, nullptr);
    const uint8_t* drawn = pass.mapped_drawn();
    ASSERT_NE(drawn, nullptr);
    uint32_t shown = 0, count = 0;
    for (uint32_t i = 0; i < pass.width() * pass.height(); ++i) {
      if (px[i * 4] == 0) continue;
      ++shown;
      EXPECT_EQ(drawn[px[i * 4] - 1], 1) << "object " << px[i * 4] - 1 << " is in the map";
    }
    for (uint32_t o = 0; o < w.scene.object_count(); ++o) count += drawn[o];
    EXPECT_GT(shown, 0u);
    EXPECT_EQ(drawn[wall_object], toward ? 1 : 0) << (toward ? "the wall ahead" : "the wall behind");
    if (!toward) {
      EXPECT_LT(count, w.scene.object_count()) << "looking away, some object is not drawn";
    }
    pass.release_pixels();
  }
}

TEST_F(Residency, RecordedLevelIsTheLevelTheSamplerUsesAtFullResolution) {
  World w;
  open(w, 1ull << 30, 0, true);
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
    const std::vector<uint32_t> truth = truth_of(w, full, vp);
    ASSERT_FALSE(truth.empty());
    const uint32_t* l = low.render_now(w.scene, vp, true);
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

// The prediction camera's guard band (a wider field of view, the ID map larger by the same
// factor) records, for every surface point the frame shows, the level the frame's own
// sampler uses there: the wider angle is taken out of the bias exactly, so the guard band
// coarsens nothing. Without that correction the levels would be log2(1.25) = 0.32 coarser.
TEST_F(Residency, TheGuardBandRecordsTheFramesOwnLevels) {
  World w;
  open(w, 1ull << 30, 0, true);
  constexpr float kGuard = 1.25f;
  gpu::IdMapPass guard, full;
  ASSERT_EQ(guard.init(uint32_t(kW / 4 * kGuard), uint32_t(kH / 4 * kGuard), kW, nullptr, kGuard), Error::Ok);
  ASSERT_EQ(full.init(kW, kH, kW), Error::Ok);
  EXPECT_NEAR(guard.level_bias(), -2.0f, 1e-5f);  // the same density as a quarter-size map
  const float aspect = float(kW) / float(kH);
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> ux(-1.6f, 1.6f), uz(1.0f, 15.0f), uy(-1.7f, 1.7f);
  uint64_t agree = 0, compared = 0;
  double bias_sum = 0;
  for (int view_i = 0; view_i < 10; ++view_i) {
    CameraPose pose;
    pose.position = glm::vec3(ux(rng), uy(rng), uz(rng));
    pose.look_at = glm::vec3(ux(rng), uy(rng) - 1.0f, uz(rng) - 6.0f);
    const glm::mat4 vp = gpu::path_view_projection(pose, w.scene.bounds(), aspect);
    const glm::mat4 wide = gpu::prediction_view_projection(pose, kGuard, w.scene.bounds(), aspect);
    const std::vector<uint32_t> truth = truth_of(w, full, vp);
    ASSERT_FALSE(truth.empty());
    const uint32_t* g = guard.render_now(w.scene, wide, true);
    ASSERT_NE(g, nullptr);
    // A guard-band pixel centre's NDC, scaled by kGuard, is where the frame shows that point.
    for (uint32_t y = 0; y < guard.height(); ++y)
      for (uint32_t x = 0; x < guard.width(); ++x) {
        const float nx = (float(x) + 0.5f) / float(guard.width()) * 2 - 1;
        const float ny = (float(y) + 0.5f) / float(guard.height()) * 2 - 1;
        const float fx = nx * kGuard, fy = ny * kGuard;
        if (std::fabs(fx) >= 1 || std::fabs(fy) >= 1) continue;  // the band itself: not in the frame
        const uint32_t px = uint32_t((fx + 1) * 0.5f * kW), py = uint32_t((fy + 1) * 0.5f * kH);
        const uint32_t* a = g + (size_t(y) * guard.width() + x) * 4;
        const uint32_t* b = truth.data() + (size_t(py) * kW + px) * 4;
        if (a[1] == 0 || a[1] != b[1]) continue;
        const float la = level_of(a), lb = level_of(b);
        if (lb <= 0.05f) continue;  // clamped at level 0: says nothing about the bias
        ++compared;
        bias_sum += double(la - lb);
        agree += std::fabs(la - lb) < 0.25f;
      }
    guard.release_pixels();
  }
  ASSERT_GT(compared, 5000u);
  const double share = double(agree) / double(compared), bias = bias_sum / double(compared);
  std::printf("guard band: level within 0.25 of the frame's on %.2f %% of %llu pixels, mean bias %+.3f\n",
              100.0 * share, static_cast<unsigned long long>(compared), bias);
  EXPECT_GE(share, 0.95);
  EXPECT_LT(std::fabs(bias), 0.05) << "the guard band biases the recorded level";
}

// The whole room seen from far outside it, through a 6 x 4 ID map whose pixel centres the
// room (about 0.6 pixel across, centred on a pixel corner) falls between: one unjittered map
// sees nothing of it; jittered maps over the coverage history see it, keep its coverage while
// it is in the history and forget it after.
TEST_F(Residency, JitteredIdMapsSeeASurfaceBetweenThePixelCentres) {
  World w;
  open(w, 1ull << 30, 0, true);
  TextureManagerOptions one, four;
  four.coverage_history = 4;
  TextureManager truth, plain, jittered;
  for (auto [m, o] : {std::pair{&truth, &one}, std::pair{&plain, &one}, std::pair{&jittered, &four}})
    ASSERT_EQ(m->init(w.engine.persistent_arena(), w.pack, w.scene.pairs().data(),
                      uint32_t(w.scene.pairs().size()), w.scene.object_count(), *o),
              Error::Ok);
  constexpr uint32_t kIw = 6, kIh = 4;
  gpu::IdMapPass full, fixed, moving;
  ASSERT_EQ(full.init(kW, kH, kW), Error::Ok);
  ASSERT_EQ(fixed.init(kIw, kIh, kW), Error::Ok);
  ASSERT_EQ(moving.init(kIw, kIh, kW), Error::Ok);
  moving.set_jitter(true);
  const glm::mat4 vp = view(w, {0, 0, 40}, {0, 0, 0});
  const uint32_t* px = full.render_now(w.scene, vp, true);
  ASSERT_NE(px, nullptr);
  ASSERT_EQ(truth.treat(px, kW * kH), Error::Ok);
  full.release_pixels();
  px = fixed.render_now(w.scene, vp, true);
  ASSERT_NE(px, nullptr);
  ASSERT_EQ(plain.treat(px, kIw * kIh), Error::Ok);
  fixed.release_pixels();
  for (int k = 0; k < 4; ++k) {
    px = moving.render_now(w.scene, vp, true);
    ASSERT_NE(px, nullptr);
    ASSERT_EQ(jittered.treat(px, kIw * kIh), Error::Ok);
    moving.release_pixels();
  }
  uint32_t seen_truth = 0, seen_plain = 0, seen_jittered = 0;
  for (uint32_t t = 0; t < w.pack.texture_count(); ++t) {
    seen_truth += truth.view(t).pixels > 0;
    seen_plain += plain.view(t).pixels > 0;
    seen_jittered += jittered.view(t).pixels > 0;
  }
  std::printf("textures seen at full resolution %u, by one %ux%u map %u, by four jittered %u\n", seen_truth,
              kIw, kIh, seen_plain, seen_jittered);
  ASSERT_GE(seen_truth, 2u);
  EXPECT_EQ(seen_plain, 0u) << "the room must fall between the unjittered map's pixel centres";
  EXPECT_GE(seen_jittered, 1u);
  // Kept while the map that saw it is in the history, gone once four maps have not seen it.
  const glm::mat4 away = view(w, {0, 0, 40}, {0, 0, 60});
  uint32_t before = seen_jittered;
  for (int k = 0; k < 4; ++k) {
    px = moving.render_now(w.scene, away, true);
    ASSERT_NE(px, nullptr);
    ASSERT_EQ(jittered.treat(px, kIw * kIh), Error::Ok);
    moving.release_pixels();
    uint32_t still = 0;
    for (uint32_t t = 0; t < w.pack.texture_count(); ++t) still += jittered.view(t).pixels > 0;
    EXPECT_LE(still, before) << "after " << k + 1 << " maps looking away";
    before = still;
    if (k == 3) {
      EXPECT_EQ(still, 0u) << "the history forgets after four maps";
    }
  }
}

// The prediction camera extrapolates the viewer's motion and turn, and does not across a cut.
TEST(PredictionCamera, ExtrapolatesMotionAndTurnsButNotCuts) {
  Aabb box;
  box.add(glm::vec3(-10.0f));
  box.add(glm::vec3(10.0f));
  gpu::PredictionCamera::Options o;
  o.frames_ahead = 3;
  gpu::PredictionCamera cam(o);
  CameraPose a;
  a.position = {0, 0, 0};
  a.look_at = {0, 0, -1};
  CameraPose first = cam.predict(a, box);
  EXPECT_EQ(first.position, a.position) << "no history: where it is";
  CameraPose b = a;
  b.position = {0.1f, 0, 0};
  const float turn = 0.02f;
  b.look_at = b.position + glm::vec3(std::sin(turn), 0, -std::cos(turn));
  const CameraPose p = cam.predict(b, box);
  EXPECT_NEAR(p.position.x, 0.4f, 1e-5f);
  const glm::vec3 d = glm::normalize(p.look_at - p.position);
  EXPECT_NEAR(std::atan2(d.x, -d.z), 4 * turn, 1e-3f) << "turned on as it turned";
  CameraPose cut = b;
  cut.position = {5, 0, 0};  // 4.9 units in a frame: over 5 % of the 34.6 diagonal
  cut.look_at = {5, 0, -1};
  EXPECT_EQ(cam.predict(cut, box).position, cut.position);
}

// The ID pass's level comes from kSamplerLevelGlsl, not from sampling a texture. Here the
// paper's level texture (level m holds m·16, the gold standard's trilinear, repeat sampler
// state) is sampled in the same fragment: both values are written side by side, full
// resolution, over random views, and must name the same level almost everywhere.
TEST_F(Residency, ShaderLevelIsTheLevelTheTrilinearSamplerUses) {
  World w;
  open(w, 1ull << 30, 0, true);
  const char* vs = R"(#version 300 es
layout(location = 0) in vec3 a_pos;
layout(location = 1) in vec2 a_uv;
uniform mat4 u_mvp;
out vec2 v_uv;
void main() { v_uv = a_uv; gl_Position = u_mvp * vec4(a_pos, 1.0); }
)";
  const std::string fs = std::string("#version 300 es\nprecision highp float;\nprecision highp int;\n") +
                         gpu::kSamplerLevelGlsl + R"(
uniform sampler2D u_levels;
uniform vec2 u_size;
uniform float u_max_level;
in vec2 v_uv;
layout(location = 0) out uvec4 o;
void main() {
  float sampled = texture(u_levels, v_uv).r * (255.0 / 16.0);
  o = uvec4(1u, floatBitsToUint(sampled), floatBitsToUint(sampler_level(v_uv, u_size, 0.0, u_max_level)), 0u);
}
)";
  std::string log;
  const GLuint program = platform::build_program(vs, fs.c_str(), &log);
  ASSERT_NE(program, 0u) << log;
  // One level texture per used texture (test code: plain GL, freed at the end).
  std::vector<GLuint> levels(w.pack.texture_count(), 0);
  for (uint32_t t = 0; t < w.pack.texture_count(); ++t) {
    if (!w.scene.textures_used()[t]) continue;
    const glm::vec3 size = w.scene.texture_size(t);
    uint32_t tw = uint32_t(size.x), th = uint32_t(size.y);
    const uint32_t count = uint32_t(size.z) + 1;
    glGenTextures(1, &levels[t]);
    glBindTexture(GL_TEXTURE_2D, levels[t]);
    glTexStorage2D(GL_TEXTURE_2D, GLsizei(count), GL_R8, GLsizei(tw), GLsizei(th));
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR_MIPMAP_LINEAR);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_REPEAT);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_REPEAT);
    glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
    for (uint32_t m = 0; m < count; ++m) {
      const std::vector<uint8_t> texels(size_t(tw) * th, uint8_t(m * 16));
      glTexSubImage2D(GL_TEXTURE_2D, GLint(m), 0, 0, GLsizei(tw), GLsizei(th), GL_RED, GL_UNSIGNED_BYTE,
                      texels.data());
      tw = std::max(1u, tw / 2);
      th = std::max(1u, th / 2);
    }
  }
  GLuint fbo = 0, rb[2] = {0, 0};
  glGenRenderbuffers(2, rb);
  glBindRenderbuffer(GL_RENDERBUFFER, rb[0]);
  glRenderbufferStorage(GL_RENDERBUFFER, GL_RGBA32UI, GLsizei(kW), GLsizei(kH));
  glBindRenderbuffer(GL_RENDERBUFFER, rb[1]);
  glRenderbufferStorage(GL_RENDERBUFFER, GL_DEPTH_COMPONENT24, GLsizei(kW), GLsizei(kH));
  glGenFramebuffers(1, &fbo);
  glBindFramebuffer(GL_FRAMEBUFFER, fbo);
  glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, rb[0]);
  glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, rb[1]);
  ASSERT_EQ(glCheckFramebufferStatus(GL_FRAMEBUFFER), GLenum(GL_FRAMEBUFFER_COMPLETE));
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> ux(-1.6f, 1.6f), uz(1.0f, 15.0f), uy(-1.7f, 1.7f);
  std::vector<uint32_t> px(size_t(kW) * kH * 4);
  uint64_t agree = 0, compared = 0;
  double abs_diff = 0;
  for (int view_i = 0; view_i < 8; ++view_i) {
    const glm::mat4 vp = view(w, {ux(rng), uy(rng), uz(rng)}, {ux(rng), uy(rng) - 1.0f, uz(rng) - 6.0f});
    glViewport(0, 0, GLsizei(kW), GLsizei(kH));
    glEnable(GL_DEPTH_TEST);
    const GLuint zero[4] = {0, 0, 0, 0};
    glClearBufferuiv(GL_COLOR, 0, zero);
    glClearBufferfi(GL_DEPTH_STENCIL, 0, 1.0f, 0);
    glUseProgram(program);
    glUniformMatrix4fv(glGetUniformLocation(program, "u_mvp"), 1, GL_FALSE, &vp[0][0]);
    glUniform1i(glGetUniformLocation(program, "u_levels"), 0);
    glActiveTexture(GL_TEXTURE0);
    w.scene.for_each_range(vp, true, [&](uint32_t, const gpu::SceneGpu::Range& r) {
      if (r.texture == pack::kNoIndex) return;
      const glm::vec3 size = w.scene.texture_size(r.texture);
      glUniform2f(glGetUniformLocation(program, "u_size"), size.x, size.y);
      glUniform1f(glGetUniformLocation(program, "u_max_level"), size.z);
      glBindTexture(GL_TEXTURE_2D, levels[r.texture]);
      glDrawArrays(GL_TRIANGLES, GLint(r.first), GLsizei(r.count));
    });
    glReadPixels(0, 0, GLsizei(kW), GLsizei(kH), GL_RGBA_INTEGER, GL_UNSIGNED_INT, px.data());
    ASSERT_EQ(glGetError(), GLenum(GL_NO_ERROR));
    for (size_t i = 0; i < size_t(kW) * kH; ++i) {
      if (px[i * 4] == 0) continue;  // background
      float sampled, shader;
      std::memcpy(&sampled, &px[i * 4 + 1], 4);
      std::memcpy(&shader, &px[i * 4 + 2], 4);
      ++compared;
      abs_diff += std::fabs(double(sampled) - double(shader));
      agree += uint32_t(sampled + 1.0f / 64) == uint32_t(shader + 1.0f / 64);
    }
  }
  glDeleteFramebuffers(1, &fbo);
  glDeleteRenderbuffers(2, rb);
  for (GLuint t : levels)
    if (t) glDeleteTextures(1, &t);
  glDeleteProgram(program);
  ASSERT_GT(compared, 200000u);
  const double share = double(agree) / double(compared), mean_diff = abs_diff / double(compared);
  std::printf("shader level = sampled level on %.2f %% of %llu pixels, mean |difference| %.3f levels\n",
              100.0 * share, static_cast<unsigned long long>(compared), mean_diff);
  EXPECT_GE(share, 0.95);
  EXPECT_LT(mean_diff, 0.1);
}

TEST_F(Residency, AnOccludedTextureGetsNoCoverage) {
  World w;
  open(w, 1ull << 30, 0, true);
  gpu::IdMapPass pass;
  ASSERT_EQ(pass.init(kW / 4, kH / 4, kW), Error::Ok);
  TextureManager m;
  ASSERT_EQ(m.init(w.engine.persistent_arena(), w.pack, w.scene.pairs().data(),
                   uint32_t(w.scene.pairs().size()), w.scene.object_count(), TextureManagerOptions{}),
            Error::Ok);
  const uint32_t hidden = uint32_t(texture(w, "hidden")), wall = uint32_t(texture(w, "wall"));
  // In front of the wall, the panel behind it is in the frustum but occluded.
  const uint32_t* px = pass.render_now(w.scene, view(w, {0, 0, 6}, {0, 0, 0}), true);
  ASSERT_NE(px, nullptr);
  ASSERT_EQ(m.treat(px, pass.width() * pass.height()), Error::Ok);
  pass.release_pixels();
  EXPECT_EQ(m.view(hidden).pixels, 0u);
  EXPECT_GT(m.view(wall).pixels, 1000u);
  // Between the two, facing the panel: it is seen.
  px = pass.render_now(w.scene, view(w, {0, 0, -0.2f}, {0, 0, -1}), true);
  ASSERT_NE(px, nullptr);
  ASSERT_EQ(m.treat(px, pass.width() * pass.height()), Error::Ok);
  pass.release_pixels();
  EXPECT_GT(m.view(hidden).pixels, 1000u);
}

TEST_F(Residency, PoolAndUploadBudgetsHoldOverRandomCamerasPoolsAndPolicies) {
  // Pools from 2.5 % to 50 % of the scene's texture bytes, 12 trials of 40 frames.
  EXPECT_EQ(test::check_budgets_over_random_cameras(pack_path_, 12, 40, 0.025, 0.5, 17, kW, kH), 12 * 40);
}

// Every policy and mode, with environment maps: after each of 24 frames of random motion GL's
// own sizes of every live texture, renderbuffer and buffer add up to the engine's GPU account
// (triage/gpu_memory.h), object by object, and the account's peak stays within its budgets.
TEST_F(Residency, TheGpuAccountIsWhatGlHoldsUnderEveryPolicy) {
  struct Case {
    TexturePolicy policy;
    ResidencyMode mode;
    uint64_t pool_share_div;  // the pool: the scene's texture bytes / this (1: fits-all)
  };
  const Case cases[] = {{TexturePolicy::Gold, ResidencyMode::FrameRate, 1},
                        {TexturePolicy::Perceptual, ResidencyMode::FrameRate, 1},
                        {TexturePolicy::Perceptual, ResidencyMode::FrameRate, 4},
                        {TexturePolicy::Perceptual, ResidencyMode::Steady, 4},
                        {TexturePolicy::ScreenSize, ResidencyMode::FrameRate, 4},
                        {TexturePolicy::VisibleLru, ResidencyMode::FrameRate, 4}};
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> ux(-1.6f, 1.6f), uz(1.0f, 15.0f), uy(-1.7f, 1.7f);
  for (const Case& c : cases) {
    const bool gold = c.policy == TexturePolicy::Gold;
    World w;
    uint64_t pool = 1ull << 30;
    if (!gold) {
      World probe;
      open(probe, 1ull << 30, 0, true);
      pool = probe.full_texture_bytes() / c.pool_share_div;
    }
    w.open(pack_path_, pool, 1 << 20, gold, 320, 240, 2);
    gpu::ResidencyController rc;
    gpu::ResidencyOptions o;
    o.id_map_interval = 1;  // the ID pass every frame (the engine's default too)
    o.policy = c.policy;
    o.mode = c.mode;
    o.pool_bytes = pool;
    o.frame_width = 320;
    o.frame_height = 240;
    std::string detail;
    ASSERT_EQ(rc.init(w.engine, w.pack, w.scene, o, &detail), Error::Ok) << detail;
    const std::string name = std::string(policy_name(c.policy)) + "/" + mode_name(c.mode) + " pool 1/" +
                             std::to_string(c.pool_share_div);
    test::expect_gpu_account_is_gl(w.engine.gpu(), name + " after init");
    for (int f = 0; f < 24; ++f) {
      w.frame(rc, view(w, {ux(rng), uy(rng), uz(rng)}, {ux(rng), uy(rng) - 1.0f, uz(rng) - 6.0f}));
      const std::string where = name + " frame " + std::to_string(f);
      test::expect_gpu_account_covers_gl(w.engine.gpu(), where + " (uploads under way)");
      gpu::StreamStats settled;
      w.scene.streamer().finish_uploads(&settled);
      test::expect_gpu_account_is_gl(w.engine.gpu(), where);
    }
    EXPECT_GT(w.engine.gpu().pool(GpuBudget::RenderTargets).used(), 0u) << name;
    EXPECT_GT(w.engine.gpu().pool(GpuBudget::Buffers).used(), 0u) << name;
    EXPECT_GT(w.engine.gpu().pool(GpuBudget::Textures).used(), 0u) << name;
    EXPECT_GT(w.engine.gpu().pool(GpuBudget::EnvMaps).used(), 0u) << name << ": the glossy boxes' maps";
  }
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
  gpu::ResidencyOptions o = options(pool);
  o.deterministic = true;  // the decisions' outcome, not the clock's (a sanitizer build is 10× slower)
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

TEST_F(Residency, SteadyFramesAllocateNothingWithTheManagerAndTheIoWorkersRunning) {
  if (!test::AllocCounter::counts_new()) GTEST_SKIP() << "this build's sanitizer owns operator new";
  World w;
  open(w, 4 << 20, 256 << 10, false);
  gpu::ResidencyController rc;
  gpu::ResidencyOptions o = options(4 << 20);
  o.view_probe = true;  // the walkthrough's measuring pass too
  std::string detail;
  ASSERT_EQ(rc.init(w.engine, w.pack, w.scene, o, &detail), Error::Ok) << detail;
  ASSERT_GE(w.scene.streamer().io().workers(), 1u);
  // Near, far, and towards the glossy boxes in turn: levels come and go, so the workers read
  // and the frame uploads, and the boxes' maps are made when they come into view and given back
  // when they leave it.
  // Every other frame the loop then waits 5 ms for its display (idle(): the streaming in it).
  auto frame = [&](int f) {
    const int v = (f / 20) % 3;
    gpu::ResidencyFrame rf = v == 2 ? w.frame(rc, view(w, {0, -0.5f, 15.0f}, {0, -1.8f, 9.0f}))
                                    : w.frame(rc, view(w, {0.3f, 0, v ? 1.5f : 6.0f}, {0, -0.5f, 0}));
    if (f % 2) {
      EXPECT_EQ(rc.idle(platform::monotonic_ns() + 5000000ull, &rf), Error::Ok);
    }
    return rf;
  };
  for (int f = 0; f < 80; ++f) frame(f);  // warm-up: every state met once
  ASSERT_EQ(rc.envmaps().glossy_count(), 2u);
  uint32_t maps = 0, decisions = 0, shown_changes = 0, shown_before = 0, observed = 0;
  uint64_t uploaded = 0;
  double io_ms = 0, idle_ms = 0;
  // The manager keeps treating, estimating and deciding, the streamer planning, the workers
  // reading and the frame uploading. Triage's code makes no allocation; Mesa's llvmpipe
  // mallocs inside its own calls and compiles shader variants with LLVM (C++) the first time it
  // meets a state: the driver's business, counted apart and reported.
  test::AllocCounter::start();
  for (int f = 80; f < 240; ++f) {
    const gpu::ResidencyFrame rf = frame(f);
    decisions += rf.decided ? 1 : 0;
    maps += rf.env.maps_completed;  // environment maps ranked, captured, filtered, read back
    shown_changes += rf.env.maps_shown != shown_before ? 1 : 0;
    shown_before = rf.env.maps_shown;
    uploaded += rf.stream.uploaded_bytes;
    io_ms += rf.io_busy_ms;
    observed += rf.view_observed;
    idle_ms += rf.idle_ms;
  }
  const uint64_t all = test::AllocCounter::stop();
  const uint64_t cxx = test::AllocCounter::new_count(), own = test::AllocCounter::own_malloc_count();
  std::printf(
      "160 frames with the manager and the I/O workers: %llu C++ allocations (the driver's own: %llu), "
      "%llu mallocs, %llu of them with no GL driver on the stack; %llu B uploaded, workers busy %.1f ms\n",
      static_cast<unsigned long long>(cxx),
      static_cast<unsigned long long>(test::AllocCounter::driver_new_count()),
      static_cast<unsigned long long>(all), static_cast<unsigned long long>(own),
      static_cast<unsigned long long>(uploaded), io_ms);
  EXPECT_GT(decisions, 60u);
  // The maps are actions of the texture decision (joint): made while the boxes are in view and
  // refreshed every frame, given back once they are out of it and the textures want the room.
  EXPECT_GT(maps, 30u) << "a map refreshed nearly every frame it was wanted";
  EXPECT_GE(shown_changes, 2u) << "cubes made and given back on demand within the counted frames";
  EXPECT_GT(uploaded, 0u) << "the counted frames streamed";
  EXPECT_GT(io_ms, 0.0) << "the workers read during the counted frames";
  EXPECT_GE(observed, 150u) << "the view probe read back nearly every counted frame";
  EXPECT_GT(idle_ms, 0.0) << "the waits between frames streamed";
  EXPECT_EQ(cxx, 0u);
  // Nor a malloc on any of the loop's threads but inside the driver's own calls.
  if (test::AllocCounter::counts_malloc()) {
    EXPECT_EQ(own, 0u);
  }
  // (test_texture_manager proves the treatment, estimate and decision make no allocation
  // of any kind, malloc included.)
}

namespace {

// Level `level` of the storage of `tex` fetched texel for texel (sRGB decoded, re-encoded by
// the sRGB target), rows in texture order.
std::vector<uint8_t> fetch_level(GLuint tex, GLint level, uint32_t w, uint32_t h) {
  std::string log;
  const GLuint prog =
      platform::build_program(platform::kFullscreenTriangleVertexShader, test::kFetchFs, &log);
  EXPECT_NE(prog, 0u) << log;
  GLuint vao = 0;
  glGenVertexArrays(1, &vao);
  glBindVertexArray(vao);
  platform::RenderTarget rt;
  EXPECT_EQ(rt.create(int(w), int(h), true), Error::Ok);
  rt.bind();
  // Whatever an earlier test left enabled, one texel per pixel straight through.
  glViewport(0, 0, GLsizei(w), GLsizei(h));
  glDisable(GL_DEPTH_TEST);
  glDisable(GL_BLEND);
  glDisable(GL_CULL_FACE);
  glDisable(GL_SCISSOR_TEST);
  glColorMask(GL_TRUE, GL_TRUE, GL_TRUE, GL_TRUE);
  glUseProgram(prog);
  glActiveTexture(GL_TEXTURE0);
  glBindTexture(GL_TEXTURE_2D, tex);
  glUniform1i(glGetUniformLocation(prog, "u_tex"), 0);
  glUniform1i(glGetUniformLocation(prog, "u_level"), level);
  glDrawArrays(GL_TRIANGLES, 0, 3);
  std::vector<uint8_t> px, out(size_t(w) * h * 4);
  EXPECT_EQ(rt.read_rgba(px), Error::Ok);
  for (uint32_t y = 0; y < h; ++y)  // read_rgba is top-down; texture row y is GL row y
    std::memcpy(&out[size_t(y) * w * 4], &px[size_t(h - 1 - y) * w * 4], size_t(w) * 4);
  glDeleteProgram(prog);
  glDeleteVertexArrays(1, &vao);
  return out;
}

int worst_difference(const std::vector<uint8_t>& a, const std::vector<uint8_t>& b) {
  int worst = 0;
  for (size_t i = 0; i < a.size() && i < b.size(); ++i)
    worst = std::max(worst, std::abs(int(a[i]) - int(b[i])));
  return a.size() == b.size() ? worst : 999;
}
}  // namespace

namespace {
// One wood-tile texture (size², in `formats`) cooked into a pack in memory, an engine over
// `desc`, and a streamer holding the texture resident as `start`: the streamer tests' set-up.
// Members in destruction order: the streamer goes before the pack and the engine it uses.
// A streamer over a pack held in memory, with its engine and reader (destroyed in the reverse
// order: the streamer first).
struct PackStreamer {
  std::vector<uint8_t> bytes;
  EngineCore engine;
  std::optional<MemorySource> src;
  PackReader pack;
  gpu::TextureStreamer st;
};
struct CopyImageOff {  // the streamers initialised meanwhile see a context without copy-image
  CopyImageOff() { setenv("TRIAGE_GL_NO_COPY_IMAGE", "1", 1); }
  ~CopyImageOff() { unsetenv("TRIAGE_GL_NO_COPY_IMAGE"); }
};
// The engine made from `desc`, `bytes` opened as its pack, and the streamer started on it with
// used[t] textures at start[t]; on a context without copy-image unless `copy_image`.
void open_streamer(PackStreamer& r, std::vector<uint8_t> bytes, const EngineDesc& desc, const uint8_t* used,
                   const uint32_t* start, bool copy_image = true) {
  r.bytes = std::move(bytes);
  ASSERT_EQ(r.engine.init(desc, platform::monotonic_clock()), Error::Ok);
  r.src.emplace(r.bytes.data(), r.bytes.size());
  ASSERT_EQ(r.pack.open(*r.src, r.engine.persistent_arena(), r.engine.desc()), Error::Ok);
  std::optional<CopyImageOff> off;
  if (!copy_image) off.emplace();
  ASSERT_EQ(r.st.init(r.engine, r.pack, used, start), Error::Ok);
  ASSERT_EQ(r.st.copy_image(), copy_image && platform::gl_has_copy_image());
}
void open_one_texture(PackStreamer& r, uint32_t size, const std::vector<uint32_t>& formats,
                      const EngineDesc& desc, uint32_t start, bool copy_image = true) {
  content::TextureCookOptions co;
  co.formats = formats;
  content::CookedTexture ct;
  ASSERT_EQ(
      content::cook_texture("wood", content::make_texture(content::TextureKind::WoodTiles, size, 2), ct, co),
      Error::Ok);
  content::PackBuilder b;
  ASSERT_EQ(b.add_texture(std::move(ct)), Error::Ok);
  const uint8_t used = 1;
  open_streamer(r, b.build(), desc, &used, &start, copy_image);
}
}  // namespace

// The streamer's storage as the driver holds it: immutable, one format, exactly the resident
// sub-pyramid; ASTC blocks uploaded by rows of blocks decode on the GPU to what the cook's
// decoder measured; a change of level keeps the kept levels through the GPU copy; a change of
// format replaces the storage. GL's own sizes equal the account at every step.
// Run with the GL work on the upload thread (the default) and inline on the frame thread.
static void streamer_formats_case(bool on_frame_thread) {
  EngineDesc d;
  d.texture_pool_bytes = 1 << 20;
  d.upload_bytes_per_frame = 1000;  // a few block rows per frame
  d.upload_on_frame_thread = on_frame_thread;
  PackStreamer r;  // astc4x4, every level
  open_one_texture(r, 100, {pack::kFormatRgba8Srgb, pack::kFormatAstc4x4Srgb, pack::kFormatAstc8x8Srgb}, d,
                   approx(1, 0));
  if (::testing::Test::HasFatalFailure()) return;
  EngineCore& engine = r.engine;
  PackReader& pack = r.pack;
  gpu::TextureStreamer& st = r.st;
  ASSERT_EQ(st.uploader().threaded(), !on_frame_thread) << st.why_inline();
  auto check_storage = [&](const char* where) {
    const uint32_t f = st.resident_format(0), first = st.resident_first(0);
    GLint immutable = 0, levels = 0, format = 0;
    glBindTexture(GL_TEXTURE_2D, st.texture(0));
    glGetTexParameteriv(GL_TEXTURE_2D, GL_TEXTURE_IMMUTABLE_FORMAT, &immutable);
    glGetTexParameteriv(GL_TEXTURE_2D, GL_TEXTURE_IMMUTABLE_LEVELS, &levels);
    glGetTexLevelParameteriv(GL_TEXTURE_2D, 0, GL_TEXTURE_INTERNAL_FORMAT, &format);
    EXPECT_EQ(immutable, GL_TRUE) << where;
    EXPECT_EQ(uint32_t(levels), pack.texture(0).level_count - first) << where;
    EXPECT_EQ(GLenum(format), gpu::texture_internal_format(pack.texture(0).formats[f])) << where;
    EXPECT_EQ(test::gl_texture_bytes(st.texture(0)), pack.subpyramid_bytes(0, f, first)) << where;
    EXPECT_EQ(st.resident_bytes(), pack.subpyramid_bytes(0, f, first)) << where;
    test::expect_gpu_account_is_gl(engine.gpu(), where);
  };
  check_storage("astc4x4 from level 0");
  // What the GPU samples is what the cook decoded from the same blocks.
  std::vector<uint8_t> blocks(pack.level(0, 1, 0).raw_bytes), want;
  for (uint32_t m : {0u, 1u, 3u}) {
    const pack::LevelRecord& lv = pack.level(0, 1, m);
    ASSERT_EQ(pack.read_level(0, 1, m, blocks.data(), blocks.size(), engine.persistent_arena()), Error::Ok);
    ASSERT_EQ(content::astc_decode(blocks.data(), lv.raw_bytes, lv.width, lv.height, pack::kFormatAstc4x4Srgb,
                                   &want),
              Error::Ok);
    EXPECT_LE(worst_difference(fetch_level(st.texture(0), GLint(m), lv.width, lv.height), want), 1)
        << "level " << m;
  }
  const std::vector<uint8_t> level2 =
      fetch_level(st.texture(0), 2, pack.level(0, 1, 2).width, pack.level(0, 1, 2).height);
  // Coarser: new storage from level 2, the kept levels copied, nothing uploaded.
  gpu::StreamStats s;
  ASSERT_TRUE(st.evict_to(0, 2, &s));
  EXPECT_EQ(s.uploaded_bytes, 0u);
  EXPECT_EQ(s.copied_bytes, pack.subpyramid_bytes(0, 1, 2));
  EXPECT_EQ(st.resident(0), approx(1, 2));
  check_storage("astc4x4 from level 2");
  EXPECT_EQ(fetch_level(st.texture(0), 0, pack.level(0, 1, 2).width, pack.level(0, 1, 2).height), level2);
  // Finer again under a small upload budget: a few block rows per frame until level 0 is in.
  const uint32_t target = approx(1, 0), order = 0;
  uint32_t frames = 0;
  while (st.resident(0) != target && frames < 100) {
    engine.begin_frame();
    gpu::StreamStats fs;
    ASSERT_EQ(st.stream(&target, &order, 1, &fs, nullptr, /*wait=*/true), Error::Ok);
    EXPECT_LE(fs.uploaded_bytes, d.upload_bytes_per_frame);
    st.end_frame();
    engine.end_frame();
    ++frames;
  }
  EXPECT_EQ(st.resident(0), target);
  EXPECT_GT(frames, 3u) << "level 1 and 0 took several frames";
  check_storage("astc4x4 from level 0 again");
  // Another format: the storage is replaced; RGBA8 level 1 then holds the 8-bit texels.
  ASSERT_EQ(st.load_now(0, approx(0, 1), &s), Error::Ok);
  EXPECT_EQ(st.resident(0), approx(0, 1));
  EXPECT_EQ(st.replacement(0), 0u);
  check_storage("rgba8 from level 1");
  std::vector<uint8_t> rgba(pack.level(0, 0, 1).raw_bytes);
  ASSERT_EQ(pack.read_level(0, 0, 1, rgba.data(), rgba.size(), engine.persistent_arena()), Error::Ok);
  EXPECT_EQ(worst_difference(
                fetch_level(st.texture(0), 0, pack.level(0, 0, 1).width, pack.level(0, 0, 1).height), rgba),
            0);
  EXPECT_LE(engine.gpu().peak(), d.texture_pool_bytes + engine.gpu().limit() - engine.texture_pool().limit());
  // The GL work ran on the upload thread, or (inline) on this one.
  if (on_frame_thread) {
    EXPECT_EQ(st.uploader().busy_ns(), 0u);
  } else {
    EXPECT_GT(st.uploader().busy_ns(), 0u);
  }
  st.release();
  EXPECT_EQ(engine.gpu().pool(GpuBudget::Textures).used(), 0u);
  EXPECT_TRUE(platform::gl_check_error("streamer formats", __FILE__, __LINE__));
}

TEST_F(Streamer, StreamerHoldsImmutableSubPyramidsInEveryFormatAndCopiesOnChange) {
  if (!(gpu::texture_format_mask() >> pack::kFormatAstc4x4Srgb & 1u))
    GTEST_SKIP() << "this context cannot sample ASTC";
  streamer_formats_case(false);
}

// The same with every storage creation, copy and upload inline on the frame thread.
TEST_F(Streamer, StreamerHoldsTheSameStorageWithItsGlWorkOnTheFrameThread) {
  if (!(gpu::texture_format_mask() >> pack::kFormatAstc4x4Srgb & 1u))
    GTEST_SKIP() << "this context cannot sample ASTC";
  streamer_formats_case(true);
}

// A fill to a finer level abandoned when the target moves back to the sampled state: the
// storage made with room for the finer levels is given back (found on gallery-x10, where four
// such textures held 1 MiB of the pool that no decision counted, and the painting waited at its
// tail for the room for 40 frames).
TEST_F(Streamer, StorageMadeForAnAbandonedFinerLevelIsGivenBack) {
  EngineDesc d;
  d.texture_pool_bytes = 1 << 20;
  d.upload_bytes_per_frame = 2000;  // a few rows of level 1 per frame
  PackStreamer r;
  open_one_texture(r, 128, {pack::kFormatRgba8Srgb}, d, approx(0, 2));
  ASSERT_FALSE(HasFatalFailure());
  EngineCore& engine = r.engine;
  PackReader& pack = r.pack;
  gpu::TextureStreamer& st = r.st;
  const uint32_t order = 0;
  // `order` lists what has something to upload: the residency controller leaves out a texture
  // whose sampled state is its target.
  auto frame = [&](uint32_t target) {
    engine.begin_frame();
    gpu::StreamStats fs;
    const uint32_t n = target == st.resident(0) ? 0 : 1;
    EXPECT_EQ(st.stream(&target, &order, n, &fs, nullptr, /*wait=*/true), Error::Ok);
    st.end_frame();
    engine.end_frame();
  };
  frame(approx(0, 0));  // level 0 wanted: storage from level 0, level 1 begins to stream
  ASSERT_EQ(st.storage_base(0), 0u);
  ASSERT_EQ(st.resident(0), approx(0, 2)) << "level 1 is not complete after one frame";
  EXPECT_GT(st.resident_bytes(), pack.subpyramid_bytes(0, 0, 2));
  uint32_t frames = 0;  // back to the sampled state: the room for levels 0 and 1 goes
  while (st.resident_bytes() != pack.subpyramid_bytes(0, 0, 2) && frames < 10) {
    frame(approx(0, 2));
    ++frames;
  }
  gpu::StreamStats done;
  st.finish_uploads(&done);
  EXPECT_EQ(st.resident(0), approx(0, 2));
  EXPECT_EQ(st.storage_base(0), 2u);
  EXPECT_EQ(st.resident_bytes(), pack.subpyramid_bytes(0, 0, 2)) << "after " << frames << " frames";
  EXPECT_EQ(test::gl_texture_bytes(st.texture(0)), pack.subpyramid_bytes(0, 0, 2));
  test::expect_gpu_account_is_gl(engine.gpu(), "after the shrink");
  st.release();
}

// The room a shrink gives back is taken in the same frame [issue 20]: the texture coming into
// view streams its levels while the one leaving is copied down, not a frame later (on
// gallery-x10's turns, frames with growths waiting for that room uploaded nothing).
namespace {
// 128² wood-tile textures in RGBA8, one per seed, cooked into a pack in memory; the bytes of a
// whole chain and of one from level 2 (the same for each).
// Calls f with `bytes` opened as a pack (its sizes, before an engine is made to fit them).
template <class F>
void pack_sizes(const std::vector<uint8_t>& bytes, F&& f) {
  MemorySource src(bytes.data(), bytes.size());
  EngineCore probe;
  ASSERT_EQ(probe.init(EngineDesc{}, platform::monotonic_clock()), Error::Ok);
  PackReader sizes;
  ASSERT_EQ(sizes.open(src, probe.persistent_arena(), probe.desc()), Error::Ok);
  f(sizes);
}
struct WoodPack {
  std::vector<uint8_t> bytes;
  uint64_t whole = 0, from2 = 0;
};
void make_wood_pack(const std::vector<uint32_t>& seeds, WoodPack* out) {
  content::PackBuilder b;
  for (size_t i = 0; i < seeds.size(); ++i) {
    content::CookedTexture ct;
    ASSERT_EQ(
        content::cook_texture("wood" + std::to_string(i),
                              content::make_texture(content::TextureKind::WoodTiles, 128, seeds[i]), ct),
        Error::Ok);
    ASSERT_EQ(b.add_texture(std::move(ct)), Error::Ok);
  }
  out->bytes = b.build();
  pack_sizes(out->bytes, [&](const PackReader& sizes) {
    out->whole = sizes.subpyramid_bytes(0, 0);
    out->from2 = sizes.subpyramid_bytes(0, 2);
  });
}
}  // namespace

static void growth_beside_shrink_case(bool on_frame_thread) {
  WoodPack wood;  // "leaving" (0) and "coming" (1)
  make_wood_pack({2, 2}, &wood);
  ASSERT_FALSE(::testing::Test::HasFatalFailure());
  const uint64_t whole = wood.whole, from2 = wood.from2;
  EngineDesc d;
  // One whole chain and two from level 2, and a little: "coming" whole fits only once
  // "leaving" has given its levels 0 and 1 back.
  d.texture_pool_bytes = whole + 2 * from2 + 1024;
  d.upload_bytes_per_frame = 1 << 20;
  d.upload_on_frame_thread = on_frame_thread;
  const uint8_t used[2] = {1, 1};
  const uint32_t start[2] = {approx(0, 0), approx(0, 2)};
  PackStreamer r;
  open_streamer(r, wood.bytes, d, used, start);
  ASSERT_FALSE(::testing::Test::HasFatalFailure());
  EngineCore& engine = r.engine;
  gpu::TextureStreamer& st = r.st;
  ASSERT_EQ(st.resident_bytes(), whole + from2);
  const uint32_t target[2] = {approx(0, 2), approx(0, 0)}, order[2] = {0, 1};
  engine.begin_frame();
  gpu::StreamStats fs;
  ASSERT_EQ(st.stream(target, order, 2, &fs, nullptr, /*wait=*/true), Error::Ok);
  st.end_frame();
  engine.end_frame();
  gpu::StreamStats done;
  st.finish_uploads(&done);
  EXPECT_EQ(st.resident(0), approx(0, 2)) << "the texture leaving view was copied down";
  EXPECT_EQ(st.resident(1), approx(0, 0)) << "the one coming into view is whole after the same frame";
  EXPECT_EQ(fs.uploaded_bytes, whole - from2) << "its levels 0 and 1 uploaded in that frame";
  EXPECT_EQ(fs.reads_discarded, 0u);
  EXPECT_LE(engine.gpu().pool(GpuBudget::Textures).peak(), d.texture_pool_bytes);
  EXPECT_EQ(st.resident_bytes(), whole + from2);
  test::expect_gpu_account_is_gl(engine.gpu(), "after the shrink and the growth");
  st.release();
}

TEST_F(Streamer, AGrowthStreamsInTheFrameAShrinkMakesItsRoom) { growth_beside_shrink_case(false); }
TEST_F(Streamer, AGrowthStreamsInTheFrameAShrinkMakesItsRoomOnTheFrameThread) {
  growth_beside_shrink_case(true);
}

// A full pool's shrinks all happen in the frame their target asks for them [issue 20]: each
// shrink's smaller storage is made beside the old one, so the first takes the room the next
// ones need; the room comes back when its copy is done, and the pass runs again on it. (They
// went one, or a few, a frame: on gallery-x10 a new view's growths then waited for room.)
static void shrinks_in_a_full_pool_case(bool on_frame_thread) {
  constexpr uint32_t kTextures = 4;
  WoodPack wood;
  make_wood_pack({1, 2, 3, 4}, &wood);
  ASSERT_FALSE(::testing::Test::HasFatalFailure());
  const uint64_t whole = wood.whole, from2 = wood.from2;
  EngineDesc d;
  // Every chain whole, and room for one chain from level 2 beside them (not for two).
  d.texture_pool_bytes = kTextures * whole + from2 + from2 / 2;
  d.upload_bytes_per_frame = 1 << 20;
  d.upload_on_frame_thread = on_frame_thread;
  uint8_t used[kTextures];
  uint32_t start[kTextures], target[kTextures];
  for (uint32_t t = 0; t < kTextures; ++t) {
    used[t] = 1;
    start[t] = approx(0, 0);
    target[t] = approx(0, 2);
  }
  PackStreamer r;
  open_streamer(r, wood.bytes, d, used, start);
  ASSERT_FALSE(::testing::Test::HasFatalFailure());
  EngineCore& engine = r.engine;
  gpu::TextureStreamer& st = r.st;
  ASSERT_EQ(st.resident_bytes(), kTextures * whole);
  engine.begin_frame();
  gpu::StreamStats fs;
  ASSERT_EQ(st.stream(target, nullptr, 0, &fs, nullptr, /*wait=*/true), Error::Ok);
  st.end_frame();
  engine.end_frame();
  for (uint32_t t = 0; t < kTextures; ++t)
    EXPECT_EQ(st.storage_base(t), 2u) << "texture " << t << " shrunk in the frame it was asked to";
  EXPECT_EQ(fs.uploaded_bytes, 0u) << "by GPU copies: no level read again";
  EXPECT_LE(engine.gpu().pool(GpuBudget::Textures).peak(), d.texture_pool_bytes);
  gpu::StreamStats done;
  st.finish_uploads(&done);
  EXPECT_EQ(st.resident_bytes(), kTextures * from2);
  test::expect_gpu_account_is_gl(engine.gpu(), "after the shrinks");
  st.release();
}

TEST_F(Streamer, AFullPoolsShrinksAllHappenInOneFrame) { shrinks_in_a_full_pool_case(false); }
TEST_F(Streamer, AFullPoolsShrinksAllHappenInOneFrameOnTheFrameThread) { shrinks_in_a_full_pool_case(true); }

// A streaming frame never waits and never reloads at once [issue 36]. Without copy-image (GLES
// 3.0 and 3.1) a change of level in the same format is a refill: new storage filled from the
// pack by the frame's budgeted uploads while the old one is still sampled, swapped in once it is
// as fine (a growth) or complete (a shrink). It was a synchronous reload: the uploader drained,
// every read dropped, the kept levels read and uploaded inside the frame.
namespace {
// One shipped frame (no wait): its stats, each asserted free of waits.
// One frame that waits for the reads and the uploader (a deterministic run's): what a frame
// does does not hang on the workers' speed.
Error waited_frame(EngineCore& engine, gpu::TextureStreamer& st, const uint32_t* target,
                   const uint32_t* order, uint32_t n) {
  engine.begin_frame();
  gpu::StreamStats fs;
  const Error e = st.stream(target, order, n, &fs, nullptr, /*wait=*/true);
  st.end_frame();
  engine.end_frame();
  return e;
}
gpu::StreamStats shipped_frame(EngineCore& engine, gpu::TextureStreamer& st, const uint32_t* target,
                               const uint32_t* order, uint32_t n) {
  engine.begin_frame();
  gpu::StreamStats fs;
  EXPECT_EQ(st.stream(target, order, n, &fs, nullptr, /*wait=*/false), Error::Ok);
  EXPECT_EQ(fs.frame_waits, 0u) << "a streaming frame waited";
  st.end_frame();
  engine.end_frame();
  glFinish();  // (the GPU done with the frame, as a frame's draws give it time: uploads into a sampled
               // storage wait for its fence, polled, never waited on)
  std::this_thread::sleep_for(std::chrono::milliseconds(1));  // (the workers' time, as a frame's draws give)
  return fs;
}
// Frames go on while `more` and less than 30 s have passed: the reads arrive when the I/O
// workers get a core (the machine is shared), not by a frame count.
template <class More>
bool more_frames(uint32_t frame, More more) {
  static std::chrono::steady_clock::time_point start;
  if (frame == 0) start = std::chrono::steady_clock::now();
  return more() && std::chrono::steady_clock::now() - start < std::chrono::seconds(30);
}
}  // namespace

static void refill_case(bool on_frame_thread) {
  EngineDesc d;
  d.texture_pool_bytes = 1 << 20;
  d.upload_bytes_per_frame = 8192;  // level 0 (64 KiB) over several frames
  d.upload_on_frame_thread = on_frame_thread;
  PackStreamer r;
  open_one_texture(r, 128, {pack::kFormatRgba8Srgb}, d, approx(0, 2), /*copy_image=*/false);
  ASSERT_FALSE(::testing::Test::HasFatalFailure());
  EngineCore& engine = r.engine;
  PackReader& pack = r.pack;
  gpu::TextureStreamer& st = r.st;
  ASSERT_FALSE(st.copy_image());
  const uint32_t order = 0;
  gpu::StreamStats sum;
  auto walk_to = [&](uint32_t target, uint32_t coarsest, const char* what) {
    for (uint32_t frame = 0;
         more_frames(frame, [&] { return st.resident(0) != target || st.replacement(0); }); ++frame) {
      const gpu::StreamStats fs = shipped_frame(engine, st, &target, &order, 1);
      sum.refills += fs.refills;
      sum.copied_bytes += fs.copied_bytes;
      EXPECT_LE(st.resident_first(0), coarsest) << what << ": the old storage is sampled meanwhile";
      EXPECT_LE(fs.uploaded_bytes, d.upload_bytes_per_frame) << what;
      EXPECT_LE(engine.gpu().pool(GpuBudget::Textures).used(), d.texture_pool_bytes) << what;
    }
    gpu::StreamStats done;
    st.finish_uploads(&done);
    EXPECT_EQ(st.resident(0), target) << what;
    EXPECT_EQ(st.storage_base(0), approx_level(target)) << what;
    EXPECT_EQ(st.resident_bytes(), pack.subpyramid_bytes(0, 0, approx_level(target))) << what;
    test::expect_gpu_account_is_gl(engine.gpu(), what);
  };
  walk_to(approx(0, 0), 2, "the growth");
  EXPECT_EQ(sum.refills, 1u);
  walk_to(approx(0, 3), 3, "the shrink");
  EXPECT_EQ(sum.refills, 2u);
  EXPECT_EQ(sum.copied_bytes, 0u) << "no GPU copy without copy-image";
  // The refilled storage holds the pack's texels.
  std::vector<uint8_t> texels(pack.level(0, 0, 3).raw_bytes);
  ASSERT_EQ(pack.read_level(0, 0, 3, texels.data(), texels.size(), engine.persistent_arena()), Error::Ok);
  EXPECT_EQ(worst_difference(
                fetch_level(st.texture(0), 0, pack.level(0, 0, 3).width, pack.level(0, 0, 3).height), texels),
            0);
  st.release();
}

TEST_F(Streamer, WithoutCopyImageAChangeOfLevelRefillsWhileTheOldStorageIsSampled) { refill_case(false); }
TEST_F(Streamer, WithoutCopyImageAChangeOfLevelRefillsOnTheFrameThreadToo) { refill_case(true); }

// A shrink whose storage the pool cannot hold beside the old one, with nothing under way to give
// room back, goes coarser where that fits, and the growth back to the asked level streams in
// after it: no frame waits, the pool holds, and the texture ends where it was asked to be. It
// was a synchronous reload (the old storage freed first, the kept levels read again at once).
static void no_room_case(bool copy_image) {
  WoodPack wood;
  make_wood_pack({1, 2}, &wood);
  ASSERT_FALSE(::testing::Test::HasFatalFailure());
  EngineDesc d;
  d.texture_pool_bytes = 2 * wood.whole + wood.from2 / 2;  // both whole; not a level-2 chain beside them
  d.upload_bytes_per_frame = 1 << 20;
  const uint8_t used[2] = {1, 1};
  const uint32_t start[2] = {approx(0, 0), approx(0, 0)};
  PackStreamer r;
  open_streamer(r, wood.bytes, d, used, start, copy_image);
  ASSERT_FALSE(::testing::Test::HasFatalFailure());
  EngineCore& engine = r.engine;
  gpu::TextureStreamer& st = r.st;
  ASSERT_EQ(st.copy_image(), copy_image);
  const uint32_t target[2] = {approx(0, 2), approx(0, 0)}, order[2] = {0, 1};
  gpu::StreamStats sum;
  uint32_t coarsest = 0, frames = 0;
  for (; more_frames(
           frames, [&] { return st.resident(0) != target[0] || st.storage_base(0) != 2 || st.in_flight(); });
       ++frames) {
    const gpu::StreamStats fs = shipped_frame(engine, st, target, order, 1);
    sum.tail_shrinks += fs.tail_shrinks;
    coarsest = std::max(coarsest, st.resident_first(0));
    EXPECT_EQ(st.resident(1), approx(0, 0)) << "the other texture is left as it is";
  }
  EXPECT_EQ(sum.tail_shrinks, 1u) << "one shrink went coarser, for room";
  EXPECT_GT(coarsest, 2u) << "the texture showed coarser levels meanwhile";
  EXPECT_EQ(st.resident(0), target[0]) << "and streamed back to the asked level (" << frames << " frames)";
  EXPECT_EQ(st.storage_base(0), 2u);
  EXPECT_LE(engine.gpu().pool(GpuBudget::Textures).peak(), d.texture_pool_bytes);
  EXPECT_EQ(st.resident_bytes(), wood.whole + wood.from2);
  test::expect_gpu_account_is_gl(engine.gpu(), "after the shrink without room");
  st.release();
}

TEST_F(Streamer, AShrinkWithoutRoomBesideItGoesCoarserThenGrowsBack) { no_room_case(true); }
TEST_F(Streamer, AShrinkWithoutRoomBesideItGoesCoarserThenGrowsBackWithoutCopyImage) { no_room_case(false); }

// A change of format refines like a change of level: the replacement is sampled as soon as it
// is as fine as the old storage, then its finer levels stream in one by one (it used to be
// sampled only once its whole chain had arrived, the texture meanwhile at its old tail).
TEST_F(Streamer, AnotherFormatIsSampledOnceAsFineAsTheOldThenRefines) {
  if (!(gpu::texture_format_mask() >> pack::kFormatAstc4x4Srgb & 1u))
    GTEST_SKIP() << "this context cannot sample ASTC";
  EngineDesc d;
  d.texture_pool_bytes = 1 << 20;
  d.upload_bytes_per_frame = 4096;  // level 0 in ASTC 4x4 (64 KiB) takes 16 frames
  PackStreamer r;                   // RGBA8 32x32 -> ASTC from 256
  open_one_texture(r, 256, {pack::kFormatRgba8Srgb, pack::kFormatAstc4x4Srgb}, d, approx(0, 5));
  ASSERT_FALSE(HasFatalFailure());
  EngineCore& engine = r.engine;
  PackReader& pack = r.pack;
  gpu::TextureStreamer& st = r.st;
  const uint32_t target = approx(1, 0), order = 0;
  std::vector<uint32_t> levels_seen;  // the ASTC level sampled, frame by frame
  for (uint32_t frame = 0; frame < 100 && st.resident(0) != target; ++frame) {
    engine.begin_frame();
    gpu::StreamStats fs;
    ASSERT_EQ(st.stream(&target, &order, 1, &fs, nullptr, /*wait=*/true), Error::Ok);
    st.end_frame();
    engine.end_frame();
    if (st.resident_format(0) == 1) levels_seen.push_back(st.resident_first(0));
    EXPECT_EQ(st.resident_bytes(), engine.gpu().pool(GpuBudget::Textures).used());
  }
  ASSERT_EQ(st.resident(0), target);
  ASSERT_FALSE(levels_seen.empty());
  EXPECT_LE(levels_seen.front(), 5u) << "never coarser than the RGBA8 level it replaced";
  EXPECT_GE(levels_seen.front(), 1u) << "sampled before level 0 had arrived";
  for (size_t i = 1; i < levels_seen.size(); ++i) EXPECT_LE(levels_seen[i], levels_seen[i - 1]);
  std::set<uint32_t> distinct(levels_seen.begin(), levels_seen.end());
  EXPECT_GE(distinct.size(), 3u) << "refined level by level";
  test::expect_gpu_account_is_gl(engine.gpu(), "after the change of format");
  // Loaded at once (a loading screen, the steady mode), the change still ends with every level
  // in: the replacement is swapped in when full, not when it first matches the old.
  gpu::StreamStats ls;
  ASSERT_EQ(st.load_now(0, approx(0, 5), &ls), Error::Ok);
  ASSERT_EQ(st.resident(0), approx(0, 5));
  ASSERT_EQ(st.load_now(0, approx(1, 0), &ls), Error::Ok);
  EXPECT_EQ(st.resident(0), approx(1, 0));
  EXPECT_EQ(st.resident_bytes(), pack.subpyramid_bytes(0, 1, 0));
  st.release();
}

namespace {
// Two 256² wood textures stored as RGBA8 and ASTC 4×4, and the sizes of either.
struct TwoFormatPack {
  std::vector<uint8_t> bytes;
  uint64_t rgba_whole = 0, rgba_from1 = 0, astc_whole = 0, tail = 0;  // tail: RGBA8 from level 5
};
void make_two_format_pack(TwoFormatPack* out) {
  content::PackBuilder b;
  content::TextureCookOptions co;
  co.formats = {pack::kFormatRgba8Srgb, pack::kFormatAstc4x4Srgb};
  for (uint32_t i = 0; i < 2; ++i) {
    content::CookedTexture ct;
    ASSERT_EQ(
        content::cook_texture("wood" + std::to_string(i),
                              content::make_texture(content::TextureKind::WoodTiles, 256, 3 + i), ct, co),
        Error::Ok);
    ASSERT_EQ(b.add_texture(std::move(ct)), Error::Ok);
  }
  out->bytes = b.build();
  pack_sizes(out->bytes, [&](const PackReader& sizes) {
    out->rgba_whole = sizes.subpyramid_bytes(0, 0, 0);
    out->rgba_from1 = sizes.subpyramid_bytes(0, 0, 1);
    out->astc_whole = sizes.subpyramid_bytes(0, 1, 0);
    out->tail = sizes.subpyramid_bytes(0, 0, 5);
  });
}
// A decision's estimate: texture t loses loss[t] per level dropped, whatever the format
// (levels beyond the chain, last[t]: its coarsest, as the texture manager's quality).
struct LinearLoss final : gpu::LevelValue {
  float loss[2] = {};
  uint32_t last[2] = {};
  float quality(uint32_t t, uint32_t, uint32_t level) const override {
    return -loss[t] * float(std::min(level, last[t]));
  }
};
}  // namespace

// The reads of a replacement (another format) show nothing until it is sampled: they are
// worth what it shows then over the held storage, per byte of the reads to get there. A
// texture at its RGBA8 tail changing to ASTC, which loses much per level, is sampled finer
// before a texture that loses little finishes its next RGBA8 level (valued by its first read
// alone, the replacement's coarsest level showed nothing and came after every other read).
TEST_F(Streamer, AChangeOfFormatIsReadInTheOrderOfWhatItShows) {
  if (!(gpu::texture_format_mask() >> pack::kFormatAstc4x4Srgb & 1u))
    GTEST_SKIP() << "this context cannot sample ASTC";
  EngineDesc d;
  d.texture_pool_bytes = 4 << 20;
  d.upload_bytes_per_frame = 4096;  // RGBA8 level 1 of a 256² texture (64 KiB) takes 16 frames
  TwoFormatPack two;
  make_two_format_pack(&two);
  ASSERT_FALSE(HasFatalFailure());
  PackStreamer r;
  const uint8_t used[2] = {1, 1};
  const uint32_t start[2] = {approx(0, 5), approx(0, 2)};
  open_streamer(r, two.bytes, d, used, start);
  ASSERT_FALSE(HasFatalFailure());
  EngineCore& engine = r.engine;
  gpu::TextureStreamer& st = r.st;
  LinearLoss value;
  value.loss[0] = 1.0f;   // at its tail on screen, close
  value.loss[1] = 1e-3f;  // far, seen at level 2
  for (uint32_t t = 0; t < 2; ++t) value.last[t] = r.pack.texture(t).level_count - 1u;
  st.set_level_value(&value);
  const uint32_t target[2] = {approx(1, 0), approx(0, 0)}, order[2] = {0, 1};
  uint32_t frames = 0, astc_at = 0, level1_at = 0;
  for (; frames < 200 && (!astc_at || !level1_at); ++frames) {
    ASSERT_EQ(waited_frame(engine, st, target, order, 2), Error::Ok);
    if (!astc_at && st.resident_format(0) == 1 && st.resident_first(0) < 5) astc_at = frames + 1;
    if (!level1_at && st.resident_first(1) <= 1) level1_at = frames + 1;
  }
  st.set_level_value(nullptr);
  ASSERT_GT(astc_at, 0u);
  ASSERT_GT(level1_at, 0u);
  EXPECT_LT(astc_at, level1_at) << "the change of format was sampled finer in frame " << astc_at
                                << ", the other texture's level 1 arrived in frame " << level1_at;
  EXPECT_LE(astc_at, 4u);
  test::expect_gpu_account_is_gl(engine.gpu(), "after the reads");
  st.release();
}

// A change to a format that holds fewer bytes gives its room back at once: the held storage
// first shrinks by a GPU copy to its finest level no larger than the wanted one (shown there
// until the replacement passes it), so a growth that needs the room starts in the same frame
// rather than after the replacement's whole chain has arrived. (Without copy-image there is no
// such shrink, a refill would upload for nothing: test_residency_machine.)
TEST_F(Streamer, AChangeToASmallerFormatGivesItsRoomAtOnce) {
  if (!(gpu::texture_format_mask() >> pack::kFormatAstc4x4Srgb & 1u))
    GTEST_SKIP() << "this context cannot sample ASTC";
  if (!platform::gl_has_copy_image()) GTEST_SKIP() << "this context has no copy-image";
  TwoFormatPack two;
  make_two_format_pack(&two);
  ASSERT_FALSE(HasFatalFailure());
  ASSERT_LE(two.rgba_from1, two.astc_whole) << "RGBA8 from level 1 is no larger than ASTC 4x4 whole";
  EngineDesc d;
  // Texture 0 whole in RGBA8, texture 1 at its tail, and the room for texture 1's RGBA8 level-1
  // chain only once texture 0 gives back what it no longer needs.
  d.texture_pool_bytes = two.rgba_whole + two.tail + two.astc_whole + two.rgba_from1 / 2;
  d.upload_bytes_per_frame = 4096;
  PackStreamer r;
  const uint8_t used[2] = {1, 1};
  const uint32_t start[2] = {approx(0, 0), approx(0, 5)};
  open_streamer(r, two.bytes, d, used, start);
  ASSERT_FALSE(HasFatalFailure());
  EngineCore& engine = r.engine;
  gpu::TextureStreamer& st = r.st;
  const uint32_t target[2] = {approx(1, 0), approx(0, 1)}, order[2] = {0, 1};
  uint32_t frames = 0, grew_at = 0, shrank_at = 0;
  for (; more_frames(frames, [&] { return st.resident(0) != target[0] || st.resident(1) != target[1]; });
       ++frames) {
    // (frames that wait: their numbers do not hang on the uploader's speed)
    ASSERT_EQ(waited_frame(engine, st, target, order, 2), Error::Ok);
    if (!shrank_at && st.resident(0) == approx(0, 1)) shrank_at = frames + 1;
    if (!grew_at && st.resident_first(1) < 5) grew_at = frames + 1;
    EXPECT_LE(engine.gpu().pool(GpuBudget::Textures).used(), d.texture_pool_bytes);
    if (st.resident_format(0) == 0) {
      EXPECT_LE(st.resident_first(0), 1u) << "never coarser than the level it shrank to";
    }
  }
  EXPECT_EQ(st.resident(0), target[0]);
  EXPECT_EQ(st.resident(1), target[1]);
  EXPECT_GT(shrank_at, 0u) << "texture 0 shrank in its format first";
  EXPECT_LE(shrank_at, 2u) << "(its copy applied a frame later at most)";
  EXPECT_GT(grew_at, 0u);
  // The other texture's growth did not wait for texture 0's ASTC chain (87 KiB at 4 KiB a frame).
  EXPECT_LT(grew_at, uint32_t(two.astc_whole / d.upload_bytes_per_frame) / 2)
      << "texture 1 first grew in frame " << grew_at;
  test::expect_gpu_account_is_gl(engine.gpu(), "after the change");
  st.release();
}

// The uploader's commands the two tests below issue: an RGBA8 storage of one level, and rows
// [y, y + rows) of its level 0 from `data` (the level's first row).
static gpu::GlTransfer storage_command(GLuint tex, uint32_t w, uint32_t h) {
  gpu::GlTransfer c;
  c.op = gpu::GlTransfer::Op::Storage;
  c.tex = tex;
  c.levels = 1;
  c.internal_format = gpu::texture_internal_format(pack::kFormatRgba8Srgb);
  c.width = w;
  c.height = h;
  return c;
}
static gpu::GlTransfer upload_command(GLuint tex, uint32_t w, uint32_t y, uint32_t rows,
                                      const uint8_t* data) {
  gpu::GlTransfer u;
  u.op = gpu::GlTransfer::Op::Upload;
  u.tex = tex;
  u.code = pack::kFormatRgba8Srgb;
  u.internal_format = gpu::texture_internal_format(pack::kFormatRgba8Srgb);
  u.y = y;
  u.width = w;
  u.height = rows;
  u.row_bytes = w * 4;
  u.bytes = uint64_t(rows) * w * 4;
  u.data = data + size_t(y) * w * 4;
  return u;
}

// The GL uploader [issue 19]: commands issued on the frame thread run in order (a storage, a
// level uploaded a few rows a call, a GPU copy of it), on the upload thread's shared context
// by default and inline when asked; either way this context then reads the copy texel for
// texel, and only the upload thread's time is counted as its own.
TEST_F(Streamer, UploaderRunsCommandsInOrderAndThisContextSeesTheirResult) {
  EngineCore engine;
  ASSERT_EQ(engine.init(EngineDesc{}, platform::monotonic_clock()), Error::Ok);
  constexpr uint32_t kTw = 128, kTh = 96;  // 48 KiB: several of the thread's calls
  std::vector<uint8_t> texels(size_t(kTw) * kTh * 4);
  for (uint32_t y = 0; y < kTh; ++y)
    for (uint32_t x = 0; x < kTw; ++x)
      for (uint32_t c = 0; c < 4; ++c)
        texels[(size_t(y) * kTw + x) * 4 + c] = uint8_t(x * 7 + y * 13 + c * 50);
  for (const bool threaded : {true, false}) {
    gpu::GlUploader up;
    std::string why;
    ASSERT_EQ(up.init(threaded, kTw * 4, engine.gpu(), &why), Error::Ok);
    ASSERT_EQ(up.threaded(), threaded) << why;
    GLuint tex[2] = {};
    glGenTextures(2, tex);
    for (GLuint t : tex) ASSERT_EQ(up.issue(storage_command(t, kTw, kTh)), Error::Ok);
    // Inline, one command goes through one unpack buffer: the level in chunks of rows that fit it.
    const uint32_t rows = threaded ? kTh : 16;
    for (uint32_t y = 0; y < kTh; y += rows)
      ASSERT_EQ(up.issue(upload_command(tex[0], kTw, y, rows, texels.data())), Error::Ok);
    gpu::GlTransfer cp;
    cp.op = gpu::GlTransfer::Op::Copy;
    cp.src = tex[0];
    cp.tex = tex[1];
    cp.width = kTw;
    cp.height = kTh;
    uint64_t last = 0;
    ASSERT_EQ(up.issue(cp, &last), Error::Ok);
    EXPECT_EQ(last, up.issued());
    EXPECT_EQ(last, 3u + kTh / rows);
    up.wait(last);
    EXPECT_EQ(up.done(), last);
    EXPECT_EQ(up.error(), Error::Ok);
    EXPECT_EQ(worst_difference(fetch_level(tex[1], 0, kTw, kTh), texels), 0)
        << (threaded ? "thread" : "inline");
    if (threaded) {
      EXPECT_GT(up.busy_ns(), 0u);
    } else {
      EXPECT_EQ(up.busy_ns(), 0u);
    }
    up.shutdown();
    glDeleteTextures(2, tex);
  }
  EXPECT_EQ(engine.gpu().pool(GpuBudget::Buffers).used(), 0u) << "the inline unpack buffers are given back";
  EXPECT_TRUE(platform::gl_check_error("uploader", __FILE__, __LINE__));
}

// An upload's client memory may be reused once the command has run (GlUploader::ran: the GL
// call took the data), before the command is done: the streamer frees a read's staging then,
// and the I/O workers read the next level into it. Overwritten as soon as ran() passes the
// upload, the bytes the texture holds are still the ones issued.
TEST_F(Streamer, AnUploadsMemoryIsFreeOnceItHasRun) {
  EngineCore engine;
  ASSERT_EQ(engine.init(EngineDesc{}, platform::monotonic_clock()), Error::Ok);
  constexpr uint32_t kTw = 256, kTh = 256;
  std::vector<uint8_t> texels(size_t(kTw) * kTh * 4), staging;
  for (size_t i = 0; i < texels.size(); ++i) texels[i] = uint8_t(i * 31 + (i >> 10));
  for (const bool threaded : {true, false}) {
    gpu::GlUploader up;
    std::string why;
    ASSERT_EQ(up.init(threaded, kTw * 4, engine.gpu(), &why), Error::Ok);
    GLuint tex = 0;
    glGenTextures(1, &tex);
    ASSERT_EQ(up.issue(storage_command(tex, kTw, kTh)), Error::Ok);
    staging = texels;
    const uint32_t rows = threaded ? 64 : 1;  // (inline: a row per unpack buffer's worth)
    uint64_t last = 0;
    for (uint32_t y = 0; y < kTh; y += rows)
      ASSERT_EQ(up.issue(upload_command(tex, kTw, y, rows, staging.data()), &last), Error::Ok);
    up.kick();
    const uint64_t give_up = platform::monotonic_ns() + 30'000'000'000ull;
    while (up.ran() < last && platform::monotonic_ns() < give_up) {
      EXPECT_LE(up.done(), up.ran());
      std::this_thread::yield();
    }
    ASSERT_EQ(up.ran(), last) << (threaded ? "thread" : "inline");
    std::fill(staging.begin(), staging.end(), uint8_t(0xA5));  // the staging reused at once
    up.wait(last);
    EXPECT_EQ(up.done(), last);
    EXPECT_EQ(worst_difference(fetch_level(tex, 0, kTw, kTh), texels), 0) << (threaded ? "thread" : "inline");
    up.shutdown();
    glDeleteTextures(1, &tex);
  }
}

// Deterministic streaming waits for each read it plans. A read needs staging that the reads
// taken before it hold until their uploads are done: the streamer must let the uploader
// finish them rather than wait on the worker, which waits on it. Found on gallery-x10 at a
// quarter, --fps 10 --deterministic (the walk stopped at frame 141; that walk is the
// reproduction, docs/results.md); here the smallest ring and a plan that keeps changing
// drive the same path, and a watchdog turns a hang into a failure in seconds.
TEST_F(Residency, DeterministicStreamingThroughTheSmallestStagingRingNeverWaitsOnItself) {
  World w;
  uint64_t largest = 0;
  {
    World probe;
    open(probe, 1ull << 30, 0, true);
    for (uint32_t t = 0; t < probe.pack.texture_count(); ++t)
      for (uint32_t f = 0; f < probe.pack.texture(t).format_count; ++f)
        for (uint32_t j = 0; j < probe.pack.texture(t).level_count; ++j)
          largest = std::max<uint64_t>(largest, probe.pack.level(t, f, j).raw_bytes);
  }
  w.staging_bytes = largest;
  open(w, 64ull << 20, 256 << 10, false);  // levels arrive over several frames
  gpu::ResidencyController rc;
  gpu::ResidencyOptions o = options(64ull << 20);
  o.deterministic = true;
  std::string detail;
  ASSERT_EQ(rc.init(w.engine, w.pack, w.scene, o, &detail), Error::Ok) << detail;
  std::mutex m;
  std::condition_variable cv;
  bool finished = false;
  std::thread watchdog([&] {
    std::unique_lock<std::mutex> lk(m);
    if (!cv.wait_for(lk, std::chrono::seconds(120), [&] { return finished; })) {
      std::fprintf(stderr, "deterministic streaming waited on itself: no frame finished in 120 s\n");
      std::abort();
    }
  });
  // Turning every few frames between the wall up close and the floor and side walls: the
  // plan changes while reads are under way, so reads are cancelled behind the taken ones and
  // keep their staging until they reach the front.
  uint64_t uploaded = 0, cancelled = 0;
  for (int f = 0; f < 80; ++f) {
    const int phase = (f / 3) % 3;
    const glm::mat4 vp = phase == 0   ? view(w, {0.3f, 0, 1.5f}, {0, -0.2f, 0})
                         : phase == 1 ? view(w, {0, 0, 9}, {-2, -1.5f, 14})
                                      : view(w, {0, 0, 9}, {2, -1.5f, 3});
    const gpu::ResidencyFrame rf = w.frame(rc, vp);
    uploaded += rf.stream.uploaded_bytes;
    cancelled += rf.stream.requests_cancelled;
  }
  std::printf("uploaded %llu bytes through a %llu-byte ring, %llu reads cancelled\n",
              static_cast<unsigned long long>(uploaded), static_cast<unsigned long long>(largest),
              static_cast<unsigned long long>(cancelled));
  {
    std::lock_guard<std::mutex> lk(m);
    finished = true;
  }
  cv.notify_all();
  watchdog.join();
  EXPECT_GT(uploaded, 2 * largest) << "more than the ring holds went through it";
}

// Latency from the player's view [ours, issue 36]: the view probe renders the frame's own
// camera each frame and reads it back late; the wall, turned to after ten frames away from it,
// is counted from the first frame that had it on screen until the first frame drawn with its
// level, every frame observed once, none too late to be matched. The ID map here looks ahead:
// it is turned to the wall three frames before the camera is, and the wall's levels stream in
// meanwhile, so the player waits fewer frames than the map's count.
TEST_F(Residency, TheViewProbeCountsFromTheFrameThePlayerFirstSawTheTexture) {
  World w;
  open(w, 64ull << 20, 1 << 20, false);
  gpu::ResidencyController rc;
  gpu::ResidencyOptions o = options(64ull << 20);
  o.deterministic = true;
  o.view_probe = true;
  std::string detail;
  ASSERT_EQ(rc.init(w.engine, w.pack, w.scene, o, &detail), Error::Ok) << detail;
  const glm::mat4 away = view(w, {0, 0, 3}, {0, 0, 10}), wall = view(w, {0, 0, 3}, {0, -0.3f, 0});
  uint32_t observed = 0, view_max = 0, map_max = 0;
  uint64_t view_samples = 0, visible = 0, below = 0;
  gpu::ResidencyFrame rf;
  for (int f = 0; f < 60; ++f) {
    // The player turns to the wall at frame 13, the ID map's camera at frame 10.
    const glm::mat4 vp = f < 13 ? away : wall, pvp = f < 10 ? away : wall;
    rf = gpu::ResidencyFrame{};
    ASSERT_EQ(rc.run_frame(w.target, vp, pvp, gpu::ResidencyController::Draw{}, &rf), Error::Ok);
    observed += rf.view_observed;
    view_samples += rf.view_samples;
    view_max = std::max(view_max, rf.view_latency_max);
    map_max = std::max(map_max, rf.latency_max);
    visible += rf.view_visible;
    below += rf.view_below;
  }
  const ViewLatency* v = rc.view_latency();
  ASSERT_NE(v, nullptr);
  std::printf("the wall: %u frames from the map that first showed it, %u from the player's first view\n",
              map_max, view_max);
  EXPECT_GE(observed, 57u) << "every frame but the last ones, whose read-backs are still under way";
  EXPECT_EQ(v->dropped(), 0u);
  EXPECT_GT(view_samples, 0u) << "the wall came on screen and reached its level";
  uint64_t counted = 0;
  for (uint32_t k = 0; k < ViewLatency::kBins; ++k) counted += v->histogram()[k];
  EXPECT_EQ(counted, view_samples) << "every sample in the histogram";
  EXPECT_GE(map_max, 2u) << "the map's count: from the map that first showed the wall";
  EXPECT_LT(view_max, map_max) << "the player saw the wall three frames after the map did";
  EXPECT_GT(visible, 0u);
  EXPECT_LE(below, visible);
  EXPECT_EQ(rf.view_below, 0u) << "at the end the wall is drawn at its level";
  EXPECT_EQ(v->waiting(), 0u);
  // Without the option: no probe.
  gpu::ResidencyController plain;
  o.view_probe = false;
  ASSERT_EQ(plain.init(w.engine, w.pack, w.scene, o, &detail), Error::Ok) << detail;
  EXPECT_EQ(plain.view_latency(), nullptr);
}

// Latency [ours, issue 19]: a texture that comes into view is counted from the frame whose ID
// map first showed it until its wanted level is resident: at least the feedback's frame of
// delay, then as many frames as the upload budget needs for its levels.
TEST_F(Residency, ATextureComingIntoViewIsTimedUntilItsLevelIsResident) {
  World w;
  open(w, 64ull << 20, 1 << 20, false);  // room for everything; 1 MiB of uploads a frame
  gpu::ResidencyController rc;
  gpu::ResidencyOptions o = options(64ull << 20);
  o.deterministic = true;
  std::string detail;
  ASSERT_EQ(rc.init(w.engine, w.pack, w.scene, o, &detail), Error::Ok) << detail;
  const uint32_t wall = uint32_t(texture(w, "wall"));
  uint64_t samples = 0, popped = 0;
  uint32_t wall_latency = 0;
  double main_max = 0, cpu_max = 0, main_sum = 0, cpu_sum = 0;
  bool wall_seen_early = false;
  gpu::ResidencyFrame rf;
  for (int f = 0; f < 60; ++f) {
    // Ten frames looking away from the wall, then turned to it from 3 m.
    const bool away = f < 10;
    rf = w.frame(rc, view(w, {0, 0, 3}, away ? glm::vec3{0, 0, 10} : glm::vec3{0, -0.3f, 0}));
    if (away && rc.manager().view(wall).pixels > 0) wall_seen_early = true;
    samples += rf.latency_samples;
    wall_latency = std::max(wall_latency, rf.latency_max);
    popped += rf.below_wanted;
    EXPECT_LE(rf.below_wanted, rf.visible_textures);
    main_max = std::max(main_max, rf.manager_ms);
    cpu_max = std::max(cpu_max, rf.manager_cpu_ms);
    main_sum += rf.manager_ms;
    cpu_sum += rf.manager_cpu_ms;
  }
  // The frame thread's CPU time over its texture work is part of that work's wall time: over
  // the walk, 0.05 ms a frame for the clocks read one after the other. Not frame by frame: on
  // these virtual machines the thread's CPU clock strays from the wall clock by tens of
  // microseconds now and then (an ASan run here: 0.230 ms of CPU time in 0.157 ms of wall).
  EXPECT_LE(cpu_sum, main_sum + 0.05 * 60);
  ASSERT_FALSE(wall_seen_early) << "the wall is behind the camera at first";
  ASSERT_GT(samples, 0u) << "the wall came into view and reached its level";
  // Every sample is in the controller's histogram, and its largest is the frames' largest.
  uint64_t counted = 0;
  uint32_t largest = 0;
  for (uint32_t k = 0; k < gpu::ResidencyController::kLatencyBins; ++k) {
    counted += rc.latency_histogram()[k];
    if (rc.latency_histogram()[k]) largest = k;
  }
  EXPECT_EQ(counted, samples);
  EXPECT_EQ(largest, wall_latency);
  // While its levels streamed in the wall was shown below them (pop); at the end it is not.
  EXPECT_GT(popped, 0u);
  EXPECT_EQ(rf.below_wanted, 0u);
  EXPECT_GT(rf.visible_textures, 0u);
  EXPECT_GT(cpu_max, 0.0);
  EXPECT_GE(wall_latency, 2u) << "the ID map's read-back and the streaming take frames";
  EXPECT_LE(wall_latency, 20u) << "1 MiB a frame brings the wall's levels in within 20 frames";
  EXPECT_EQ(w.scene.streamer().resident_first(wall), approx_level(rc.target()[wall]));
  EXPECT_GT(main_max, 0.0);
}

// The loop's wait for its display [issue 36]: between frames, ResidencyController::idle treats the
// ID map the frame rendered before its draw, decides, and uploads each read as it arrives, so a
// texture the map of frame f shows is drawn at its level in frame f + 1. Without the wait the
// map is decided after frame f's draw (the pump), its reads are read and uploaded from frame
// f + 1's update on, and that frame samples them only where the upload thread finished them
// while its ID pass rendered: never in frame f, at its level in f + 1 at the soonest.
// The wait is the caller's time, not the frame's slice: with a slice of 1 us, which the frame's
// first step spends, the wait still does the whole decision and its uploads.
TEST_F(Residency, TheWaitBetweenFramesStreamsWhatTheMapShowedForTheNextFrame) {
  struct Case {
    bool wait;
    uint32_t slice_us;
  };
  for (const Case c : {Case{false, EngineLimits::kMaxAllocatorSliceUs},
                       Case{true, EngineLimits::kMaxAllocatorSliceUs}, Case{true, 1}}) {
    const bool wait = c.wait;
    SCOPED_TRACE(std::string(wait ? "with the wait" : "frames back to back") + ", a slice of " +
                 std::to_string(c.slice_us) + " us");
    World w;
    // The mechanism, not this machine's speed: back to back, the whole pipeline in one slice;
    // no environment maps, whose refresh may spend it (their ranking by the wait's map: below).
    w.slice_us = c.slice_us;
    open(w, 64ull << 20, 64ull << 20, false);  // room and upload budget for everything
    gpu::ResidencyController rc;
    gpu::ResidencyOptions o = options(64ull << 20);
    o.envmaps = false;
    std::string detail;
    ASSERT_EQ(rc.init(w.engine, w.pack, w.scene, o, &detail), Error::Ok) << detail;
    const uint32_t wall = uint32_t(texture(w, "wall"));
    uint32_t latency = 0;
    uint64_t samples = 0;
    double idle_ms = 0, idle_cpu_ms = 0;
    bool over_budget = false;
    // Ten frames looking away from the wall, then turned to it from 3 m, until a latency sample
    // came and the wall is at its level (back to back, the streaming's pace and the ID map's are
    // the machine's: frames go on for up to 30 s, more_frames; on a loaded machine 60 frames
    // were seen to go by without the wall's latency sample).
    for (uint32_t f = 0;
         more_frames(f,
                     [&] {
                       return !(f > 11 && samples > 0 &&
                                w.scene.streamer().resident_first(wall) <= approx_level(rc.target()[wall]));
                     });
         ++f) {
      gpu::ResidencyFrame rf =
          w.frame(rc, view(w, {0, 0, 3}, f < 10 ? glm::vec3{0, 0, 10} : glm::vec3{0, -0.3f, 0}));
      const double main_before = rf.manager_ms;
      if (wait) {
        ASSERT_EQ(rc.idle(platform::monotonic_ns() + 2000000000ull, &rf), Error::Ok);
        if (f == 10) {
          EXPECT_FALSE(w.scene.streamer().in_flight()) << "it returns once nothing is under way";
        }
        EXPECT_EQ(rf.manager_ms, main_before) << "its runs are the caller's time, not the frame's slice";
      }
      idle_ms += rf.idle_ms;
      idle_cpu_ms += rf.idle_cpu_ms;
      over_budget = over_budget || rf.over_pool;
      samples += rf.latency_samples;
      latency = std::max(latency, rf.latency_max);
    }
    ASSERT_GT(samples, 0u) << "the wall came into view and reached its level";
    EXPECT_EQ(w.scene.streamer().resident_first(wall), approx_level(rc.target()[wall]));
    EXPECT_FALSE(over_budget);
    if (wait) {
      EXPECT_EQ(latency, 1u) << "the map of frame 10 showed the wall; frame 11 draws it at its level";
      EXPECT_GT(idle_ms, 0.0);
      EXPECT_GT(idle_cpu_ms, 0.0);
    } else {
      EXPECT_GE(latency, 1u) << "decided after frame 10's draw: frame 11 at the soonest";
      EXPECT_EQ(idle_ms, 0.0);
    }
  }
}

// The upload budget is the next frame's in the wait [issue 36]: a frame that spent its budget
// leaves the wait after its draw the next frame's whole budget (EngineCore::start_upload_period),
// so that what the wait's decision wants is uploaded before the frame that draws it, and every
// frame's uploads (the wait before it and its own) stay within one budget. Walking up to the
// wall at a few KiB a frame, the waits, which come first in each frame's budget, do most of the
// uploading; when the wait had only what its frame left, they did none once the frames spent it.
// (The frame is finished before each wait: an upload into storage a frame still samples waits
// for the GPU, on llvmpipe until the next frame; with 20 ms waits a GPU would be done.)
TEST_F(Residency, TheWaitUploadsInTheNextFramesBudget) {
  World w;
  w.slice_us = EngineLimits::kMaxAllocatorSliceUs;  // the mechanism, not this machine's speed
  constexpr uint64_t kUpload = 16 << 10;            // the wall's finer levels over many frames
  open(w, 64ull << 20, kUpload, false);
  gpu::ResidencyController rc;
  gpu::ResidencyOptions o = options(64ull << 20);
  o.envmaps = false;
  std::string detail;
  ASSERT_EQ(rc.init(w.engine, w.pack, w.scene, o, &detail), Error::Ok) << detail;
  ASSERT_EQ(rc.prime(view(w, {0, 0, 14}, {0, -0.3f, 0})), Error::Ok);  // from afar: coarse levels
  uint64_t in_frames = 0, in_waits = 0;
  uint32_t rows_over = 0, waits_uploading = 0;
  for (int f = 0; f < 40; ++f) {
    gpu::ResidencyFrame rf = w.frame(rc, view(w, {0, 0, 1.5f}, {0, -0.3f, 0}));  // up close
    rows_over += rf.stream.uploaded_bytes > kUpload ? 1 : 0;
    EXPECT_LE(w.engine.upload().used(), kUpload);
    in_frames += rf.stream.uploaded_bytes;
    glFinish();  // (above)
    ASSERT_EQ(rc.idle(platform::monotonic_ns() + 20000000ull, &rf), Error::Ok);
    EXPECT_EQ(w.engine.upload().used(), rf.idle_uploaded_bytes) << "the wait starts the next frame's budget";
    in_waits += rf.idle_uploaded_bytes;
    waits_uploading += rf.idle_uploaded_bytes > 0 ? 1 : 0;
  }
  EXPECT_EQ(rows_over, 0u) << "a frame's uploads, the wait's before it among them, within one budget";
  ASSERT_GT(in_frames, 4 * kUpload) << "the walk streamed for several frames";
  EXPECT_GT(waits_uploading, 4u);
  EXPECT_GT(2 * in_waits, in_frames) << "the waits, first in each frame's budget, uploaded most of it";
}

// A frame draws what the upload thread finished after the frame's update, while its ID pass
// rendered: frames back to back (no wait between them), the camera gliding between random
// points at a 1 MiB pool (the scene has ~7 MiB of textures) and 256 KiB a frame, apply such
// levels just before their draw (without that step they would wait for the next frame's
// update). Deterministic runs apply nothing there: their update waited for every upload.
TEST_F(Residency, AFrameDrawsTheLevelsFinishedWhileItsIdPassRendered) {
  for (const bool deterministic : {false, true}) {
    uint32_t levels = 0, before_draw = 0, frames_with = 0;
    constexpr uint32_t kFrames = 300;
    ASSERT_NO_FATAL_FAILURE(
        glide_back_to_back(deterministic, 36, kFrames, [&](const gpu::ResidencyFrame& rf) {
          EXPECT_LE(rf.levels_before_draw, rf.stream.levels_completed);
          levels += rf.stream.levels_completed;
          before_draw += rf.levels_before_draw;
          frames_with += rf.levels_before_draw > 0 ? 1 : 0;
        }));
    std::printf("%s: %u levels completed, %u of them just before the draw, in %u frames of %u\n",
                deterministic ? "deterministic" : "real time", levels, before_draw, frames_with, kFrames);
    ASSERT_GT(levels, 20u) << "the walk streamed all along";
    if (deterministic)
      EXPECT_EQ(before_draw, 0u);
    else
      EXPECT_GT(frames_with, 0u) << "no frame drew a level that finished during its ID pass";
  }
}

// A frame's ID map is treated in the frame that rendered it, after its draw, where its slice
// has time left: frames back to back (no wait between them) then stream by each map from the
// next frame's update on, one frame sooner than if the next update treated it. Deterministic
// runs treat it in the next update (their frame does nothing after its draw).
TEST_F(Residency, AFramesIdMapIsTreatedAfterItsDrawWhereTheSliceHasTimeLeft) {
  for (const bool deterministic : {false, true}) {
    uint32_t treated = 0, own_frame = 0, max_age = 0;
    constexpr uint32_t kFrames = 120;
    ASSERT_NO_FATAL_FAILURE(
        glide_back_to_back(deterministic, 37, kFrames, [&](const gpu::ResidencyFrame& rf) {
          if (!rf.treated) return;
          ++treated;
          own_frame += rf.treated_map_age == 0 ? 1 : 0;
          max_age = std::max(max_age, rf.treated_map_age);
        }));
    std::printf("%s: %u maps treated, %u in the frame that rendered them, oldest %u frames\n",
                deterministic ? "deterministic" : "real time", treated, own_frame, max_age);
    ASSERT_GT(treated, kFrames / 2) << "an ID pass every frame, treated within the slice";
    if (deterministic) {
      EXPECT_EQ(own_frame, 0u);
    } else {
      EXPECT_GT(2 * own_frame, treated) << "most maps waited for the next frame's update";
    }
  }
}

// The environment maps are ranked by the latest treated map, also when the wait after a frame
// treated it (idle): glossy boxes that come into view get their maps in a paced loop.
TEST_F(Residency, AMapTreatedInTheWaitRanksTheEnvironmentMaps) {
  World w;
  w.slice_us = EngineLimits::kMaxAllocatorSliceUs;  // the mechanism, not this machine's speed (as above)
  constexpr uint64_t kPool = 64 << 20;
  w.open(pack_path_, kPool, 64ull << 20, false, kW, kH, 2);
  gpu::ResidencyController rc;
  gpu::ResidencyOptions o = options(kPool);
  std::string detail;
  ASSERT_EQ(rc.init(w.engine, w.pack, w.scene, o, &detail), Error::Ok) << detail;
  ASSERT_EQ(rc.envmaps().glossy_count(), 2u);
  const glm::mat4 away = view(w, {0.3f, 0, 6.0f}, {0, -0.5f, 0}),
                  boxes = view(w, {0, -0.5f, 15.0f}, {0, -1.8f, 9.0f});
  ASSERT_EQ(rc.prime(away), Error::Ok);
  uint32_t shown_before = 0, shown = 0, treated_in_wait = 0;
  for (int f = 0; f < 30; ++f) {
    gpu::ResidencyFrame rf = w.frame(rc, f < 5 ? away : boxes);
    if (f < 5) shown_before = std::max(shown_before, rf.env.maps_shown);
    shown = rf.env.maps_shown;
    ASSERT_EQ(rc.idle(platform::monotonic_ns() + 2000000000ull, &rf), Error::Ok);
    treated_in_wait += rf.treated ? 1 : 0;
  }
  EXPECT_EQ(shown_before, 0u) << "the boxes are behind the camera at first";
  EXPECT_GT(treated_in_wait, 20u) << "the maps were treated in the waits";
  EXPECT_EQ(shown, 2u) << "both boxes in view, two slots: both have their maps";
}

// Issue 20's joint decision: the glossy boxes' maps are actions of the texture decision, their
// cubes made on demand in the texture pool (not preallocated in the envmaps budget), at most as
// many as there are slots, the cap's loss in the gap bound; the split mode for comparison.
TEST_F(Residency, JointEnvMapsAreCubesInThePoolCappedByTheSlots) {
  struct Case {
    bool joint;
    uint32_t slots;
  };
  for (const Case c : {Case{false, 1}, Case{true, 1}, Case{true, 2}}) {
    World w;
    constexpr uint64_t kPool = 64 << 20;  // every texture and both maps fit: both maps chosen
    w.open(pack_path_, kPool, 256 << 10, false, kW, kH, c.slots);
    gpu::ResidencyController rc;
    gpu::ResidencyOptions o = options(kPool);
    o.joint_envmaps = c.joint;
    o.deterministic = true;
    std::string detail;
    ASSERT_EQ(rc.init(w.engine, w.pack, w.scene, o, &detail), Error::Ok) << detail;
    ASSERT_EQ(rc.envmaps().glossy_count(), 2u);
    EXPECT_EQ(rc.envmaps().joint(), c.joint);
    const std::string name =
        std::string(c.joint ? "joint" : "split") + ", " + std::to_string(c.slots) + " slots";
    // The fallback and the capture cube, with their chains, in the envmaps budget; split: the
    // slot too; joint: no map there.
    const uint64_t cube = gpu::cube_bytes(32, gpu::cube_level_count(32));
    EXPECT_EQ(w.engine.gpu().pool(GpuBudget::EnvMaps).used(), (c.joint ? 2 : 2 + c.slots) * cube) << name;
    const glm::mat4 vp = view(w, {0, -0.5f, 15.0f}, {0, -1.8f, 9.0f});  // both boxes in view
    ASSERT_EQ(rc.prime(vp), Error::Ok);  // the fallback, each object's first estimate, the first maps
    uint32_t both = 0, one = 0, capped = 0;
    for (int f = 0; f < 30; ++f) {
      const gpu::ResidencyFrame rf = w.frame(rc, vp);
      const std::string where = name + " frame " + std::to_string(f);
      EXPECT_FALSE(rf.over_pool) << where;
      EXPECT_LE(w.engine.envmap_slots().used(), c.slots) << where;
      EXPECT_LE(rf.env.maps_shown, c.slots) << where;
      if (c.joint) {  // one account: the textures and the maps' cubes
        EXPECT_EQ(w.engine.gpu().pool(GpuBudget::Textures).used(), rf.resident_bytes + rf.env.bytes) << where;
        EXPECT_GE(rf.gap_bound, 0.0) << where;
      } else {
        EXPECT_EQ(rf.env.bytes, 0u) << where;
      }
      both += rf.env.maps_shown == 2 ? 1 : 0;
      one += rf.env.maps_shown == 1 ? 1 : 0;
      capped += rc.envmaps().cap_loss() > 0 ? 1 : 0;
    }
    gpu::StreamStats settled;
    w.scene.streamer().finish_uploads(&settled);
    test::expect_gpu_account_is_gl(w.engine.gpu(), name);
    if (c.slots == 2) {
      EXPECT_GE(both, 28u) << name << ": both maps chosen and made";
      EXPECT_EQ(capped, 0u) << name << ": nothing to cap";
    } else {
      EXPECT_GE(one, 28u) << name << ": the cap held one map";
      if (c.joint) {
        EXPECT_GE(capped, 28u) << name << ": both chosen, the cap took one, its loss in the gap bound";
      }
    }
    if (c.joint) {
      EXPECT_EQ(w.engine.gpu().pool(GpuBudget::EnvMaps).used(), 2 * cube) << name;
    }
  }
}
