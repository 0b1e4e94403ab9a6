// The public API (engine/gpu/include/triage/renderer.h) as a game uses it: created from a
// description and a pack, driven frame by frame, budgets readable at any time, policy and
// mode switched between frames, misuse answered with named errors, and no allocation after
// create().
#include <gtest/gtest.h>

#include <unistd.h>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <vector>

#include "support/alloc_counter.h"
#include "triage/gpu/runtime.h"
#include "triage/platform/clock.h"
#include "triage/platform/egl_context.h"
#include "triage/renderer.h"

using namespace triage;
namespace fs = std::filesystem;

namespace {
class Api : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    gl_ = new platform::HeadlessGl();
    gl_error_ = gl_->create();
    dir_ = fs::temp_directory_path() / ("triage-api-" + std::to_string(getpid()));
    fs::create_directories(dir_);
    const std::string cmd = std::string(TRIAGE_BIN_DIR) + "/triage-cook " + TRIAGE_SOURCE_DIR +
                            "/content/scenes/example-room.json -o " + (dir_ / "room.pack").string() +
                            " --radiosity-eps 2e-3 > /dev/null 2>&1";
    cooked_ = std::system(cmd.c_str()) == 0;
    pack_path_ = (dir_ / "room.pack").string();
  }
  static void TearDownTestSuite() {
    delete gl_;
    fs::remove_all(dir_);
  }
  void SetUp() override {
    ASSERT_EQ(gl_error_, Error::Ok) << "no headless GLES 3 context";
    ASSERT_TRUE(cooked_);
  }
  static RendererDesc desc() {
    RendererDesc d;
    d.pack_path = pack_path_.c_str();
    d.width = 192;
    d.height = 144;
    d.engine.texture_pool_bytes = 2 << 20;  // less than the room's textures: decisions to make
    d.engine.envmap_slots = 1;              // two glossy objects for one slot
    return d;
  }
  static platform::HeadlessGl* gl_;
  static Error gl_error_;
  static fs::path dir_;
  static bool cooked_;
  static std::string pack_path_;
};
platform::HeadlessGl* Api::gl_ = nullptr;
Error Api::gl_error_ = Error::Ok;
fs::path Api::dir_;
bool Api::cooked_ = false;
std::string Api::pack_path_;

Error walk(Renderer& r, uint32_t frames, float t0 = 0.0f) {
  for (uint32_t f = 0; f < frames; ++f) {
    CameraPose pose;
    if (Error e = r.path_pose(0, t0 + float(f) / 30.0f, &pose); e != Error::Ok) return e;
    if (Error e = r.set_camera(pose); e != Error::Ok) return e;
    if (Error e = r.draw(); e != Error::Ok) return e;
  }
  return Error::Ok;
}
}  // namespace

TEST_F(Api, MistakesAreNamedErrors) {
  std::unique_ptr<Renderer> r;
  RendererDesc d = desc();
  d.pack_path = nullptr;
  EXPECT_EQ(Renderer::create(d, &r), Error::InvalidArgument);
  EXPECT_EQ(r, nullptr);
  d = desc();
  d.width = 0;
  EXPECT_EQ(Renderer::create(d, &r), Error::InvalidArgument);
  d = desc();
  const std::string missing = (dir_ / "missing.pack").string();
  d.pack_path = missing.c_str();
  char detail[128] = "";
  EXPECT_EQ(Renderer::create(d, &r, detail, sizeof detail), Error::FileNotFound);
  EXPECT_NE(std::string(detail).find("missing.pack"), std::string::npos) << detail;
  d = desc();
  d.engine.envmap_slots = 100000;
  EXPECT_EQ(Renderer::create(d, &r), Error::InvalidDescription);
  // GPU budgets too small for what the renderer must hold: its frame target, its vertices,
  // its environment maps. A named error, nothing left behind.
  d = desc();
  d.engine.render_target_bytes = 1024;
  EXPECT_EQ(Renderer::create(d, &r), Error::GpuMemoryFull);
  d = desc();
  d.engine.buffer_bytes = 1024;
  EXPECT_EQ(Renderer::create(d, &r, detail, sizeof detail), Error::GpuMemoryFull);
  EXPECT_NE(std::string(detail).find("buffers GPU budget"), std::string::npos) << detail;
  d = desc();
  d.engine.envmap_bytes = 1024;
  EXPECT_EQ(Renderer::create(d, &r), Error::GpuMemoryFull);
  EXPECT_EQ(r, nullptr);
  EXPECT_EQ(Renderer::create(desc(), nullptr), Error::InvalidArgument);

  ASSERT_EQ(Renderer::create(desc(), &r), Error::Ok);
  EXPECT_EQ(r->idle(0.001), Error::Ok) << "before the first frame: nothing to do";
  EXPECT_EQ(r->idle(-1.0), Error::InvalidArgument);
  EXPECT_EQ(r->idle(std::numeric_limits<double>::quiet_NaN()), Error::InvalidArgument);
  EXPECT_EQ(r->draw(), Error::InvalidState) << "no camera yet";
  CameraPose pose;
  pose.position = pose.look_at = glm::vec3(1.0f);
  EXPECT_EQ(r->set_camera(pose), Error::InvalidArgument) << "looking at itself";
  pose.position.x = std::numeric_limits<float>::quiet_NaN();
  EXPECT_EQ(r->set_camera(pose), Error::InvalidArgument);
  EXPECT_EQ(r->path_pose(7, 0.0f, &pose), Error::InvalidArgument) << "no such path";
  EXPECT_EQ(r->find_path("nowhere"), -1);
  EXPECT_EQ(r->set_policy(TexturePolicy::Gold), Error::InvalidArgument) << "gold is chosen at create()";
  std::vector<uint8_t> small(16);
  ASSERT_EQ(walk(*r, 1), Error::Ok);
  EXPECT_EQ(r->read_pixels(small.data(), small.size()), Error::InvalidArgument);
}

TEST_F(Api, WalksAPathWithinEveryBudgetAndReportsThem) {
  std::unique_ptr<Renderer> r;
  ASSERT_EQ(Renderer::create(desc(), &r), Error::Ok);
  ASSERT_GE(r->path_count(), 1u);
  EXPECT_STREQ(r->path_name(0), "walk");
  EXPECT_EQ(r->find_path("walk"), 0);
  EXPECT_FLOAT_EQ(r->path_duration(0), 8.0f);
  // Readable before the first frame.
  EXPECT_EQ(r->stats().texture_pool.limit, 2u << 20);
  EXPECT_EQ(r->stats().envmap_slots.limit, 1u);
  ASSERT_EQ(walk(*r, 90), Error::Ok);
  const RendererStats& s = r->stats();
  EXPECT_EQ(s.frames, 90u);
  for (const BudgetStats* b : {&s.texture_pool, &s.upload_per_frame, &s.envmap_slots, &s.elements,
                               &s.envmap_bytes, &s.render_target_bytes, &s.buffer_bytes}) {
    EXPECT_LE(b->used, b->limit) << b->name;
    EXPECT_LE(b->peak, b->limit) << b->name;
    EXPECT_GE(b->peak, b->used) << b->name;
  }
  EXPECT_GT(s.texture_pool.used, 0u);
  // Every GL object the renderer made, together: the texture pool, the map, the targets, the
  // vertices; never above the budgets' sum.
  EXPECT_EQ(s.gpu_bytes,
            s.texture_pool.used + s.envmap_bytes.used + s.render_target_bytes.used + s.buffer_bytes.used);
  EXPECT_GT(s.envmap_bytes.used, 0u);
  EXPECT_GT(s.render_target_bytes.used, 0u);
  EXPECT_GT(s.buffer_bytes.used, 0u);
  EXPECT_GE(s.gpu_bytes_peak, s.gpu_bytes);
  EXPECT_LE(s.gpu_bytes_peak, s.gpu_bytes_limit);
  EXPECT_EQ(s.envmap_slots.used, 1u) << "the one slot is in use";
  EXPECT_EQ(s.envmaps_shown, 1u);
  EXPECT_EQ(s.budget_violations, 0u);
  EXPECT_GE(s.decisions, 40u) << "an ID map every frame, a decision at least every second";
  EXPECT_GT(s.allocator_ms_max, 0.0);
  EXPECT_GT(s.frame_ms, 0.0);
  EXPECT_LE(s.quality, 0.0);
  std::vector<uint8_t> px(size_t(r->width()) * r->height() * 4);
  ASSERT_EQ(r->read_pixels(px.data(), px.size()), Error::Ok);
  double sum = 0;
  for (size_t i = 0; i < px.size(); i += 4) sum += px[i] + px[i + 1] + px[i + 2];
  EXPECT_GT(sum / double(px.size() / 4), 60.0) << "a lit room, not a black frame";
}

// A game at 10 frames a second: after each draw, the rest of its 100 ms goes to idle(), where
// the streaming goes on, apart from the frame's slice. The frame's pump has treated its map
// where the slice allowed, so the waits run only what it left: in this small room, a few.
// (No environment maps: their refresh may take a frame's whole slice, which leaves the wait
// nothing to run in.) RunCli.APacedGameLoopKeepsItsRateAndStreamsInTheWait streams more in its
// waits, through this API, closing in on a wall.
TEST_F(Api, AGameAtASetRateStreamsInItsWait) {
  std::unique_ptr<Renderer> r;
  RendererDesc d = desc();
  d.envmaps = false;
  ASSERT_EQ(Renderer::create(d, &r), Error::Ok);
  double idle_ms = 0;
  uint32_t frames_with_runs = 0;
  for (uint32_t f = 0; f < 40; ++f) {
    CameraPose pose;
    ASSERT_EQ(r->path_pose(0, float(f) / 10.0f, &pose), Error::Ok);
    ASSERT_EQ(r->set_camera(pose), Error::Ok);
    ASSERT_EQ(r->draw(), Error::Ok);
    const double before = r->stats().manager_ms;
    EXPECT_EQ(r->stats().idle_ms, 0.0) << "a new frame's wait has not begun";
    ASSERT_EQ(r->idle(std::max(0.0, 0.1 - r->stats().frame_ms / 1000.0)), Error::Ok);
    const RendererStats& s = r->stats();
    EXPECT_EQ(s.manager_ms, before) << "the wait's runs are apart from the frame's slice";
    idle_ms += s.idle_ms;
    frames_with_runs += s.idle_ms > 0 ? 1 : 0;
  }
  EXPECT_GT(idle_ms, 0.0);
  EXPECT_GT(frames_with_runs, 0u) << "no wait ran the streaming";
  EXPECT_EQ(r->stats().budget_violations, 0u);
}

// pace() is idle() and then the rest of the time asleep: it returns when the next frame is
// due, where idle() returns once nothing is under way (a room at rest, after its first
// frames).
TEST_F(Api, APacedWaitEndsWhenTheNextFrameIsDue) {
  std::unique_ptr<Renderer> r;
  RendererDesc d = desc();
  d.envmaps = false;
  ASSERT_EQ(Renderer::create(d, &r), Error::Ok);
  EXPECT_EQ(r->pace(-1.0), Error::InvalidArgument);
  EXPECT_EQ(r->pace(std::nan("")), Error::InvalidArgument);
  constexpr double kPeriod = 0.05;
  uint32_t idle_short = 0;
  for (uint32_t f = 0; f < 12; ++f) {
    CameraPose pose;
    ASSERT_EQ(r->path_pose(0, 0.0f, &pose), Error::Ok);
    ASSERT_EQ(r->set_camera(pose), Error::Ok);
    ASSERT_EQ(r->draw(), Error::Ok);
    uint64_t t0 = platform::monotonic_ns();
    ASSERT_EQ(r->idle(kPeriod), Error::Ok);
    idle_short += double(platform::monotonic_ns() - t0) / 1e9 < kPeriod ? 1 : 0;
    t0 = platform::monotonic_ns();
    ASSERT_EQ(r->pace(kPeriod), Error::Ok);
    EXPECT_GE(double(platform::monotonic_ns() - t0) / 1e9, kPeriod) << "frame " << f;
  }
  EXPECT_GT(idle_short, 0u) << "idle() never returned before its time: pace() was not told apart";
}

TEST_F(Api, PolicyAndModeSwitchBetweenFramesAndNothingAllocatesAfterCreate) {
  std::unique_ptr<Renderer> r;
  ASSERT_EQ(Renderer::create(desc(), &r), Error::Ok);
  std::vector<uint8_t> px(size_t(r->width()) * r->height() * 4);
  ASSERT_EQ(walk(*r, 30), Error::Ok);  // warm-up
  test::AllocCounter::start();
  Error status = Error::Ok;
  const TexturePolicy policies[] = {TexturePolicy::ScreenSize, TexturePolicy::VisibleLru,
                                    TexturePolicy::Perceptual};
  for (int k = 0; k < 6 && status == Error::Ok; ++k) {
    if ((status = r->set_policy(policies[k % 3])) != Error::Ok) break;
    if ((status = r->set_mode(k % 2 ? ResidencyMode::Steady : ResidencyMode::FrameRate)) != Error::Ok) break;
    if ((status = walk(*r, 20, 1.0f + float(k))) != Error::Ok) break;
    status = r->read_pixels(px.data(), px.size());
  }
  test::AllocCounter::stop();
  const uint64_t cxx = test::AllocCounter::new_count();
  ASSERT_EQ(status, Error::Ok);
  EXPECT_EQ(cxx, 0u) << "C++ allocations in 120 frames with policy and mode switches";
  EXPECT_EQ(r->policy(), TexturePolicy::Perceptual);
  EXPECT_EQ(r->mode(), ResidencyMode::Steady);
  EXPECT_EQ(r->stats().budget_violations, 0u);
  EXPECT_EQ(r->stats().frames, 150u);
}

TEST_F(Api, GoldKeepsEveryLevelAndGivesEveryGlossyObjectItsMap) {
  RendererDesc d = desc();
  d.policy = TexturePolicy::Gold;
  d.engine.texture_pool_bytes = 64 << 20;
  d.engine.envmap_slots = 4;
  std::unique_ptr<Renderer> r;
  ASSERT_EQ(Renderer::create(d, &r), Error::Ok);
  ASSERT_EQ(walk(*r, 10), Error::Ok);
  EXPECT_EQ(r->stats().envmaps_shown, 2u);
  EXPECT_EQ(r->stats().decisions, 0u);
  EXPECT_EQ(r->set_policy(TexturePolicy::Perceptual), Error::InvalidArgument);
}

// The Renderer is the runtime's public face (gpu::Runtime, issue 35): the same description
// through either gives the same frames, pixel for pixel, and the same decisions.
TEST_F(Api, TheRendererRunsTheRuntimesFrame) {
  RendererDesc d = desc();
  d.deterministic = true;  // (decisions by work done, not by the clock)
  std::unique_ptr<Renderer> r;
  ASSERT_EQ(Renderer::create(d, &r), Error::Ok);
  gpu::RuntimeDesc rd;
  rd.engine = d.engine;
  rd.pack_path = d.pack_path;
  rd.width = d.width;
  rd.height = d.height;
  rd.residency.deterministic = true;
  rd.residency.envmap.policy = gpu::EnvMapPolicy::Perceptual;
  gpu::Runtime rt;
  std::string detail;
  ASSERT_EQ(rt.open(rd, &detail), Error::Ok) << detail;
  ASSERT_EQ(rt.prime(), Error::Ok);
  std::vector<uint8_t> a(size_t(d.width) * d.height * 4), b;
  for (uint32_t f = 0; f < 8; ++f) {
    const CameraPose pose = rt.path_pose(0, float(f) / 10.0f);
    ASSERT_EQ(r->set_camera(pose), Error::Ok);
    ASSERT_EQ(r->draw(), Error::Ok);
    gpu::ResidencyFrame rf;
    ASSERT_EQ(rt.frame(&pose, {}, &rf), Error::Ok);
    ASSERT_EQ(r->read_pixels(a.data(), a.size()), Error::Ok);
    ASSERT_EQ(rt.target().read_rgba(b), Error::Ok);
    ASSERT_EQ(a.size(), b.size());
    EXPECT_TRUE(a == b) << "frame " << f;
    EXPECT_EQ(r->stats().quality, rf.quality) << "frame " << f;
  }
  EXPECT_GT(r->stats().decisions, 0u);
}

// Every default the runtime takes from elsewhere is filled in one place: the frame's size, the
// ID map's (a quarter each way by default), the guard band's scale, the engine's pool.
TEST_F(Api, TheRuntimeResolvesItsDefaultsOnce) {
  gpu::RuntimeDesc d;
  d.width = 400;
  d.height = 300;
  d.prediction.fov_scale = 1.5f;
  const gpu::RuntimeDesc r = gpu::resolve_runtime_desc(d);
  EXPECT_EQ(r.residency.frame_width, 400u);
  EXPECT_EQ(r.residency.frame_height, 300u);
  EXPECT_EQ(r.residency.id_map_width, 100u);
  EXPECT_EQ(r.residency.id_map_height, 75u);
  EXPECT_EQ(r.residency.id_map_fov_scale, 1.5f);
  d.id_map_scale = 8;
  d.residency.id_map_width = 33;  // given: kept
  const gpu::RuntimeDesc g = gpu::resolve_runtime_desc(d);
  EXPECT_EQ(g.residency.id_map_width, 33u);
  EXPECT_EQ(g.residency.id_map_height, 37u);
  // The pool: the engine's texture pool unless the residency is given one.
  gpu::RuntimeDesc p;
  p.pack_path = pack_path_;
  p.width = 64;
  p.height = 48;
  p.engine = desc().engine;
  gpu::Runtime rt;
  std::string detail;
  ASSERT_EQ(rt.open(p, &detail), Error::Ok) << detail;
  EXPECT_EQ(rt.desc().residency.pool_bytes, rt.engine().texture_pool().limit());
  EXPECT_EQ(rt.residency().options().id_map_width, 16u);
}

TEST_F(Api, TheRuntimeNamesBadInput) {
  gpu::RuntimeDesc d;
  std::string detail;
  {
    gpu::Runtime rt;
    EXPECT_EQ(rt.open(d, &detail), Error::InvalidArgument);  // no pack
    EXPECT_FALSE(detail.empty());
  }
  d.pack_path = (dir_ / "missing.pack").string();
  {
    gpu::Runtime rt;
    detail.clear();
    EXPECT_EQ(rt.open(d, &detail), Error::FileNotFound);
    EXPECT_NE(detail.find("missing.pack"), std::string::npos) << detail;
  }
  d.pack_path = pack_path_;
  d.id_map_scale = 0;
  {
    gpu::Runtime rt;
    EXPECT_EQ(rt.open(d, &detail), Error::InvalidArgument);
  }
  d.id_map_scale = 4;
  d.width = 64;
  d.height = 48;
  // The frame loop's options out of their ranges (the same as the command line's).
  for (int k = 0; k < 3; ++k) {
    gpu::RuntimeDesc bad = d;
    if (k == 0) bad.prediction.fov_scale = 3.0f;
    if (k == 1) bad.residency.coverage_history = kMaxCoverageHistory + 1;
    if (k == 2) bad.criterion = 2;
    gpu::Runtime r;
    EXPECT_EQ(r.open(bad, &detail), Error::InvalidArgument) << k;
  }
  gpu::Runtime rt;
  ASSERT_EQ(rt.open(d, &detail), Error::Ok) << detail;
  EXPECT_EQ(rt.reload_mesh(100, 0, &detail), Error::InvalidState)
      << "a controller holds the scene's textures";
}

// The mesh comparison's runtime: the scene alone, its mesh reloaded at another count; a frame
// draws it from the framing view.
TEST_F(Api, ARuntimeWithoutAControllerReloadsTheMesh) {
  gpu::RuntimeDesc d;
  d.pack_path = pack_path_;
  d.width = 64;
  d.height = 48;
  d.engine.texture_pool_bytes = 64ull << 20;
  d.controller = false;
  gpu::Runtime rt;
  std::string detail;
  ASSERT_EQ(rt.open(d, &detail), Error::Ok) << detail;
  const uint32_t full = rt.scene().elements_shown();
  ASSERT_GT(full, 8u);
  gpu::SceneStats st;
  ASSERT_EQ(rt.frame(nullptr, {}, nullptr, &st), Error::Ok);
  const uint32_t triangles = st.triangles;
  ASSERT_EQ(rt.reload_mesh(full / 4, 1, &detail), Error::Ok) << detail;
  EXPECT_LT(rt.scene().elements_shown(), full);
  ASSERT_EQ(rt.frame(nullptr, {}, nullptr, &st), Error::Ok);
  EXPECT_LT(st.triangles, triangles);
}
