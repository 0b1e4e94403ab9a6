// Real third-party textures (../shared/content/, never copied into the repository): every
// image of the Dabrovic Sponza cooks, and its perception table behaves. Skips, saying so,
// where the content is absent.
#include <gtest/gtest.h>

#include <algorithm>
#include <cctype>
#include <filesystem>

#include "triage/content/astc.h"
#include "triage/content/image_import.h"
#include "triage/content/image_metrics.h"
#include "triage/content/mip.h"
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

namespace {
// Spearman's rank correlation of two equally long series.
double spearman(const std::vector<double>& a, const std::vector<double>& b) {
  auto ranks = [](const std::vector<double>& v) {
    std::vector<size_t> idx(v.size());
    for (size_t i = 0; i < idx.size(); ++i) idx[i] = i;
    std::sort(idx.begin(), idx.end(), [&](size_t x, size_t y) { return v[x] < v[y]; });
    std::vector<double> r(v.size());
    for (size_t i = 0; i < idx.size(); ++i) r[idx[i]] = double(i);
    return r;
  };
  const std::vector<double> ra = ranks(a), rb = ranks(b);
  const double n = double(a.size());
  double d2 = 0;
  for (size_t i = 0; i < ra.size(); ++i) d2 += (ra[i] - rb[i]) * (ra[i] - rb[i]);
  return 1.0 - 6.0 * d2 / (n * (n * n - 1.0));
}
}  // namespace

// The compressed formats' tables on real photographs: the perception model's error of each
// ASTC block size rises with the block size on every image, and across images it orders the
// textures as the measured CIELAB error of the decoded blocks does (an independent metric).
TEST(RealContent, AstcErrorsOfTheTablesFollowTheMeasuredColourError) {
  std::vector<fs::path> images;
  for (const fs::path& p : sponza_images())
    if (p.extension() == ".jpg" || p.extension() == ".JPG") images.push_back(p);
  if (images.empty()) GTEST_SKIP() << "no Sponza content at " << content_dir() / "dabrovic-sponza";
  ASSERT_GE(images.size(), 10u);
  content::TextureCookOptions o;
  o.formats = content::default_texture_formats();
  std::vector<double> table_err[3], measured[3];
  for (const fs::path& p : images) {
    ImageF img;
    ASSERT_EQ(content::load_image(p.string(), img), Error::Ok) << p;
    content::CookedTexture t;
    ASSERT_EQ(content::cook_texture(p.stem().string(), img, t, o), Error::Ok) << p;
    ASSERT_EQ(t.formats.size(), 4u);
    const std::vector<uint8_t> ref = encode_srgb8(img);
    content::metrics::LabFrame ref_lab, dec_lab;
    content::metrics::to_lab(ref.data(), img.width, img.height, ref_lab);
    float last = 0.0f;
    double last_de = 0.0;
    for (uint32_t f = 1; f < 4; ++f) {
      const content::CookedFormat& cf = t.formats[f];
      const float own = cf.spatial[ApproximationTable::index(t.level_count(), 0, 0)];
      // (>=: a near-uniform map, x01_st-bump, is lossless at 4x4 in both measures)
      EXPECT_GE(own, last) << p << " " << pack::format_info(cf.format)->name;
      last = own;
      // Decode level 0 as the GPU will and measure it against the 8-bit original.
      std::vector<uint8_t> blocks, back;
      ASSERT_EQ(content::astc_encode(ref.data(), img.width, img.height, cf.format, o.effort, &blocks),
                Error::Ok);
      ASSERT_EQ(content::astc_decode(blocks.data(), blocks.size(), img.width, img.height, cf.format, &back),
                Error::Ok);
      content::metrics::to_lab(back.data(), img.width, img.height, dec_lab);
      const double de = content::metrics::compare(ref_lab, dec_lab).delta_e_mean;
      EXPECT_GE(de, last_de) << p;
      last_de = de;
      table_err[f - 1].push_back(double(own));
      measured[f - 1].push_back(de);
    }
  }
  for (int f = 1; f < 3; ++f) {  // and strictly over the set
    double a = 0, b = 0;
    for (size_t i = 0; i < images.size(); ++i) {
      a += table_err[f][i] - table_err[f - 1][i];
      b += measured[f][i] - measured[f - 1][i];
    }
    EXPECT_GT(a, 0.0);
    EXPECT_GT(b, 0.0);
  }
  for (int f = 0; f < 3; ++f) {
    const double rho = spearman(table_err[f], measured[f]);
    std::printf("ASTC format %d: Spearman rho(table error, measured dE) over %zu images = %.3f\n", f + 1,
                images.size(), rho);
    EXPECT_GT(rho, 0.6) << "format index " << f + 1;
  }
}


// The spatial term S(0, j) on real photographs (docs/perception.md, "How S orders real
// textures"): across the Sponza colour maps, the loss of dropping j = 1, 2, 3 levels as the
// table predicts it is ranked against two image metrics of the shown image (level j magnified by
// the sampler against level 0, both as the display shows them): CIELAB ΔE mean, and 1 − SSIM
// (which discounts busy content, as masking does). The table must rank the images as the
// metrics do at every j, at least as well as the plain mean luma difference |ΔY| / Ȳ less a
// small margin: a spatial term that over-discounts busy textures falls behind it, the coarser
// the level the further (what the issue measured of the previous term: 0.93 / 0.85 / 0.71).
TEST(RealContent, SpatialTermRanksLevelDropsAsTheImageMetricsDo) {
  std::vector<fs::path> images;
  for (const fs::path& p : sponza_images())
    if ((p.extension() == ".jpg" || p.extension() == ".JPG") &&
        p.stem().string().find("-bump") == std::string::npos)
      images.push_back(p);
  if (images.empty()) GTEST_SKIP() << "no Sponza content at " << content_dir() / "dabrovic-sponza";
  ASSERT_GE(images.size(), 10u);
  constexpr uint32_t kDrops = 3;
  std::vector<double> s[kDrops], plain[kDrops], de[kDrops], ssim_loss[kDrops];
  for (const fs::path& p : images) {
    ImageF img;
    ASSERT_EQ(content::load_image(p.string(), img), Error::Ok) << p;
    std::vector<ImageF> chain = build_mip_chain(img);
    for (ImageF& l : chain) {  // the stored 8-bit levels, as cook_texture keeps them
      const std::vector<uint8_t> b = encode_srgb8(l);
      l = decode_srgb8(b.data(), l.width, l.height);
    }
    ASSERT_GT(chain.size(), kDrops);
    const SpatialTable tab = compute_spatial_table(chain);
    const ImageF& l0 = chain[0];
    const std::vector<uint8_t> ref8 = encode_srgb8(l0);
    content::metrics::LabFrame ref_lab, shown_lab;
    content::metrics::to_lab(ref8.data(), l0.width, l0.height, ref_lab);
    for (uint32_t j = 1; j <= kDrops; ++j) {
      const ImageF up = magnify_like_sampler(chain[j], l0.width, l0.height);
      double d = 0, mean = 0;
      for (size_t i = 0; i < l0.texel_count(); ++i) {
        const float* a = &l0.texels[i * 4];
        const float* b = &up.texels[i * 4];
        const float ya = perception::luminance(a[0], a[1], a[2]);
        d += std::fabs(ya - perception::luminance(b[0], b[1], b[2]));
        mean += ya;
      }
      const std::vector<uint8_t> up8 = encode_srgb8(up);
      content::metrics::to_lab(up8.data(), l0.width, l0.height, shown_lab);
      const content::metrics::FrameDiff diff = content::metrics::compare(ref_lab, shown_lab);
      s[j - 1].push_back(tab.s(0, j));
      plain[j - 1].push_back(d / mean);
      de[j - 1].push_back(diff.delta_e_mean);
      ssim_loss[j - 1].push_back(1.0 - diff.ssim);
      std::printf("%-12s j=%u S=%.4f plain=%.4f dE=%.3f 1-SSIM=%.4f\n", p.stem().string().c_str(), j,
                  tab.s(0, j), d / mean, diff.delta_e_mean, 1.0 - diff.ssim);
    }
  }
  for (uint32_t j = 0; j < kDrops; ++j) {
    const double s_de = spearman(s[j], de[j]), p_de = spearman(plain[j], de[j]);
    const double s_ss = spearman(s[j], ssim_loss[j]), p_ss = spearman(plain[j], ssim_loss[j]);
    std::printf(
        "j=%u over %zu images: rho(S, dE) = %.3f, rho(plain, dE) = %.3f; rho(S, 1-SSIM) = %.3f, "
        "rho(plain, 1-SSIM) = %.3f\n",
        j + 1, images.size(), s_de, p_de, s_ss, p_ss);
    // (the previous term: 0.81 / 0.82 / 0.69 against ΔE, falling with j)
    EXPECT_GE(s_de, 0.8) << "j=" << j + 1;
    EXPECT_GE(s_ss, 0.75) << "j=" << j + 1;
    EXPECT_GT(s_ss, p_ss) << "j=" << j + 1 << ": masking should rank busy textures as SSIM does";
  }
}
