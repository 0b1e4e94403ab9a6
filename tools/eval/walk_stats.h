// A walk's frames summed up, the same way wherever a walk runs (triage-run's walkthrough and
// each variant of the comparison): the evaluation's bookkeeping, kept out of the engine's
// headers. Its series are reserved for the walk's frames before it starts (reserve), so the
// walk's loop grows none of them.
#pragma once

#include <algorithm>
#include <cstdint>
#include <vector>

#include "triage/gpu/runtime.h"  // (gpu::ResidencyFrame)

namespace triage::eval {

struct WalkStats {
  std::vector<double> frame_ms, manager_ms, manager_cpu_ms, allocator_ms,
      treat_ms;  // allocator: decided frames
  std::vector<double> io_busy_ms, upload_busy_ms;
  std::vector<double>
      pop_share;  // per frame: the share of the textures on screen shown below their wanted level
  uint32_t frames_over_slice = 0, frames_over_slice_cpu = 0, io_errors = 0;
  uint64_t latency_samples = 0;  // every texture that came into view and reached its level
  uint32_t latency_max = 0;
  uint64_t visible_texture_frames = 0, below_wanted_texture_frames = 0;
  // The same from the frame's own view (gpu::ResidencyOptions::view_probe).
  uint64_t view_samples = 0, view_visible = 0, view_below = 0, view_observed = 0;
  uint32_t view_latency_max = 0;
  std::vector<double> view_probe_ms, view_pop_share;  // per frame (pop: of the frame observed then)
  // The runs in the wait between frames (gpu::ResidencyController::idle; not in manager_ms),
  // summed; the waits whose runs ended past their time, and by how much at most.
  double idle_ms_total = 0, idle_cpu_ms_total = 0, idle_late_ms_max = 0;
  uint32_t waits_late = 0;
  uint64_t requests_cancelled = 0, reads_discarded = 0;
  uint64_t frame_waits = 0;         // StreamStats::frame_waits, summed
  uint32_t frames_that_waited = 0;  // frames with one or more
  uint64_t refills = 0, tail_shrinks = 0;
  Error first_io_error = Error::Ok;
  uint32_t first_io_error_texture = 0;
  uint64_t upload_total = 0, read_total = 0, resident_peak = 0;
  uint32_t violations = 0, decisions = 0, env_maps_completed = 0;
  double gap_max = 0;

  void reserve(size_t frames) {
    for (std::vector<double>* v : {&frame_ms, &manager_ms, &manager_cpu_ms, &allocator_ms, &treat_ms,
                                   &io_busy_ms, &upload_busy_ms, &pop_share, &view_probe_ms, &view_pop_share})
      v->reserve(frames);
  }
  void add(const gpu::ResidencyFrame& rf, double ms) {
    env_maps_completed += rf.env.maps_completed;
    frame_ms.push_back(ms);
    manager_ms.push_back(rf.manager_ms);
    manager_cpu_ms.push_back(rf.manager_cpu_ms);
    io_busy_ms.push_back(rf.io_busy_ms);
    upload_busy_ms.push_back(rf.upload_busy_ms);
    pop_share.push_back(rf.visible_textures ? double(rf.below_wanted) / double(rf.visible_textures) : 0.0);
    if (rf.stream.io_errors && !io_errors) {
      first_io_error = rf.stream.first_io_error;
      first_io_error_texture = rf.stream.first_io_error_texture;
    }
    io_errors += rf.stream.io_errors;
    idle_ms_total += rf.idle_ms;
    idle_cpu_ms_total += rf.idle_cpu_ms;
    idle_late_ms_max = std::max(idle_late_ms_max, rf.idle_late_ms);
    waits_late += rf.idle_late_ms > 0 ? 1 : 0;
    requests_cancelled += rf.stream.requests_cancelled;
    reads_discarded += rf.stream.reads_discarded;
    frame_waits += rf.stream.frame_waits;
    frames_that_waited += rf.stream.frame_waits ? 1 : 0;
    refills += rf.stream.refills;
    tail_shrinks += rf.stream.tail_shrinks;
    if (rf.decided) {
      allocator_ms.push_back(rf.allocator_ms);
      ++decisions;
    }
    if (rf.treat_ms > 0) treat_ms.push_back(rf.treat_ms);
    frames_over_slice += rf.over_slice ? 1 : 0;
    frames_over_slice_cpu += rf.over_slice_cpu ? 1 : 0;
    latency_samples += rf.latency_samples;
    latency_max = std::max(latency_max, rf.latency_max);
    visible_texture_frames += rf.visible_textures;
    below_wanted_texture_frames += rf.below_wanted;
    view_samples += rf.view_samples;
    view_latency_max = std::max(view_latency_max, rf.view_latency_max);
    view_visible += rf.view_visible;
    view_below += rf.view_below;
    view_observed += rf.view_observed;
    view_probe_ms.push_back(rf.view_probe_ms);
    view_pop_share.push_back(rf.view_visible ? double(rf.view_below) / double(rf.view_visible) : 0.0);
    upload_total += rf.stream.uploaded_bytes;
    read_total += rf.stream.read_bytes;
    resident_peak = std::max(resident_peak, rf.resident_bytes);
    violations += rf.over_pool ? 1 : 0;
    gap_max = std::max(gap_max, rf.gap_bound);
  }
};

}  // namespace triage::eval
