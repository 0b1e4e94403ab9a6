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
