// Environment maps (METHOD.md §3) on the CPU: cube geometry, the normalised Phong prefilter,
// the lobe's face size, and the trends of the paper's Figure 10 in the quality terms.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "triage/content/elevation.h"
#include "triage/content/mip.h"
#include "triage/content/procedural.h"
#include "triage/envmap.h"

using namespace triage;
using namespace triage::content;
using envmap::CubeMap;

namespace {
constexpr float kPi = 3.14159265358979f;

// A checkered environment: luminance 0.5 ± contrast/2 in 8 × 8 squares per face.
CubeMap checker(uint32_t size, float contrast) {
  CubeMap m(size);
  for (uint32_t f = 0; f < 6; ++f)
    for (uint32_t y = 0; y < size; ++y)
      for (uint32_t x = 0; x < size; ++x) {
        const bool on = ((x * 4 / size) + (y * 4 / size) + f) % 2 == 0;
        m.at(f, x, y) = glm::vec3(0.5f + (on ? 0.5f : -0.5f) * contrast);
      }
  return m;
}

CubeMap coarsest(CubeMap m) {
  while (m.size > 1) m = envmap::downsample(m);
  return m;
}

// ε_E's spatial term of an environment filtered with exponent n at the lobe's face size.
float env_spatial(const CubeMap& env, float n) {
  const CubeMap filtered = envmap::prefilter_phong(env, n, envmap::face_size_for_lobe(n, 4, 16));
  return envmap::spatial_difference(filtered, coarsest(filtered));
}
}  // namespace

TEST(EnvMap, TexelSolidAnglesCoverTheSphere) {
  for (uint32_t size : {1u, 3u, 16u}) {
    double sum = 0;
    for (uint32_t f = 0; f < 6; ++f)
      for (uint32_t y = 0; y < size; ++y)
        for (uint32_t x = 0; x < size; ++x) sum += envmap::texel_solid_angle(x, y, size);
    EXPECT_NEAR(sum, 4.0 * kPi, 1e-4) << size;
  }
  // Corner texels subtend less than centre ones.
  EXPECT_LT(envmap::texel_solid_angle(0, 0, 8), envmap::texel_solid_angle(3, 3, 8));
}

TEST(EnvMap, LookupFindsTheTexelOfEachDirection) {
  CubeMap m(6);
  for (uint32_t f = 0; f < 6; ++f)
    for (uint32_t y = 0; y < 6; ++y)
      for (uint32_t x = 0; x < 6; ++x) m.at(f, x, y) = glm::vec3(float(f), float(x), float(y));
  for (uint32_t f = 0; f < 6; ++f)
    for (uint32_t y = 0; y < 6; ++y)
      for (uint32_t x = 0; x < 6; ++x) {
        const glm::vec3 d = envmap::direction(f, (float(x) + 0.5f) / 6.0f, (float(y) + 0.5f) / 6.0f);
        EXPECT_EQ(m.lookup(d), glm::vec3(float(f), float(x), float(y)));
      }
  // GL's face order: +X, -X, +Y, -Y, +Z, -Z at the face centres.
  EXPECT_NEAR(envmap::direction(0, 0.5f, 0.5f).x, 1.0f, 1e-6f);
  EXPECT_NEAR(envmap::direction(3, 0.5f, 0.5f).y, -1.0f, 1e-6f);
  EXPECT_NEAR(envmap::direction(5, 0.5f, 0.5f).z, -1.0f, 1e-6f);
}

TEST(EnvMap, NormalisedPhongLobeIntegratesToOne) {
  for (float n : {1.0f, 10.0f, 100.0f})
    EXPECT_NEAR(envmap::lobe_integral(n, {0.3f, 0.5f, -0.8f}, 64), 1.0f, 0.02f) << n;
}

TEST(EnvMap, PrefilterKeepsAUniformEnvironmentUniformAndConservesEnergy) {
  const CubeMap flat(12, glm::vec3(0.3f, 0.6f, 0.9f));
  for (float n : {2.0f, 40.0f}) {
    const CubeMap f = envmap::prefilter_phong(flat, n, 6);
    for (const auto& face : f.faces)
      for (const glm::vec3& c : face) {
        EXPECT_NEAR(c.r, 0.3f, 1e-5f);
        EXPECT_NEAR(c.b, 0.9f, 1e-5f);
      }
  }
  // One bright region: the filtered peak faces it, a wider lobe spreads it lower, and the
  // sphere's total is kept.
  CubeMap spot(12, glm::vec3(0.05f));
  for (uint32_t y = 5; y < 7; ++y)
    for (uint32_t x = 5; x < 7; ++x) spot.at(4, x, y) = glm::vec3(20.0f);
  const CubeMap sharp = envmap::prefilter_phong(spot, 60.0f, 12),
                wide = envmap::prefilter_phong(spot, 4.0f, 12);
  const glm::vec3 towards(0, 0, 1);
  EXPECT_GT(sharp.lookup(towards).r, wide.lookup(towards).r);
  EXPECT_GT(wide.lookup(towards).r, wide.lookup(-towards).r);
  EXPECT_NEAR(envmap::mean_luminance(wide), envmap::mean_luminance(spot),
              0.03f * envmap::mean_luminance(spot));
}

TEST(EnvMap, WiderLobesNeedFewerTexels) {
  uint32_t last = 0;
  for (float n : {1.0f, 4.0f, 16.0f, 64.0f, 256.0f, 1024.0f}) {
    const uint32_t s = envmap::face_size_for_lobe(n, 4, 256);
    EXPECT_GE(s, last) << n;
    EXPECT_EQ(s & (s - 1), 0u) << "a power of two";
    last = s;
  }
  EXPECT_LE(envmap::face_size_for_lobe(1.0f, 4, 256), 8u);
  EXPECT_GE(envmap::face_size_for_lobe(1000.0f, 4, 256), 64u);
  EXPECT_EQ(envmap::face_size_for_lobe(1e7f, 4, 256), 256u);  // a mirror: the largest
}

// The paper's Figure 10, diffuse side: Q_D = −α Σ (A_m/A) · L_d/TVI(L_d + L_s) · S(m, j).
TEST(EnvMap, SpatialTermAgainstTheCoarsestLevelNeedsNoMipChain) {
  // The renderer's allocation-free form equals the mip-chain form up to the box mip's lack of
  // solid-angle weights; 0 for a uniform map, larger for more contrast.
  for (float contrast : {0.2f, 0.8f}) {
    const CubeMap filtered = envmap::prefilter_phong(checker(16, contrast), 20.0f, 16);
    const float a = envmap::spatial_to_coarsest(filtered),
                b = envmap::spatial_difference(filtered, coarsest(filtered));
    EXPECT_GT(a, 0.0f);
    EXPECT_NEAR(a, b, 0.05f * b) << "contrast " << contrast;
  }
  EXPECT_NEAR(envmap::spatial_to_coarsest(CubeMap(8, glm::vec3(0.4f))), 0.0f, 1e-6f);
  EXPECT_GT(envmap::spatial_to_coarsest(envmap::prefilter_phong(checker(16, 0.8f), 20.0f, 16)),
            2.0f * envmap::spatial_to_coarsest(envmap::prefilter_phong(checker(16, 0.2f), 20.0f, 16)));
}

// The joint decision's smaller maps (issue 20): the loss of a map made at a smaller face size is
// the spatial term against its box-filtered blocks; it matches the mip chain's form, grows with
// every octave dropped, and is 0 where the detail is coarser than the blocks.
TEST(EnvMap, SpatialTermOfASmallerMapGrowsWithEachOctaveDropped) {
  const CubeMap fine = envmap::prefilter_phong(checker(16, 0.8f), 200.0f, 16);
  EXPECT_EQ(envmap::spatial_to_coarser(fine, 1), 0.0f);
  EXPECT_FLOAT_EQ(envmap::spatial_to_coarser(fine, 16), envmap::spatial_to_coarsest(fine));
  float last = 0.0f;
  CubeMap down = fine;
  for (uint32_t factor = 2; factor <= 16; factor *= 2) {
    const float d = envmap::spatial_to_coarser(fine, factor);
    EXPECT_GT(d, last) << "factor " << factor;
    down = envmap::downsample(down);
    const float b = envmap::spatial_difference(fine, down);
    EXPECT_NEAR(d, b, 0.1f * b + 1e-4f) << "factor " << factor;
    last = d;
  }
  // The checker's squares are 4 texels wide: blocks of 2 and 4 hold one square each, so
  // before the prefilter blurs them a smaller map down to a quarter loses nothing.
  const CubeMap squares = checker(16, 0.8f);
  EXPECT_NEAR(envmap::spatial_to_coarser(squares, 2), 0.0f, 1e-6f);
  EXPECT_NEAR(envmap::spatial_to_coarser(squares, 4), 0.0f, 1e-6f);
  EXPECT_GT(envmap::spatial_to_coarser(squares, 8), 0.1f);
}

TEST(EnvMap, DiffuseQualityFollowsTheFigure10Trends) {
  const perception::DisplayModel display;
  auto factor = [&](float rs, float light) {
    envmap::Shading s;
    s.rd = 1.0f - rs;
    s.rs = rs;
    s.light = light;
    s.env_mean = 0.5f;
    return envmap::diffuse_factor(display, s);
  };
  // Falls as rs rises (0 → 0.3 → 0.7), lower under low light, zero for pure specular.
  EXPECT_GT(factor(0.0f, 0.5f), factor(0.3f, 0.5f));
  EXPECT_GT(factor(0.3f, 0.5f), factor(0.7f, 0.5f));
  EXPECT_GT(factor(0.3f, 0.5f), factor(0.3f, 0.02f));
  EXPECT_EQ(factor(1.0f, 0.5f), 0.0f);
  // No texture (flat content): the spatial term, and so Q_D, is zero; a textured wood is not.
  ImageF flat(64, 64);
  for (size_t i = 0; i < flat.texels.size(); ++i) flat.texels[i] = i % 4 == 3 ? 1.0f : 0.4f;
  const SpatialTable none = compute_spatial_table(build_mip_chain(flat));
  const SpatialTable wood =
      compute_spatial_table(build_mip_chain(content::make_texture(content::TextureKind::WoodTiles, 64, 3)));
  EXPECT_NEAR(none.s(0, 3), 0.0f, 1e-6f);
  EXPECT_GT(wood.s(0, 3) * factor(0.3f, 0.5f), 0.0f);
}

// The paper's Figure 10, specular side: Q_E = −α · L_s/TVI(L_d + L_s) · spatial / Ē.
// The diffuse error's display factor taken through the texels' luminance quarters: equal to the
// mean's where the display is linear over them; where the bright quarters clip, only the
// quarters the display still shows count (the mean's factor gives a clipped surface the full
// weight of white).
TEST(EnvMap, DiffuseFactorThroughTheTexelsCountsWhatTheDisplayShows) {
  const perception::DisplayModel display;
  envmap::Shading s;
  s.light = 0.3f;
  const float flat[4] = {1, 1, 1, 1};
  const float mean_only = envmap::diffuse_factor(display, s);
  EXPECT_NEAR(envmap::diffuse_factor(display, s, flat) / mean_only, 1.0f, 0.01f);
  const float none[4] = {0, 0, 0, 0};
  EXPECT_EQ(envmap::diffuse_factor(display, s, none), mean_only) << "not recorded: the mean's";
  // Bright quarters at 1.3 and 1.7 times a mean lit to 0.9: both clip, even 10 % darker.
  s.light = 0.9f;
  const float spread[4] = {0.3f, 0.7f, 1.3f, 1.7f};
  const float clipped = envmap::diffuse_factor(display, s, spread),
              at_mean = envmap::diffuse_factor(display, s);
  EXPECT_GT(clipped, 0.0f);
  EXPECT_LT(clipped, 0.75f * at_mean) << clipped << " vs " << at_mean;
  float expect = 0.0f;  // what the two quarters the display shows give
  for (float r : {0.3f, 0.7f}) {
    const float one[4] = {r, r, r, r};
    expect += 0.25f * envmap::diffuse_factor(display, s, one);
  }
  EXPECT_NEAR(clipped, expect, 0.05f * expect);
  // A mean beyond white: the mean's factor is white's, the texels' is that of the dark quarter.
  s.light = 1.5f;
  EXPECT_LT(envmap::diffuse_factor(display, s, spread), 0.5f * envmap::diffuse_factor(display, s));
  // A specular lobe raises the adaptation (the TVI sees both lobes) but does not clip the
  // diffuse texels: its mean light is not where its highlight is.
  s.light = 0.3f;
  envmap::Shading glossy = s;
  glossy.rs = 1.0f;
  glossy.env_mean = 0.8f;  // diffuse + specular mean 1.1: the mean would clip
  const float with_lobe = envmap::diffuse_factor(display, glossy, flat);
  EXPECT_GT(with_lobe, 0.0f);
  EXPECT_LT(with_lobe, envmap::diffuse_factor(display, s, flat)) << "a brighter adaptation hides more";
}

TEST(EnvMap, EnvironmentQualityFollowsTheFigure10Trends) {
  const perception::DisplayModel display;
  // Falls when the environment's contrast falls...
  const float high = env_spatial(checker(16, 0.8f), 40.0f), mid = env_spatial(checker(16, 0.4f), 40.0f),
              low = env_spatial(checker(16, 0.1f), 40.0f);
  EXPECT_GT(high, mid);
  EXPECT_GT(mid, low);
  EXPECT_NEAR(env_spatial(CubeMap(8, glm::vec3(0.5f)), 40.0f), 0.0f, 1e-6f);
  // ...and when the lobe widens.
  const CubeMap env = checker(16, 0.8f);
  const float sharp = env_spatial(env, 200.0f), glossy = env_spatial(env, 20.0f),
              wide = env_spatial(env, 2.0f);
  EXPECT_GT(sharp, glossy);
  EXPECT_GT(glossy, wide);
  // It rises when the diffuse reflection is low, and texture masking lowers it.
  auto error = [&](float rd, float elevation) {
    envmap::Shading s;
    s.rd = rd;
    s.rs = 0.3f;
    s.light = 0.6f;
    s.env_mean = 0.5f;
    return envmap::envmap_error(display, s, high, elevation);
  };
  EXPECT_GT(error(0.1f, 1.0f), error(0.7f, 1.0f));
  EXPECT_GT(error(0.5f, 1.0f), error(0.5f, 3.0f));
  envmap::Shading matte;
  matte.rd = 1.0f;
  matte.light = 0.5f;
  EXPECT_EQ(envmap::envmap_error(display, matte, high, 1.0f), 0.0f);  // no specular lobe: no map needed
}

namespace {
// A glossy object of reflectance rd = 1 − rs under light 0.5 in an environment of mean 0.5.
envmap::Candidate candidate(float coverage, float rs, float spatial) {
  envmap::Candidate c;
  c.coverage = coverage;
  c.shading.rd = 1.0f - rs;
  c.shading.rs = rs;
  c.shading.light = 0.5f;
  c.shading.env_mean = 0.5f;
  c.spatial = spatial;
  return c;
}
}  // namespace

// Environment-map slots go, by the shared allocator, to the objects whose map would be missed
// most: coverage × ε_E (METHOD §3: maps with lower quality go first, tiny objects lose theirs).
TEST(EnvMap, SlotsGoToTheMapsThatWouldBeMissedMost) {
  const perception::DisplayModel display;
  std::vector<uint8_t> memory(1 << 16);
  LinearArena arena(memory.data(), memory.size());
  ResourceAllocator alloc;
  ASSERT_EQ(alloc.init(arena, 16), Error::Ok);
  const envmap::Candidate c[5] = {
      candidate(0.20f, 1.0f, 0.5f),    // a large chrome piece
      candidate(0.0005f, 1.0f, 0.5f),  // chrome, under 0.1 % of the screen
      candidate(0.10f, 0.3f, 0.5f),    // glossy wood
      candidate(0.10f, 0.3f, 0.02f),   // glossy wood in a flat environment
      candidate(0.30f, 0.0f, 0.5f),    // matte: no specular lobe
  };
  uint32_t choice[5];
  AllocationResult r;
  ASSERT_EQ(envmap::choose_maps(alloc, display, c, 5, 2, choice, &r), Error::Ok);
  EXPECT_EQ(choice[0], 0u);
  EXPECT_EQ(choice[2], 0u);
  EXPECT_EQ(choice[1], 1u);
  EXPECT_EQ(choice[3], 1u);
  EXPECT_EQ(choice[4], 1u);
  EXPECT_EQ(r.cost, 2u);
  ASSERT_EQ(envmap::choose_maps(alloc, display, c, 5, 3, choice, &r), Error::Ok);
  EXPECT_EQ(choice[3], 0u) << "the third slot goes to the flat-environment wood before the tiny chrome";
  EXPECT_EQ(choice[1], 1u);
  // Enough slots: every glossy object keeps its map, and the matte one asks for none.
  ASSERT_EQ(envmap::choose_maps(alloc, display, c, 5, 8, choice, &r), Error::Ok);
  for (int i = 0; i < 4; ++i) EXPECT_EQ(choice[i], 0u) << i;
  // No slot: nobody has a map. The budget never holds more maps than slots.
  ASSERT_EQ(envmap::choose_maps(alloc, display, c, 5, 0, choice, &r), Error::Ok);
  for (uint32_t x : choice) EXPECT_EQ(x, 1u);
  std::mt19937 rng(9);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  for (int trial = 0; trial < 200; ++trial) {
    envmap::Candidate many[16];
    for (auto& m : many) m = candidate(u(rng) * 0.2f, u(rng), u(rng));
    const uint32_t slots = uint32_t(trial % 9);
    uint32_t ch[16];
    ASSERT_EQ(envmap::choose_maps(alloc, display, many, 16, slots, ch, &r), Error::Ok);
    uint32_t maps = 0;
    for (uint32_t x : ch) maps += x == 0;
    EXPECT_LE(maps, slots);
  }
  EXPECT_EQ(envmap::choose_maps(alloc, display, c, 17, 2, choice, &r), Error::ContainerFull);
}

// With the frame pooled as a p-norm (the pack's p, TextureManager::error_pooling), a large
// object's clearly seen loss outweighs a tiny object's larger one that the plain sum of
// coverage × ε_E would let win; an error above the judge's range counts at the ceiling.
TEST(EnvMap, PooledSlotsWeighALargeObjectsLossAboveATinyOnesOutlier) {
  const perception::DisplayModel display;
  std::vector<uint8_t> memory(1 << 16);
  LinearArena arena(memory.data(), memory.size());
  ResourceAllocator alloc;
  ASSERT_EQ(alloc.init(arena, 4), Error::Ok);
  envmap::Candidate c[2] = {candidate(0.0f, 0.2f, 1.0f), candidate(0.0f, 0.2f, 1.0f)};
  const float unit = envmap::envmap_error(display, c[0].shading, 1.0f, 1.0f);
  ASSERT_GT(unit, 0.0f);
  c[0].spatial = 2.0f / unit;   // the table: ε_E = 2, clearly seen
  c[1].spatial = 20.0f / unit;  // a dark piece's highlight: ε_E = 20, beyond the judge's range
  c[0].coverage = 0.1f;
  c[1].coverage = 2.0f * c[0].coverage * 2.0f / 20.0f;  // twice the table's α·ε_E
  uint32_t choice[2];
  ASSERT_EQ(envmap::choose_maps(alloc, display, c, 2, 1, choice, nullptr, 1.0f), Error::Ok);
  EXPECT_EQ(choice[1], 0u) << "summed, the tiny piece's map is missed most";
  ASSERT_EQ(envmap::choose_maps(alloc, display, c, 2, 1, choice, nullptr, 3.0f), Error::Ok);
  EXPECT_EQ(choice[0], 0u) << "0.1·2³ = 0.8 against 0.02·3³ = 0.54";
  EXPECT_EQ(choice[1], 1u);
  EXPECT_EQ(envmap::choose_maps(alloc, display, c, 2, 1, choice, nullptr, 0.5f), Error::InvalidArgument);
}

// The slot cap beside the maps' code (issue 35): four maps each worth a different loss, room
// in the pool for all, two slots. The two whose absence costs most keep their maps, the cap's
// loss is the other two's, and the gap bound covers the true optimum under the cap (found by
// trying every pair).
TEST(EnvMap, TheSlotCapKeepsTheMapsWorthMostAndBoundsTheGap) {
  std::vector<uint8_t> memory(1 << 16);
  LinearArena arena(memory.data(), memory.size());
  ResourceAllocator alloc;
  ASSERT_EQ(alloc.init(arena, 4, 8), Error::Ok);
  ASSERT_EQ(alloc.begin(4), Error::Ok);
  constexpr uint32_t kStride = 8;
  const float loss[4] = {0.30f, 0.05f, 0.20f, 0.10f};  // q without the map
  const uint64_t bytes[4] = {100, 300, 200, 50};
  float q[4 * kStride] = {};
  uint64_t cost[4 * kStride] = {};
  uint8_t first[4] = {0, 0, 0, 0}, n[4] = {2, 2, 2, 2};
  for (uint32_t k = 0; k < 4; ++k) {
    q[k * kStride + 0] = 0.0f;  // the map
    cost[k * kStride + 0] = bytes[k];
    q[k * kStride + 1] = -loss[k];  // none: the fallback, free
    cost[k * kStride + 1] = 0;
    ASSERT_EQ(alloc.set_action(k, first[k], n[k], cost + k * kStride, q + k * kStride), Error::Ok);
  }
  uint32_t pick[4] = {}, scratch[4] = {};
  AllocationResult r;
  Error status = alloc.decide(1000, nullptr, pick, &r);
  ASSERT_EQ(status, Error::Ok);
  for (uint32_t k = 0; k < 4; ++k) EXPECT_EQ(pick[k], 0u) << "room for every map before the cap";
  const envmap::SlotActions maps{0, 4, kStride, q, cost, first, n};
  float scratch_q[kStride];
  double cap_loss = -1;
  ASSERT_EQ(envmap::cap_slots(alloc, 1000, maps, 2, pick, scratch, scratch_q, &r, &status, &cap_loss),
            Error::Ok);
  EXPECT_EQ(status, Error::Ok);
  EXPECT_EQ(pick[0], 0u);
  EXPECT_EQ(pick[2], 0u);
  EXPECT_EQ(pick[1], 1u);
  EXPECT_EQ(pick[3], 1u);
  EXPECT_NEAR(cap_loss, 0.05 + 0.10, 1e-6);
  EXPECT_NEAR(r.quality, -(0.05 + 0.10), 1e-6);
  double opt = -1e9;  // the best pair of maps
  for (uint32_t a = 0; a < 4; ++a)
    for (uint32_t b = a + 1; b < 4; ++b) {
      double qq = 0;
      for (uint32_t k = 0; k < 4; ++k) qq -= (k == a || k == b) ? 0.0 : double(loss[k]);
      opt = std::max(opt, qq);
    }
  EXPECT_GE(r.quality + r.gap_bound + 1e-9, opt);
  EXPECT_GE(r.gap_bound, 0.0);
  // Under the cap already: nothing changes.
  double none = -1;
  AllocationResult r2 = r;
  ASSERT_EQ(envmap::cap_slots(alloc, 1000, maps, 4, pick, scratch, scratch_q, &r2, &status, &none),
            Error::Ok);
  EXPECT_EQ(none, 0.0);
  EXPECT_EQ(r2.quality, r.quality);
}
