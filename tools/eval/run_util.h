// Small helpers shared by triage-run's walkthrough and its comparison: order statistics of a
// run's per-frame series, the scene name a pack's file gives, and the renderer banner.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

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

// The frame thread's texture work and the latency of newly visible textures (issue 19), the
// same fields in the walkthrough's and each comparison variant's summary.
template <class Walk>
inline void add_texture_timing(nlohmann::json& j, const Walk& ws, double slice_ms) {
  j["texture_main_ms_p99"] = percentile(ws.manager_ms, 0.99);  // update(): the frame thread's texture work
  j["texture_main_ms_max"] =
      ws.manager_ms.empty() ? 0.0 : *std::max_element(ws.manager_ms.begin(), ws.manager_ms.end());
  j["frames_over_slice"] = ws.frames_over_slice;
  j["allocator_slice_ms"] = slice_ms;
  j["latency_frames_p50"] = percentile(ws.latency_frames, 0.5);
  j["latency_frames_p95"] = percentile(ws.latency_frames, 0.95);
  j["latency_samples"] = ws.latency_frames.size() + ws.latency_more;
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
