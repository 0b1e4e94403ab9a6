// The texture manager's CPU half (METHOD.md §2, §4): treatment of an ID map, quality
// estimates, the policies' decisions, and no heap allocation in its frame loop.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <vector>

#include "support/alloc_counter.h"
#include "triage/content/pack_writer.h"
#include "triage/content/procedural.h"
#include "triage/envmap.h"
#include "triage/pack_reader.h"
#include "triage/texture_manager.h"

using namespace triage;
using namespace triage::content;

namespace {

// Three textures: busy tiles, a flat grey, and a larger busy brick.
struct Pack {
  std::vector<uint8_t> bytes;
  MemorySource src{nullptr, 0};
  std::vector<uint8_t> memory = std::vector<uint8_t>(8 << 20);
  LinearArena arena;
  PackReader reader;
  // `pooling`: the tables' p (ElevationParams::Table::pooling), which the pack records.
  explicit Pack(float pooling = ElevationParams{}.table.pooling) {
    content::PackBuilder b;
    content::CookedTexture t;
    content::TextureCookOptions o;
    o.params.table.pooling = pooling;
    EXPECT_EQ(content::cook_texture("tiles", content::make_texture(content::TextureKind::Tiles, 64, 1), t, o),
              Error::Ok);
    EXPECT_EQ(b.add_texture(std::move(t)), Error::Ok);
    ImageF flat(64, 64);
    for (size_t i = 0; i < flat.texels.size(); ++i) flat.texels[i] = i % 4 == 3 ? 1.0f : 0.4f;
    EXPECT_EQ(content::cook_texture("flat", flat, t, o), Error::Ok);
    EXPECT_EQ(b.add_texture(std::move(t)), Error::Ok);
    EXPECT_EQ(
        content::cook_texture("brick", content::make_texture(content::TextureKind::Brick, 128, 2), t, o),
        Error::Ok);
    EXPECT_EQ(b.add_texture(std::move(t)), Error::Ok);
    bytes = b.build();
    src = MemorySource(bytes.data(), bytes.size());
    arena.reset_memory(memory.data(), memory.size());
    EngineDesc desc;
    EXPECT_EQ(reader.open(src, arena, resolve_desc(desc).value), Error::Ok);
  }
};

struct IdMap {
  std::vector<uint32_t> px;
  explicit IdMap(uint32_t n) : px(size_t(n) * 4, 0) {}
  void set(uint32_t i, uint32_t object, uint32_t pair, float level, float light) {
    px[i * 4 + 0] = object + 1;
    px[i * 4 + 1] = pair == ~0u ? 0 : pair + 1;
    std::memcpy(&px[i * 4 + 2], &level, 4);
    std::memcpy(&px[i * 4 + 3], &light, 4);
  }
  uint32_t count() const { return uint32_t(px.size() / 4); }
};

// Pairs: 0 = tiles on object 0, 1 = flat on object 1, 2 = brick on object 2, 3 = tiles on object 3.
const DrawPair kPairs[] = {{0, 0}, {1, 1}, {2, 2}, {0, 3}};

// The brick close (level 0, 400 pixels), the tiles further (level 1, 100), flat unseen.
IdMap brick_close_tiles_further() {
  IdMap id(1000);
  for (uint32_t i = 0; i < 400; ++i) id.set(i, 2, 2, 0.0f, 0.5f);
  for (uint32_t i = 400; i < 500; ++i) id.set(i, 0, 0, 1.0f, 0.5f);
  return id;
}

TextureManager make_manager(Pack& p, TexturePolicy policy, uint64_t pool) {
  TextureManager m;
  TextureManagerOptions o;
  o.policy = policy;
  o.pool_bytes = pool;
  EXPECT_EQ(m.init(p.arena, p.reader, kPairs, 4, 4, o), Error::Ok);
  return m;
}

}  // namespace

TEST(TextureManager, TreatmentCountsCoveragePerLevelAndFinestVisibleLevel) {
  Pack p;
  TextureManager m = make_manager(p, TexturePolicy::Perceptual, 1 << 20);
  IdMap id(100);
  for (uint32_t i = 0; i < 30; ++i) id.set(i, 0, 0, i < 10 ? 1.4f : 2.0f, 0.5f);  // tiles: 10 at 1, 20 at 2
  for (uint32_t i = 30; i < 40; ++i) id.set(i, 3, 3, 3.7f, 0.2f);                 // tiles again, object 3
  for (uint32_t i = 40; i < 60; ++i) id.set(i, 2, 2, 0.0f, 0.5f);                 // brick at 0
  for (uint32_t i = 60; i < 70; ++i) id.set(i, 1, ~0u, 0.0f, 0.5f);  // untextured part of object 1
  ASSERT_EQ(m.treat(id.px.data(), id.count()), Error::Ok);
  EXPECT_EQ(m.frame_pixels(), 100u);
  EXPECT_EQ(m.view(0).pixels, 40u);
  EXPECT_EQ(m.view(0).finest, 1u);
  EXPECT_EQ(m.view(0).level_pixels[1], 10u);
  EXPECT_EQ(m.view(0).level_pixels[2], 20u);
  EXPECT_EQ(m.view(0).level_pixels[3], 10u);
  EXPECT_FLOAT_EQ(m.view(0).level_light[2], 0.5f);  // mean illumination per level
  EXPECT_FLOAT_EQ(m.view(0).level_light[3], 0.2f);
  EXPECT_TRUE(m.object_visible(3));
  EXPECT_EQ(m.view(1).pixels, 0u);  // not visible
  EXPECT_EQ(m.view(2).pixels, 20u);
  EXPECT_EQ(m.view(2).finest, 0u);
  EXPECT_EQ(m.object_pixels(0), 30u);
  EXPECT_EQ(m.object_pixels(1), 10u);
  EXPECT_EQ(m.object_pixels(3), 10u);
  EXPECT_NEAR(m.object_light(0), 0.5f, 1e-6f);  // over all of the object's pixels,
  EXPECT_NEAR(m.object_light(1), 0.5f, 1e-6f);  // untextured ones included
  EXPECT_NEAR(m.object_light(2), 0.5f, 1e-6f);
  // A pixel naming a pair or object the scene does not have is a caller error.
  IdMap bad(1);
  bad.set(0, 0, 9, 0.0f, 0.5f);
  EXPECT_EQ(m.treat(bad.px.data(), 1), Error::InvalidArgument);
}

TEST(TextureManager, QualityFollowsCoverageLightAndContent) {
  Pack p;
  TextureManager m = make_manager(p, TexturePolicy::Perceptual, 1 << 20);
  auto quality_of = [&](uint32_t pair, uint32_t pixels, float level, float light, uint32_t j) {
    IdMap id(1000);
    for (uint32_t i = 0; i < pixels; ++i) id.set(i, kPairs[pair].object, pair, level, light);
    EXPECT_EQ(m.treat(id.px.data(), id.count()), Error::Ok);
    m.estimate_quality();
    return m.quality(kPairs[pair].texture, j);
  };
  // Zero error at and finer than the finest visible level; coarser loses, monotonically.
  EXPECT_EQ(quality_of(0, 100, 2.0f, 0.5f, 2), 0.0f);
  EXPECT_EQ(m.quality(0, 0), 0.0f);
  EXPECT_LT(m.quality(0, 3), 0.0f);
  for (uint32_t j = 3; j < 7; ++j) EXPECT_LE(m.quality(0, j), m.quality(0, j - 1));
  // Twice the coverage, twice the loss.
  EXPECT_NEAR(quality_of(0, 200, 2.0f, 0.5f, 4), 2.0f * quality_of(0, 100, 2.0f, 0.5f, 4), 1e-6f);
  // Under low light the same approximation is less visible (TVI).
  EXPECT_GT(quality_of(0, 100, 2.0f, 0.005f, 4), quality_of(0, 100, 2.0f, 0.5f, 4));
  // A flat texture loses (almost) nothing; a busy one loses.
  EXPECT_GT(quality_of(1, 100, 0.0f, 0.5f, 4), 0.1f * quality_of(0, 100, 0.0f, 0.5f, 4));
  // A specular lobe on the object hides the diffuse texture's approximation (TVI of both
  // lobes, METHOD.md §3), the more the brighter the reflection.
  const float plain = quality_of(0, 100, 2.0f, 0.5f, 4);
  m.set_specular_light(kPairs[0].object, 0.5f);
  const float glossy = quality_of(0, 100, 2.0f, 0.5f, 4);
  m.set_specular_light(kPairs[0].object, 2.0f);
  const float shiny = quality_of(0, 100, 2.0f, 0.5f, 4);
  EXPECT_GT(glossy, plain);
  EXPECT_GT(shiny, glossy);
  m.set_specular_light(kPairs[0].object, 0.0f);
  EXPECT_EQ(quality_of(0, 100, 2.0f, 0.5f, 4), plain);
  // A texture on two objects keeps the larger error, not the sum.
  IdMap id(1000);
  for (uint32_t i = 0; i < 100; ++i) id.set(i, 0, 0, 0.0f, 0.5f);
  for (uint32_t i = 100; i < 150; ++i) id.set(i, 3, 3, 0.0f, 0.5f);
  ASSERT_EQ(m.treat(id.px.data(), id.count()), Error::Ok);
  m.estimate_quality();
  EXPECT_NEAR(m.quality(0, 4), quality_of(0, 100, 0.0f, 0.5f, 4), 1e-7f);
}

TEST(TextureManager, PixelsPoolOverTheFrameWithTheTablesExponent) {
  // q(f, j) = −Σ_m (A_m/A)·(L̄/TVI · S_f(m, j))^p with the pack's p: where one level m is
  // seen, the ratio of two approximations' losses is the ratio of their S to the power p,
  // and the loss stays linear in coverage (the frame's p-norm to the p-th is a sum over pixels).
  for (float pooling : {1.0f, 3.0f}) {
    Pack p(pooling);
    ASSERT_EQ(p.reader.spatial_pooling(), pooling);
    TextureManager m = make_manager(p, TexturePolicy::Perceptual, 1 << 20);
    EXPECT_EQ(m.error_pooling(), pooling);
    auto quality_at = [&](uint32_t pixels, uint32_t j) {
      IdMap id(1000);
      for (uint32_t i = 0; i < pixels; ++i) id.set(i, 2, 2, 1.0f, 0.5f);  // brick, level 1
      EXPECT_EQ(m.treat(id.px.data(), id.count()), Error::Ok);
      m.estimate_quality();
      return m.quality(2, j);
    };
    const float q2 = quality_at(100, 2), q4 = quality_at(100, 4);
    ASSERT_LT(q2, 0.0f);
    const float s2 = p.reader.spatial(2, 1, 2), s4 = p.reader.spatial(2, 1, 4);
    ASSERT_GT(s4, s2);
    EXPECT_NEAR(q4 / q2, std::pow(s4 / s2, pooling), 1e-3f * std::pow(s4 / s2, pooling)) << pooling;
    EXPECT_NEAR(quality_at(300, 4), 3.0f * q4, 1e-4f * std::fabs(q4)) << pooling;
    // An environment map's loss on the same scale: share · error^p, an uncalibrated error
    // above the judge's range counted at its ceiling (p > 1).
    EXPECT_FLOAT_EQ(envmap::map_quality(0.25f, 2.0f, m.error_pooling()), -0.25f * std::pow(2.0f, pooling));
    EXPECT_FLOAT_EQ(
        envmap::map_quality(0.25f, 28.0f, m.error_pooling()),
        pooling == 1.0f ? -0.25f * 28.0f : -0.25f * std::pow(perception::kUncalibratedErrorCeiling, pooling));
  }
}

// Visible-lru, the classical streaming engine, is the manager's alone (the residency controller
// streams its target like any other policy's): the visible at their sampled level, the rest as
// resident, and while the pool cannot hold that, the least recently visible to its tail.
TEST(TextureManager, VisibleLruEvictsTheLeastRecentlyVisibleToItsTail) {
  Pack p;
  const uint32_t tiles = 0, flat = 1, brick = 2;
  auto tail = [&](TextureManager& m, uint32_t t) { return approx(0, m.tail_level(t)); };
  auto bytes = [&](TextureManager& m, uint32_t t, uint32_t a) { return m.approx_bytes(t, a); };
  TextureManager probe = make_manager(p, TexturePolicy::VisibleLru, 1 << 20);
  // Room for the brick and one 64² texture at level 0 and the other at its tail, not for all
  // three at 0 (the tiles and the flat grey are the same size). The least recent is the brick,
  // the last by index: an eviction in index order would take the tiles.
  const uint64_t pool = bytes(probe, brick, approx(0, 0)) + bytes(probe, tiles, approx(0, 0)) +
                        bytes(probe, flat, tail(probe, flat));
  ASSERT_EQ(bytes(probe, tiles, approx(0, 0)), bytes(probe, flat, approx(0, 0)));
  ASSERT_LT(pool, bytes(probe, tiles, approx(0, 0)) + bytes(probe, flat, approx(0, 0)) +
                      bytes(probe, brick, approx(0, 0)));
  TextureManager m = make_manager(p, TexturePolicy::VisibleLru, pool);
  uint32_t current[3], target[3];
  for (uint32_t t = 0; t < 3; ++t) current[t] = tail(m, t);
  auto show = [&](uint32_t pair) {
    IdMap id(1000);
    for (uint32_t i = 0; i < 200; ++i) id.set(i, kPairs[pair].object, pair, 0.0f, 0.5f);
    ASSERT_EQ(m.treat(id.px.data(), id.count()), Error::Ok);
    AllocationResult r;
    const Error e = m.decide(current, target, &r);
    ASSERT_TRUE(e == Error::Ok || e == Error::BudgetExceeded) << error_name(e);
    uint64_t held = 0;
    for (uint32_t t = 0; t < 3; ++t) {
      held += bytes(m, t, target[t]);
      current[t] = target[t];  // streamed at once
    }
    EXPECT_LE(held, pool);
  };
  show(2);  // the brick, then the tiles, then the flat grey: the brick is the least recent
  EXPECT_EQ(target[brick], approx(0, 0));
  show(0);
  EXPECT_EQ(target[tiles], approx(0, 0));
  EXPECT_EQ(target[brick], approx(0, 0)) << "hidden, but room for it: kept as resident";
  show(1);
  EXPECT_EQ(target[flat], approx(0, 0));
  EXPECT_EQ(target[tiles], approx(0, 0)) << "seen more recently than the brick";
  EXPECT_EQ(target[brick], tail(m, brick)) << "the least recently visible goes to its tail";
  // Without the resident state: the visible one, nothing asked of the others.
  AllocationResult r;
  ASSERT_EQ(m.decide(nullptr, target, &r), Error::Ok);
  EXPECT_EQ(target[flat], approx(0, 0));
  EXPECT_EQ(target[tiles], TextureManager::kNotVisible);
}

TEST(TextureManager, PerceptualFitsThePoolAndDropsInvisibleLevelsFirst) {
  Pack p;
  const uint64_t all =
      p.reader.subpyramid_bytes(0, 0) + p.reader.subpyramid_bytes(1, 0) + p.reader.subpyramid_bytes(2, 0);
  // The pool holds brick at level 0 and tiles at level 1, but not everything.
  // (and flat's coarsest tail, levels of at most 8 x 8: 3..6)
  const uint64_t pool =
      p.reader.subpyramid_bytes(2, 0) + p.reader.subpyramid_bytes(0, 1) + p.reader.subpyramid_bytes(1, 3);
  ASSERT_LT(pool, all);
  TextureManager m = make_manager(p, TexturePolicy::Perceptual, pool);
  const IdMap id = brick_close_tiles_further();
  ASSERT_EQ(m.treat(id.px.data(), id.count()), Error::Ok);
  m.estimate_quality();
  uint32_t target[3];
  AllocationResult r;
  ASSERT_EQ(m.decide(nullptr, target, &r), Error::Ok);  // a first decision: no change to plan for
  EXPECT_LE(r.cost, pool);
  EXPECT_EQ(r.reserved, 0u);
  EXPECT_EQ(target[2], 0u);               // the visible levels stay
  EXPECT_EQ(target[0], 1u);               // tiles' invisible level 0 went
  EXPECT_EQ(target[1], m.tail_level(1));  // flat is invisible: down to its tail
  EXPECT_DOUBLE_EQ(r.quality, 0.0);
  // Walking up to the tiles: they want level 0, the brick gives way.
  IdMap close(1000);
  for (uint32_t i = 0; i < 700; ++i) close.set(i, 0, 0, 0.0f, 0.5f);
  for (uint32_t i = 700; i < 760; ++i) close.set(i, 2, 2, 0.0f, 0.5f);
  ASSERT_EQ(m.treat(close.px.data(), close.count()), Error::Ok);
  m.estimate_quality();
  const uint32_t before[3] = {target[0], target[1], target[2]};
  ASSERT_EQ(m.decide(before, target, &r), Error::Ok);
  EXPECT_EQ(target[0], 0u);
  EXPECT_GT(target[2], 0u);
  EXPECT_LT(r.quality, 0.0);
  // Room for the change itself: the tiles' old storage is held while the new one is made,
  // and the state and that moment fit the pool together.
  EXPECT_GE(r.reserved, m.approx_bytes(0, before[0]));
  EXPECT_LE(r.cost + r.reserved, pool);
}

TEST(TextureManager, ScreenSizeBiasesEveryTextureUniformly) {
  Pack p;
  const uint64_t pool =
      p.reader.subpyramid_bytes(2, 1) + p.reader.subpyramid_bytes(0, 2) + p.reader.subpyramid_bytes(1, 3);
  TextureManager m = make_manager(p, TexturePolicy::ScreenSize, pool);
  const IdMap id = brick_close_tiles_further();
  ASSERT_EQ(m.treat(id.px.data(), id.count()), Error::Ok);
  m.estimate_quality();
  uint32_t target[3];
  AllocationResult r;
  ASSERT_EQ(m.decide(nullptr, target, &r), Error::Ok);
  EXPECT_LE(r.cost, pool);
  EXPECT_EQ(target[2], 1u);  // wanted 0, bias 1
  EXPECT_EQ(target[0], 2u);  // wanted 1, bias 1
  EXPECT_EQ(target[1], m.tail_level(1));
}

TEST(TextureManager, NoHeapAllocationInTheFrameLoop) {
  Pack p;
  TextureManager m = make_manager(p, TexturePolicy::Perceptual, 40000);
  IdMap id(256 * 192);
  uint32_t target[3] = {0, 0, 0};
  AllocationResult r;
  test::AllocCounter::start();
  for (uint32_t f = 0; f < 200; ++f) {
    for (uint32_t i = 0; i < id.count(); ++i)
      id.set(i, (i + f) % 4, (i + f) % 4, float((i / 97 + f) % 6), 0.3f);
    ASSERT_EQ(m.treat(id.px.data(), id.count()), Error::Ok);
    m.estimate_quality();
    ASSERT_EQ(m.decide(target, target, &r), Error::Ok);
  }
  EXPECT_EQ(test::AllocCounter::stop(), 0u);
}

// The stages in small steps, as the controller runs them across frames under the allocator
// slice: the same views, object coverage, quality and decision as the whole calls, and what the
// rest of the manager reads does not change until a stage completes.
TEST(TextureManager, StagesInStepsGiveTheWholeCallsResultsAndPublishOnlyWhenComplete) {
  Pack pa, pb;
  TextureManager whole = make_manager(pa, TexturePolicy::Perceptual, 40000);
  TextureManager steps = make_manager(pb, TexturePolicy::Perceptual, 40000);
  IdMap first(64), second(400);
  for (uint32_t i = 0; i < 64; ++i) first.set(i, 1, 1, 0.0f, 0.3f);  // only the flat texture
  for (uint32_t i = 0; i < 400; ++i) {
    const uint32_t pair = i % 4;
    second.set(i, kPairs[pair].object, pair, float(i % 5) * 0.7f, 0.1f + float(i % 7) * 0.1f);
  }
  // Both have treated and estimated the first map; the second is treated whole and in steps.
  for (TextureManager* m : {&whole, &steps}) {
    ASSERT_EQ(m->treat(first.px.data(), first.count()), Error::Ok);
    m->estimate_quality();
  }
  ASSERT_EQ(whole.treat(second.px.data(), second.count()), Error::Ok);
  ASSERT_EQ(steps.treat_begin(second.px.data(), second.count()), Error::Ok);
  Error status = Error::Ok;
  uint32_t calls = 0;
  while (!steps.treat_step(7, &status)) {
    ++calls;
    // Mid-treatment, the published results are still the first map's.
    EXPECT_EQ(steps.view(0).pixels, 0u);
    EXPECT_EQ(steps.view(1).pixels, 64u);
    EXPECT_EQ(steps.object_pixels(0), 0u);
    EXPECT_EQ(steps.frame_pixels(), 64u);
  }
  EXPECT_EQ(status, Error::Ok);
  EXPECT_GE(calls, 400u / 7);
  for (uint32_t t = 0; t < 3; ++t) {
    EXPECT_EQ(steps.view(t).pixels, whole.view(t).pixels) << t;
    EXPECT_EQ(steps.view(t).finest, whole.view(t).finest) << t;
    for (uint32_t m = 0; m < TextureManager::kMaxLevels; ++m) {
      EXPECT_EQ(steps.view(t).level_pixels[m], whole.view(t).level_pixels[m]) << t << " " << m;
      EXPECT_FLOAT_EQ(steps.view(t).level_light[m], whole.view(t).level_light[m]) << t << " " << m;
    }
  }
  for (uint32_t o = 0; o < 4; ++o) EXPECT_FLOAT_EQ(steps.object_light(o), whole.object_light(o)) << o;
  // The estimate: one pair a step; the first map's quality stands until the last.
  whole.estimate_quality();
  const float before = steps.quality(0, 0, 3);
  steps.estimate_begin();
  calls = 0;
  while (!steps.estimate_step(1)) {
    ++calls;
    EXPECT_EQ(steps.quality(0, 0, 3), before) << "published only when complete";
  }
  EXPECT_EQ(calls, 3u) << "four pairs, one a step";
  for (uint32_t t = 0; t < 3; ++t)
    for (uint32_t j = 0; j < steps.level_count(t); ++j)
      EXPECT_EQ(steps.quality(t, 0, j), whole.quality(t, 0, j)) << t << " " << j;
  // The decision: one texture a step; the target is written only by the last.
  uint32_t target_whole[3], target_steps[3] = {77, 77, 77};
  AllocationResult rw, rs;
  ASSERT_EQ(whole.decide(nullptr, target_whole, &rw), Error::Ok);
  steps.decide_begin(nullptr);
  calls = 0;
  while (!steps.decide_step(1, target_steps, &rs, &status)) {
    ++calls;
    EXPECT_EQ(target_steps[0], 77u) << "no partial decision is visible";
  }
  EXPECT_EQ(status, Error::Ok);
  EXPECT_EQ(calls, 2u) << "three textures, one a step; the last step also runs the allocator";
  for (uint32_t t = 0; t < 3; ++t) EXPECT_EQ(target_steps[t], target_whole[t]) << t;
  EXPECT_DOUBLE_EQ(rs.quality, rw.quality);
  EXPECT_EQ(rs.cost, rw.cost);
}

// Issue 20's joint decision: another resource's actions (the environment maps) in the same
// pool, ranked with the textures by quality lost per byte, within the gap bound of the optimum.
TEST(TextureManager, ExtraActionsShareThePoolRankedByQualityPerByte) {
  Pack p;
  // The brick at level 0 and the tiles at level 1 visible; the pool holds exactly them (and
  // flat's tail): a map's bytes come from a texture's levels.
  const uint64_t tex =
      p.reader.subpyramid_bytes(2, 0) + p.reader.subpyramid_bytes(0, 1) + p.reader.subpyramid_bytes(1, 3);
  constexpr uint64_t kMap = 16 << 10;
  TextureManager m;
  TextureManagerOptions o;
  o.policy = TexturePolicy::Perceptual;
  o.pool_bytes = tex;
  o.extra_actions = 2;
  ASSERT_EQ(m.init(p.arena, p.reader, kPairs, 4, 4, o), Error::Ok);
  const IdMap id = brick_close_tiles_further();
  ASSERT_EQ(m.treat(id.px.data(), id.count()), Error::Ok);
  m.estimate_quality();
  uint32_t target[3];
  AllocationResult alone;
  ASSERT_EQ(m.decide(nullptr, target, &alone), Error::Ok);  // never set: 0 bytes, q = 0
  EXPECT_EQ(m.extra_choice(0), 0u);
  EXPECT_EQ(target[2], 0u);
  // The brick's level 0 against a map: what dropping it loses per byte.
  const float brick_loss = m.quality(2, 0) - m.quality(2, 1);
  const double per_byte = double(brick_loss) / double(m.approx_bytes(2, 0) - m.approx_bytes(2, 1));
  // Map 0 loses 100 times that per byte when absent; map 1 a hundredth of it.
  const uint64_t cost[2] = {kMap, 0};
  const float q0[2] = {0.0f, float(-100.0 * per_byte * double(kMap))};
  const float q1[2] = {0.0f, float(-0.01 * per_byte * double(kMap))};
  EXPECT_EQ(m.set_extra_action(0, 0, 2, cost, q0, 1), Error::Ok);
  EXPECT_EQ(m.set_extra_action(1, 0, 2, cost, q1, 1), Error::Ok);
  AllocationResult r;  // (no current state: no transient reserve, the whole pool is the budget)
  ASSERT_EQ(m.decide(nullptr, target, &r), Error::Ok);
  EXPECT_EQ(r.reserved, 0u);
  EXPECT_EQ(m.extra_choice(0), 0u) << "the map worth more per byte than the brick's level 0 is made";
  EXPECT_EQ(m.extra_choice(1), 1u) << "the map worth less per byte than any texture level is not";
  EXPECT_GT(target[2], 0u) << "the brick gave way to the map";
  uint64_t texture_bytes = 0;
  for (uint32_t t = 0; t < 3; ++t) texture_bytes += m.approx_bytes(t, target[t]);
  EXPECT_LE(texture_bytes + kMap + r.reserved, tex) << "one pool: the textures, the map and the transient";
  EXPECT_EQ(r.cost, texture_bytes + kMap);
  EXPECT_NEAR(r.quality, m.utility(target) + double(q1[1]), 1e-9);
  // The optimum by exhaustion over every texture level and both maps is within the gap bound.
  double best = -1e30;
  const uint32_t first[3] = {1, m.tail_level(1), 0};  // the finest each may hold (visible; flat unseen)
  for (uint32_t a = first[0]; a <= m.tail_level(0); ++a)
    for (uint32_t b = first[1]; b <= m.tail_level(1); ++b)
      for (uint32_t c = first[2]; c <= m.tail_level(2); ++c)
        for (uint32_t e = 0; e < 4; ++e) {
          const uint64_t bytes = m.approx_bytes(0, a) + m.approx_bytes(1, b) + m.approx_bytes(2, c) +
                                 ((e & 1) ? 0 : kMap) + ((e & 2) ? 0 : kMap);
          if (bytes > tex) continue;
          const double q = double(m.quality(0, a)) + m.quality(1, b) + m.quality(2, c) + double(q0[e & 1]) +
                           double(q1[(e >> 1) & 1]);
          best = std::max(best, q);
        }
  EXPECT_LE(r.quality, best + 1e-9);
  EXPECT_LE(best, r.quality + r.gap_bound + 1e-9);
  // A cap of one held, in a pool for every texture and one map: both maps worth more than their
  // bytes (held together without the cap, the brick at level 1), the cheaper loss gives way,
  // its bytes go back to the brick's level 0, and the optimum under the cap is within the gap
  // bound.
  const float q1b[2] = {0.0f, float(-90.0 * per_byte * double(kMap))};
  auto decide_with_cap = [&](uint32_t cap, TextureManager& mc, Pack& pk, uint32_t* tc, AllocationResult* rc) {
    TextureManagerOptions oc = o;
    oc.extra_cap = cap;
    oc.pool_bytes = tex + kMap;  // the textures and one map
    ASSERT_EQ(mc.init(pk.arena, pk.reader, kPairs, 4, 4, oc), Error::Ok);
    ASSERT_EQ(mc.treat(id.px.data(), id.count()), Error::Ok);
    mc.estimate_quality();
    EXPECT_EQ(mc.set_extra_action(0, 0, 2, cost, q0, 1), Error::Ok);
    EXPECT_EQ(mc.set_extra_action(1, 0, 2, cost, q1b, 1), Error::Ok);
    ASSERT_EQ(mc.decide(nullptr, tc, rc), Error::Ok);
  };
  Pack p2, p3;
  TextureManager uncapped, capped;
  uint32_t tu[3], tc[3];
  AllocationResult ru, rc;
  decide_with_cap(~0u, uncapped, p2, tu, &ru);
  decide_with_cap(1, capped, p3, tc, &rc);
  ASSERT_EQ(uncapped.extra_choice(0), 0u);
  ASSERT_EQ(uncapped.extra_choice(1), 0u) << "without the cap both maps are held";
  EXPECT_EQ(uncapped.extra_cap_loss(), 0.0);
  EXPECT_EQ(capped.extra_choice(0), 0u) << "the map whose absence shows most is kept";
  EXPECT_EQ(capped.extra_choice(1), 1u) << "the cap took the other";
  EXPECT_NEAR(capped.extra_cap_loss(), -double(q1b[1]), 1e-6);
  uint64_t bu = 0, bc = 0;
  for (uint32_t t = 0; t < 3; ++t) {
    bu += uncapped.approx_bytes(t, tu[t]);
    bc += capped.approx_bytes(t, tc[t]);
  }
  EXPECT_GT(tu[2], 0u);
  EXPECT_EQ(tc[2], 0u) << "the capped map's bytes went to the brick";
  EXPECT_GT(bc, bu);
  EXPECT_EQ(rc.cost, bc + kMap);
  double best_capped = -1e30;
  for (uint32_t a = first[0]; a <= capped.tail_level(0); ++a)
    for (uint32_t b = first[1]; b <= capped.tail_level(1); ++b)
      for (uint32_t c = first[2]; c <= capped.tail_level(2); ++c)
        for (uint32_t e = 1; e < 4; ++e) {  // at most one map held (e = 0: both)
          const uint64_t bytes = capped.approx_bytes(0, a) + capped.approx_bytes(1, b) +
                                 capped.approx_bytes(2, c) + ((e & 1) ? 0 : kMap) + ((e & 2) ? 0 : kMap);
          if (bytes > tex + kMap) continue;
          best_capped =
              std::max(best_capped, double(capped.quality(0, a)) + capped.quality(1, b) +
                                        capped.quality(2, c) + double(q0[e & 1]) + double(q1b[(e >> 1) & 1]));
        }
  EXPECT_LE(rc.quality, best_capped + 1e-9);
  EXPECT_LE(best_capped, rc.quality + rc.gap_bound + 1e-9);
  // The slot's Lagrangian bound is tighter than the bound against the uncapped optimum.
  std::printf("capped: Q %.4f, optimum %.4f, gap bound %.4f (against the uncapped optimum: %.4f)\n",
              rc.quality, best_capped, rc.gap_bound, ru.quality + ru.gap_bound - rc.quality);
  EXPECT_LT(rc.gap_bound, ru.quality + ru.gap_bound - rc.quality);
  // Only the last approximation allowed (first = 1): the map worth most is not made.
  EXPECT_EQ(m.set_extra_action(0, 1, 2, cost, q0, 1), Error::Ok);
  ASSERT_EQ(m.decide(nullptr, target, &r), Error::Ok);
  EXPECT_EQ(m.extra_choice(0), 1u);
  // Caller mistakes are named.
  EXPECT_EQ(m.set_extra_action(2, 0, 2, cost, q0, 0), Error::InvalidArgument);
  EXPECT_EQ(m.set_extra_action(0, 0, 0, cost, q0, 0), Error::InvalidArgument);
  EXPECT_EQ(m.set_extra_action(0, 0, 2, cost, q0, 2), Error::InvalidArgument);
  EXPECT_EQ(m.set_extra_action(0, 2, 2, cost, q0, 1), Error::InvalidArgument);
  EXPECT_EQ(m.set_extra_action(0, 1, 2, cost, q0, 0), Error::InvalidArgument) << "held below what is allowed";
}

// Issue 20 at scale: the levels of textures no map sees go least recently seen first, and
// before any texture on screen gives up quality (an LRU order among what the paper's q
// leaves at no loss, where its order was the index's).
TEST(TextureManager, HiddenTexturesAreReleasedLeastRecentlySeenFirst) {
  // The tiles and flat (64², the same bytes) each seen close in turn, then only the brick: the
  // pool holds the brick, one of the two whole and little more.
  auto walk = [](bool tiles_last, bool recency, uint32_t* target, AllocationResult* r, uint32_t* unseen) {
    Pack p;
    TextureManager m;
    TextureManagerOptions o;
    o.policy = TexturePolicy::Perceptual;
    o.hidden_recency = recency;
    auto tail_of = [&](uint32_t t) {  // the first level of at most tail_max_size a side
      uint32_t j = 0;
      while (std::max(p.reader.level(t, 0, j).width, p.reader.level(t, 0, j).height) > o.tail_max_size) ++j;
      return j;
    };
    const uint64_t tail = p.reader.subpyramid_bytes(1, tail_of(1));
    o.pool_bytes = p.reader.subpyramid_bytes(2, 0) + p.reader.subpyramid_bytes(0, 0) + 2 * tail +
                   p.reader.subpyramid_bytes(2, tail_of(2));
    const uint64_t pool = o.pool_bytes;
    ASSERT_LT(pool, p.reader.subpyramid_bytes(2, 0) + 2 * p.reader.subpyramid_bytes(0, 0));
    ASSERT_EQ(m.init(p.arena, p.reader, kPairs, 4, 4, o), Error::Ok);
    ASSERT_EQ(m.tail_level(1), tail_of(1));
    EXPECT_EQ(m.maps_unseen(0), TextureManager::kNeverSeen);
    uint32_t held[3] = {approx(0, m.tail_level(0)), approx(0, m.tail_level(1)), approx(0, m.tail_level(2))};
    const uint32_t order[2] = {tiles_last ? 1u : 0u, tiles_last ? 0u : 1u};  // pairs 0 (tiles), 1 (flat)
    for (uint32_t step = 0; step < 3; ++step) {
      IdMap id(1000);
      if (step < 2)
        for (uint32_t i = 0; i < 300; ++i) id.set(i, order[step], order[step], 0.0f, 0.5f);
      else
        for (uint32_t i = 0; i < 400; ++i) id.set(i, 2, 2, 0.0f, 0.5f);
      ASSERT_EQ(m.treat(id.px.data(), id.count()), Error::Ok);
      m.estimate_quality();
      ASSERT_EQ(m.decide(held, target, r), Error::Ok) << step;
      EXPECT_LE(r->cost + r->reserved, pool);
      std::copy(target, target + 3, held);  // loaded at once
    }
    for (uint32_t t = 0; t < 3; ++t) unseen[t] = m.maps_unseen(t);
  };
  uint32_t a[3], b[3], ua[3], ub[3];
  AllocationResult ra, rb;
  walk(/*tiles_last=*/true, true, a, &ra, ua);
  walk(/*tiles_last=*/false, true, b, &rb, ub);
  ASSERT_FALSE(::testing::Test::HasFatalFailure());
  EXPECT_EQ(ua[0], 1u);  // tiles: seen by the second map of three
  EXPECT_EQ(ua[1], 2u);  // flat: by the first
  EXPECT_EQ(ua[2], 0u);
  EXPECT_EQ(a[2], 0u) << "the brick on screen keeps its level 0";
  EXPECT_EQ(b[2], 0u);
  EXPECT_DOUBLE_EQ(ra.quality, 0.0) << "nothing on screen lost quality";
  EXPECT_EQ(a[0], 0u) << "tiles, seen last, are kept whole";
  EXPECT_GT(approx_level(a[1]), 1u) << "flat, seen longer ago, gave its levels";
  EXPECT_EQ(b[1], 0u) << "the other way round: flat kept";
  EXPECT_GT(approx_level(b[0]), 1u) << "and the tiles gave way";
  // The paper's order (no recency): the same texture gives way whichever was seen last.
  uint32_t c[3], d[3], uc[3];
  AllocationResult rc, rd;
  walk(true, false, c, &rc, uc);
  walk(false, false, d, &rd, uc);
  EXPECT_EQ(c[0], d[0]);
  EXPECT_EQ(c[1], d[1]);
}

// The levels of a visible texture finer than any map samples now are released in the same
// least-recently-sampled order as a hidden texture's (per level, not per texture): a texture
// seen close a map ago and far now keeps its fine levels before a texture hidden longer gives
// up its own. In the paper's order they are free steps and went first, and the camera that
// walks back toward it found them gone (gallery-x10, issue 20).
TEST(TextureManager, UnsampledLevelsOfAVisibleTextureGoAfterLevelsSampledLongerAgo) {
  for (const bool recency : {true, false}) {
    Pack p;
    TextureManager m;
    TextureManagerOptions o;
    o.policy = TexturePolicy::Perceptual;
    o.hidden_recency = recency;
    // The brick whole, one of the 64² textures whole, the other from level 2, with room for
    // the transient of a change to level 2.
    o.pool_bytes = p.reader.subpyramid_bytes(2, 0) + p.reader.subpyramid_bytes(0, 0) +
                   2 * p.reader.subpyramid_bytes(1, 2);
    ASSERT_LT(o.pool_bytes, p.reader.subpyramid_bytes(2, 0) + 2 * p.reader.subpyramid_bytes(0, 0));
    ASSERT_EQ(m.init(p.arena, p.reader, kPairs, 4, 4, o), Error::Ok);
    uint32_t held[3] = {approx(0, 0), approx(0, 0), approx(0, m.tail_level(2))}, target[3];
    AllocationResult r;
    IdMap flat_close(1000), tiles_close(1000), now(1000);
    for (uint32_t i = 0; i < 300; ++i) flat_close.set(i, 1, 1, 0.0f, 0.5f);
    for (uint32_t i = 0; i < 300; ++i) tiles_close.set(i, 0, 0, 0.0f, 0.5f);
    for (uint32_t i = 0; i < 400; ++i) now.set(i, 2, 2, 0.0f, 0.5f);    // the brick close,
    for (uint32_t i = 400; i < 420; ++i) now.set(i, 0, 0, 2.0f, 0.5f);  // the tiles far, flat hidden
    for (const IdMap* id : {&flat_close, &tiles_close, &now})
      ASSERT_EQ(m.treat(id->px.data(), id->count()), Error::Ok);
    EXPECT_EQ(m.maps_unseen(0, 0), 1u) << "the tiles' level 0: sampled by the second map of three";
    EXPECT_EQ(m.maps_unseen(0, 2), 0u) << "their level 2: by the last";
    EXPECT_EQ(m.maps_unseen(0), 0u);
    EXPECT_EQ(m.maps_unseen(1, 0), 2u) << "flat: by the first";
    EXPECT_EQ(m.maps_unseen(2, 0), 0u);
    m.estimate_quality();
    ASSERT_EQ(m.decide(held, target, &r), Error::Ok);
    EXPECT_LE(r.cost + r.reserved, o.pool_bytes);
    EXPECT_EQ(target[2], approx(0, 0)) << "the brick on screen whole";
    EXPECT_LE(approx_level(target[0]), 2u) << "the tiles keep what the map samples";
    if (recency) {
      EXPECT_EQ(target[0], approx(0, 0)) << "the tiles, close a map ago, keep their fine levels";
      EXPECT_GE(approx_level(target[1]), 2u) << "flat, sampled longer ago, gives its levels";
    } else {
      EXPECT_EQ(approx_level(target[0]), 2u) << "the paper: levels no map samples are free, the tiles' go";
    }
  }
}

// The coverage history keeps what the jitter's quarter-pixel offsets miss inside the latest
// map's frustum, not what has left it: a row of an object the latest ID pass did not draw counts
// nothing. Without that, gallery-x10's room left behind kept its coverage for three maps and the
// room ahead was compressed to make room for it (issue 34).
TEST(TextureManager, TheHistoryCountsNoObjectTheLatestMapDidNotDraw) {
  Pack p;
  TextureManager m;
  TextureManagerOptions o;
  o.policy = TexturePolicy::Perceptual;
  o.coverage_history = 4;
  // The brick whole and the tiles from level 1 (and room for a transient): not both whole.
  o.pool_bytes = p.reader.subpyramid_bytes(2, 0) + p.reader.subpyramid_bytes(0, 1) + (4 << 10);
  ASSERT_LT(o.pool_bytes, p.reader.subpyramid_bytes(2, 0) + p.reader.subpyramid_bytes(0, 0));
  ASSERT_EQ(m.init(p.arena, p.reader, kPairs, 4, 4, o), Error::Ok);
  IdMap tiles(1000), brick(1000);
  for (uint32_t i = 0; i < 300; ++i) tiles.set(i, 0, 0, 0.0f, 0.5f);
  for (uint32_t i = 0; i < 400; ++i) brick.set(i, 2, 2, 0.0f, 0.5f);
  for (const bool tiles_drawn : {true, false}) {
    uint8_t drawn[4] = {1, 1, 1, 1};
    drawn[0] = tiles_drawn ? 1 : 0;
    ASSERT_EQ(m.treat(tiles.px.data(), tiles.count()), Error::Ok);
    ASSERT_EQ(m.treat(brick.px.data(), brick.count(), drawn), Error::Ok);
    EXPECT_EQ(m.view(0).latest_pixels, 0u);
    EXPECT_EQ(m.view(0).pixels, tiles_drawn ? 300u : 0u)
        << (tiles_drawn ? "inside the frustum, the history keeps the tiles" : "outside it, they are gone");
    EXPECT_EQ(m.object_pixels(0), tiles_drawn ? 300u : 0u);
    EXPECT_EQ(m.view(2).pixels, 400u);
    uint32_t held[3] = {approx(0, 0), approx(0, m.tail_level(1)), approx(0, m.tail_level(2))}, target[3];
    AllocationResult r;
    m.estimate_quality();
    ASSERT_EQ(m.decide(held, target, &r), Error::Ok);
    EXPECT_LE(r.cost + r.reserved, o.pool_bytes);
    if (!tiles_drawn) {
      EXPECT_EQ(target[2], approx(0, 0)) << "the brick on screen whole";
      EXPECT_GT(approx_level(target[0]), 0u) << "the tiles, out of view, give their levels";
    } else {
      EXPECT_GT(approx_level(target[0]) + approx_level(target[2]), 0u) << "weighed as on screen: one gives";
    }
  }
}

// A texture the latest map does not see is not moved to another format: its levels would be
// read and uploaded again for nothing on screen (at scale, hundreds of such requests held the
// visible textures' reads back), to save bytes that its coarser levels in the resident format
// save by a GPU copy. The same with a coverage history that still counts it (a texture that has
// just left the view: after a cut into another room, gallery-x10's old room was changed to ASTC
// while the new room's levels waited, issue 34).
TEST(TextureManager, AHiddenTextureKeepsTheFormatItIsResidentIn) {
  content::PackBuilder b;
  content::CookedTexture t;
  content::TextureCookOptions two;
  two.formats = {pack::kFormatRgba8Srgb, pack::kFormatAstc4x4Srgb};
  ASSERT_EQ(content::cook_texture("tiles", content::make_texture(content::TextureKind::Tiles, 64, 1), t, two),
            Error::Ok);
  ASSERT_EQ(b.add_texture(std::move(t)), Error::Ok);
  ASSERT_EQ(content::cook_texture("brick", content::make_texture(content::TextureKind::Brick, 128, 2), t),
            Error::Ok);
  ASSERT_EQ(b.add_texture(std::move(t)), Error::Ok);
  const std::vector<uint8_t> bytes = b.build();
  MemorySource src(bytes.data(), bytes.size());
  std::vector<uint8_t> memory(8 << 20);
  LinearArena arena;
  arena.reset_memory(memory.data(), memory.size());
  EngineDesc desc;
  PackReader reader;
  ASSERT_EQ(reader.open(src, arena, resolve_desc(desc).value), Error::Ok);
  const DrawPair pairs[] = {{0, 0}, {1, 1}};
  for (const uint32_t history : {1u, 4u})
    for (const bool recency : {true, false}) {
      TextureManager m;
      TextureManagerOptions o;
      o.policy = TexturePolicy::Perceptual;
      o.hidden_recency = recency;
      o.coverage_history = history;
      // The brick whole and the tiles' RGBA8 levels 1.. (with room for a transient).
      o.pool_bytes = reader.subpyramid_bytes(1, 0) + reader.subpyramid_bytes(0, 0, 1) + (4 << 10);
      ASSERT_EQ(m.init(arena, reader, pairs, 2, 2, o), Error::Ok);
      uint32_t held[2] = {approx(0, m.tail_level(0)), approx(0, m.tail_level(1))}, target[2];
      AllocationResult r;
      IdMap tiles(1000), brick(1000);
      for (uint32_t i = 0; i < 300; ++i) tiles.set(i, 0, 0, 0.0f, 0.5f);
      for (uint32_t i = 0; i < 400; ++i) brick.set(i, 1, 1, 0.0f, 0.5f);
      ASSERT_EQ(m.treat(tiles.px.data(), tiles.count()), Error::Ok);
      m.estimate_quality();
      ASSERT_EQ(m.decide(held, target, &r), Error::Ok);
      ASSERT_EQ(target[0], approx(0, 0)) << "the tiles close: RGBA8, level 0";
      std::copy(target, target + 2, held);
      ASSERT_EQ(m.treat(brick.px.data(), brick.count()), Error::Ok);
      EXPECT_EQ(m.view(0).latest_pixels, 0u);
      EXPECT_EQ(m.view(0).pixels, history > 1 ? 300u : 0u) << "the history still counts the tiles";
      m.estimate_quality();
      ASSERT_EQ(m.decide(held, target, &r), Error::Ok);
      EXPECT_EQ(approx_format(target[0]), 0u) << "the tiles, out of the latest map, stay in RGBA8 (recency "
                                              << recency << ", history " << history << ")";
      if (history == 1) {
        EXPECT_EQ(target[1], approx(0, 0)) << "the brick on screen whole";
        EXPECT_GT(approx_level(target[0]), 0u) << "and the hidden tiles give their levels";
      } else {  // the history weighs the tiles as if on screen: one of the two gives a level
        EXPECT_GT(approx_level(target[0]) + approx_level(target[1]), 0u);
      }
      EXPECT_LE(r.cost + r.reserved, o.pool_bytes);
      arena.reset_memory(memory.data(), memory.size());
      ASSERT_EQ(reader.open(src, arena, resolve_desc(desc).value), Error::Ok);
    }
}
