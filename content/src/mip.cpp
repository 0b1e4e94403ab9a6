#include "triage/content/mip.h"

#include <algorithm>
#include <cmath>

#include "triage/assert.h"

namespace triage::content {

namespace {

struct Tap {
  uint32_t first;  // first source texel
  uint32_t count;  // 1..3 texels
  float weight[3];
};

// Exact overlap weights, in integers scaled by d: texel k spans [k*d, (k+1)*d) and the
// destination texel i spans [i*s, (i+1)*s); the weight is overlap / s.
std::vector<Tap> make_taps(uint32_t s, uint32_t d) {
  std::vector<Tap> taps(d);
  for (uint32_t i = 0; i < d; ++i) {
    const uint64_t lo = uint64_t(i) * s, hi = uint64_t(i + 1) * s;
    const uint32_t k0 = uint32_t(lo / d);
    const uint32_t k1 = uint32_t((hi + d - 1) / d);  // exclusive
    Tap& t = taps[i];
    t.first = k0;
    t.count = k1 - k0;
    TRIAGE_ASSERT(t.count >= 1 && t.count <= 3, "a halving filter spans 1 to 3 texels");
    for (uint32_t k = k0; k < k1; ++k) {
      const uint64_t a = std::max<uint64_t>(uint64_t(k) * d, lo);
      const uint64_t b = std::min<uint64_t>(uint64_t(k + 1) * d, hi);
      t.weight[k - k0] = float(double(b - a) / double(s));
    }
  }
  return taps;
}

// 7 channels: premultiplied r, g, b, alpha, then straight r, g, b (fallback for a == 0).
constexpr int kCh = 7;

}  // namespace

ImageF downsample(const ImageF& src) {
  const uint32_t dw = std::max(1u, src.width / 2), dh = std::max(1u, src.height / 2);
  const std::vector<Tap> tx = make_taps(src.width, dw), ty = make_taps(src.height, dh);

  // Horizontal pass into a 7-channel buffer of dw x src.height.
  std::vector<float> tmp(size_t(dw) * src.height * kCh, 0.0f);
  for (uint32_t y = 0; y < src.height; ++y) {
    for (uint32_t x = 0; x < dw; ++x) {
      float* o = &tmp[(size_t(y) * dw + x) * kCh];
      const Tap& t = tx[x];
      for (uint32_t k = 0; k < t.count; ++k) {
        const float* p = src.at(t.first + k, y);
        const float w = t.weight[k];
        const float a = p[3];
        o[0] += w * p[0] * a;
        o[1] += w * p[1] * a;
        o[2] += w * p[2] * a;
        o[3] += w * a;
        o[4] += w * p[0];
        o[5] += w * p[1];
        o[6] += w * p[2];
      }
    }
  }
  ImageF dst(dw, dh);
  for (uint32_t y = 0; y < dh; ++y) {
    const Tap& t = ty[y];
    for (uint32_t x = 0; x < dw; ++x) {
      float acc[kCh] = {};
      for (uint32_t k = 0; k < t.count; ++k) {
        const float* p = &tmp[(size_t(t.first + k) * dw + x) * kCh];
        for (int c = 0; c < kCh; ++c) acc[c] += t.weight[k] * p[c];
      }
      float* o = dst.at(x, y);
      const float a = acc[3];
      if (a > 1e-6f) {
        o[0] = acc[0] / a;
        o[1] = acc[1] / a;
        o[2] = acc[2] / a;
      } else {
        o[0] = acc[4];
        o[1] = acc[5];
        o[2] = acc[6];
      }
      o[3] = a;
    }
  }
  return dst;
}

std::vector<ImageF> build_mip_chain(const ImageF& level0) {
  std::vector<ImageF> chain;
  chain.push_back(level0);
  while (chain.back().width > 1 || chain.back().height > 1) chain.push_back(downsample(chain.back()));
  return chain;
}

ImageF magnify_like_sampler(const ImageF& src, uint32_t w, uint32_t h) {
  ImageF out(w, h);
  auto tap = [](uint32_t x, uint32_t n_dst, uint32_t n_src, uint32_t* a, uint32_t* b, float* f) {
    const double s = (double(x) + 0.5) * double(n_src) / double(n_dst) - 0.5;
    const double fl = std::floor(s);
    const int64_t n = int64_t(n_src);
    *a = uint32_t(((int64_t(fl) % n) + n) % n);
    *b = uint32_t(((int64_t(fl) + 1) % n + n) % n);
    *f = float(s - fl);
  };
  for (uint32_t y = 0; y < h; ++y) {
    uint32_t y0, y1;
    float fy;
    tap(y, h, src.height, &y0, &y1, &fy);
    for (uint32_t x = 0; x < w; ++x) {
      uint32_t x0, x1;
      float fx;
      tap(x, w, src.width, &x0, &x1, &fx);
      const float* p00 = &src.texels[(size_t(y0) * src.width + x0) * 4];
      const float* p10 = &src.texels[(size_t(y0) * src.width + x1) * 4];
      const float* p01 = &src.texels[(size_t(y1) * src.width + x0) * 4];
      const float* p11 = &src.texels[(size_t(y1) * src.width + x1) * 4];
      float* o = &out.texels[(size_t(y) * w + x) * 4];
      for (int c = 0; c < 4; ++c) {
        const float a = p00[c] + (p10[c] - p00[c]) * fx;
        const float b = p01[c] + (p11[c] - p01[c]) * fx;
        o[c] = a + (b - a) * fy;
      }
    }
  }
  return out;
}

}  // namespace triage::content
