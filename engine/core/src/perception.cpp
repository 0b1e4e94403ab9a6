#include "triage/perception.h"

#include <algorithm>
#include <cmath>

#include "triage/color.h"

namespace triage::perception {

float DisplayModel::luminance_of_display_value(float value) const {
  const float v = std::min(1.0f, std::max(0.0f, value));
  const float lin = transfer == Transfer::Srgb ? srgb_to_linear(v) : std::pow(v, 2.2f);
  return white_luminance * lin;
}

float DisplayModel::luminance_of_linear(float linear) const {
  const float v = std::min(1.0f, std::max(0.0f, linear));  // tone map: clamp to the display
  float enc = transfer == Transfer::Srgb ? linear_to_srgb(v) : std::pow(v, 1.0f / 2.2f);
  const float levels = float((1u << bits) - 1u);
  enc = std::round(enc * levels) / levels;  // quantise as the frame buffer does
  return luminance_of_display_value(enc);
}

// The published formulas leave a step at the upper joins: the power-law branch ends 0.003
// (cones, 1.9) and 0.012 (rods, -1.44) log units above where the Weber branch starts, so the
// curve dips there. [ours] The power-law branch is capped at the Weber branch's value at the
// join, which makes each curve continuous and monotone while keeping the Weber branch (and
// every other value) exactly as published; the change is at most the step, over less than
// 0.015 log units of adaptation below the join.
float tvi_cones_log10(float x) {
  if (x <= -2.6f) return -0.72f;
  if (x >= 1.9f) return x - 1.255f;
  return std::min(std::pow(0.249f * x + 0.65f, 2.7f) - 0.72f, 1.9f - 1.255f);
}

float tvi_rods_log10(float x) {
  if (x <= -3.94f) return -2.86f;
  if (x >= -1.44f) return x - 0.395f;
  return std::min(std::pow(0.405f * x + 1.6f, 2.18f) - 2.86f, -1.44f - 0.395f);
}

float tvi_log10(float x) { return std::min(tvi_cones_log10(x), tvi_rods_log10(x)); }

float tvi(float la) { return std::pow(10.0f, tvi_log10(std::log10(std::max(la, 1e-6f)))); }

float csf_barten(float f, float l) {
  if (f <= 0.0f) return 0.0f;
  l = std::max(l, 1e-4f);
  const float a = 440.0f * std::pow(1.0f + 0.7f / l, -0.2f);
  const float b = 0.3f * std::pow(1.0f + 100.0f / l, 0.15f);
  const float ebf = std::exp(b * f);
  return a * f / ebf * std::sqrt(1.0f + 0.06f * ebf);
}

float csf_peak(float l, float* peak_f) {
  // Golden-section search over log f in [0.05, 60] cpd; the function is unimodal there.
  double lo = std::log(0.05), hi = std::log(60.0);
  const double g = 0.6180339887498949;
  double x1 = hi - g * (hi - lo), x2 = lo + g * (hi - lo);
  double f1 = csf_barten(float(std::exp(x1)), l), f2 = csf_barten(float(std::exp(x2)), l);
  for (int i = 0; i < 60; ++i) {
    if (f1 < f2) {
      lo = x1;
      x1 = x2;
      f1 = f2;
      x2 = lo + g * (hi - lo);
      f2 = csf_barten(float(std::exp(x2)), l);
    } else {
      hi = x2;
      x2 = x1;
      f2 = f1;
      x1 = hi - g * (hi - lo);
      f1 = csf_barten(float(std::exp(x1)), l);
    }
  }
  const double x = 0.5 * (lo + hi);
  if (peak_f) *peak_f = float(std::exp(x));
  return csf_barten(float(std::exp(x)), l);
}

float daly_masking(float c) {
  c = std::fabs(c);
  const float inner = 0.0153f * std::pow(392.498f * c, 0.7f);
  const float i2 = inner * inner;
  return std::pow(1.0f + i2 * i2, 0.25f);
}

namespace {
float lab_f(float t) {
  constexpr float d = 6.0f / 29.0f;
  return t > d * d * d ? std::cbrt(t) : t / (3 * d * d) + 4.0f / 29.0f;
}
}  // namespace

Lab lab_from_linear_srgb(float r, float g, float b) {
  // sRGB (D65) -> XYZ, IEC 61966-2-1 matrix.
  const float x = 0.4124564f * r + 0.3575761f * g + 0.1804375f * b;
  const float y = 0.2126729f * r + 0.7151522f * g + 0.0721750f * b;
  const float z = 0.0193339f * r + 0.1191920f * g + 0.9503041f * b;
  const float fx = lab_f(x / 0.95047f), fy = lab_f(y), fz = lab_f(z / 1.08883f);
  return Lab{116.0f * fy - 16.0f, 500.0f * (fx - fy), 200.0f * (fy - fz)};
}

float delta_e(const Lab& p, const Lab& q) {
  const float dl = p.l - q.l, da = p.a - q.a, db = p.b - q.b;
  return std::sqrt(dl * dl + da * da + db * db);
}

}  // namespace triage::perception
