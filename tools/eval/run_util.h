// Small helpers shared by triage-run's walkthrough and its comparison: order statistics of a
// run's per-frame series, the scene name a pack's file gives, and the renderer banner.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "eval/walk_stats.h"
#include "triage/engine_core.h"
#include "triage/gpu_memory.h"
#include "triage/pack_reader.h"
#include "triage/platform/clock.h"
#include "triage/platform/egl_context.h"
#include "triage/platform/file.h"

namespace triage::eval {

// A pack opened with a small engine of its own: what a run must size its own engine by (the
// scene's texture memory, its leaf count) before it makes that engine.
struct PackProbe {
  EngineCore engine;
  platform::FileSource source;
  PackReader pack;
  // Error::Ok, or the error with `what` naming what failed ("engine" or the pack's path).
  Error open(const std::string& path, std::string* what) {
    EngineDesc d;
    d.texture_pool_bytes = 1ull << 20;
    *what = "engine";
    if (Error e = engine.init(d, platform::monotonic_clock()); e != Error::Ok) return e;
    *what = path;
    if (Error e = source.open(path); e != Error::Ok) return e;
    return pack.open(source, engine.persistent_arena(), engine.desc());
  }
};

// The q-quantile (nearest rank) of v; 0 for an empty series.
inline double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, size_t(std::lround(q * double(v.size() - 1))))];
}

inline double mean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? 0 : s / double(v.size());
}

// How many of v exceed limit.
inline size_t count_over(const std::vector<double>& v, double limit) {
  return size_t(std::count_if(v.begin(), v.end(), [&](double x) { return x > limit; }));
}

// "dir/gallery.pack" -> "gallery".
inline std::string pack_stem(const std::string& path) {
  std::string name = path.substr(path.find_last_of('/') + 1);
  if (name.size() > 5 && name.compare(name.size() - 5, 5, ".pack") == 0) name.resize(name.size() - 5);
  return name;
}

// The GPU memory account for summary.json: every budget's limit, use and peak, and the
// peak of all of them together (docs/budgets.md).
inline nlohmann::json gpu_budgets_json(const GpuMemory& gpu) {
  nlohmann::json budgets = nlohmann::json::object();
  for (uint32_t b = 0; b < GpuMemory::kBudgets; ++b) {
    const Budget& p = gpu.pool(GpuBudget(b));
    budgets[gpu_budget_name(GpuBudget(b))] = {{"limit", p.limit()}, {"used", p.used()}, {"peak", p.peak()}};
  }
  return budgets;
}

// The formats a pack stores its textures in (any texture), by name, best first; and those of
// them a format mask (bit c = code c) lets a run use.
inline nlohmann::json texture_formats_json(const PackReader& pack, uint32_t mask = ~0u) {
  uint32_t seen = 0;
  for (uint32_t t = 0; t < pack.texture_count(); ++t)
    for (uint32_t f = 0; f < pack.texture(t).format_count; ++f) seen |= 1u << pack.texture(t).formats[f];
  nlohmann::json names = nlohmann::json::array();
  for (const pack::FormatInfo& f : pack::kFormats)
    if ((seen & mask) >> f.code & 1u) names.push_back(f.name);
  return names;
}

// The q-quantile (nearest rank, as percentile()) of the samples a histogram counts: hist[k]
// samples of value k, k < bins.
inline double histogram_percentile(const uint32_t* hist, uint32_t bins, double q) {
  uint64_t n = 0;
  for (uint32_t k = 0; k < bins; ++k) n += hist[k];
  if (n == 0) return 0;
  const uint64_t rank = uint64_t(std::llround(q * double(n - 1)));
  uint64_t seen = 0;
  for (uint32_t k = 0; k < bins; ++k) {
    seen += hist[k];
    if (seen > rank) return double(k);
  }
  return double(bins - 1);
}

// The share of a histogram's samples in bins above `k` (0 when it is empty).
inline double histogram_share_above(const uint32_t* hist, uint32_t bins, uint32_t k) {
  uint64_t n = 0, above = 0;
  for (uint32_t b = 0; b < bins; ++b) {
    n += hist[b];
    above += b > k ? hist[b] : 0;
  }
  return n ? double(above) / double(n) : 0.0;
}

// The frame thread's texture work, by wall time and by its own CPU time, and the latency of
// newly visible textures (issue 19, every sample counted: the controller's histogram) and the
// share shown below their wanted level (issue 36), the same fields in the walkthrough's and
// each comparison variant's summary.
inline void add_texture_timing(nlohmann::json& j, const WalkStats& ws, double slice_ms,
                               const uint32_t* latency_hist, const ViewLatency* view = nullptr) {
  auto max_of = [](const std::vector<double>& v) {
    return v.empty() ? 0.0 : *std::max_element(v.begin(), v.end());
  };
  j["texture_main_ms_p99"] = percentile(ws.manager_ms, 0.99);  // update(): the frame thread's texture work
  j["texture_main_ms_max"] = max_of(ws.manager_ms);
  j["texture_main_cpu_ms_p99"] = percentile(ws.manager_cpu_ms, 0.99);  // the same, the thread's CPU time
  j["texture_main_cpu_ms_max"] = max_of(ws.manager_cpu_ms);
  double main_total = 0, cpu_total = 0;  // over the walk: where the two clocks can be compared
  for (double v : ws.manager_ms) main_total += v;
  for (double v : ws.manager_cpu_ms) cpu_total += v;
  j["texture_main_ms_total"] = main_total;
  j["texture_main_cpu_ms_total"] = cpu_total;
  // The runs in the wait between frames (paced), apart from the frames' texture work above.
  j["idle_ms_total"] = ws.idle_ms_total;
  j["idle_cpu_ms_total"] = ws.idle_cpu_ms_total;
  j["waits_late"] = ws.waits_late;  // waits whose runs ended past the next frame's time
  j["idle_late_ms_max"] = ws.idle_late_ms_max;
  j["frames_over_slice"] = ws.frames_over_slice;
  j["frames_over_slice_cpu"] = ws.frames_over_slice_cpu;
  j["allocator_slice_ms"] = slice_ms;
  constexpr uint32_t bins = gpu::ResidencyController::kLatencyBins;
  j["latency_frames_p50"] = histogram_percentile(latency_hist, bins, 0.5);
  j["latency_frames_p95"] = histogram_percentile(latency_hist, bins, 0.95);
  j["latency_frames_p99"] = histogram_percentile(latency_hist, bins, 0.99);
  j["latency_frames_max"] = ws.latency_max;
  j["latency_samples"] = ws.latency_samples;
  // Pop: texture-frames on screen below their wanted level, of all texture-frames on screen.
  j["visible_texture_frames"] = ws.visible_texture_frames;
  j["pop_texture_frames"] = ws.below_wanted_texture_frames;
  j["pop_share"] = ws.visible_texture_frames
                       ? double(ws.below_wanted_texture_frames) / double(ws.visible_texture_frames)
                       : 0.0;
  // The same from the frame's own view (the view probe: what the player had on screen), where
  // the walk ran it: every sample counted (ViewLatency's histogram), those still waiting at the
  // end, the read-backs that came too late to be matched.
  if (view) {
    constexpr uint32_t vb = ViewLatency::kBins;
    j["view_latency_frames_p50"] = histogram_percentile(view->histogram(), vb, 0.5);
    j["view_latency_frames_p95"] = histogram_percentile(view->histogram(), vb, 0.95);
    j["view_latency_frames_p99"] = histogram_percentile(view->histogram(), vb, 0.99);
    j["view_latency_frames_max"] = ws.view_latency_max;
    // Samples of more than one frame, of all: what a p95 of 1 frame bounds by about 5 % (the
    // percentile's rank is rounded), finer than a percentile of whole frames.
    j["view_latency_share_over_1"] = histogram_share_above(view->histogram(), vb, 1);
    j["view_latency_samples"] = ws.view_samples;
    j["view_latency_waiting"] = view->waiting();
    j["view_frames_observed"] = ws.view_observed;
    j["view_frames_dropped"] = view->dropped();
    j["view_visible_texture_frames"] = ws.view_visible;
    j["view_pop_texture_frames"] = ws.view_below;
    j["view_pop_share"] = ws.view_visible ? double(ws.view_below) / double(ws.view_visible) : 0.0;
    j["view_probe_ms_p99"] = percentile(ws.view_probe_ms, 0.99);
  }
  // The I/O workers: their busy time per frame (reading, checking, decompressing), and the
  // reads that failed (the run goes on with what is resident; triage-run then exits non-zero).
  j["io_busy_ms_p99"] = percentile(ws.io_busy_ms, 0.99);
  double busy = 0;
  for (double v : ws.io_busy_ms) busy += v;
  j["io_busy_ms_total"] = busy;
  double up = 0;
  for (double v : ws.upload_busy_ms) up += v;
  j["upload_busy_ms_p99"] = percentile(ws.upload_busy_ms, 0.99);
  j["upload_busy_ms_total"] = up;
  j["io_errors"] = ws.io_errors;
  // Waits of the streaming inside a frame, for the uploader or a read (none by design), and the
  // frames they were in; refills (no copy-image) and shrinks that went coarser for lack of room.
  j["frame_waits"] = ws.frame_waits;
  j["frames_that_waited"] = ws.frames_that_waited;
  j["refills"] = ws.refills;
  j["tail_shrinks"] = ws.tail_shrinks;
  j["io_requests_cancelled"] = ws.requests_cancelled;  // planned reads the plan dropped
  j["io_reads_discarded"] = ws.reads_discarded;        // reads stale on arrival
  if (ws.io_errors) {
    j["io_error"] = error_name(ws.first_io_error);
    j["io_error_texture"] = ws.first_io_error_texture;
  }
}

inline void print_gl_info(const platform::GlInfo& gl) {
  std::printf("GL_VENDOR:   %s\nGL_RENDERER: %s\nGL_VERSION:  %s\nEGL platform: %s\n", gl.vendor.c_str(),
              gl.renderer.c_str(), gl.version.c_str(), gl.egl_platform.c_str());
}

}  // namespace triage::eval
