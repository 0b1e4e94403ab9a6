// The GPU Phong-lobe prefilter against the CPU reference (envmap::prefilter_phong): the same
// filtered map within the cube format's precision, a uniform environment kept uniform, and
// a wider lobe giving a lower peak.
#include <gtest/gtest.h>

#include <GLES3/gl3.h>

#include <cmath>

#include "envmap_gpu.h"
#include "triage/envmap.h"
#include "triage/platform/egl_context.h"
#include "triage/platform/gl.h"

using namespace triage;

namespace {
class EnvMapGl : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    gl_ = new platform::HeadlessGl();
    std::string detail;
    error_ = gl_->create(&detail);
  }
  static void TearDownTestSuite() {
    delete gl_;
    gl_ = nullptr;
  }
  void SetUp() override { ASSERT_EQ(error_, Error::Ok) << "no headless GLES 3 context"; }
  // Relative precision of the cube format (half floats, or 8-bit sRGB).
  static float tolerance() { return run::cube_format() == GL_RGBA16F ? 4e-3f : 2.5e-2f; }
  static platform::HeadlessGl* gl_;
  static Error error_;
};
platform::HeadlessGl* EnvMapGl::gl_ = nullptr;
Error EnvMapGl::error_ = Error::Ok;

envmap::CubeMap gpu_filter(const envmap::CubeMap& in, float n, uint32_t out_size) {
  run::CubePrefilter pf;
  EXPECT_EQ(pf.init(), Error::Ok);
  const GLuint src = run::create_cube(in.size), dst = run::create_cube(out_size);
  run::upload_cube(src, in);
  EXPECT_EQ(pf.run(src, in.size, dst, out_size, n), Error::Ok);
  envmap::CubeMap out;
  EXPECT_EQ(run::read_cube(dst, out_size, out), Error::Ok);
  glDeleteTextures(1, &src);
  glDeleteTextures(1, &dst);
  return out;
}
}  // namespace

TEST_F(EnvMapGl, GpuPrefilterMatchesTheCpuReference) {
  envmap::CubeMap env(8);
  for (uint32_t f = 0; f < 6; ++f)
    for (uint32_t y = 0; y < 8; ++y)
      for (uint32_t x = 0; x < 8; ++x)
        env.at(f, x, y) = glm::vec3(0.1f + 0.1f * float(f), ((x / 2 + y / 2) % 2) ? 0.9f : 0.2f, float(x) / 8.0f);
  for (float n : {3.0f, 30.0f}) {
    const envmap::CubeMap cpu = envmap::prefilter_phong(env, n, 4), gpu = gpu_filter(env, n, 4);
    float worst = 0;
    for (uint32_t f = 0; f < 6; ++f)
      for (size_t i = 0; i < cpu.faces[f].size(); ++i)
        for (int c = 0; c < 3; ++c)
          worst = std::max(worst, std::fabs(cpu.faces[f][i][c] - gpu.faces[f][i][c]) /
                                      std::max(0.05f, std::fabs(cpu.faces[f][i][c])));
    EXPECT_LT(worst, tolerance()) << "n = " << n;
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
  EXPECT_NEAR(envmap::mean_luminance(wide), envmap::mean_luminance(spot), 0.05f * envmap::mean_luminance(spot));
}
