// Real third-party textures (../shared/content/, never copied into the repository): every
// image of the Dabrovic Sponza cooks, and its perception table behaves. Skips, saying so,
// where the content is absent.
#include <gtest/gtest.h>

#include <algorithm>
#include <cctype>
#include <filesystem>

#include "triage/content/astc.h"
#include "triage/content/image_import.h"
#include "triage/content/judge.h"
#include "triage/content/pack_writer.h"

namespace fs = std::filesystem;
using namespace triage;
using namespace triage::content;

namespace {
fs::path content_dir() {
  if (const char* env = std::getenv("TRIAGE_CONTENT_DIR")) return env;
  return TRIAGE_SHARED_CONTENT_DIR;
}
std::vector<fs::path> sponza_images() {
  std::vector<fs::path> out;
  const fs::path dir = content_dir() / "dabrovic-sponza";
  if (!fs::is_directory(dir)) return out;
  for (const auto& e : fs::directory_iterator(dir)) {
    std::string ext = e.path().extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(),
                   [](unsigned char c) { return char(std::tolower(c)); });
    if (ext == ".jpg" || ext == ".png") out.push_back(e.path());
  }
  std::sort(out.begin(), out.end());
  return out;
}
}  // namespace

TEST(RealContent, EverySponzaImageGetsATableThatGrowsWithJ) {
  const std::vector<fs::path> images = sponza_images();
  if (images.empty()) GTEST_SKIP() << "no Sponza content at " << content_dir() / "dabrovic-sponza";
  EXPECT_EQ(images.size(), 27u) << "19 colour maps (JPEG) and 8 normal maps (PNG)";
  for (const fs::path& p : images) {
    ImageF img;
    std::string detail;
    ASSERT_EQ(content::load_image(p.string(), img, nullptr, &detail), Error::Ok) << p << ": " << detail;
    content::CookedTexture t;
    ASSERT_EQ(content::cook_texture(p.stem().string(), img, t), Error::Ok) << p;
    const SpatialTable& tab = t.table;
    ASSERT_EQ(tab.levels, t.formats.at(0).levels.size());
    ASSERT_GE(tab.levels, 2u);
    // Grows with j: never falls by more than float noise on the plateau of the last, uniform
    // levels (5e-4), and the coarsest approximation loses clearly more than the finest.
    for (uint32_t j = 2; j < tab.levels; ++j)
      EXPECT_GE(tab.s(0, j), tab.s(0, j - 1) - 5e-4f) << p << " j=" << j;
    EXPECT_GT(tab.s(0, tab.levels - 1), 2.0f * tab.s(0, 1)) << p;
    EXPECT_GT(tab.s(0, 1), 0.0f) << p;
    for (float e : tab.elevation_mean) EXPECT_TRUE(e >= 1.0f && e <= 10.0f) << p;
  }
}

// The perception tables judged on real photographs (docs/perception.md, "Calibrated against a
// judge"): every image of the Sponza, each approximation the allocator can choose (format ×
// first level) shown where the screen samples level 1 (half size: a quarter of the judge's
// cost of level 0; `make measure` judges levels 0 to 2 of every shared image). Across images at
// equal (format, levels dropped) the tables' S_f must rank the approximations as Butteraugli
// does better than the naive measures, the mean luma difference and CIELAB ΔE (the mean of
// Spearman's ρ over the groups), and within an image order its pairs of approximations as
// Butteraugli does at least as often as either. Before the calibration S ranked them worse
// than the luma difference: ρ 0.687 against 0.745 at this level.
TEST(RealContent, TheTablesRankApproximationsAsButteraugliDoes) {
  const std::vector<fs::path> images = sponza_images();
  if (images.empty()) GTEST_SKIP() << "no Sponza content at " << content_dir() / "dabrovic-sponza";
  const metrics::Butteraugli butteraugli;
  judge::Options o;
  o.first_display = 1;
  o.display_levels = 2;
  std::vector<judge::Row> rows;
  for (const fs::path& p : images) {
    ImageF img;
    ASSERT_EQ(content::load_image(p.string(), img), Error::Ok) << p;
    judge::Prepared t;
    std::string why;
    ASSERT_EQ(judge::prepare(p.stem().string(), img, o, butteraugli, &t, &why), Error::Ok)
        << p << ": " << why;
    rows.insert(rows.end(), t.rows.begin(), t.rows.end());
  }
  const judge::Summary s = judge::summarize(rows);
  ASSERT_EQ(s.within.size(), 1u);
  ASSERT_EQ(s.groups.size(), 15u) << "RGBA8 j-d = 1..3, three ASTC block sizes j-d = 0..3";
  for (const judge::Summary::Group& g : s.groups) {
    std::printf(
        "format %u j-d=%u over %zu images: rho(S, B) = %.3f, rho(luma, B) = %.3f, rho(dE, B) = %.3f\n",
        g.format, g.drop, g.textures, g.rho_spatial, g.rho_luma, g.rho_delta_e);
    EXPECT_GT(g.rho_spatial, 0.5) << "format " << g.format << " j-d=" << g.drop;
    // A level dropped: S ranks it better than the luma difference at every format and drop.
    if (g.drop > 0) {
      EXPECT_GT(g.rho_spatial, g.rho_luma) << "format " << g.format << " j-d=" << g.drop;
    }
  }
  const judge::Summary::Within& w = s.within[0];
  std::printf(
      "mean rho: S %.3f, luma %.3f, dE %.3f; pairs ordered as Butteraugli (%zu): S %.3f, luma %.3f, dE "
      "%.3f\n",
      s.mean_rho_spatial[0], s.mean_rho_luma[0], s.mean_rho_delta_e[0], w.pairs, w.spatial, w.luma,
      w.delta_e);
  EXPECT_GT(s.mean_rho_spatial[0], s.mean_rho_luma[0]);
  EXPECT_GT(s.mean_rho_spatial[0], s.mean_rho_delta_e[0]);
  EXPECT_GE(w.spatial, w.luma);
  EXPECT_GE(w.spatial, w.delta_e);
  // The ASTC block sizes in order: S_f(d, d) never falls from 4×4 to 6×6 to 8×8 on any image.
  for (const judge::Row& a : rows)
    for (const judge::Row& b : rows)
      if (a.texture == b.texture && a.first == a.display && b.first == b.display &&
          b.format == a.format + 1 && pack::format_compressed(a.format)) {
        EXPECT_GE(b.spatial, a.spatial) << a.texture << " format " << a.format;
      }
}
