// The GPU Phong-lobe prefilter against the CPU reference (envmap::prefilter_phong): the same
// filtered map within the importance sampling's error and the format's precision, a uniform
// environment kept uniform, and a wider lobe giving a lower peak.
#include <gtest/gtest.h>

#include "support/gl_suite.h"

#include <GLES3/gl3.h>

#include <unistd.h>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "triage/engine_core.h"
#include "triage/envmap.h"
#include "triage/gpu/envmap_control.h"
#include "triage/gpu/envmap_gpu.h"
#include "triage/gpu/scene_gpu.h"
#include "triage/pack_reader.h"
#include "triage/platform/clock.h"
#include "triage/platform/egl_context.h"
#include "triage/platform/file.h"
#include "triage/platform/gl.h"

using namespace triage;

namespace {
class EnvMapGl : public test::GlSuite {
 protected:
  // Relative precision of the cube format (half floats, or 8-bit sRGB).
  static float tolerance() { return gpu::cube_format() == GL_RGBA16F ? 4e-3f : 2.5e-2f; }
};

envmap::CubeMap gpu_filter(const envmap::CubeMap& in, float n, uint32_t out_size) {
  gpu::CubePrefilter pf;
  EXPECT_EQ(pf.init(), Error::Ok);
  // The source with its mip chain, as the renderer's capture has.
  const GLuint src = gpu::create_cube(in.size, gpu::cube_level_count(in.size)),
               dst = gpu::create_cube(out_size);
  gpu::upload_cube(src, in);
  glGenerateMipmap(GL_TEXTURE_CUBE_MAP);
  EXPECT_EQ(pf.run(src, in.size, dst, out_size, n), Error::Ok);
  envmap::CubeMap out;
  EXPECT_EQ(gpu::read_cube(dst, out_size, out), Error::Ok);
  glDeleteTextures(1, &src);
  glDeleteTextures(1, &dst);
  return out;
}
}  // namespace

TEST_F(EnvMapGl, GpuPrefilterMatchesTheCpuReference) {
  // An environment resolved for the lobes (face_size_for_lobe(30) = 16): 4-texel squares.
  envmap::CubeMap env(16);
  for (uint32_t f = 0; f < 6; ++f)
    for (uint32_t y = 0; y < 16; ++y)
      for (uint32_t x = 0; x < 16; ++x)
        env.at(f, x, y) =
            glm::vec3(0.1f + 0.1f * float(f), ((x / 4 + y / 4) % 2) ? 0.9f : 0.2f, float(x) / 16.0f);
  for (float n : {3.0f, 30.0f}) {
    const envmap::CubeMap cpu = envmap::prefilter_phong(env, n, 8), gpu = gpu_filter(env, n, 8);
    float worst = 0;
    for (uint32_t f = 0; f < 6; ++f)
      for (size_t i = 0; i < cpu.faces[f].size(); ++i)
        for (int c = 0; c < 3; ++c)
          worst = std::max(worst, std::fabs(cpu.faces[f][i][c] - gpu.faces[f][i][c]) /
                                      std::max(0.05f, std::fabs(cpu.faces[f][i][c])));
    // 128 importance samples per texel against the brute-force sum over every texel: within
    // 2.5 % (1.5 % measured) at the worst texel and channel, on top of the format's precision.
    EXPECT_LT(worst, 0.025f + tolerance()) << "n = " << n;
  }
}

TEST_F(EnvMapGl, UniformEnvironmentStaysUniform) {
  const envmap::CubeMap flat(8, glm::vec3(0.25f, 0.5f, 0.75f));
  const envmap::CubeMap out = gpu_filter(flat, 12.0f, 8);
  for (const auto& face : out.faces)
    for (const glm::vec3& c : face) {
      EXPECT_NEAR(c.r, 0.25f, 0.25f * tolerance());
      EXPECT_NEAR(c.g, 0.5f, 0.5f * tolerance());
      EXPECT_NEAR(c.b, 0.75f, 0.75f * tolerance());
    }
}

TEST_F(EnvMapGl, WiderLobeSpreadsABrightSpotLower) {
  envmap::CubeMap spot(8, glm::vec3(0.05f));
  spot.at(4, 3, 3) = spot.at(4, 4, 3) = spot.at(4, 3, 4) = spot.at(4, 4, 4) = glm::vec3(1.0f);
  const envmap::CubeMap sharp = gpu_filter(spot, 80.0f, 8), wide = gpu_filter(spot, 4.0f, 8);
  const glm::vec3 towards(0, 0, 1);
  EXPECT_GT(sharp.lookup(towards).r, wide.lookup(towards).r);
  EXPECT_GT(wide.lookup(towards).r, wide.lookup(-towards).r);
  EXPECT_NEAR(envmap::mean_luminance(wide), envmap::mean_luminance(spot),
              0.05f * envmap::mean_luminance(spot));
}

namespace {
// A 4 m room whose six walls have six colours (the ceiling glows), and a grey box at its centre.
const char* kRoom = R"({
  "materials": {
    "red": {"color": [0.8, 0.1, 0.1]}, "green": {"color": [0.1, 0.8, 0.1]}, "blue": {"color": [0.1, 0.1, 0.8]},
    "yellow": {"color": [0.8, 0.8, 0.1]}, "grey": {"color": [0.5, 0.5, 0.5]},
    "glow": {"color": [1, 1, 1], "emission": [3, 3, 3]}
  },
  "objects": [
    {"name": "px", "material": "red", "polygons": [{"p": [[2,-2,-2],[2,-2,2],[2,2,2],[2,2,-2]]}]},
    {"name": "nx", "material": "green", "polygons": [{"p": [[-2,-2,2],[-2,-2,-2],[-2,2,-2],[-2,2,2]]}]},
    {"name": "py", "material": "glow", "polygons": [{"p": [[-2,2,-2],[2,2,-2],[2,2,2],[-2,2,2]]}]},
    {"name": "ny", "material": "grey", "polygons": [{"p": [[-2,-2,2],[2,-2,2],[2,-2,-2],[-2,-2,-2]]}]},
    {"name": "pz", "material": "blue", "polygons": [{"p": [[2,-2,2],[-2,-2,2],[-2,2,2],[2,2,2]]}]},
    {"name": "nz", "material": "yellow", "polygons": [{"p": [[-2,-2,-2],[2,-2,-2],[2,2,-2],[-2,2,-2]]}]},
    {"name": "centre", "material": "grey", "box": {"min": [-0.3,-0.3,-0.3], "max": [0.3,0.3,0.3]}}
  ],
  "radiosity": {"epsilon": 1e-2, "elements": 200}
})";
}  // namespace

TEST_F(EnvMapGl, CaptureSeesEachWallInItsFaceAndLeavesItsObjectOut) {
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("triage-envcap-" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "room.json") << kRoom;
  const std::string cmd = std::string(TRIAGE_BIN_DIR) + "/triage-cook " + (dir / "room.json").string() +
                          " -o " + (dir / "room.pack").string() + " > /dev/null 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  EngineCore engine;
  ASSERT_EQ(engine.init(EngineDesc{}, platform::monotonic_clock()), Error::Ok);
  platform::FileSource src;
  ASSERT_EQ(src.open((dir / "room.pack").string()), Error::Ok);
  PackReader pack;
  ASSERT_EQ(pack.open(src, engine.persistent_arena(), engine.desc()), Error::Ok);
  gpu::SceneGpu scene;
  std::string detail;
  ASSERT_EQ(scene.load(engine, pack, 0, -1, &detail), Error::Ok) << detail;
  uint32_t centre = pack::kNoIndex;
  for (uint32_t o = 0; o < pack.object_count(); ++o)
    if (std::strcmp(pack.object_name(o), "centre") == 0) centre = o;
  ASSERT_NE(centre, pack::kNoIndex);
  gpu::CubeCapture cap;
  ASSERT_EQ(cap.init(16), Error::Ok);
  envmap::CubeMap seen, blocked;
  ASSERT_EQ(cap.capture(scene, glm::vec3(0.0f), 0.05f, 20.0f, centre), Error::Ok);
  ASSERT_EQ(gpu::read_cube(cap.cube(), 16, seen), Error::Ok);
  ASSERT_EQ(cap.capture(scene, glm::vec3(0.0f), 0.05f, 20.0f, pack::kNoIndex), Error::Ok);
  ASSERT_EQ(gpu::read_cube(cap.cube(), 16, blocked), Error::Ok);
  auto dominant = [](const glm::vec3& c) { return c.r > c.g && c.r > c.b ? 'r' : c.g > c.b ? 'g' : 'b'; };
  EXPECT_EQ(dominant(seen.lookup({1, 0, 0})), 'r');
  EXPECT_EQ(dominant(seen.lookup({-1, 0, 0})), 'g');
  EXPECT_EQ(dominant(seen.lookup({0, 0, 1})), 'b');
  const glm::vec3 yellow = seen.lookup({0, 0, -1});
  EXPECT_GT(yellow.r, 3.0f * yellow.b);
  EXPECT_GT(yellow.g, 3.0f * yellow.b);
  auto lum = [](const glm::vec3& c) { return perception::luminance(c.r, c.g, c.b); };
  EXPECT_GT(lum(seen.lookup({0, 1, 0})), 2.0f * lum(seen.lookup({0, -1, 0}))) << "the glowing ceiling above";
  // With its own box drawn, the centre sees the grey box (lit reddish by the red wall), not
  // the red wall itself.
  const glm::vec3 wall = seen.lookup({1, 0, 0}), box = blocked.lookup({1, 0, 0});
  EXPECT_GT(wall.r / wall.b, 2.0f * box.r / box.b);
  std::filesystem::remove_all(dir);
}

TEST_F(EnvMapGl, SlotsArePreallocatedAndTheBudgetIsHard) {
  EngineDesc d;
  d.envmap_slots = 3;
  EngineCore engine;
  ASSERT_EQ(engine.init(d, platform::monotonic_clock()), Error::Ok);
  gpu::EnvMapSlots slots;
  ASSERT_EQ(slots.init(engine, 16), Error::Ok);
  ASSERT_EQ(slots.capacity(), 3u);
  for (uint32_t i = 0; i < 3; ++i) EXPECT_TRUE(glIsTexture(slots.cube(i)));
  uint32_t a = 99, b = 99, c = 99, extra = 99;
  ASSERT_EQ(slots.acquire(&a), Error::Ok);
  ASSERT_EQ(slots.acquire(&b), Error::Ok);
  ASSERT_EQ(slots.acquire(&c), Error::Ok);
  EXPECT_NE(a, b);
  EXPECT_NE(b, c);
  EXPECT_EQ(slots.acquire(&extra), Error::EnvmapSlotsFull);
  EXPECT_EQ(extra, 99u);
  EXPECT_EQ(engine.envmap_slots().used(), 3u);
  slots.give_back(b);
  slots.give_back(b);  // twice is harmless
  EXPECT_EQ(engine.envmap_slots().used(), 2u);
  ASSERT_EQ(slots.acquire(&extra), Error::Ok);
  EXPECT_EQ(extra, b);
  // A captured, filtered map goes into a slot's own storage.
  const envmap::CubeMap flat(8, glm::vec3(0.5f));
  const GLuint src = gpu::create_cube(8);
  gpu::upload_cube(src, flat);
  gpu::CubePrefilter pf;
  ASSERT_EQ(pf.init(), Error::Ok);
  ASSERT_EQ(pf.run(src, 8, slots.cube(a), 16, 20.0f), Error::Ok);
  envmap::CubeMap out;
  ASSERT_EQ(gpu::read_cube(slots.cube(a), 16, out), Error::Ok);
  EXPECT_NEAR(out.lookup({0, 0, 1}).g, 0.5f, 0.01f);
  glDeleteTextures(1, &src);
  slots.release();
  EXPECT_EQ(engine.envmap_slots().used(), 0u);
}

namespace {
// The spheres scene (content/scenes/spheres.json) cooked once for the tests below, loaded
// with every texture resident.
struct Spheres {
  std::filesystem::path dir;
  EngineCore engine;
  platform::FileSource src;
  PackReader pack;
  gpu::SceneGpu scene;
  platform::RenderTarget target;
  explicit Spheres(uint32_t slots) {
    dir = std::filesystem::temp_directory_path() / ("triage-spheres-" + std::to_string(getpid()));
    std::filesystem::create_directories(dir);
    const std::string cmd = std::string(TRIAGE_BIN_DIR) + "/triage-cook " + TRIAGE_SOURCE_DIR +
                            "/content/scenes/spheres.json -o " + (dir / "s.pack").string() +
                            " > /dev/null 2>&1";
    EXPECT_EQ(std::system(cmd.c_str()), 0);
    EngineDesc d;
    d.envmap_slots = slots;
    EXPECT_EQ(engine.init(d, platform::monotonic_clock()), Error::Ok);
    EXPECT_EQ(src.open((dir / "s.pack").string()), Error::Ok);
    EXPECT_EQ(pack.open(src, engine.persistent_arena(), engine.desc()), Error::Ok);
    std::string detail;
    EXPECT_EQ(scene.load(engine, pack, 0, -1, &detail), Error::Ok) << detail;
    EXPECT_EQ(target.create(160, 120), Error::Ok);
  }
  ~Spheres() { std::filesystem::remove_all(dir); }
  std::vector<uint8_t> render(bool specular) {
    CameraPose pose;
    pose.position = glm::vec3(0, 0, 1.8f);
    pose.look_at = glm::vec3(0.0f);
    target.bind();
    scene.draw(gpu::path_view_projection(pose, scene.bounds(), 160.0f / 120.0f), true, false,
               gpu::DebugView::None, pack::kNoIndex, specular);
    std::vector<uint8_t> px;
    EXPECT_EQ(target.read_rgba(px), Error::Ok);
    return px;
  }
};
}  // namespace

TEST_F(EnvMapGl, AnObjectWithoutASlotShowsTheFallbackNotGarbage) {
  Spheres w(8);
  gpu::EnvMapController env;
  gpu::EnvMapOptions o;
  o.policy = gpu::EnvMapPolicy::All;
  std::string detail;
  ASSERT_EQ(env.init(w.engine, w.pack, w.scene, o, &detail), Error::Ok) << detail;
  ASSERT_EQ(env.glossy_count(), 2u);
  ASSERT_EQ(env.prime(nullptr), Error::Ok);
  for (uint32_t k = 0; k < 2; ++k) EXPECT_TRUE(env.estimate(k).has_map);
  const std::vector<uint8_t> diffuse = w.render(false), own = w.render(true);
  // Every glossy object on the fallback (what one without a slot shows).
  for (uint32_t k = 0; k < 2; ++k) w.scene.set_object_envmap(env.estimate(k).object, 0, 0.0f);
  const std::vector<uint8_t> fallback = w.render(true);
  // Where the reflections show (the own maps change the pixel), the fallback shows a
  // reflection of the same room: far from the diffuse-only image, near the own maps'.
  double own_sum = 0, fb_sum = 0, diff_sum = 0, fb_err = 0;
  size_t n = 0;
  for (size_t i = 0; i < own.size(); i += 4) {
    int d = 0;
    for (int c = 0; c < 3; ++c) d += std::abs(int(own[i + c]) - int(diffuse[i + c]));
    if (d < 30) continue;
    ++n;
    for (int c = 0; c < 3; ++c) {
      own_sum += own[i + c];
      fb_sum += fallback[i + c];
      diff_sum += diffuse[i + c];
      fb_err += std::abs(int(fallback[i + c]) - int(own[i + c]));
    }
  }
  ASSERT_GT(n, 400u) << "the two spheres cover that many pixels";
  EXPECT_NEAR(fb_sum, own_sum, 0.2 * own_sum) << "the fallback keeps the reflections' brightness";
  EXPECT_GT(std::fabs(fb_sum - diff_sum), 0.5 * std::fabs(own_sum - diff_sum));
  EXPECT_LT(fb_err / double(3 * n), 50.0) << "mean channel error of the fallback against the own maps";
}

TEST_F(EnvMapGl, RefreshStepsAdaptToTheFrameTimeTarget) {
  Spheres w(8);
  gpu::EnvMapController env;
  gpu::EnvMapOptions o;
  o.policy = gpu::EnvMapPolicy::All;
  o.target_ms = 20.0;
  std::string detail;
  ASSERT_EQ(env.init(w.engine, w.pack, w.scene, o, &detail), Error::Ok) << detail;
  ASSERT_EQ(env.prime(nullptr), Error::Ok);
  gpu::EnvMapFrame f;
  // Frames under 80 % of the target (the worse of the last two): one more step each frame, up
  // to a whole map (14: the read-back is started in one step and consumed in the next once its
  // fence has signalled; until then the frame's steps stop).
  uint32_t last = 0, completed = 0, steps = 0;
  for (int i = 0; i < 20; ++i) {
    ASSERT_EQ(env.update(nullptr, false, 10.0, &f), Error::Ok);
    EXPECT_GE(f.allowance, last);
    EXPECT_LE(f.allowance, 14u);
    EXPECT_LE(f.steps, f.allowance);
    EXPECT_GE(f.steps + 1, f.allowance) << "the two maps always have a refresh to do (one wait at most)";
    last = f.allowance;
    completed += f.maps_completed;
    steps += f.steps;
  }
  EXPECT_EQ(last, 14u);
  EXPECT_EQ(completed, steps / 14) << "14 steps make one map";
  // Over the target: halved each frame, down to no refresh at all.
  for (int i = 0; i < 6; ++i) {
    ASSERT_EQ(env.update(nullptr, false, 35.0, &f), Error::Ok);
    EXPECT_LE(f.allowance, last / 2 + 1);
    last = f.allowance;
  }
  EXPECT_EQ(f.allowance, 0u);
  EXPECT_EQ(f.steps, 0u);
  // Between 80 % and 100 % of the target it holds.
  ASSERT_EQ(env.update(nullptr, false, 10.0, &f), Error::Ok);
  ASSERT_EQ(env.update(nullptr, false, 10.0, &f), Error::Ok);
  const uint32_t held = f.allowance;
  for (int i = 0; i < 5; ++i) {
    ASSERT_EQ(env.update(nullptr, false, 19.0, &f), Error::Ok);
    EXPECT_EQ(f.allowance, held);
  }
  // One slow frame among fast ones still counts (with --id-map-every 2 the ID pass makes every
  // other frame dearer).
  ASSERT_EQ(env.update(nullptr, false, 25.0, &f), Error::Ok);
  EXPECT_EQ(f.allowance, held / 2);
  ASSERT_EQ(env.update(nullptr, false, 5.0, &f), Error::Ok);
  EXPECT_EQ(f.allowance, held / 4) << "the 25 ms frame is still one of the last two";
  // The maps stay shown throughout (a refresh never unbinds a finished map).
  EXPECT_EQ(f.maps_shown, 2u);
}
