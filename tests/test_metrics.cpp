// Image metrics of the evaluation: CIELAB ΔE statistics, JND share, SSIM, heat map.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "triage/color.h"
#include "triage/content/image_metrics.h"

using namespace triage;
using namespace triage::content;

namespace {
std::vector<uint8_t> flat(uint32_t w, uint32_t h, uint8_t r, uint8_t g, uint8_t b) {
  std::vector<uint8_t> px(size_t(w) * h * 4, 255);
  for (size_t i = 0; i < size_t(w) * h; ++i) {
    px[i * 4] = r;
    px[i * 4 + 1] = g;
    px[i * 4 + 2] = b;
  }
  return px;
}
metrics::LabFrame lab(const std::vector<uint8_t>& px, uint32_t w, uint32_t h) {
  metrics::LabFrame f;
  metrics::to_lab(px.data(), w, h, f);
  return f;
}
}  // namespace

TEST(Metrics, IdenticalFramesHaveNoDifference) {
  std::mt19937 rng(1);
  std::vector<uint8_t> px(64 * 48 * 4);
  for (auto& v : px) v = uint8_t(rng());
  const metrics::FrameDiff d = metrics::compare(lab(px, 64, 48), lab(px, 64, 48));
  EXPECT_EQ(d.delta_e_mean, 0.0);
  EXPECT_EQ(d.delta_e_p95, 0.0);
  EXPECT_EQ(d.jnd_share, 0.0);
  EXPECT_NEAR(d.ssim, 1.0, 1e-12);
}

TEST(Metrics, DeltaEOfAUniformShiftIsTheColourDifference) {
  const auto a = flat(32, 32, 120, 60, 200), b = flat(32, 32, 126, 60, 200);
  const float ref = perception::delta_e(
      perception::lab_from_linear_srgb(srgb_to_linear(120 / 255.f), srgb_to_linear(60 / 255.f),
                                       srgb_to_linear(200 / 255.f)),
      perception::lab_from_linear_srgb(srgb_to_linear(126 / 255.f), srgb_to_linear(60 / 255.f),
                                       srgb_to_linear(200 / 255.f)));
  const metrics::FrameDiff d = metrics::compare(lab(a, 32, 32), lab(b, 32, 32));
  EXPECT_NEAR(d.delta_e_mean, ref, 1e-4);
  EXPECT_NEAR(d.delta_e_p95, ref, 0.01);
  EXPECT_EQ(d.jnd_share, ref > metrics::kJnd ? 1.0 : 0.0);
}

TEST(Metrics, PercentileAndJndShareCountPixels) {
  // 90 % of the pixels identical, 10 % far off: p95 is far off, mean a tenth, JND share 10 %.
  const uint32_t w = 100, h = 10;
  auto a = flat(w, h, 100, 100, 100), b = a;
  for (uint32_t x = 0; x < 10; ++x)
    for (uint32_t y = 0; y < h; ++y) b[(size_t(y) * w + x) * 4] = 220;
  std::vector<float> de;
  const metrics::FrameDiff d = metrics::compare(lab(a, w, h), lab(b, w, h), &de);
  const double off = de[0];
  ASSERT_GT(off, 10.0);
  EXPECT_NEAR(d.delta_e_mean, off / 10.0, 1e-4);
  EXPECT_NEAR(d.jnd_share, 0.10, 1e-12);
  EXPECT_NEAR(d.delta_e_p95, off, 0.01);
  EXPECT_EQ(de[size_t(w) - 1], 0.0f);
}

TEST(Metrics, SsimFallsWithNoiseAndBlur) {
  std::mt19937 rng(2);
  const uint32_t w = 96, h = 64;
  std::vector<float> a(size_t(w) * h), noisy(a.size()), blurred(a.size());
  for (uint32_t y = 0; y < h; ++y)
    for (uint32_t x = 0; x < w; ++x) a[size_t(y) * w + x] = ((x / 4 + y / 4) % 2) ? 0.8f : 0.2f;
  std::normal_distribution<float> n(0.0f, 0.05f);
  for (size_t i = 0; i < a.size(); ++i) noisy[i] = a[i] + n(rng);
  for (uint32_t y = 0; y < h; ++y)
    for (uint32_t x = 0; x < w; ++x) {
      float s = 0;
      for (int k = -2; k <= 2; ++k) s += a[size_t(y) * w + std::clamp<int>(int(x) + k, 0, int(w) - 1)];
      blurred[size_t(y) * w + x] = s / 5;
    }
  const double s_same = metrics::ssim(a.data(), a.data(), w, h);
  const double s_noise = metrics::ssim(a.data(), noisy.data(), w, h);
  const double s_blur = metrics::ssim(a.data(), blurred.data(), w, h);
  EXPECT_NEAR(s_same, 1.0, 1e-12);
  EXPECT_LT(s_noise, 0.99);
  EXPECT_GT(s_noise, 0.5);
  EXPECT_LT(s_blur, 0.95);
  EXPECT_DOUBLE_EQ(metrics::ssim(a.data(), blurred.data(), w, h),
                   metrics::ssim(blurred.data(), a.data(), w, h));
}

TEST(Metrics, HeatMapIsBlackWithoutErrorAndRedBeyondAJnd) {
  std::vector<uint8_t> rgba;
  metrics::heat_map({0.0f, 2.0f, 5.0f, 30.0f}, rgba);
  ASSERT_EQ(rgba.size(), 16u);
  EXPECT_EQ(rgba[0] + rgba[1] + rgba[2], 0);
  EXPECT_GT(rgba[4], rgba[6]);  // under one JND: yellowish
  EXPECT_EQ(rgba[8], 255);      // 2 JND: red-orange
  EXPECT_LT(rgba[10], 50);
  EXPECT_EQ(rgba[12] + rgba[13] + rgba[14], 3 * 255);  // 4 JND and beyond: white
}

// Butteraugli through libjxl: the judge's distance is 0 for the same frame, grows with the
// error, sees a blur that ΔE barely sees, and reports bad input by name.
#include "triage/content/butteraugli.h"

namespace {
// A grey image of 8-bit noise texels (a "busy" texture) and the same blurred by a 3×3 box.
std::vector<uint8_t> noise(uint32_t w, uint32_t h, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> u(40, 215);
  std::vector<uint8_t> px(size_t(w) * h * 4, 255);
  for (size_t i = 0; i < size_t(w) * h; ++i) px[i * 4] = px[i * 4 + 1] = px[i * 4 + 2] = uint8_t(u(rng));
  return px;
}
}  // namespace

TEST(Butteraugli, TheSameFrameIsAtDistanceZeroAndTheDistanceGrowsWithTheError) {
  const metrics::Butteraugli judge(2);
  ASSERT_TRUE(judge.ok());
  EXPECT_EQ(judge.intensity_target(), perception::DisplayModel{}.white_luminance);
  const uint32_t w = 64, h = 48;
  const std::vector<uint8_t> a = flat(w, h, 120, 110, 100);
  metrics::ButteraugliScore s;
  std::vector<float> map;
  ASSERT_EQ(judge.score(a.data(), a.data(), w, h, &s, &map), Error::Ok);
  EXPECT_EQ(s.max, 0.0);
  EXPECT_EQ(s.norm3, 0.0);
  ASSERT_EQ(map.size(), size_t(w) * h);
  // One step of 4 codes, then of 16: farther.
  const std::vector<uint8_t> b = flat(w, h, 124, 110, 100), c = flat(w, h, 136, 110, 100);
  metrics::ButteraugliScore sb, sc;
  ASSERT_EQ(judge.score(a.data(), b.data(), w, h, &sb), Error::Ok);
  ASSERT_EQ(judge.score(a.data(), c.data(), w, h, &sc), Error::Ok);
  EXPECT_GT(sb.norm3, 0.0);
  EXPECT_GT(sc.norm3, sb.norm3);
  EXPECT_GE(sc.max, sc.norm3) << "the max distance bounds the 3-norm";
  // Alpha is not what the display shows: it changes nothing.
  std::vector<uint8_t> c_alpha = c;
  for (size_t i = 3; i < c_alpha.size(); i += 4) c_alpha[i] = 7;
  metrics::ButteraugliScore sa;
  ASSERT_EQ(judge.score(a.data(), c_alpha.data(), w, h, &sa), Error::Ok);
  EXPECT_EQ(sa.norm3, sc.norm3);
}

TEST(Butteraugli, MapsWhereTheErrorIsAndRefusesImagesItCannotScore) {
  const metrics::Butteraugli judge(1);
  const uint32_t w = 96, h = 64;
  const std::vector<uint8_t> a = flat(w, h, 90, 90, 90);
  std::vector<uint8_t> b = a;
  for (uint32_t y = 20; y < 40; ++y)  // a bright square on the right half only
    for (uint32_t x = 60; x < 80; ++x)
      for (int c = 0; c < 3; ++c) b[(size_t(y) * w + x) * 4 + c] = 160;
  metrics::ButteraugliScore s;
  std::vector<float> map;
  ASSERT_EQ(judge.score(a.data(), b.data(), w, h, &s, &map), Error::Ok);
  double left = 0, right = 0;
  for (uint32_t y = 0; y < h; ++y)
    for (uint32_t x = 0; x < w; ++x)
      (x < 40 ? left : right) = std::max(x < 40 ? left : right, double(map[y * w + x]));
  EXPECT_GT(right, 1.0) << "a visible square";
  EXPECT_LT(left, 0.25 * right) << "far from it the map stays low";
  EXPECT_NEAR(right, s.max, 1e-4);
  std::vector<uint8_t> heat;
  metrics::butteraugli_heat_map(map, heat);
  ASSERT_EQ(heat.size(), map.size() * 4);
  EXPECT_EQ(heat[0], 0) << "no difference: black";
  std::string why;
  EXPECT_EQ(judge.score(a.data(), b.data(), 7, 7, &s, nullptr, &why), Error::InvalidArgument);
  EXPECT_NE(why.find("8 x 8"), std::string::npos) << why;
  EXPECT_EQ(judge.score(nullptr, b.data(), w, h, &s), Error::InvalidArgument);
}

// What ΔE cannot tell: masking. The same small error pattern added to a flat frame and to a
// busy one has about the same ΔE, but Butteraugli sees it far less on the busy one.
TEST(Butteraugli, TheSameErrorOnABusyFrameIsSeenLessThanOnAFlatOne) {
  const metrics::Butteraugli judge;
  const uint32_t w = 128, h = 128;
  const std::vector<uint8_t> busy = noise(w, h, 3), plain = flat(w, h, 128, 128, 128);
  std::mt19937 rng(11);
  std::bernoulli_distribution sign(0.5);
  std::vector<uint8_t> busy_err = busy, plain_err = plain;
  for (size_t i = 0; i < size_t(w) * h; ++i) {
    const int e = sign(rng) ? 6 : -6;
    for (int c = 0; c < 3; ++c) {
      busy_err[i * 4 + c] = uint8_t(busy[i * 4 + c] + e);
      plain_err[i * 4 + c] = uint8_t(plain[i * 4 + c] + e);
    }
  }
  const double de_busy = metrics::compare(lab(busy, w, h), lab(busy_err, w, h)).delta_e_mean;
  const double de_plain = metrics::compare(lab(plain, w, h), lab(plain_err, w, h)).delta_e_mean;
  EXPECT_NEAR(de_busy / de_plain, 1.0, 0.35) << "ΔE calls the two errors alike";
  metrics::ButteraugliScore sb, sp;
  ASSERT_EQ(judge.score(busy.data(), busy_err.data(), w, h, &sb), Error::Ok);
  ASSERT_EQ(judge.score(plain.data(), plain_err.data(), w, h, &sp), Error::Ok);
  EXPECT_LT(sb.norm3, 0.5 * sp.norm3) << "busy " << sb.norm3 << ", flat " << sp.norm3;
}
