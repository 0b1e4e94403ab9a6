// Perception: TVI, CSF, masking, display model, CIELAB, elevation maps, spatial tables.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

#include "triage/color.h"
#include "triage/content/butteraugli.h"
#include "triage/content/elevation.h"
#include "triage/content/image.h"
#include "triage/content/mip.h"
#include "triage/content/procedural.h"
#include "triage/perception.h"

using namespace triage;
using namespace triage::content;
using namespace triage::perception;

TEST(Tvi, ContinuousAtEveryJoin) {
  const float eps = 1e-4f;
  for (float join : {-2.6f, 1.9f})
    EXPECT_NEAR(tvi_cones_log10(join - eps), tvi_cones_log10(join + eps), 0.02f) << join;
  for (float join : {-3.94f, -1.44f})
    EXPECT_NEAR(tvi_rods_log10(join - eps), tvi_rods_log10(join + eps), 0.02f) << join;
  // The combined envelope is continuous too, everywhere on a fine sweep.
  for (float x = -6.0f; x < 6.0f; x += 0.001f) ASSERT_NEAR(tvi_log10(x), tvi_log10(x + 0.001f), 0.02f) << x;
}

TEST(Tvi, MonotoneAndKnownValues) {
  for (float x = -6.0f; x < 6.0f; x += 0.01f) {
    ASSERT_LE(tvi_cones_log10(x), tvi_cones_log10(x + 0.01f) + 1e-6f) << x;
    ASSERT_LE(tvi_rods_log10(x), tvi_rods_log10(x + 0.01f) + 1e-6f) << x;
    ASSERT_LE(tvi_log10(x), tvi_log10(x + 0.01f) + 1e-6f) << x;
  }
  EXPECT_FLOAT_EQ(tvi_cones_log10(-3.0f), -0.72f) << "cones at L_a = 1e-3 cd/m²";
  EXPECT_NEAR(tvi_cones_log10(2.5f), 2.5f - 1.255f, 1e-6f) << "Weber region above 10^1.9";
  EXPECT_NEAR(tvi_cones_log10(3.0f), 3.0f - 1.255f, 1e-6f);
  EXPECT_FLOAT_EQ(tvi_rods_log10(-5.0f), -2.86f);
  // Photopic: the cones are the envelope; scotopic: the rods.
  EXPECT_FLOAT_EQ(tvi_log10(2.0f), tvi_cones_log10(2.0f));
  EXPECT_FLOAT_EQ(tvi_log10(-4.0f), tvi_rods_log10(-4.0f));
  EXPECT_NEAR(tvi(100.0f), std::pow(10.0f, 2.0f - 1.255f), 1e-3f);
}

TEST(Csf, PeakNormalisedAndBandPass) {
  float f_peak = 0;
  const float peak = csf_peak(50.0f, &f_peak);
  EXPECT_GT(f_peak, 1.0f);
  EXPECT_LT(f_peak, 8.0f) << "human peak sensitivity lies at a few cycles per degree";
  EXPECT_GT(peak, 100.0f);
  EXPECT_LT(csf_barten(0.2f, 50.0f), peak * 0.7f) << "low-frequency fall-off";
  EXPECT_LT(csf_barten(30.0f, 50.0f), peak * 0.1f) << "high-frequency fall-off";
  EXPECT_GT(csf_peak(100.0f), csf_peak(1.0f)) << "sensitivity rises with luminance";
  for (float f = 0.1f; f < 60.0f; f *= 1.1f) EXPECT_LE(csf_barten(f, 50.0f), peak * 1.0001f);
}

TEST(Masking, DalyFunction) {
  EXPECT_NEAR(daly_masking(0.0f), 1.0f, 1e-6f);
  EXPECT_NEAR(daly_masking(0.1f), 1.0f, 1e-3f) << "sub-threshold maskers do not mask";
  // Above threshold it grows with the learning slope 0.7.
  EXPECT_NEAR(std::log(daly_masking(1000.0f) / daly_masking(100.0f)) / std::log(10.0f), 0.7f, 0.01f);
  for (float c = 0.01f; c < 1e4f; c *= 1.5f) EXPECT_LE(daly_masking(c), daly_masking(c * 1.5f));
}

TEST(Display, LuminanceIsWhatTheDisplayShows) {
  DisplayModel d;  // sRGB, 100 cd/m², 8 bits
  EXPECT_FLOAT_EQ(d.luminance_of_linear(1.0f), 100.0f);
  EXPECT_FLOAT_EQ(d.luminance_of_linear(2.0f), 100.0f) << "clamped to the display's white";
  EXPECT_FLOAT_EQ(d.luminance_of_linear(-1.0f), 0.0f);
  // Quantisation: two linear values within one 8-bit code (128: linear 0.2140 .. 0.2177)
  // show the same luminance, that of the code.
  const float code128 = 100.0f * srgb_to_linear(128.0f / 255.0f);
  EXPECT_FLOAT_EQ(d.luminance_of_linear(0.2150f), code128);
  EXPECT_FLOAT_EQ(d.luminance_of_linear(0.2170f), code128);
  EXPECT_LT(d.luminance_of_linear(0.2100f), code128);
  DisplayModel g;
  g.transfer = Transfer::Gamma22;
  EXPECT_NEAR(g.luminance_of_display_value(0.5f), 100.0f * std::pow(0.5f, 2.2f), 1e-3f);
}

TEST(Lab, PublishedValues) {
  auto near = [](Lab got, float l, float a, float b) {
    EXPECT_NEAR(got.l, l, 0.05f);
    EXPECT_NEAR(got.a, a, 0.05f);
    EXPECT_NEAR(got.b, b, 0.05f);
  };
  near(lab_from_linear_srgb(1, 1, 1), 100.0f, 0.0f, 0.0f);
  near(lab_from_linear_srgb(1, 0, 0), 53.24f, 80.09f, 67.20f);
  near(lab_from_linear_srgb(0, 1, 0), 87.73f, -86.18f, 83.18f);
  near(lab_from_linear_srgb(0, 0, 1), 32.30f, 79.19f, -107.86f);
  EXPECT_NEAR(delta_e(lab_from_linear_srgb(1, 1, 1), lab_from_linear_srgb(0, 0, 0)), 100.0f, 0.01f);
  EXPECT_NEAR(luminance(1, 1, 1), 1.0f, 1e-6f);
}

TEST(Viewing, PixelsPerDegree) {
  ViewingConditions v;
  EXPECT_FLOAT_EQ(v.pixels_per_degree(), 40.0f) << "the documented default";
  v.display_width_px = 640;
  v.display_width_deg = 32;
  EXPECT_FLOAT_EQ(v.pixels_per_degree(), 20.0f);
}

namespace {
GreyImage make_grey(uint32_t n, float (*f)(uint32_t, uint32_t, uint32_t)) {
  GreyImage g(n, n);
  for (uint32_t y = 0; y < n; ++y)
    for (uint32_t x = 0; x < n; ++x) g.at(x, y) = f(x, y, n);
  return g;
}
float mean_of(const GreyImage& g) {
  double s = 0;
  for (float v : g.v) s += v;
  return float(s / double(g.v.size()));
}
}  // namespace

TEST(Elevation, FlatIsUnmaskedAndBusyIsMasked) {
  const GreyImage flat = make_grey(128, [](uint32_t, uint32_t, uint32_t) { return 0.4f; });
  const GreyImage gradient =
      make_grey(128, [](uint32_t x, uint32_t, uint32_t n) { return 0.1f + 0.8f * float(x) / float(n); });
  const GreyImage checker =
      make_grey(128, [](uint32_t x, uint32_t y, uint32_t) { return ((x + y) & 1) ? 0.7f : 0.2f; });
  std::mt19937 rng(4);
  std::uniform_real_distribution<float> u(0.2f, 0.6f);
  GreyImage noise(128, 128);
  for (float& v : noise.v) v = u(rng);
  const float e_flat = mean_of(elevation_map(flat)), e_grad = mean_of(elevation_map(gradient));
  const float e_check = mean_of(elevation_map(checker)), e_noise = mean_of(elevation_map(noise));
  EXPECT_LE(e_flat, 1.05f);
  EXPECT_GE(e_flat, 1.0f);
  EXPECT_LT(e_grad, 1.5f) << "a smooth gradient hardly masks";
  EXPECT_GT(e_noise, 3.0f * e_grad);
  EXPECT_GT(e_check, 3.0f * e_grad);
  for (const GreyImage* g : std::initializer_list<const GreyImage*>{&flat, &gradient, &checker, &noise})
    for (float v : elevation_map(*g).v) ASSERT_TRUE(v >= 1.0f && v <= 10.0f);
}

TEST(Elevation, ContrastNotLevelDrivesIt) {
  std::mt19937 rng(8);
  std::uniform_real_distribution<float> u(0.05f, 0.25f);
  GreyImage img(96, 96);
  for (uint32_t y = 0; y < 96; ++y)
    for (uint32_t x = 0; x < 96; ++x) img.at(x, y) = u(rng) * (0.5f + 0.5f * std::sin(float(x) * 0.2f));
  GreyImage brighter = img;
  for (float& v : brighter.v) v *= 2.0f;
  const float a = mean_of(elevation_map(img)), b = mean_of(elevation_map(brighter));
  EXPECT_LT(std::fabs(b - a) / a, 0.05f) << a << " vs " << b;
}

namespace {
std::vector<ImageF> stored_chain(const ImageF& img) {
  std::vector<ImageF> out;
  for (const ImageF& l : build_mip_chain(img)) {
    const std::vector<uint8_t> enc = encode_srgb8(l);
    out.push_back(decode_srgb8(enc.data(), l.width, l.height));
  }
  return out;
}
}  // namespace

TEST(SpatialTable, IndexCoversTheTriangleOnce) {
  for (uint32_t levels : {1u, 2u, 5u, 11u}) {
    std::vector<int> seen(SpatialTable::pair_count(levels), 0);
    for (uint32_t m = 0; m < levels; ++m)
      for (uint32_t j = m + 1; j < levels; ++j) ++seen[SpatialTable::index(levels, m, j)];
    for (int s : seen) EXPECT_EQ(s, 1);
  }
}

TEST(SpatialTable, FlatTextureHasNoSpatialError) {
  ImageF img(64, 64);
  for (size_t i = 0; i < img.texel_count(); ++i) {
    img.texels[i * 4 + 0] = 0.3f;
    img.texels[i * 4 + 1] = 0.5f;
    img.texels[i * 4 + 2] = 0.2f;
    img.texels[i * 4 + 3] = 1.0f;
  }
  const SpatialTable t = compute_spatial_table(stored_chain(img));
  ASSERT_EQ(t.levels, 7u);
  for (float s : t.spatial) EXPECT_NEAR(s, 0.0f, 1e-6f);
  for (float e : t.elevation_mean) EXPECT_NEAR(e, 1.0f, 1e-6f);
}

// Built-in textures at 256² (the relations hold at 512² and 1024² too; this keeps the test
// quick on two cores). One table per kind, shared by the tests below.
class BuiltinTables : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    for (content::TextureKind k : content::kAllTextureKinds)
      tables_.push_back(compute_spatial_table(stored_chain(content::make_texture(k, 256, 1))));
  }
  static const SpatialTable& table(content::TextureKind k) { return tables_[size_t(k)]; }
  static std::vector<SpatialTable> tables_;
};
std::vector<SpatialTable> BuiltinTables::tables_;

TEST_F(BuiltinTables, NonDecreasingInJ) {
  // Tolerance: 5e-4, i.e. 0.05 % contrast per unit elevation — float noise on plateaus where
  // the coarsest levels are already uniform, far below a just-noticeable difference.
  for (content::TextureKind k : content::kAllTextureKinds) {
    const SpatialTable& t = table(k);
    for (uint32_t m = 0; m < t.levels; ++m)
      for (uint32_t j = m + 2; j < t.levels; ++j)
        EXPECT_GE(t.s(m, j), t.s(m, j - 1) - 5e-4f)
            << content::texture_kind_name(k) << " m=" << m << " j=" << j;
  }
}

TEST_F(BuiltinTables, PaperFigure6OrderAndFigure7Elevation) {
  using K = content::TextureKind;
  EXPECT_GT(table(K::Tiles).s(0, 3), table(K::Marble).s(0, 3));
  EXPECT_GT(table(K::Marble).s(0, 3), table(K::PlainWood).s(0, 3));
  for (K k : content::kAllTextureKinds) {
    if (k == K::PlainWood) continue;
    EXPECT_LT(table(K::PlainWood).elevation_mean[0], table(k).elevation_mean[0])
        << "plain wood has the lowest mean elevation; " << content::texture_kind_name(k) << " is lower";
  }
}

TEST_F(BuiltinTables, CoarsestApproximationLosesMost) {
  for (content::TextureKind k : content::kAllTextureKinds) {
    const SpatialTable& t = table(k);
    EXPECT_GT(t.s(0, t.levels - 1), t.s(0, 1)) << content::texture_kind_name(k);
    EXPECT_GT(t.s(0, 1), 0.0f) << content::texture_kind_name(k);
  }
}

// Textures with known spectra: gratings of a chosen period (texels) and contrast about a mean,
// periodic over the texture so that REPEAT sampling sees no seam.
namespace {
struct Grating {
  float period_x = 0, period_y = 0;  // texels; 0 = constant along that axis
  float contrast = 0;
};
ImageF grating_texture(uint32_t n, float mean, std::initializer_list<Grating> gratings) {
  ImageF img(n, n);
  const float two_pi = 6.28318531f;
  for (uint32_t y = 0; y < n; ++y)
    for (uint32_t x = 0; x < n; ++x) {
      float v = 1.0f;
      for (const Grating& g : gratings) {
        const float ax = g.period_x > 0 ? two_pi * (float(x) + 0.5f) / g.period_x : 0.0f;
        const float ay = g.period_y > 0 ? two_pi * (float(y) + 0.5f) / g.period_y : 0.0f;
        v += g.contrast * std::sin(ax + ay);
      }
      float* t = &img.texels[(size_t(y) * n + x) * 4];
      t[0] = t[1] = t[2] = mean * v;
      t[3] = 1.0f;
    }
  return img;
}
// S_f(0, 0) of showing `shown` where `reference` is sampled (an approximation table's diagonal:
// the error is exactly the difference of the two level-0 images). Float chains, not 8-bit: the
// quantisation's own small mean shifts would be unmasked error beside the one under test.
float error_of(const ImageF& reference, const ImageF& shown, ElevationParams p = {}) {
  const std::vector<ImageF> ref = build_mip_chain(reference), app = build_mip_chain(shown);
  std::vector<ApproximationTable> t;
  compute_spatial_table(ref, p, nullptr, {&app}, &t);
  return t.at(0).s(0, 0);
}
// The same with E = 1 everywhere (no bands analysed) and the texels pooled by their mean: the
// plain difference |ΔY| / Ȳ.
float plain_error_of(const ImageF& reference, const ImageF& shown) {
  ElevationParams none;
  none.max_bands = 0;
  none.table.pooling = 1.0f;
  return error_of(reference, shown, none);
}
// The judge's view of the same two images as the display shows them: Butteraugli's 3-norm.
double judged(const ImageF& reference, const ImageF& shown) {
  static const metrics::Butteraugli judge;
  const std::vector<uint8_t> a = encode_srgb8(reference), b = encode_srgb8(shown);
  metrics::ButteraugliScore s;
  EXPECT_EQ(judge.score(a.data(), b.data(), reference.width, reference.height, &s), Error::Ok);
  return s.norm3;
}
}  // namespace

// The CSF factor of METHOD.md's elevation: the same contrast lost at 10 cpd (a 4-texel period
// at 40 px/°) is less visible than at 2.5 cpd (16 texels), Barten's sensitivity being about 2×
// lower there; the plain difference cannot tell them apart. Butteraugli, the judge, agrees.
TEST(SpatialTerm, FineDetailIsLessVisibleThanMidFrequencyDetailOfTheSameContrast) {
  const ImageF flat = grating_texture(256, 0.4f, {});
  const ImageF fine = grating_texture(256, 0.4f, {{4, 0, 0.2f}}),
               mid = grating_texture(256, 0.4f, {{16, 0, 0.2f}});
  // (the 4-texel grating's samples sit at ±0.71 of its amplitude, the 16-texel one's average
  // 0.64: the plain differences differ by that 11 %)
  const float pf = plain_error_of(fine, flat), pm = plain_error_of(mid, flat);
  ASSERT_NEAR(pf / pm, 1.11f, 0.03f) << pf << " " << pm;
  const float sf = error_of(fine, flat), sm = error_of(mid, flat);
  const double bf = judged(fine, flat), bm = judged(mid, flat);
  std::printf(
      "grating lost: 4 texels S = %.4f, 16 texels S = %.4f (plain %.4f, %.4f; Butteraugli %.3f, %.3f)\n", sf,
      sm, pf, pm, bf, bm);
  ASSERT_GT(bm, 1.3 * bf) << "the judge: the mid-frequency loss is the more visible";
  EXPECT_GT(sm / pm, 1.6f * sf / pf) << "fine " << sf << ", mid " << sm;
  // and through the mip chain: dropping 5 levels removes either grating, the fine one costs less
  ElevationParams none;
  none.max_bands = 0;
  const std::vector<ImageF> cf = build_mip_chain(fine), cm = build_mip_chain(mid);
  const float tf = compute_spatial_table(cf).s(0, 5), tm = compute_spatial_table(cm).s(0, 5);
  const float qf = compute_spatial_table(cf, none).s(0, 5), qm = compute_spatial_table(cm, none).s(0, 5);
  EXPECT_GT(tm / qm, 1.6f * tf / qf) << "fine " << tf << " (plain " << qf << "), mid " << tm << " (plain "
                                     << qm << ")";
}

// Masking is within an octave or so of the masker (Daly's channels): a strong 1.25 cpd grating
// that the approximation keeps hides little of the loss of a faint 10 cpd grating: S must not
// call that loss much cheaper than the same loss alone (the term issue 20 replaced gave it 0.29
// of it), and Butteraugli agrees.
TEST(SpatialTerm, ContentTheApproximationKeepsDoesNotMaskDetailItLoses) {
  const ImageF busy = grating_texture(256, 0.4f, {{0, 32, 0.4f}, {4, 0, 0.05f}});
  const ImageF busy_without = grating_texture(256, 0.4f, {{0, 32, 0.4f}});
  const ImageF bare = grating_texture(256, 0.4f, {{4, 0, 0.05f}}), flat = grating_texture(256, 0.4f, {});
  const float pb = plain_error_of(busy, busy_without), pr = plain_error_of(bare, flat);
  ASSERT_NEAR(pb / pr, 1.0f, 0.1f) << pb << " " << pr;
  const float sb = error_of(busy, busy_without), sr = error_of(bare, flat);
  const double jb = judged(busy, busy_without), jr = judged(bare, flat);
  std::printf("faint grating lost: beside a strong one S = %.4f, alone S = %.4f (Butteraugli %.3f, %.3f)\n",
              sb, sr, jb, jr);
  ASSERT_GT(jb / jr, 0.4) << "the judge";
  EXPECT_GT(sb / sr, 0.4f) << "busy " << sb << ", bare " << sr;
}

// Content that both images hold and an error in its own band: the same faint grating added (a
// format's error) on a strong grating of its frequency and on a flat texture. S must rank the
// two as Butteraugli does.
TEST(SpatialTerm, AnErrorOnContentOfItsBandIsRankedAsTheJudgeRanksIt) {
  const ImageF busy = grating_texture(256, 0.4f, {{4, 0, 0.4f}}), flat = grating_texture(256, 0.4f, {});
  const ImageF busy_err = grating_texture(256, 0.4f, {{4, 0, 0.4f}, {0, 4, 0.03f}});
  const ImageF flat_err = grating_texture(256, 0.4f, {{0, 4, 0.03f}});
  const float pb = plain_error_of(busy, busy_err), pf = plain_error_of(flat, flat_err);
  ASSERT_NEAR(pb / pf, 1.0f, 0.05f) << pb << " " << pf;
  const float sb = error_of(busy, busy_err), sf = error_of(flat, flat_err);
  const double jb = judged(busy, busy_err), jf = judged(flat, flat_err);
  std::printf(
      "faint grating added: on a strong one of its frequency S = %.4f, on flat S = %.4f "
      "(Butteraugli %.3f, %.3f)\n",
      sb, sf, jb, jf);
  ASSERT_GT(sf, 0.0f);
  EXPECT_EQ(sb < sf, jb < jf) << "busy " << sb << ", flat " << sf;
}
