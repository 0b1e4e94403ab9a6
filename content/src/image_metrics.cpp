#include "triage/content/image_metrics.h"

#include <algorithm>
#include <cmath>

#include "triage/color.h"

namespace triage::content::metrics {

void to_lab(const uint8_t* rgba, uint32_t w, uint32_t h, LabFrame& out, const ParallelFor& pf) {
  out.width = w;
  out.height = h;
  out.lab.resize(size_t(w) * h);
  out.luma.resize(size_t(w) * h);
  struct Ctx {
    const uint8_t* rgba;
    LabFrame* out;
    const float* lut;
  } ctx{rgba, &out, srgb8_to_linear_table()};
  pf(
      size_t(w) * h,
      [](void* c, size_t b, size_t e) {
        const Ctx& x = *static_cast<Ctx*>(c);
        for (size_t i = b; i < e; ++i) {
          const uint8_t* p = x.rgba + i * 4;
          x.out->lab[i] = perception::lab_from_linear_srgb(x.lut[p[0]], x.lut[p[1]], x.lut[p[2]]);
          x.out->luma[i] = (0.2126f * p[0] + 0.7152f * p[1] + 0.0722f * p[2]) / 255.0f;
        }
      },
      &ctx);
}

double ssim(const float* a, const float* b, uint32_t w, uint32_t h) {
  constexpr uint32_t k = 8;
  if (w < k || h < k) return 1.0;
  const size_t W = size_t(w) + 1;
  // Summed tables of a, b, a², b², ab (double: sums over a whole frame).
  std::vector<double> sa(W * (h + 1)), sb(sa.size()), saa(sa.size()), sbb(sa.size()), sab(sa.size());
  for (uint32_t y = 0; y < h; ++y) {
    double ra = 0, rb = 0, raa = 0, rbb = 0, rab = 0;
    for (uint32_t x = 0; x < w; ++x) {
      const double va = a[size_t(y) * w + x], vb = b[size_t(y) * w + x];
      ra += va;
      rb += vb;
      raa += va * va;
      rbb += vb * vb;
      rab += va * vb;
      const size_t i = (size_t(y) + 1) * W + x + 1, up = size_t(y) * W + x + 1;
      sa[i] = sa[up] + ra;
      sb[i] = sb[up] + rb;
      saa[i] = saa[up] + raa;
      sbb[i] = sbb[up] + rbb;
      sab[i] = sab[up] + rab;
    }
  }
  auto box = [&](const std::vector<double>& s, uint32_t x, uint32_t y) {
    return s[(size_t(y) + k) * W + x + k] - s[size_t(y) * W + x + k] - s[(size_t(y) + k) * W + x] +
           s[size_t(y) * W + x];
  };
  constexpr double c1 = 0.01 * 0.01, c2 = 0.03 * 0.03, n = double(k * k);
  double total = 0;
  for (uint32_t y = 0; y + k <= h; ++y)
    for (uint32_t x = 0; x + k <= w; ++x) {
      const double ma = box(sa, x, y) / n, mb = box(sb, x, y) / n;
      const double va = std::max(0.0, box(saa, x, y) / n - ma * ma);
      const double vb = std::max(0.0, box(sbb, x, y) / n - mb * mb);
      const double cov = box(sab, x, y) / n - ma * mb;
      total += ((2 * ma * mb + c1) * (2 * cov + c2)) / ((ma * ma + mb * mb + c1) * (va + vb + c2));
    }
  return total / (double(w - k + 1) * double(h - k + 1));
}

FrameDiff compare(const LabFrame& gold, const LabFrame& test, std::vector<float>* delta_e,
                  const ParallelFor& pf) {
  FrameDiff d;
  const size_t n = gold.lab.size();
  if (n == 0 || test.lab.size() != n) return d;
  std::vector<float> local;
  std::vector<float>& de = delta_e ? *delta_e : local;
  de.resize(n);
  struct Ctx {
    const LabFrame *g, *t;
    float* de;
  } ctx{&gold, &test, de.data()};
  pf(
      n,
      [](void* c, size_t b, size_t e) {
        const Ctx& x = *static_cast<Ctx*>(c);
        for (size_t i = b; i < e; ++i) x.de[i] = perception::delta_e(x.g->lab[i], x.t->lab[i]);
      },
      &ctx);
  // Mean, JND share, and the 95th percentile from a fine histogram (0.01 ΔE bins).
  constexpr double kBin = 0.01;
  constexpr size_t kBins = 30000;
  std::vector<uint32_t> hist(kBins + 1, 0);
  double sum = 0;
  size_t above = 0;
  for (float v : de) {
    sum += v;
    above += v > kJnd;
    ++hist[std::min(kBins, size_t(double(v) / kBin))];
  }
  d.delta_e_mean = sum / double(n);
  d.jnd_share = double(above) / double(n);
  const size_t rank = size_t(std::ceil(0.95 * double(n)));
  size_t acc = 0;
  for (size_t b = 0; b <= kBins; ++b) {
    acc += hist[b];
    if (acc >= rank) {
      d.delta_e_p95 = (double(b) + 0.5) * kBin;
      break;
    }
  }
  if (d.delta_e_mean == 0) d.delta_e_p95 = 0;
  d.ssim = ssim(gold.luma.data(), test.luma.data(), gold.width, gold.height);
  return d;
}

void heat_map(const std::vector<float>& de, std::vector<uint8_t>& rgba, float unit) {
  rgba.resize(de.size() * 4);
  for (size_t i = 0; i < de.size(); ++i) {
    const float u = de[i] / unit;  // in JNDs
    float r, g, b;
    if (u <= 1.0f) {  // black -> blue -> yellow: below one JND
      r = 0.9f * u * u;
      g = 0.8f * u * u;
      b = 0.5f * u * (1.0f - u) * 2.0f;
    } else {  // orange -> red -> white from 1 to 4 JND
      const float v = std::min(1.0f, (u - 1.0f) / 3.0f);
      r = 1.0f;
      g = v < 0.5f ? 0.55f * (1.0f - 2.0f * v) : (v - 0.5f) * 2.0f;
      b = v < 0.5f ? 0.0f : (v - 0.5f) * 2.0f;
    }
    rgba[i * 4 + 0] = uint8_t(std::lround(std::clamp(r, 0.0f, 1.0f) * 255.0f));
    rgba[i * 4 + 1] = uint8_t(std::lround(std::clamp(g, 0.0f, 1.0f) * 255.0f));
    rgba[i * 4 + 2] = uint8_t(std::lround(std::clamp(b, 0.0f, 1.0f) * 255.0f));
    rgba[i * 4 + 3] = 255;
  }
}

}  // namespace triage::content::metrics
