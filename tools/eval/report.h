// The comparison report: one self-contained HTML page (inline SVG plots, inline CSS, a small
// script that checks every image loaded), its images beside it in the output directory.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "triage/error.h"

namespace triage::eval {

struct VariantReport {
  std::string name;     // directory name: gold, fits-all, perceptual, ...
  std::string label;    // as shown
  std::string colour;   // plot colour
  std::string formats;  // the texture formats it could use ("rgba8,astc4x4,...")
  // Per frame.
  std::vector<double> frame_ms, transfer_ms, uploaded, resident, gpu_bytes, q, frame_de_mean, frame_de_p95,
      frame_jnd_pct, frame_ssim, texture_main_ms, texture_main_cpu_ms, io_busy_ms, pop_share,
      view_pop_share;  // pop from the player's view: of the frame observed then
  // Per judged frame (ReportData::judged): Butteraugli's 3-norm and max distance against gold.
  std::vector<double> frame_ba, frame_ba_max;
  // Summary.
  double frame_ms_median = 0, frame_ms_p95 = 0, transfer_ms_median = 0, transfer_ms_total = 0;
  double de_mean = 0, de_p95 = 0, jnd_pct = 0, ssim_mean = 1;
  double ba_mean = 0, ba_p95 = 0, ba_max = 0;  // over the judged frames' 3-norms (the headline)
  double ba_max_mean = 0;                      // the judged frames' max distance, mean
  double allocator_ms_median = 0, treat_ms_median = 0, manager_ms_median = 0, gap_bound_max = 0;
  uint64_t upload_total = 0, resident_peak = 0, pool = 0;
  // The GPU memory account (triage/gpu_memory.h): all budgets together, and each budget's peak
  // in GpuBudget order (textures, envmaps, render_targets, buffers).
  uint64_t gpu_peak = 0, gpu_limit = 0;
  std::vector<uint64_t> gpu_budget_peak, gpu_budget_limit;
  uint32_t violations = 0;
  // The frame thread's texture work against the allocator slice (wall and the thread's CPU
  // time), the latency of textures coming into view (frames, every one), the share of on-screen
  // texture-frames below their wanted level (pop), the I/O workers (summary.json's fields).
  double texture_main_p99 = 0, texture_main_max = 0, texture_main_cpu_p99 = 0, texture_main_cpu_max = 0;
  double latency_p50 = 0, latency_p95 = 0, latency_p99 = 0, latency_max = 0, pop_share_total = 0,
         io_busy_total = 0;
  uint32_t frames_over_slice = 0, frames_over_slice_cpu = 0, io_errors = 0;
  uint64_t latency_samples = 0;
  // The same from the player's view (the view probe: summary.json's view_* fields).
  double view_latency_p50 = 0, view_latency_p95 = 0, view_latency_p99 = 0, view_latency_max = 0,
         view_pop_share_total = 0;
  uint64_t view_latency_samples = 0;
  // Environment maps (scenes with glossy objects).
  std::string envmap_policy;
  std::vector<double> env_shown, env_steps;  // per frame: maps shown, refresh steps run
  std::vector<double> env_texels;            // per frame: Σ face size of the maps shown
  uint32_t env_maps_completed = 0;
  uint32_t frames_over_target = 0;
  struct Shot {
    uint32_t frame = 0;
    double time = 0, de_mean = 0, ba = 0;         // ba: Butteraugli 3-norm
    std::string gold_png, png, heat_png, ba_png;  // relative to the report (ba_png: its distance map)
  };
  std::vector<Shot> worst;  // the judged frames of largest Butteraugli distance
};

// Figure 15: per texture at one frame, the level the gold standard samples and what each
// budgeted policy keeps resident.
struct TextureBars {
  uint32_t frame = 0;
  double time = 0;
  std::vector<std::string> names;
  std::vector<int> wanted;                 // v_i (finest level sampled)
  std::vector<double> coverage;            // share of the ID map
  std::vector<std::string> variants;       // which variants' residency follows
  std::vector<std::vector<int>> resident;  // [variant][texture]
};

// Figure 16: the glossy objects ranked by what losing their environment map would cost
// (−q_E), and which have one, at one frame.
struct EnvBars {
  uint32_t frame = 0;
  double time = 0;
  std::vector<std::string> names;
  std::vector<double> loss, coverage;  // −q_E; α
  std::vector<uint8_t> has_map;
};

struct ReportData {
  std::string scene, pack, path, renderer, gl_version, machine;
  uint32_t width = 0, height = 0, frames = 0;
  double fps = 0, bus_bytes_per_s = 0;
  uint64_t pool = 0, full_texture_bytes = 0, upload_per_frame = 0;
  std::string pack_formats;  // the formats the pack stores
  std::vector<double> time;  // path time of each frame
  // Butteraugli's frames: every `judge_every`-th, their path times.
  uint32_t judge_every = 1;
  std::vector<uint32_t> judged;
  std::vector<double> judged_time;
  double judge_seconds = 0, compare_seconds = 0;  // Butteraugli's wall time, the whole loop's
  std::vector<VariantReport> variants;
  // Figure 13-B: the perceptual policy's finest resident level of the most shown textures.
  std::vector<std::string> level_names;
  std::vector<std::vector<double>> level_series;
  std::vector<TextureBars> bars;
  // Environment maps: glossy objects, slots of the budgeted variants, the frame-time target.
  uint32_t glossy = 0, envmap_slots = 0;
  double target_ms = 0;
  std::vector<EnvBars> env_bars;  // the perceptual variant's ranking
};

// Writes dir/report.html atomically. `detail` names what failed.
Error write_report(const ReportData& data, const std::string& dir, std::string* detail);

// triage-run --mesh-compare's page (mesh_compare.h): each criterion's error against the full
// solution by element count, and the images of the first view.
struct MeshReportData {
  std::string scene, pack, renderer, path;  // path: the camera path the views are on ("" = framing view)
  uint32_t width = 0, height = 0, full_elements = 0, views = 1;
  std::vector<double> times;  // the views' path times
  struct Row {
    std::string criterion;
    uint32_t requested = 0, elements = 0;
    double de_mean = 0, de_p95 = 0, jnd_pct = 0, ssim = 1;
    double ba = 0, ba_max = 0;  // Butteraugli 3-norm and max distance, means over the views
  };
  std::vector<Row> rows;  // per criterion, per count (the counts in the same order for each)
};
Error write_mesh_report(const MeshReportData& data, const std::string& dir, std::string* detail);

}  // namespace triage::eval
