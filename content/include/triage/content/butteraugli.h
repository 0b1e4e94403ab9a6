// Butteraugli (Alakuijala et al., the JPEG XL project's psychovisual distance), the
// evaluation's perceptual judge: a model of masking, contrast sensitivity and opponent colour
// that CIELAB ΔE lacks. Through Debian's libjxl (jxl/butteraugli.h) and its thread runner.
// Frames are what the display shows (8-bit sRGB RGBA rows, alpha ignored); the display's white
// sets Butteraugli's intensity target. Distances near 1 are at the threshold of visibility;
// Butteraugli is calibrated up to about 3. Evaluation-time code: it may use the heap.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "triage/error.h"
#include "triage/perception.h"

namespace triage::content::metrics {

struct ButteraugliScore {
  double max = 0;    // the largest distance of any pixel
  double norm3 = 0;  // the 3-norm of the distance map: the frame's figure (libjxl's p-norm)
};

class Butteraugli {
 public:
  // `threads` 0: the machine's hardware threads.
  explicit Butteraugli(uint32_t threads = 0, const perception::DisplayModel& display = {});
  ~Butteraugli();
  Butteraugli(const Butteraugli&) = delete;
  Butteraugli& operator=(const Butteraugli&) = delete;

  // Scores `test` against `reference` (both width × height RGBA8 sRGB). `distance_map`
  // (optional) receives the distance of every pixel, row-major. InvalidArgument for an
  // empty image or one smaller than 8 × 8 (Butteraugli's smallest), MetricFailed when libjxl
  // refuses (`detail` says which call).
  Error score(const uint8_t* reference, const uint8_t* test, uint32_t width, uint32_t height,
              ButteraugliScore* out, std::vector<float>* distance_map = nullptr,
              std::string* detail = nullptr) const;
  bool ok() const { return api_ != nullptr; }
  float intensity_target() const { return intensity_; }

 private:
  void* api_ = nullptr;
  void* runner_ = nullptr;
  float intensity_ = 100.0f;
};

// A distance map as RGBA for a heat-map image, on the same scale as the ΔE maps with one
// Butteraugli unit (the threshold) where they have one JND: black at 0, blue → yellow below it,
// orange → red → white from 1 to 4 and beyond.
void butteraugli_heat_map(const std::vector<float>& distance, std::vector<uint8_t>& rgba);

}  // namespace triage::content::metrics
