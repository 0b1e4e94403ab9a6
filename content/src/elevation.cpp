#include "triage/content/elevation.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "triage/assert.h"

namespace triage::content {

namespace {

// A view of a grey buffer.
struct Plane {
  const float* v;
  uint32_t w, h;
};

// Blur with the binomial kernel [1 3 3 1]/8 centred between texels 2k and 2k+1 and keep one
// sample per pair (a Burt & Adelson pyramid, texel-centre aligned: low-pass sample k sits at
// fine position 2k + 1/2, exactly where the bilinear expand() below expects it). Borders are
// extended by point reflection, f(-1) = 2 f(0) - f(1), which continues a linear ramp
// exactly: a mirror would fold it into a kink and report contrast the image does not have.
void reduce(const Plane& g, float* out, uint32_t ow, uint32_t oh, std::vector<float>& tmp,
            std::vector<float>& row) {
  constexpr float k0 = 1 / 8.f, k1 = 3 / 8.f;
  // Horizontal pass into rows 1..h of tmp; rows 0 and h+1 are the reflected rows.
  tmp.resize(size_t(ow) * (g.h + 2));
  row.resize(size_t(g.w) + 2);
  for (uint32_t y = 0; y < g.h; ++y) {
    const float* r = g.v + size_t(y) * g.w;
    float* p = row.data() + 1;  // p[-1] .. p[w]
    std::copy(r, r + g.w, p);
    p[-1] = g.w > 1 ? 2 * r[0] - r[1] : r[0];
    p[g.w] = g.w > 1 ? 2 * r[g.w - 1] - r[g.w - 2] : r[0];
    float* o = tmp.data() + size_t(y + 1) * ow;
    if (g.w == 1) {
      o[0] = r[0];
      continue;
    }
    for (uint32_t x = 0; x < ow; ++x) {
      const float* q = p + 2 * x;
      o[x] = k0 * (q[-1] + q[2]) + k1 * (q[0] + q[1]);
    }
  }
  float* top = tmp.data();
  float* bottom = tmp.data() + size_t(g.h + 1) * ow;
  const float* first = tmp.data() + ow;
  const float* last = tmp.data() + size_t(g.h) * ow;
  const float* second = g.h > 1 ? first + ow : first;
  const float* before_last = g.h > 1 ? last - ow : last;
  for (uint32_t x = 0; x < ow; ++x) {
    top[x] = 2 * first[x] - second[x];
    bottom[x] = 2 * last[x] - before_last[x];
  }
  for (uint32_t y = 0; y < oh; ++y) {
    float* o = out + size_t(y) * ow;
    if (g.h == 1) {
      std::copy(first, first + ow, o);
      continue;
    }
    const float* r0 = tmp.data() + size_t(2 * y) * ow;  // fine row 2y - 1 (shifted by one)
    const float* r1 = r0 + ow;
    const float* r2 = r1 + ow;
    const float* r3 = r2 + ow;
    for (uint32_t x = 0; x < ow; ++x) o[x] = k0 * (r0[x] + r3[x]) + k1 * (r1[x] + r2[x]);
  }
}

// Bilinear resampling taps from a source axis of n_src to n_dst texels, texel centres aligned
// in normalised coordinates (as a GPU sampler does). `wrap` repeats (the sampler's REPEAT);
// otherwise the outermost pair is extrapolated linearly.
struct AxisTaps {
  std::vector<uint32_t> i0, i1;
  std::vector<float> f;
};
void axis_taps(uint32_t n_src, uint32_t n_dst, bool wrap, AxisTaps& t) {
  t.i0.resize(n_dst);
  t.i1.resize(n_dst);
  t.f.resize(n_dst);
  for (uint32_t x = 0; x < n_dst; ++x) {
    const double s = (double(x) + 0.5) * double(n_src) / double(n_dst) - 0.5;
    const double fl = std::floor(s);
    int64_t a = int64_t(fl), b = a + 1;
    t.f[x] = float(s - fl);
    if (wrap) {
      a = ((a % int64_t(n_src)) + int64_t(n_src)) % int64_t(n_src);
      b = ((b % int64_t(n_src)) + int64_t(n_src)) % int64_t(n_src);
    } else if (n_src == 1) {
      a = b = 0;
    } else if (a < 0 || b > int64_t(n_src) - 1) {
      // Past the outer texel centres: extrapolate linearly from the two outermost texels,
      // the same continuation as reduce()'s point reflection.
      a = a < 0 ? 0 : int64_t(n_src) - 2;
      b = a + 1;
      t.f[x] = float(s - double(a));
    }
    t.i0[x] = uint32_t(a);
    t.i1[x] = uint32_t(b);
  }
}

// Bilinear magnification of `g` into `out` (w x h), plus `add` if given.
void expand_add(const Plane& g, float* out, uint32_t w, uint32_t h, const float* add, AxisTaps& tx,
                AxisTaps& ty) {
  axis_taps(g.w, w, false, tx);
  axis_taps(g.h, h, false, ty);
  for (uint32_t y = 0; y < h; ++y) {
    const float* r0 = g.v + size_t(ty.i0[y]) * g.w;
    const float* r1 = g.v + size_t(ty.i1[y]) * g.w;
    const float fy = ty.f[y];
    float* o = out + size_t(y) * w;
    const float* ad = add ? add + size_t(y) * w : nullptr;
    for (uint32_t x = 0; x < w; ++x) {
      const float a = r0[tx.i0[x]] + (r0[tx.i1[x]] - r0[tx.i0[x]]) * tx.f[x];
      const float b = r1[tx.i0[x]] + (r1[tx.i1[x]] - r1[tx.i0[x]]) * tx.f[x];
      o[x] = a + (b - a) * fy + (ad ? ad[x] : 0.0f);
    }
  }
}

// log2 and exp2 to about 1e-4 relative error (polynomial on the mantissa / fraction): the
// elevation is a perceptual heuristic clamped to [1, 10], and these are its inner loop.
inline float fast_log2(float x) {
  uint32_t bits;
  std::memcpy(&bits, &x, 4);
  const float e = float(int32_t((bits >> 23) & 0xFF) - 127);
  bits = (bits & 0x007FFFFFu) | 0x3F800000u;  // mantissa in [1, 2)
  float m;
  std::memcpy(&m, &bits, 4);
  const float t = m - 1.0f;  // log2(1 + t), cubic
  return e + t * (1.44254494f + t * (-0.71814525f + t * 0.27560029f));
}
inline float fast_exp2(float x) {
  x = std::clamp(x, -126.0f, 126.0f);
  const float fl = std::floor(x);
  const float f = x - fl;  // 2^f on [0, 1), cubic
  const float p = 1.0f + f * (0.69583356f + f * (0.22606716f + f * 0.07944023f));
  uint32_t bits;
  std::memcpy(&bits, &p, 4);
  bits += uint32_t(int32_t(fl)) << 23;
  float out;
  std::memcpy(&out, &bits, 4);
  return out;
}

// Daly's masking (1 + (0.0153 (392.498 c)^0.7)^4)^(1/4); since 0.0153 · 392.498^0.7 = 1.0006
// it is (1 + k c^2.8)^(1/4) with k = 0.0153^4 · 392.498^2.8: one fast power per texel.
inline float masking_fast(float c, float k) {
  if (c <= 1e-6f) return 1.0f;
  const float x = k * fast_exp2(2.8f * fast_log2(c));
  return std::sqrt(std::sqrt(1.0f + x));
}

// Buffers reused across bands and levels: on this kind of machine fresh pages cost more than
// the arithmetic, so nothing is reallocated once the largest level has been seen.
struct ElevationWorkspace {
  static constexpr uint32_t kMaxBands = 16;
  std::vector<float> pyr[kMaxBands + 1];  // Gaussian pyramid, pyr[0] = luminance
  std::vector<float> num[kMaxBands], den[kMaxBands];
  std::vector<float> up, tmp, acc_n[2], acc_d[2];
  std::vector<float> row;
  AxisTaps tx, ty;
};

void elevation_into(const float* lum, uint32_t width, uint32_t height, const ElevationParams& p,
                    ElevationWorkspace& ws, float* out) {
  const size_t n0 = size_t(width) * height;
  const float ppd = p.viewing.pixels_per_degree();
  const float lref = p.viewing.reference_luminance;
  const float s_peak = perception::csf_peak(lref);
  const float kmask = std::pow(0.0153f, 4.0f) * std::pow(392.498f, 2.8f);
  double mean = 0;
  for (size_t i = 0; i < n0; ++i) mean += lum[i];
  mean /= double(std::max<size_t>(1, n0));
  const float floor_l = float(0.01 * mean) + 1e-5f;  // low-pass floor: no contrast blow-up in black

  ws.pyr[0].assign(lum, lum + n0);
  uint32_t dims[ElevationWorkspace::kMaxBands + 1][2];
  dims[0][0] = width;
  dims[0][1] = height;
  const uint32_t max_bands = std::min(p.max_bands, ElevationWorkspace::kMaxBands);
  uint32_t bands = 0;
  for (uint32_t k = 0; k < max_bands && (dims[k][0] > 1 || dims[k][1] > 1); ++k) {
    const uint32_t w = dims[k][0], h = dims[k][1];
    const uint32_t lw = std::max(1u, w / 2), lh = std::max(1u, h / 2);
    dims[k + 1][0] = lw;
    dims[k + 1][1] = lh;
    ws.pyr[k + 1].resize(size_t(lw) * lh);
    reduce(Plane{ws.pyr[k].data(), w, h}, ws.pyr[k + 1].data(), lw, lh, ws.tmp, ws.row);
    ws.up.resize(size_t(w) * h);
    expand_add(Plane{ws.pyr[k + 1].data(), lw, lh}, ws.up.data(), w, h, nullptr, ws.tx, ws.ty);
    const float f = ppd / (float(1u << (k + 1)) * 1.41421356f);
    const float s_abs = perception::csf_barten(f, lref);
    (void)s_peak;
    ws.num[k].resize(size_t(w) * h);
    ws.den[k].resize(size_t(w) * h);
    float* nk = ws.num[k].data();
    float* dk = ws.den[k].data();
    const float* gv = ws.pyr[k].data();
    const float* up = ws.up.data();
    for (size_t i = 0, n = size_t(w) * h; i < n; ++i) {
      const float c = std::fabs(gv[i] - up[i]) / std::max(up[i], floor_l) * s_abs;
      dk[i] = c;
      nk[i] = c * masking_fast(c, kmask);
    }
    bands = k + 1;
  }
  if (bands == 0) {
    std::fill(out, out + n0, 1.0f);
    return;
  }
  // Coarse to fine: bring the running sums up one band at a time and add the band's own.
  const float* an = ws.num[bands - 1].data();
  const float* ad = ws.den[bands - 1].data();
  for (uint32_t b = bands - 1; b-- > 0;) {
    const uint32_t w = dims[b][0], h = dims[b][1], cw = dims[b + 1][0], ch = dims[b + 1][1];
    std::vector<float>& on = ws.acc_n[b & 1];
    std::vector<float>& od = ws.acc_d[b & 1];
    on.resize(size_t(w) * h);
    od.resize(size_t(w) * h);
    expand_add(Plane{an, cw, ch}, on.data(), w, h, ws.num[b].data(), ws.tx, ws.ty);
    expand_add(Plane{ad, cw, ch}, od.data(), w, h, ws.den[b].data(), ws.tx, ws.ty);
    an = on.data();
    ad = od.data();
  }
  for (size_t i = 0; i < n0; ++i) out[i] = std::clamp((1.0f + an[i]) / (1.0f + ad[i]), 1.0f, p.max_elevation);
}

}  // namespace

GreyImage luminance_image(const ImageF& image) {
  GreyImage g(image.width, image.height);
  for (size_t i = 0; i < g.v.size(); ++i) {
    const float* t = &image.texels[i * 4];
    g.v[i] = perception::luminance(t[0], t[1], t[2]);
  }
  return g;
}

GreyImage elevation_map(const GreyImage& lum, const ElevationParams& p) {
  ElevationWorkspace ws;
  GreyImage out(lum.width, lum.height);
  elevation_into(lum.v.data(), lum.width, lum.height, p, ws, out.v.data());
  return out;
}

namespace {
// Everything the table needs besides the workspace, kept per thread so that a content
// pipeline cooking thousands of textures pays for fresh pages once, not per texture.
struct TableWorkspace {
  ElevationWorkspace elevation;
  std::vector<float> lum, elev, min_e;
  std::vector<std::vector<float>> ye;  // per level: (Y, E) interleaved for the pair loop
};
}  // namespace

namespace {
// S(m, j) for every m < j (or m <= j with `diagonal`) of one approximation chain against the
// reference: `ref[m]` holds the reference level m's (Y, E) interleaved, `src[j]` the shown
// level j's (Y, E) (E always the reference's: masking is by the original content).
void spatial_pairs(const std::vector<ImageF>& levels, const std::vector<float>& luminance_mean,
                   const std::vector<std::vector<float>>& ref, const std::vector<std::vector<float>>& src,
                   bool diagonal, TableWorkspace& tw, float* out) {
  const uint32_t n = uint32_t(levels.size());
  AxisTaps& tx = tw.elevation.tx;
  AxisTaps& ty = tw.elevation.ty;
  std::vector<float>& min_e = tw.min_e;  // per texel of level m: min(E_m, E_m+1↑m, ..., E_j↑m)
  size_t k = 0;
  for (uint32_t m = 0; m < n; ++m) {
    const uint32_t wm = levels[m].width, hm = levels[m].height;
    const uint32_t j0 = diagonal ? m : m + 1;
    const float mean = luminance_mean[m];
    if (mean < 1e-6f) {  // a black level shows no error: S stays 0
      for (uint32_t j = j0; j < n; ++j) out[k++] = 0.0f;
      continue;
    }
    const float* src_m = ref[m].data();
    min_e.resize(size_t(wm) * hm);
    for (size_t i = 0; i < min_e.size(); ++i) min_e[i] = src_m[2 * i + 1];
    for (uint32_t j = j0; j < n; ++j) {
      const uint32_t wj = levels[j].width, hj = levels[j].height;
      axis_taps(wj, wm, true, tx);
      axis_taps(hj, hm, true, ty);
      const float* src_j = src[j].data();
      double sum = 0;
      for (uint32_t y = 0; y < hm; ++y) {
        const float* r0 = src_j + size_t(ty.i0[y]) * wj * 2;
        const float* r1 = src_j + size_t(ty.i1[y]) * wj * 2;
        const float fy = ty.f[y];
        const float* rm = src_m + size_t(y) * wm * 2;
        float* me = &min_e[size_t(y) * wm];
        float row = 0;
        for (uint32_t x = 0; x < wm; ++x) {
          const uint32_t a = tx.i0[x] * 2, b = tx.i1[x] * 2;
          const float fx = tx.f[x];
          const float y0 = r0[a] + (r0[b] - r0[a]) * fx, y1 = r1[a] + (r1[b] - r1[a]) * fx;
          const float e0 = r0[a + 1] + (r0[b + 1] - r0[a + 1]) * fx;
          const float e1 = r1[a + 1] + (r1[b + 1] - r1[a + 1]) * fx;
          const float yj = y0 + (y1 - y0) * fy;
          me[x] = std::min(me[x], e0 + (e1 - e0) * fy);
          row += std::fabs(rm[2 * x] - yj) / me[x];
        }
        sum += row;
      }
      out[k++] = float(sum / (double(wm) * hm) / mean);
    }
  }
}
}  // namespace

SpatialTable compute_spatial_table(const std::vector<ImageF>& levels, const ElevationParams& p,
                                   std::vector<GreyImage>* elevation_maps,
                                   const std::vector<const std::vector<ImageF>*>& approximations,
                                   std::vector<ApproximationTable>* approximation_tables) {
  thread_local TableWorkspace tw;
  SpatialTable t;
  t.levels = uint32_t(levels.size());
  t.elevation_mean.resize(t.levels);
  t.luminance_mean.resize(t.levels);
  t.spatial.assign(SpatialTable::pair_count(t.levels), 0.0f);

  if (tw.ye.size() < t.levels) tw.ye.resize(t.levels);
  if (elevation_maps) elevation_maps->clear();
  for (uint32_t m = 0; m < t.levels; ++m) {
    const ImageF& img = levels[m];
    const size_t n = img.texel_count();
    tw.lum.resize(n);
    tw.elev.resize(n);
    for (size_t i = 0; i < n; ++i) {
      const float* c = &img.texels[i * 4];
      tw.lum[i] = perception::luminance(c[0], c[1], c[2]);
    }
    elevation_into(tw.lum.data(), img.width, img.height, p, tw.elevation, tw.elev.data());
    std::vector<float>& ye = tw.ye[m];
    ye.resize(n * 2);
    double sy = 0, se = 0;
    for (size_t i = 0; i < n; ++i) {
      ye[2 * i] = tw.lum[i];
      ye[2 * i + 1] = tw.elev[i];
      sy += tw.lum[i];
      se += tw.elev[i];
    }
    t.luminance_mean[m] = float(sy / double(n));
    t.elevation_mean[m] = float(se / double(n));
    if (elevation_maps) {
      GreyImage e(img.width, img.height);
      e.v.assign(tw.elev.begin(), tw.elev.begin() + long(n));
      elevation_maps->push_back(std::move(e));
    }
  }
  tw.ye.resize(t.levels);
  spatial_pairs(levels, t.luminance_mean, tw.ye, tw.ye, false, tw, t.spatial.data());

  if (approximation_tables) approximation_tables->clear();
  for (const std::vector<ImageF>* chain : approximations) {
    TRIAGE_ASSERT(chain && chain->size() == levels.size(),
                  "an approximation chain has the reference's levels");
    ApproximationTable a;
    a.levels = t.levels;
    a.luminance_mean.resize(t.levels);
    a.spatial.assign(ApproximationTable::value_count(t.levels), 0.0f);
    std::vector<std::vector<float>> shown(t.levels);  // decoded Y with the reference's E
    for (uint32_t m = 0; m < t.levels; ++m) {
      const ImageF& img = (*chain)[m];
      TRIAGE_ASSERT(img.width == levels[m].width && img.height == levels[m].height, "same level sizes");
      const size_t n = img.texel_count();
      shown[m].resize(n * 2);
      double sy = 0;
      for (size_t i = 0; i < n; ++i) {
        const float* c = &img.texels[i * 4];
        shown[m][2 * i] = perception::luminance(c[0], c[1], c[2]);
        shown[m][2 * i + 1] = tw.ye[m][2 * i + 1];
        sy += shown[m][2 * i];
      }
      a.luminance_mean[m] = float(sy / double(std::max<size_t>(n, 1)));
    }
    spatial_pairs(levels, t.luminance_mean, tw.ye, shown, true, tw, a.spatial.data());
    if (approximation_tables) approximation_tables->push_back(std::move(a));
  }
  return t;
}

}  // namespace triage::content

namespace triage::content {

PeriodicBoxMean::PeriodicBoxMean(const GreyImage& map) : w_(map.width), h_(map.height) {
  sat_.assign(size_t(w_ + 1) * (h_ + 1), 0.0);
  for (uint32_t y = 0; y < h_; ++y) {
    double row = 0;
    for (uint32_t x = 0; x < w_; ++x) {
      row += map.at(x, y);
      sat_[size_t(y + 1) * (w_ + 1) + x + 1] = sat_[size_t(y) * (w_ + 1) + x + 1] + row;
    }
  }
}

double PeriodicBoxMean::integral(double x, double y) const {
  // Whole periods plus the remainder, along each axis (bilinear within a texel).
  auto split = [](double v, uint32_t n, int64_t* whole, double* rest) {
    const double q = std::floor(v / n);
    *whole = int64_t(q);
    *rest = v - q * n;
  };
  int64_t qx, qy;
  double rx, ry;
  split(x, w_, &qx, &rx);
  split(y, h_, &qy, &ry);
  auto sat_frac = [&](double fx, double fy) {  // sat at fractional texel coordinates
    const uint32_t x0 = std::min(uint32_t(fx), w_), y0 = std::min(uint32_t(fy), h_);
    const uint32_t x1 = std::min(x0 + 1, w_), y1 = std::min(y0 + 1, h_);
    const double tx = fx - x0, ty = fy - y0;
    const double a = at(x0, y0) + (at(x1, y0) - at(x0, y0)) * tx;
    const double b = at(x0, y1) + (at(x1, y1) - at(x0, y1)) * tx;
    return a + (b - a) * ty;
  };
  const double total = at(w_, h_);
  return double(qx) * double(qy) * total + double(qx) * sat_frac(w_, ry) + double(qy) * sat_frac(rx, h_) +
         sat_frac(rx, ry);
}

float PeriodicBoxMean::mean(float u0, float v0, float u1, float v1) const {
  if (w_ == 0) return 1.0f;
  const double x0 = double(u0) * w_, x1 = double(u1) * w_, y0 = double(v0) * h_, y1 = double(v1) * h_;
  const double area = (x1 - x0) * (y1 - y0);
  if (area <= 1e-9) {  // degenerate box: the value at the point
    const uint32_t px = uint32_t(((int64_t(std::floor(x0)) % w_) + w_) % w_);
    const uint32_t py = uint32_t(((int64_t(std::floor(y0)) % h_) + h_) % h_);
    return float((at(px + 1, py + 1) - at(px, py + 1) - at(px + 1, py) + at(px, py)));
  }
  const double s = integral(x1, y1) - integral(x0, y1) - integral(x1, y0) + integral(x0, y0);
  return float(s / area);
}

}  // namespace triage::content
