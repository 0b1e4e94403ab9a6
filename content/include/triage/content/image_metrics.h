// Image quality against the gold standard, as the evaluation reports it (issue: the
// headless comparison): CIELAB ΔE*ab per pixel (mean, 95th percentile, share above one
// just-noticeable difference, 2.3) and SSIM on luminance. Frames are what the display shows:
// 8-bit sRGB RGBA rows. Evaluation-time code: it may use the heap (never in the frame loop).
#pragma once

#include <cstdint>
#include <vector>

#include "triage/parallel.h"
#include "triage/perception.h"

namespace triage::content::metrics {

inline constexpr float kJnd = 2.3f;  // ΔE*ab of one just-noticeable difference (Sharma 2003)

// A frame in CIELAB (D65, from the display's sRGB) with its luma for SSIM.
struct LabFrame {
  uint32_t width = 0, height = 0;
  std::vector<perception::Lab> lab;
  std::vector<float> luma;  // Rec. 709 luma of the encoded values, [0, 1]
};
void to_lab(const uint8_t* rgba, uint32_t width, uint32_t height, LabFrame& out, const ParallelFor& pf = {});

struct FrameDiff {
  double delta_e_mean = 0;
  double delta_e_p95 = 0;
  double jnd_share = 0;  // share of pixels with ΔE > kJnd, [0, 1]
  double ssim = 1;       // mean SSIM over 8×8 windows of luma (C1 = 0.01², C2 = 0.03²)
};
// `delta_e` (optional) receives ΔE per pixel. Both frames must have the same size.
FrameDiff compare(const LabFrame& gold, const LabFrame& test, std::vector<float>* delta_e = nullptr,
                  const ParallelFor& pf = {});

// SSIM of two luma images over every 8×8 window (stride 1), uniform weights, from summed
// tables: exact and O(pixels).
double ssim(const float* a, const float* b, uint32_t width, uint32_t height);

// A ΔE map as RGBA for a heat-map image: black at 0, blue → yellow up to one JND (`unit`),
// then orange → red → white up to 4 JND and beyond. Butteraugli's maps use it with their own
// unit (butteraugli.h).
void heat_map(const std::vector<float>& delta_e, std::vector<uint8_t>& rgba, float unit = kJnd);

}  // namespace triage::content::metrics
