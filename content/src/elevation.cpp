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

// Bilinear magnification of `g` into `out` (w x h), plus `add` if given. `wrap`: REPEAT, as the
// sampler shows a coarser level in place of a finer one; otherwise the pyramid's linear
// continuation past the outer texels.
void expand_add(const Plane& g, float* out, uint32_t w, uint32_t h, const float* add, AxisTaps& tx,
                AxisTaps& ty, bool wrap = false) {
  axis_taps(g.w, w, wrap, tx);
  axis_taps(g.h, h, wrap, ty);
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
inline float masking_fast(float c, float k, float power = 2.8f) {
  if (c <= 1e-6f) return 1.0f;
  const float x = k * fast_exp2(power * fast_log2(c));
  return std::sqrt(std::sqrt(1.0f + x));
}

// The contrast pyramid of one image (Peli 1990): per band k the signed band-pass G_k − ↑G_k+1 and
// the local low-pass it is a contrast of (floored at 1 % of the image mean so that black areas do
// not blow contrast up), plus the low-pass left below the last band.
struct Bands {
  static constexpr uint32_t kMaxBands = 16;
  uint32_t count = 0;
  uint32_t dims[kMaxBands + 1][2] = {};
  std::vector<float> band[kMaxBands], low[kMaxBands];
  // The band's magnitude with phase uncertainty: |band| blurred by [1 2 1]/4 each way, so that a
  // masker counts over its whole cycle and not only at its crests (a grating's band-pass passes
  // through zero twice a period; the masking it gives does not).
  std::vector<float> magnitude[kMaxBands];
  std::vector<float> residual;  // G_count, dims[count]
};

// [1 2 1]/4 each way with clamped borders.
void blur121(const float* in, uint32_t w, uint32_t h, std::vector<float>& tmp, float* out) {
  tmp.resize(size_t(w) * h);
  for (uint32_t y = 0; y < h; ++y) {
    const float* r = in + size_t(y) * w;
    float* o = tmp.data() + size_t(y) * w;
    for (uint32_t x = 0; x < w; ++x) {
      const float l = r[x > 0 ? x - 1 : 0], c = r[x], rr = r[x + 1 < w ? x + 1 : x];
      o[x] = 0.25f * (l + rr) + 0.5f * c;
    }
  }
  for (uint32_t y = 0; y < h; ++y) {
    const float* a = tmp.data() + size_t(y > 0 ? y - 1 : 0) * w;
    const float* c = tmp.data() + size_t(y) * w;
    const float* b = tmp.data() + size_t(y + 1 < h ? y + 1 : y) * w;
    float* o = out + size_t(y) * w;
    for (uint32_t x = 0; x < w; ++x) o[x] = 0.25f * (a[x] + b[x]) + 0.5f * c[x];
  }
}

// Buffers reused across bands and levels: on this kind of machine fresh pages cost more than
// the arithmetic, so nothing is reallocated once the largest level has been seen.
struct ElevationWorkspace {
  std::vector<float> pyr[Bands::kMaxBands + 1];  // Gaussian pyramid, pyr[0] = luminance
  std::vector<float> num[Bands::kMaxBands + 1], den[Bands::kMaxBands + 1];
  std::vector<float> acc_n[2], acc_d[2];
  std::vector<float> tmp, row;
  Bands bands;  // elevation_into's own decomposition
  AxisTaps tx, ty;
};

float low_floor(const float* lum, size_t n) {
  double mean = 0;
  for (size_t i = 0; i < n; ++i) mean += lum[i];
  mean /= double(std::max<size_t>(1, n));
  return float(0.01 * mean) + 1e-5f;
}

void decompose(const float* lum, uint32_t width, uint32_t height, uint32_t max_bands, float floor_l,
               ElevationWorkspace& ws, Bands& out) {
  const size_t n0 = size_t(width) * height;
  ws.pyr[0].assign(lum, lum + n0);
  out.dims[0][0] = width;
  out.dims[0][1] = height;
  max_bands = std::min(max_bands, Bands::kMaxBands);
  uint32_t k = 0;
  for (; k < max_bands && (out.dims[k][0] > 1 || out.dims[k][1] > 1); ++k) {
    const uint32_t w = out.dims[k][0], h = out.dims[k][1];
    const uint32_t lw = std::max(1u, w / 2), lh = std::max(1u, h / 2);
    out.dims[k + 1][0] = lw;
    out.dims[k + 1][1] = lh;
    ws.pyr[k + 1].resize(size_t(lw) * lh);
    reduce(Plane{ws.pyr[k].data(), w, h}, ws.pyr[k + 1].data(), lw, lh, ws.tmp, ws.row);
    std::vector<float>& lo = out.low[k];
    std::vector<float>& bp = out.band[k];
    lo.resize(size_t(w) * h);
    bp.resize(size_t(w) * h);
    expand_add(Plane{ws.pyr[k + 1].data(), lw, lh}, lo.data(), w, h, nullptr, ws.tx, ws.ty);
    const float* gv = ws.pyr[k].data();
    std::vector<float>& mag = out.magnitude[k];
    mag.resize(size_t(w) * h);
    for (size_t i = 0, n = size_t(w) * h; i < n; ++i) {
      bp[i] = gv[i] - lo[i];
      lo[i] = std::max(lo[i], floor_l);
      mag[i] = std::fabs(bp[i]);
    }
    blur121(mag.data(), w, h, ws.tmp, mag.data());
  }
  out.count = k;
  out.residual.assign(ws.pyr[k].begin(), ws.pyr[k].end());
}

// Bring per-band (num, den) sums from the coarsest band to band 0's resolution, adding each
// band's own on the way (bilinear expansion), and write num / den clamped to [1, max] — or
// `none` where num is below `eps` (no contrast there to weigh the bands by).
void combine_bands(const Bands& b, uint32_t coarsest, ElevationWorkspace& ws, float eps, float none,
                   float max_e, float* out) {
  const float* an = ws.num[coarsest].data();
  const float* ad = ws.den[coarsest].data();
  for (uint32_t k = coarsest; k-- > 0;) {
    const uint32_t w = b.dims[k][0], h = b.dims[k][1], cw = b.dims[k + 1][0], ch = b.dims[k + 1][1];
    std::vector<float>& on = ws.acc_n[k & 1];
    std::vector<float>& od = ws.acc_d[k & 1];
    on.resize(size_t(w) * h);
    od.resize(size_t(w) * h);
    expand_add(Plane{an, cw, ch}, on.data(), w, h, ws.num[k].data(), ws.tx, ws.ty);
    expand_add(Plane{ad, cw, ch}, od.data(), w, h, ws.den[k].data(), ws.tx, ws.ty);
    an = on.data();
    ad = od.data();
  }
  const size_t n0 = size_t(b.dims[0][0]) * b.dims[0][1];
  for (size_t i = 0; i < n0; ++i)
    out[i] = an[i] < eps ? none : std::clamp(an[i] / std::max(ad[i], 1e-30f), 1.0f, max_e);
}

// Band k's entries of the pooled sums: f(i, &num, &den) for each of its texels.
template <class F>
void band_terms(const Bands& b, uint32_t k, ElevationWorkspace& ws, F&& f) {
  const size_t n = size_t(b.dims[k][0]) * b.dims[k][1];
  ws.num[k].resize(n);
  ws.den[k].resize(n);
  float* nk = ws.num[k].data();
  float* dk = ws.den[k].data();
  for (size_t i = 0; i < n; ++i) f(i, nk + i, dk + i);
}

// Per band of the viewing setup: the absolute CSF sensitivity at the band's centre frequency and
// the CSF's threshold factor there, S_peak / S(f_k).
struct BandConstants {
  float s_abs[Bands::kMaxBands] = {};
  float csf_factor[Bands::kMaxBands] = {};
  float csf_max = 1;  // largest factor over the analysed bands
  float kmask = 0;
  // The tables' error elevation: Daly's F with the table's slope (k, 4 · slope), the CSF factor
  // raised to the table's exponent, its largest value.
  float table_k = 0, table_power = 2.8f, table_csf[Bands::kMaxBands] = {}, table_csf_max = 1;
  explicit BandConstants(const ElevationParams& p) {
    const float ppd = p.viewing.pixels_per_degree();
    const float lref = p.viewing.reference_luminance;
    const float s_peak = perception::csf_peak(lref);
    for (uint32_t k = 0; k < Bands::kMaxBands; ++k) {
      const float f = ppd / (float(1u << (k + 1)) * 1.41421356f);
      s_abs[k] = perception::csf_barten(f, lref);
      csf_factor[k] = std::max(1.0f, s_peak / std::max(s_abs[k], 1e-6f));
      if (k < p.max_bands) csf_max = std::max(csf_max, csf_factor[k]);
    }
    kmask = std::pow(0.0153f, 4.0f) * std::pow(392.498f, 2.8f);
    // (1 + c^(4 s))^(1/4): no elevation below one threshold unit, slope s above (Daly's
    // constants put the onset at c = 1.0006 for his slope 0.7; kept at 1 for any slope).
    table_power = 4.0f * p.table.masking_slope;
    table_k = 1.0f;
    for (uint32_t k = 0; k < Bands::kMaxBands; ++k) {
      table_csf[k] = std::pow(csf_factor[k], p.table.csf_exponent);
      if (k < p.max_bands) table_csf_max = std::max(table_csf_max, table_csf[k]);
    }
  }
};

// The masker map of an image from its contrast pyramid: per band the texture's contrast in
// threshold units c_k weighs Daly's elevation F(c_k), E = (1 + Σ c_k e_k) / (1 + Σ c_k), the
// unit weight at elevation 1 (the coarsest entry) standing for "no masker".
void elevation_from_bands(const Bands& b, const BandConstants& bc, float max_e, ElevationWorkspace& ws,
                          float* out) {
  if (b.count == 0) {
    std::fill(out, out + size_t(b.dims[0][0]) * b.dims[0][1], 1.0f);
    return;
  }
  for (uint32_t k = 0; k < b.count; ++k) {
    const float* bp = b.band[k].data();
    const float* lo = b.low[k].data();
    const float s = bc.s_abs[k];
    band_terms(b, k, ws, [&](size_t i, float* num, float* den) {
      const float c = std::fabs(bp[i]) / lo[i] * s;
      *den = c;
      *num = c * masking_fast(c, bc.kmask);
    });
  }
  const size_t nc = size_t(b.dims[b.count][0]) * b.dims[b.count][1];
  ws.num[b.count].assign(nc, 1.0f);
  ws.den[b.count].assign(nc, 1.0f);
  combine_bands(b, b.count, ws, 0.0f, 1.0f, max_e, out);
}

void elevation_into(const float* lum, uint32_t width, uint32_t height, const ElevationParams& p,
                    ElevationWorkspace& ws, float* out) {
  decompose(lum, width, height, p.max_bands, low_floor(lum, size_t(width) * height), ws, ws.bands);
  elevation_from_bands(ws.bands, BandConstants(p), p.max_elevation, ws, out);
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
  std::vector<float> lum, elev, min_e, shown, pair_e, residual, shown_o1, shown_o2;
  std::vector<std::vector<float>> ref_opp;  // per level: the reference's opponent channels, o1 then o2
  std::vector<std::vector<float>> y;        // per level: the reference's luminance
  std::vector<Bands> ref_bands;             // per level: the reference's contrast pyramid
  std::vector<float> ref_floor;             // per level: its low-pass floor
  Bands shown_bands;
};

// The elevation an error sees where the reference R is shown as the approximation A (both at
// R's level size): per band k of the error R_k − A_k, weight w_k = its contrast |R_k − A_k| / R's
// local low-pass, elevation e_k = (S_peak / S(f_k)) · F(min(c^R_k, c^A_k)), with c the band's
// masker contrast in threshold units and the minimum because a masker that only one of the
// two images holds does not hide the difference between them (a blurred level holds none of the
// detail it lost). Below the last band the error's low-pass gets elevation 1. Pooled per texel
// as what passes the thresholds, E = Σ w_k / Σ (w_k / e_k): the least masked band of the error
// dominates. `shown` null: A holds no content in any band (levels far coarser than R), and
// `shown_residual` is its low-pass at R's coarsest band size.
void pair_elevation(const Bands& r, const Bands* shown, const float* shown_residual, const BandConstants& bc,
                    float floor_l, float max_e, ElevationWorkspace& ws, float* out) {
  for (uint32_t k = 0; k < r.count; ++k) {
    const float* rb = r.band[k].data();
    const float* lo = r.low[k].data();
    const float s = bc.s_abs[k], csf = bc.table_csf[k];
    if (!shown) {
      band_terms(r, k, ws, [&](size_t i, float* num, float* den) {
        *num = std::fabs(rb[i]) / lo[i];
        *den = *num / csf;
      });
      continue;
    }
    const float* ab = shown->band[k].data();
    const float* rm = r.magnitude[k].data();
    const float* am = shown->magnitude[k].data();
    band_terms(r, k, ws, [&](size_t i, float* num, float* den) {
      const float inv = 1.0f / lo[i];
      const float c = std::min(rm[i], am[i]) * inv * s;
      *num = std::fabs(rb[i] - ab[i]) * inv;
      *den = *num / (csf * std::min(masking_fast(c, bc.table_k, bc.table_power), max_e));
    });
  }
  const uint32_t kc = r.count;
  const size_t nc = size_t(r.dims[kc][0]) * r.dims[kc][1];
  ws.num[kc].resize(nc);
  ws.den[kc].resize(nc);
  const float* rr = r.residual.data();
  const float* ar = shown ? shown->residual.data() : shown_residual;
  for (size_t i = 0; i < nc; ++i) {
    const float w = std::fabs(rr[i] - ar[i]) / std::max(rr[i], floor_l);
    ws.num[kc][i] = w;
    ws.den[kc][i] = w;
  }
  combine_bands(r, kc, ws, 1e-7f, max_e * bc.table_csf_max, max_e * bc.table_csf_max, out);
}

// S(m, j) for every m < j (or m <= j with `diagonal`) of one approximation chain against the
// reference: `shown[j]` is the luminance of the chain's level j (the reference's own for the
// plain table, the decoded format's for an approximation).
void spatial_pairs(const std::vector<ImageF>& levels, const std::vector<float>& luminance_mean,
                   const std::vector<std::vector<float>>& shown,
                   const std::vector<std::vector<float>>* shown_opp, bool diagonal, const ElevationParams& p,
                   const BandConstants& bc, TableWorkspace& tw, float* out) {
  const float chroma = shown_opp ? p.table.chroma_weight : 0.0f;
  const uint32_t n = uint32_t(levels.size());
  ElevationWorkspace& ws = tw.elevation;
  std::vector<float>& min_e = tw.min_e;  // per texel of level m: min over the chain's E so far
  size_t k = 0;
  for (uint32_t m = 0; m < n; ++m) {
    const uint32_t wm = levels[m].width, hm = levels[m].height;
    const size_t nm = size_t(wm) * hm;
    const uint32_t j0 = diagonal ? m : m + 1;
    const float mean = luminance_mean[m];
    if (mean < 1e-6f) {  // a black level shows no error: S stays 0
      for (uint32_t j = j0; j < n; ++j) out[k++] = 0.0f;
      continue;
    }
    const Bands& r = tw.ref_bands[m];
    const float* ym = tw.y[m].data();
    min_e.assign(nm, p.table.max_masking * bc.table_csf_max);
    tw.shown.resize(nm);
    tw.pair_e.resize(nm);
    for (uint32_t j = j0; j < n; ++j) {
      const uint32_t wj = levels[j].width, hj = levels[j].height;
      expand_add(Plane{shown[j].data(), wj, hj}, tw.shown.data(), wm, hm, nullptr, ws.tx, ws.ty, true);
      if (shown_opp && chroma > 0) {  // the opponent channels, magnified as the sampler does (linear values)
        tw.shown_o1.resize(nm);
        tw.shown_o2.resize(nm);
        expand_add(Plane{(*shown_opp)[j].data(), wj, hj}, tw.shown_o1.data(), wm, hm, nullptr, ws.tx, ws.ty,
                   true);
        expand_add(Plane{(*shown_opp)[j].data() + size_t(wj) * hj, wj, hj}, tw.shown_o2.data(), wm, hm,
                   nullptr, ws.tx, ws.ty, true);
      }
      // A level more than one octave past the analysed bands holds no content in them: its
      // pyramid is not built, only its low-pass at the coarsest band's size (exactly the
      // sampler's magnification of level j to that size).
      if (j - m <= r.count + 1) {
        decompose(tw.shown.data(), wm, hm, r.count, tw.ref_floor[m], ws, tw.shown_bands);
        pair_elevation(r, &tw.shown_bands, nullptr, bc, tw.ref_floor[m], p.table.max_masking, ws,
                       tw.pair_e.data());
      } else {
        const uint32_t rw = r.dims[r.count][0], rh = r.dims[r.count][1];
        tw.residual.resize(size_t(rw) * rh);
        expand_add(Plane{shown[j].data(), wj, hj}, tw.residual.data(), rw, rh, nullptr, ws.tx, ws.ty, true);
        pair_elevation(r, nullptr, tw.residual.data(), bc, tw.ref_floor[m], p.table.max_masking, ws,
                       tw.pair_e.data());
      }
      double sum = 0;
      const bool chain = p.table.chain_minimum;
      const float pool = p.table.pooling;
      const float* ro = chroma > 0 ? tw.ref_opp[m].data() : nullptr;
      for (uint32_t y = 0; y < hm; ++y) {
        const size_t o = size_t(y) * wm;
        float row = 0;
        for (uint32_t x = 0; x < wm; ++x) {
          float& me = min_e[o + x];
          me = chain ? std::min(me, tw.pair_e[o + x]) : tw.pair_e[o + x];
          float err = std::fabs(ym[o + x] - tw.shown[o + x]);
          if (ro) {
            const float d1 = ro[o + x] - tw.shown_o1[o + x], d2 = ro[nm + o + x] - tw.shown_o2[o + x];
            err += chroma * std::sqrt(d1 * d1 + d2 * d2);
          }
          const float v = err / me;
          row += pool == 1.0f ? v : (v > 0 ? fast_exp2(pool * fast_log2(v)) : 0.0f);
        }
        sum += row;
      }
      // Non-decreasing in j: at the last few levels a coarser one can sit closer to the
      // original than a finer one (a 1×1 mean against a 2×2 level's bilinear ramps), and the
      // allocator takes every step down the chain as a loss.
      const float sj =
          float((pool == 1.0f ? sum / double(nm) : std::pow(sum / double(nm), 1.0 / pool)) / mean);
      out[k] = j > j0 ? std::max(sj, out[k - 1]) : sj;
      ++k;
    }
  }
}
}  // namespace

namespace {
// The opponent channels of a linear image, red–green O1 = R − G then blue–yellow
// O2 = B − (R + G) / 2, one plane after the other.
void opponent_channels(const ImageF& img, std::vector<float>& out) {
  const size_t n = img.texel_count();
  out.resize(2 * n);
  for (size_t i = 0; i < n; ++i) {
    const float* c = &img.texels[i * 4];
    out[i] = c[0] - c[1];
    out[n + i] = c[2] - 0.5f * (c[0] + c[1]);
  }
}

// The mean of each quarter of `y` over the whole mean, darkest first (`tmp` is partitioned at
// the quarter boundaries, not sorted).
void quartile_means(const std::vector<float>& y, std::vector<float>& tmp, float* out) {
  tmp.assign(y.begin(), y.end());
  const size_t n = tmp.size();
  size_t bound[5];
  for (size_t q = 0; q <= 4; ++q) bound[q] = q * n / 4;
  for (size_t q = 1; q < 4; ++q)  // each boundary within the part the previous one left above it
    if (bound[q] > bound[q - 1] && bound[q] < n)
      std::nth_element(tmp.begin() + long(bound[q - 1]), tmp.begin() + long(bound[q]), tmp.end());
  double total = 0;
  for (float v : tmp) total += v;
  const double mean = total / double(std::max<size_t>(n, 1));
  for (size_t q = 0; q < 4; ++q) {
    // (fewer than 4 texels: a quarter is the one texel at its boundary)
    const size_t a = std::min(bound[q], n - 1), b = std::max(a + 1, bound[q + 1]);
    double sum = 0;
    for (size_t i = a; i < b; ++i) sum += tmp[i];
    out[q] = mean > 1e-9 ? float(sum / double(b - a) / mean) : 0.0f;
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
  t.pooling = p.table.pooling;
  t.elevation_mean.resize(t.levels);
  t.luminance_mean.resize(t.levels);
  t.luminance_quartiles.resize(size_t(t.levels) * 4);
  t.spatial.assign(SpatialTable::pair_count(t.levels), 0.0f);

  const BandConstants bc(p);
  if (tw.y.size() < t.levels) tw.y.resize(t.levels);
  if (tw.ref_bands.size() < t.levels) tw.ref_bands.resize(t.levels);
  tw.ref_floor.resize(t.levels);
  if (elevation_maps) elevation_maps->clear();
  for (uint32_t m = 0; m < t.levels; ++m) {
    const ImageF& img = levels[m];
    const size_t n = img.texel_count();
    std::vector<float>& y = tw.y[m];
    y.resize(n);
    tw.elev.resize(n);
    for (size_t i = 0; i < n; ++i) {
      const float* c = &img.texels[i * 4];
      y[i] = perception::luminance(c[0], c[1], c[2]);
    }
    tw.ref_floor[m] = low_floor(y.data(), n);
    decompose(y.data(), img.width, img.height, p.max_bands, tw.ref_floor[m], tw.elevation, tw.ref_bands[m]);
    elevation_from_bands(tw.ref_bands[m], bc, p.max_elevation, tw.elevation, tw.elev.data());
    double sy = 0, se = 0;
    for (size_t i = 0; i < n; ++i) {
      sy += y[i];
      se += tw.elev[i];
    }
    t.luminance_mean[m] = float(sy / double(n));
    t.elevation_mean[m] = float(se / double(n));
    quartile_means(y, tw.lum, &t.luminance_quartiles[size_t(m) * 4]);
    if (elevation_maps) {
      GreyImage e(img.width, img.height);
      e.v.assign(tw.elev.begin(), tw.elev.begin() + long(n));
      elevation_maps->push_back(std::move(e));
    }
  }
  tw.y.resize(t.levels);
  tw.ref_bands.resize(t.levels);
  const bool chroma = p.table.chroma_weight > 0;
  if (chroma) {
    tw.ref_opp.resize(t.levels);
    for (uint32_t m = 0; m < t.levels; ++m) opponent_channels(levels[m], tw.ref_opp[m]);
  }
  spatial_pairs(levels, t.luminance_mean, tw.y, chroma ? &tw.ref_opp : nullptr, false, p, bc, tw,
                t.spatial.data());

  if (approximation_tables) approximation_tables->clear();
  for (const std::vector<ImageF>* chain : approximations) {
    TRIAGE_ASSERT(chain && chain->size() == levels.size(),
                  "an approximation chain has the reference's levels");
    ApproximationTable a;
    a.levels = t.levels;
    a.luminance_mean.resize(t.levels);
    a.luminance_quartiles.resize(size_t(t.levels) * 4);
    a.spatial.assign(ApproximationTable::value_count(t.levels), 0.0f);
    std::vector<std::vector<float>> shown(t.levels), shown_opp(chroma ? t.levels : 0);  // decoded Y, O1 O2
    for (uint32_t m = 0; m < t.levels; ++m) {
      const ImageF& img = (*chain)[m];
      TRIAGE_ASSERT(img.width == levels[m].width && img.height == levels[m].height, "same level sizes");
      const size_t n = img.texel_count();
      shown[m].resize(n);
      double sy = 0;
      for (size_t i = 0; i < n; ++i) {
        const float* c = &img.texels[i * 4];
        shown[m][i] = perception::luminance(c[0], c[1], c[2]);
        sy += shown[m][i];
      }
      a.luminance_mean[m] = float(sy / double(std::max<size_t>(n, 1)));
      if (chroma) opponent_channels(img, shown_opp[m]);
      quartile_means(shown[m], tw.lum, &a.luminance_quartiles[size_t(m) * 4]);
    }
    spatial_pairs(levels, t.luminance_mean, shown, chroma ? &shown_opp : nullptr, true, p, bc, tw,
                  a.spatial.data());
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
