// triage-run --mesh-compare: the radiosity mesh at N elements under each criterion of the pack
// (photometric, perceptual) against the full solution, from the same views, by the project's
// image metrics (content/image_metrics.h: ΔE*ab mean and p95, JND %, SSIM). Writes every
// image and its ΔE heat map, mesh-compare.csv (one row per criterion, count and view),
// summary.json (each criterion and count over the views) and report.html (docs/radiosity.md).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "triage/error.h"
#include "triage/platform/egl_context.h"

namespace triage::eval {

struct MeshCompareOptions {
  std::string pack_path, path_name, out_dir;
  uint32_t width = 512, height = 384;
  std::vector<uint32_t> counts;  // element counts, each below the pack's leaves
  // Views: with a camera path (path_name, else the pack's first), this many poses spread
  // evenly over it (at (k + ½) / views of its duration); without one, the framing view.
  uint32_t views = 4;
};

// One criterion at one count, over the views.
struct MeshCompareRow {
  std::string criterion;  // "photometric" or "perceptual"
  uint32_t requested = 0, elements = 0;
  double de_mean = 0, de_p95 = 0, jnd_pct = 0, ssim = 1;  // means over the views
  double ba = 0, ba_max = 0;  // Butteraugli 3-norm and max distance, means over the views
};

// Exit status of the tool (0, or 1 with the error printed). `rows` (optional) receives the
// summary rows, photometric first, counts in the order given.
int run_mesh_compare(const MeshCompareOptions& options, const platform::GlInfo& gl,
                     std::vector<MeshCompareRow>* rows = nullptr);

// triage-run --mesh-compare N --pick-criterion: of the two orders at one count, the one with
// the lower mean ΔE over the views (perceptual, the cook's default, on a tie),
// written to DIR/criterion.json ({"criterion", "elements", "photometric_de_mean",
// "perceptual_de_mean", "photometric_butteraugli", "perceptual_butteraugli"}) for the cook
// to read (triage-cook --criterion auto, docs/cooking.md). `rows` as run_mesh_compare gives
// them for one count. Exit status as run_mesh_compare's.
int write_criterion_pick(const std::vector<MeshCompareRow>& rows, const std::string& out_dir);

}  // namespace triage::eval
