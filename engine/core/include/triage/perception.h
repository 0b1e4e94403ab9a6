// The perceived-error half of the utility (METHOD.md §2, "Reference formulas"): how the
// display turns values into luminance, and the threshold models of human vision that the
// quality estimates divide by. No GL, no heap: these run in the frame loop.
#pragma once

#include <cmath>
#include <cstdint>
#include <limits>

namespace triage::perception {

// ---------------------------------------------------------------------------------------
// Display model. The error is judged on what the display really shows [ours, METHOD §2]:
// a linear-light value is clamped to [0, 1], encoded with the display's transfer function,
// quantised to the frame buffer's bits, decoded, and scaled to the display's white.
enum class Transfer : uint8_t {
  Srgb,     // IEC 61966-2-1 (the frame buffer is GL_SRGB8_ALPHA8)
  Gamma22,  // a plain 2.2 power law, L = L_white * value^2.2
};

struct DisplayModel {
  float white_luminance = 100.0f;  // cd/m² of a full-white pixel
  Transfer transfer = Transfer::Srgb;
  uint32_t bits = 8;  // frame-buffer bits per channel

  // Display value (encoded, [0, 1]) -> cd/m².
  float luminance_of_display_value(float value) const;
  // Linear-light value (what the shader computes, T * I) -> cd/m² as shown.
  float luminance_of_linear(float linear) const;
};

// ---------------------------------------------------------------------------------------
// Viewing conditions: pixels per degree of visual angle, from the display's resolution and
// the angle it subtends. Default: 1920 px across 48°, a 24-inch display seen from 60 cm,
// 40 pixels per degree. The reference luminance is the adaptation level at which the
// content tool evaluates the CSF for elevation maps (view-independent; the TVI handles the
// real luminance at run time).
struct ViewingConditions {
  float display_width_px = 1920.0f;
  float display_width_deg = 48.0f;
  float reference_luminance = 50.0f;  // cd/m²
  float pixels_per_degree() const { return display_width_px / display_width_deg; }
};

// ---------------------------------------------------------------------------------------
// Threshold versus intensity (Ferwerda, Pattanaik, Shirley & Greenberg 1996). Arguments and
// results are log10 cd/m²: log10 ΔL_threshold at adaptation log10 L_a.
float tvi_cones_log10(float log10_la);
float tvi_rods_log10(float log10_la);
// Combined: the lower envelope of the two (whichever system is more sensitive).
float tvi_log10(float log10_la);
// ΔL threshold in cd/m² at adaptation luminance L_a in cd/m² (L_a <= 0 is taken as 1e-6).
float tvi(float la);

// ---------------------------------------------------------------------------------------
// Contrast sensitivity (Barten 1989, simplified): S(f, L) = a f e^{-bf} sqrt(1 + 0.06 e^{bf}),
// a = 440 (1 + 0.7/L)^-0.2, b = 0.3 (1 + 100/L)^0.15; f in cycles/degree, L in cd/m².
// Absolute sensitivity (1 / threshold contrast).
float csf_barten(float f_cpd, float luminance);
// Peak over frequency at this luminance, and the frequency where it occurs.
float csf_peak(float luminance, float* peak_f_cpd = nullptr);

// ---------------------------------------------------------------------------------------
// Masking (Daly 1993): threshold elevation for a masker of contrast c in threshold units
// (contrast × absolute CSF sensitivity): (1 + (0.0153 (392.498 c)^0.7)^4)^(1/4), >= 1.
float daly_masking(float c);

// ---------------------------------------------------------------------------------------
// Colour: CIELAB from linear sRGB (D65 white 0.95047, 1, 1.08883) and ΔE*ab (CIE 1976).
struct Lab {
  float l = 0, a = 0, b = 0;
};
Lab lab_from_linear_srgb(float r, float g, float b);
float delta_e(const Lab& x, const Lab& y);
// Relative luminance Y of linear sRGB (Rec. 709 primaries).
inline float luminance(float r, float g, float b) { return 0.2126f * r + 0.7152f * g + 0.0722f * b; }

// ---------------------------------------------------------------------------------------
// Pooling over the frame [ours, issue 34]: one region's error e in threshold units (about the
// judge's distance: 1 = just seen) as the decision sums it, e^p for the p the tables pool
// texels with. `ceiling` bounds e first where p > 1, for an estimate not calibrated against
// the judge (the environment maps': kUncalibratedErrorCeiling). p = 1: e itself, METHOD.md's
// sum, which a single outlier cannot blow up.
inline float pooled_error(float e, float p, float ceiling = std::numeric_limits<float>::infinity()) {
  if (p == 1.0f) return e;
  const float x = e < ceiling ? e : ceiling;
  return p == 3.0f ? x * x * x : std::pow(x, p);
}
// Butteraugli, the judge the p-norm follows, is calibrated up to a distance of about 3; an
// uncalibrated estimate above it is counted there (a dark glossy piece's missing reflection,
// estimated at 28, would otherwise outweigh every near-threshold loss on screen cubed).
inline constexpr float kUncalibratedErrorCeiling = 3.0f;

}  // namespace triage::perception
