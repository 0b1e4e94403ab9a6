// Elevation maps and the precomputed spatial tables of the factored VDP (METHOD.md §2,
// Ramasubramanian et al. 1999): what the content tool computes per texture so that the
// runtime's quality estimate is a table look-up times the TVI term. Content-time code:
// it may use the heap; the frame loop only reads the resulting tables.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "triage/content/image.h"
#include "triage/perception.h"

namespace triage::content {

struct GreyImage {
  uint32_t width = 0;
  uint32_t height = 0;
  std::vector<float> v;
  GreyImage() = default;
  GreyImage(uint32_t w, uint32_t h, float fill = 0.0f) : width(w), height(h), v(size_t(w) * h, fill) {}
  float& at(uint32_t x, uint32_t y) { return v[size_t(y) * width + x]; }
  float at(uint32_t x, uint32_t y) const { return v[size_t(y) * width + x]; }
};

// Relative luminance Y of a linear image.
GreyImage luminance_image(const ImageF& image);

struct ElevationParams {
  perception::ViewingConditions viewing{};
  uint32_t max_bands = 4;       // pyramid bands analysed (4 octaves: 1.8 .. 14 cpd at 40 ppd)
  float max_elevation = 10.0f;  // clamp [1, max]
  // The spatial tables' terms [ours], calibrated against Butteraugli on the shared textures
  // (docs/perception.md, "Calibrated against a judge"; the elevation maps above do not use
  // them). The values before the calibration, METHOD.md's: chain minimum, masking up to 10,
  // CSF exponent 1, pooling 1 (the mean).
  struct Table {
    // Divide the pair (m, j)'s error by the minimum elevation over the chain m..j (METHOD.md's
    // min(E_m, ..., E_j)), or by the pair's own elevation alone.
    bool chain_minimum = false;
    float masking_slope = 0.7f;  // Daly's slope above threshold in the error's elevation
    float max_masking = 1.25f;   // the largest masking credited (the clamp on F; before: 10)
    float csf_exponent = 2.0f;   // (S_peak / S(f_k))^γ: the CSF factor's weight (0: none)
    float chroma_weight = 0.0f;  // opponent-colour error beside the luminance error (0: none)
    // The texels' masked errors pooled as a p-norm, (mean (err / E)^p)^(1/p) (1: the mean).
    float pooling = 3.0f;
  } table;
};

// The elevation map of an image viewed at one texel per pixel: one threshold factor >= 1 per
// texel, what the image's own content hides of an error of unknown frequency (the radiosity
// criterion's Elevation_0, the env maps' masking by the diffuse texture, the PNGs). Contrast
// pyramid of the luminance (Peli 1990: band-pass over the local low-pass, binomial kernel,
// point-reflected borders); band k sits at f_k = ppd / (2^(k+1) √2) cpd. In band k a texel's
// contrast in threshold units is c_k = |C_k| · S(f_k, L_ref) (Barten), its elevation
// e_k = F_mask(c_k) (Daly). Combined per texel as the contrast-weighted mean
//   E = (1 + Σ_k c_k e_k) / (1 + Σ_k c_k),
// where the unit weight at elevation 1 stands for "no masker", then clamped to
// [1, max_elevation]. The CSF's threshold factor S_peak / S(f_k) is not in this map (the
// error's frequency is not known here); the spatial tables below apply it per band of the
// error, where it is.
GreyImage elevation_map(const GreyImage& luminance, const ElevationParams& params = {});

// Per texture: per level m its mean elevation, mean luminance and luminance quarters, and for
// every m < j the spatial contribution (docs/perception.md, METHOD.md §2, with the terms of
// ElevationParams::Table)
//   S(m, j) = ((1/N_m) Σ_texels (|Y_m − Y_j↑m| / E_{m,j})^p)^(1/p) / Ȳ_m      (p: table.pooling)
// with level j magnified to level m's size as the GPU sampler does (bilinear at texel centres
// in normalised coordinates, repeat wrapping, on linear values), and E_{m,j} the elevation the
// error of showing j for m sees, per texel: both images' contrast pyramids at level m's size,
// per band k of the error R_k − A_k its contrast w_k and elevation
//   e_k = (S_peak / S(f_k))^table.csf_exponent · min(F_mask(min(c^R_k, c^A_k)), table.max_masking)
// (the CSF's threshold factor times the masking that both images hold: a magnified level holds
// none of the detail it lost, so that detail's loss is unmasked), pooled as what passes the
// thresholds, E = Σ_k w_k / Σ_k (w_k / e_k), the error's low-pass below the last band at
// elevation 1. With table.chain_minimum the texel's E is the minimum over the chain m..j
// (METHOD.md's form). S is made non-decreasing in j (the last few levels can sit closer to the
// original than the one before). With table.chroma_weight > 0 the opponent channels' error
// (R − G, B − (R + G)/2 of the linear texels) is added to |ΔY| at that weight.
struct SpatialTable {
  uint32_t levels = 0;
  float pooling = 1.0f;               // the p its texels were pooled with (ElevationParams::Table::pooling)
  std::vector<float> elevation_mean;  // [levels]
  std::vector<float> luminance_mean;  // [levels], relative Y of the stored texels
  // [levels][4]: the mean Y of each quarter of the level's texels (darkest first) over the
  // level's mean, so that the display model can see where the detail is (clipped highlights,
  // dark texels quantised to black) and not only the mean. 0 for a black level.
  std::vector<float> luminance_quartiles;
  std::vector<float> spatial;  // [levels (levels - 1) / 2], see index()

  static size_t pair_count(uint32_t levels) { return size_t(levels) * (levels ? levels - 1 : 0) / 2; }
  // Row-major upper triangle: m ascending, then j ascending (m < j).
  static size_t index(uint32_t levels, uint32_t m, uint32_t j) {
    return size_t(m) * (levels - 1) - size_t(m) * (m ? m - 1 : 0) / 2 + (j - m - 1);
  }
  float s(uint32_t m, uint32_t j) const { return m < j ? spatial[index(levels, m, j)] : 0.0f; }
};

// The table of an approximation of the reference chain (a compressed format, METHOD.md §2):
// for every m <= j the error of showing its level j (decoded) where the reference has level m,
//   S_f(m, j) = ((1/N_m) Σ_texels (|Y_m − D_j↑m| / E_{m,j})^p)^(1/p) / Ȳ_m,
// with D the decoded approximation and E_{m,j} as above between Y_m and D_j↑m (masking by what
// both show). The diagonal S_f(m, m) is the format's own error at level m.
struct ApproximationTable {
  uint32_t levels = 0;
  std::vector<float> luminance_mean;       // [levels], relative Y of the decoded texels
  std::vector<float> luminance_quartiles;  // [levels][4], as SpatialTable's, of the decoded texels
  std::vector<float> spatial;              // [levels (levels + 1) / 2], see index()

  static size_t value_count(uint32_t levels) { return size_t(levels) * (levels + 1) / 2; }
  // Row-major upper triangle with its diagonal: m ascending, then j ascending (m <= j).
  static size_t index(uint32_t levels, uint32_t m, uint32_t j) {
    return size_t(m) * levels - size_t(m) * (m ? m - 1 : 0) / 2 + (j - m);
  }
  // For m > j the pixels' own level is shown: S_f(m, m).
  float s(uint32_t m, uint32_t j) const { return spatial[index(levels, m, m > j ? m : j)]; }
};

// `levels` is the mip chain as stored (decoded from the 8-bit texels the GPU will sample).
// When `elevation_maps` is given it receives the elevation map of every level. Each chain in
// `approximations` (same level sizes, decoded to linear RGBA) gets its ApproximationTable in
// `approximation_tables`, computed with the same elevation maps.
SpatialTable compute_spatial_table(const std::vector<ImageF>& levels, const ElevationParams& params = {},
                                   std::vector<GreyImage>* elevation_maps = nullptr,
                                   const std::vector<const std::vector<ImageF>*>& approximations = {},
                                   std::vector<ApproximationTable>* approximation_tables = nullptr);

}  // namespace triage::content

namespace triage::content {

// Mean of a map over any axis-aligned box of texture coordinates, with REPEAT wrapping,
// in O(1) from a summed-area table (the radiosity criterion's "mean elevation of the
// polygon's texture at level 0 over the node's area", METHOD.md §5).
class PeriodicBoxMean {
 public:
  PeriodicBoxMean() = default;
  explicit PeriodicBoxMean(const GreyImage& map);
  // Mean over [u0, u1] x [v0, v1] in texture coordinates (1 = one repeat); u0 <= u1, v0 <= v1.
  float mean(float u0, float v0, float u1, float v1) const;
  bool empty() const { return w_ == 0; }

 private:
  double integral(double x, double y) const;  // over [0, x] x [0, y] in texels, periodic
  double at(uint32_t x, uint32_t y) const { return sat_[size_t(y) * (w_ + 1) + x]; }
  uint32_t w_ = 0, h_ = 0;
  std::vector<double> sat_;  // (w+1) x (h+1), sat(x, y) = sum over [0, x) x [0, y)
};

}  // namespace triage::content
