#include "triage/content/butteraugli.h"

#include <jxl/butteraugli.h>
#include <jxl/thread_parallel_runner.h>

#include <algorithm>
#include <thread>

#include "triage/content/image_metrics.h"

namespace triage::content::metrics {

Butteraugli::Butteraugli(uint32_t threads, const perception::DisplayModel& display)
    : intensity_(display.white_luminance) {
  JxlButteraugliApi* api = JxlButteraugliApiCreate(nullptr);
  if (!api) return;
  const uint32_t n = threads ? threads : std::max(1u, std::thread::hardware_concurrency());
  runner_ = n > 1 ? JxlThreadParallelRunnerCreate(nullptr, n) : nullptr;
  if (runner_) JxlButteraugliApiSetParallelRunner(api, JxlThreadParallelRunner, runner_);
  // Butteraugli's luminance scale: the display's white in cd/m² (the display model's).
  JxlButteraugliApiSetIntensityTarget(api, intensity_);
  api_ = api;
}

Butteraugli::~Butteraugli() {
  if (api_) JxlButteraugliApiDestroy(static_cast<JxlButteraugliApi*>(api_));
  if (runner_) JxlThreadParallelRunnerDestroy(runner_);
}

Error Butteraugli::score(const uint8_t* reference, const uint8_t* test, uint32_t w, uint32_t h,
                         ButteraugliScore* out, std::vector<float>* distance_map, std::string* detail) const {
  if (!api_) {
    if (detail) *detail = "JxlButteraugliApiCreate failed";
    return Error::MetricFailed;
  }
  if (!reference || !test || !out || w < 8 || h < 8) {
    if (detail) *detail = "Butteraugli needs two images of at least 8 x 8 pixels";
    return Error::InvalidArgument;
  }
  // RGB only (alpha is not what the display shows), 8-bit samples: sRGB-encoded to libjxl
  // (float ones would be linear).
  const size_t n = size_t(w) * h;
  std::vector<uint8_t> a(n * 3), b(n * 3);
  for (size_t i = 0; i < n; ++i)
    for (size_t c = 0; c < 3; ++c) {
      a[i * 3 + c] = reference[i * 4 + c];
      b[i * 3 + c] = test[i * 4 + c];
    }
  const JxlPixelFormat format{3, JXL_TYPE_UINT8, JXL_NATIVE_ENDIAN, 0};
  JxlButteraugliResult* r = JxlButteraugliCompute(static_cast<const JxlButteraugliApi*>(api_), w, h, &format,
                                                  a.data(), a.size(), &format, b.data(), b.size());
  if (!r) {
    if (detail) *detail = "JxlButteraugliCompute failed";
    return Error::MetricFailed;
  }
  out->max = double(JxlButteraugliResultGetMaxDistance(r));
  out->norm3 = double(JxlButteraugliResultGetDistance(r, 3.0f));
  if (distance_map) {
    const float* map = nullptr;
    uint32_t stride = 0;
    JxlButteraugliResultGetDistmap(r, &map, &stride);
    distance_map->resize(size_t(w) * h);
    for (uint32_t y = 0; y < h; ++y)
      for (uint32_t x = 0; x < w; ++x) (*distance_map)[size_t(y) * w + x] = map[size_t(y) * stride + x];
  }
  JxlButteraugliResultDestroy(r);
  return Error::Ok;
}

void butteraugli_heat_map(const std::vector<float>& distance, std::vector<uint8_t>& rgba) {
  heat_map(distance, rgba, 1.0f);
}

}  // namespace triage::content::metrics
