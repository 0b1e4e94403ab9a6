// The tables' judge (content/judge.h): every approximation of a texture scored by Butteraugli
// beside the naive measures and the table's estimate, and the summary of how each ranks them.
#include <gtest/gtest.h>

#include <algorithm>
#include <set>

#include "triage/content/judge.h"
#include "triage/content/procedural.h"

using namespace triage;
using namespace triage::content;

TEST(Judge, SpearmanRanksWithTiesSharingTheirMeanRank) {
  EXPECT_NEAR(judge::spearman({1, 2, 3, 4}, {10, 20, 30, 40}), 1.0, 1e-12);
  EXPECT_NEAR(judge::spearman({1, 2, 3, 4}, {4, 3, 2, 1}), -1.0, 1e-12);
  EXPECT_NEAR(judge::spearman({1, 2, 3, 4, 5}, {1, 2, 3, 5, 4}), 0.9, 1e-12);
  // Ties: (1, 2.5, 2.5, 4) against (1, 2, 3, 4): Pearson of the ranks.
  EXPECT_NEAR(judge::spearman({1, 2, 2, 3}, {1, 2, 3, 4}), 0.9486832980505138, 1e-12);
  EXPECT_EQ(judge::spearman({1, 1, 1}, {1, 2, 3}), 0.0) << "a constant series ranks nothing";
  EXPECT_EQ(judge::spearman({1, 2}, {1, 2}), 0.0) << "fewer than 3 values";
}

TEST(Judge, EveryFormatAndFirstLevelIsScoredAtEachDisplayedLevel) {
  const metrics::Butteraugli butteraugli(2);
  judge::Options o;  // every format, displayed levels 0..2, drops up to 3
  const ImageF tex = make_spectrum_texture(64, 2.0f, 0.1f, 0.45f, 0.5f, 7);
  judge::Prepared p;
  std::string why;
  ASSERT_EQ(judge::prepare("spectrum", tex, o, butteraugli, &p, &why), Error::Ok) << why;
  // 64² has 7 levels; displayed 0, 1, 2 (64, 32, 16 texels, all >= 8).
  size_t expect = 0;
  for (uint32_t d = 0; d < 3; ++d) expect += 3 + 3 * 4;  // RGBA8 j = d+1..d+3; three ASTC j = d..d+3
  ASSERT_EQ(p.rows.size(), expect);
  std::set<std::tuple<uint32_t, uint32_t, uint32_t>> seen;
  for (const judge::Row& r : p.rows) {
    EXPECT_TRUE(seen.insert({r.format, r.display, r.first}).second) << "each approximation once";
    EXPECT_GE(r.first, r.display);
    if (r.format == pack::kFormatRgba8Srgb) {
      EXPECT_GT(r.first, r.display) << "RGBA8 at j = d is the original";
    }
    EXPECT_EQ(r.width, 64u >> r.display);
    EXPECT_GE(r.butteraugli_max, r.butteraugli);
    EXPECT_GT(r.butteraugli, 0.0);
    EXPECT_GT(r.luma_mad, 0.0);
    EXPECT_GT(r.delta_e, 0.0);
    EXPECT_GT(r.spatial, 0.0);
  }
  // Within one format and displayed level every measure grows with the levels dropped.
  for (const judge::Row& a : p.rows)
    for (const judge::Row& b : p.rows)
      if (a.format == b.format && a.display == b.display && b.first == a.first + 1) {
        EXPECT_GT(b.butteraugli, a.butteraugli) << a.format << " d=" << a.display << " j=" << a.first;
        EXPECT_GE(b.spatial, a.spatial) << a.format << " d=" << a.display << " j=" << a.first;
        EXPECT_GT(b.luma_mad, a.luma_mad);
      }
  // estimate() with the cook's parameters gives back the cooked tables' values.
  std::vector<double> cooked;
  for (const judge::Row& r : p.rows) cooked.push_back(r.spatial);
  judge::estimate(p, o.cook.params);
  for (size_t i = 0; i < p.rows.size(); ++i) EXPECT_FLOAT_EQ(float(p.rows[i].spatial), float(cooked[i])) << i;
  // A displayed level below Butteraugli's 8 × 8 is left out: 16² has displayed levels 0 and 1.
  judge::Prepared small;
  ASSERT_EQ(
      judge::prepare("small", make_spectrum_texture(16, 2.0f, 0.1f, 0.45f, 0.0f, 8), o, butteraugli, &small),
      Error::Ok);
  uint32_t top = 0;
  for (const judge::Row& r : small.rows) top = std::max(top, r.display);
  EXPECT_EQ(top, 1u);
}

TEST(Judge, TheSummaryCountsGroupsAcrossTexturesAndPairsWithinEach) {
  // Three textures, two approximations each at d = 0 (RGBA8 j = 1, ASTC 4×4 j = 0), scores
  // chosen so that S agrees with the judge across textures and within two of the three.
  auto row = [](const char* t, uint32_t f, uint32_t j, double s, double b, double mad, double de) {
    judge::Row r;
    r.texture = t;
    r.format = f;
    r.display = 0;
    r.first = j;
    r.spatial = s;
    r.butteraugli = b;
    r.luma_mad = mad;
    r.delta_e = de;
    return r;
  };
  const uint32_t rgba = pack::kFormatRgba8Srgb, astc = pack::kFormatAstc4x4Srgb;
  const std::vector<judge::Row> rows = {
      row("a", rgba, 1, 0.1, 1.0, 0.3, 3), row("a", astc, 0, 0.05, 0.5, 0.1, 1),
      row("b", rgba, 1, 0.2, 2.0, 0.2, 2), row("b", astc, 0, 0.1, 1.0, 0.3, 3),
      row("c", rgba, 1, 0.3, 2.5, 0.1, 1), row("c", astc, 0, 0.4, 2.0, 0.2, 2),
  };
  const judge::Summary s = judge::summarize(rows);
  ASSERT_EQ(s.groups.size(), 2u);
  for (const judge::Summary::Group& g : s.groups) {
    EXPECT_EQ(g.textures, 3u);
    EXPECT_NEAR(g.rho_spatial, 1.0, 1e-12);
  }
  EXPECT_NEAR(s.groups[0].rho_luma, -1.0, 1e-12) << "RGBA8's MAD runs the other way";
  ASSERT_EQ(s.within.size(), 1u);
  EXPECT_EQ(s.within[0].pairs, 3u);
  EXPECT_NEAR(s.within[0].spatial, 2.0 / 3.0, 1e-12) << "c's pair is misordered by S";
  EXPECT_NEAR(s.within[0].luma, 1.0 / 3.0, 1e-12);
  // Every approximation at once: S's order against the judge's over all six.
  ASSERT_EQ(s.pooled_rho_spatial.size(), 1u);
  EXPECT_NEAR(s.pooled_rho_spatial[0], judge::spearman({0.1, 0.05, 0.2, 0.1, 0.3, 0.4}, {1.0, 0.5, 2.0, 1.0, 2.5, 2.0}),
              1e-12);
  EXPECT_GT(s.pooled_rho_spatial[0], s.pooled_rho_luma[0]);
  // Pairs and pooled values above the judge's calibrated range are left out.
  const judge::Summary near = judge::summarize(rows, 1.5);
  EXPECT_EQ(near.within[0].pairs, 1u);
  EXPECT_NEAR(near.pooled_rho_spatial[0], judge::spearman({0.1, 0.05, 0.1}, {1.0, 0.5, 1.0}), 1e-12);
}

TEST(Judge, TableTermsAreSetByNameWithinTheirRanges) {
  ElevationParams p;
  std::string why;
  EXPECT_TRUE(judge::parse_table_param(p, "masking-slope=0.4", &why)) << why;
  EXPECT_FLOAT_EQ(p.table.masking_slope, 0.4f);
  EXPECT_TRUE(judge::parse_table_param(p, "chain-minimum=0", &why));
  EXPECT_FALSE(p.table.chain_minimum);
  EXPECT_FALSE(judge::parse_table_param(p, "chain-minimum=2", &why));
  EXPECT_FALSE(judge::parse_table_param(p, "max-masking=0.5", &why));
  EXPECT_NE(why.find("max-masking"), std::string::npos) << why;
  EXPECT_FALSE(judge::parse_table_param(p, "sharpness=1", &why));
  EXPECT_NE(why.find("unknown"), std::string::npos) << why;
  EXPECT_FALSE(judge::parse_table_param(p, "csf-exponent=", &why));
  EXPECT_FALSE(judge::parse_table_param(p, "csf-exponent=x", &why));
}
