// The perception tables judged by an outside model of vision (issue 34, docs/perception.md):
// for one texture, every approximation the allocator can choose — a stored format × the first
// resident level j — shown where the screen wants level d (the sampler magnifying level j of
// that format to level d's size, or the format's own level d when j <= d), against the
// original 8-bit level d. Each is scored by Butteraugli (the judge), by two naive measures
// (the mean luma difference |ΔY| / Ȳ and CIELAB ΔE mean) and by the table's estimate
// S_f(d, j). A summary says how well each measure ranks the approximations as the judge does:
// across textures at equal (format, d, j − d) by Spearman's ρ, and within a texture by the
// share of pairs ("drop a level or compress?") ordered as the judge orders them.
// Content-time code: it may use the heap.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "triage/content/butteraugli.h"
#include "triage/content/image.h"
#include "triage/content/pack_writer.h"

namespace triage::content::judge {

struct Options {
  TextureCookOptions cook{default_texture_formats()};  // the formats judged, as the cook stores them
  uint32_t first_display = 0;                          // d = first_display .. display_levels − 1
  uint32_t display_levels = 3;
  uint32_t max_drop = 3;  // j − d = 0 (compressed formats) or 1 .. max_drop
};

struct Row {
  std::string texture;
  uint32_t format = 0;             // pack::TextureFormat code
  uint32_t display = 0;            // d: the level the screen samples
  uint32_t first = 0;              // j: the finest level the approximation holds (j >= d)
  uint32_t width = 0, height = 0;  // level d's size
  double spatial = 0;              // S_f(d, j), the table's estimate (what the allocator divides by TVI)
  double butteraugli = 0, butteraugli_max = 0;  // the judge: 3-norm, max
  double luma_mad = 0;                          // mean |Y_ref − Y_shown| / mean Y_ref, linear luminance
  double delta_e = 0;                           // CIELAB ΔE*ab mean of the displayed images
  uint32_t drop() const { return first - display; }
};

// One texture made ready to judge: its chains as the GPU samples them and the judge's scores,
// so that the tables' estimate can be computed again with other parameters (the calibration).
struct Prepared {
  std::string name;
  std::vector<ImageF> stored;                // the 8-bit reference chain, decoded (linear)
  std::vector<std::vector<ImageF>> decoded;  // per compressed format judged, its chain as decoded
  std::vector<uint32_t> decoded_formats;     // their codes
  std::vector<Row> rows;                     // every approximation scored
};

// Cooks `level0` as the cook does (cook_texture: the same levels, blocks and tables) and
// scores every approximation at every displayed level at least 8 × 8 texels (Butteraugli's
// smallest). RGBA8 at j = d is the original itself and is left out. The rows' `spatial` is
// the cooked table's. Errors: cook_texture's, DecompressFailed, Butteraugli's.
Error prepare(const std::string& name, const ImageF& level0, const Options& options,
              const metrics::Butteraugli& judge, Prepared* out, std::string* detail = nullptr);
// The rows' `spatial` computed again from the chains with `params` (compute_spatial_table).
void estimate(Prepared& texture, const ElevationParams& params);

// Spearman's rank correlation (ties share their mean rank); 0 for fewer than 3 values or a
// constant series.
double spearman(const std::vector<double>& a, const std::vector<double>& b);

struct Summary {
  // Across textures: one group per (display d, format, drop j − d) with at least 3 textures.
  struct Group {
    uint32_t display = 0, format = 0, drop = 0;
    size_t textures = 0;
    double rho_spatial = 0, rho_luma = 0, rho_delta_e = 0;  // each measure's ρ with the judge
  };
  std::vector<Group> groups;
  // Within a texture at one displayed level: every pair of its approximations whose judge
  // scores differ by more than `tie` and are both at most `max_distance` (near threshold,
  // where the judge is calibrated), counted per d; the shares ordered as the judge orders them.
  struct Within {
    uint32_t display = 0;
    size_t pairs = 0;
    double spatial = 0, luma = 0, delta_e = 0;
  };
  std::vector<Within> within;
  // Means of the groups' ρ per displayed level (the headline), same order as `within`.
  std::vector<double> mean_rho_spatial, mean_rho_luma, mean_rho_delta_e;
  // Across every approximation of every texture at one displayed level (both scores > 0, the
  // judge's at most `max_distance`): ρ with the judge. What the allocator compares, losses of
  // different textures and formats on one scale, same order as `within`.
  std::vector<double> pooled_rho_spatial, pooled_rho_luma, pooled_rho_delta_e;
};
Summary summarize(const std::vector<Row>& rows, double max_distance = 3.0, double tie = 0.02);

// Sets one of the tables' terms (ElevationParams::Table) by name: chain-minimum (0 or 1),
// masking-slope, max-masking, csf-exponent, chroma-weight, pooling. False with the reason for an unknown
// name or a value out of its range.
bool set_table_param(ElevationParams& params, const std::string& name, double value, std::string* why);
// "masking-slope=0.5" -> set_table_param.
bool parse_table_param(ElevationParams& params, const std::string& assignment, std::string* why);

}  // namespace triage::content::judge
