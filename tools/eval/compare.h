// triage-run --compare: the gold standard and every policy walked along the same path at
// the same resolution, in lock step (frame f of each variant, one after the other, each
// timed on its own), every frame measured against the gold image, and the report
// (report.h) written from it. Variants: gold, fits-all (the perceptual manager with a pool
// that holds everything: the frame-time reference), perceptual, screen-size, visible-lru,
// and perceptual in steady mode (the paper's Figure 17); in a scene with glossy objects also
// env-largest (perceptual textures, environment-map slots to the largest objects on screen:
// the environment maps' baseline). Gold and fits-all give every glossy object its map.
#pragma once

#include <cstdint>
#include <string>

#include "triage/gpu/runtime.h"
#include "triage/platform/egl_context.h"
#include "triage/renderer.h"

namespace triage::eval {

struct CompareOptions {
  std::string pack_path, path_name, out_dir;
  // The run's shared options (triage/options.h): the frame's size, the engine's upload budget,
  // env-map slots and upload thread, the ID map, the prediction, the coverage history, the
  // formats the managed variants may use (bit c = code c; the context's too: where the pack
  // has compressed formats that this allows, a perceptual variant limited to RGBA8 runs beside
  // them, "perceptual-rgba8"), determinism, the maps' frame-time target; each variant's
  // policy, mode, pool and env-map policy are its own. finish_frames: a comparison ends every
  // frame with glFinish (each variant's frame timed with its GPU work).
  RendererDesc frame = [] {
    RendererDesc d;
    d.finish_frames = true;
    return d;
  }();
  float fps = 30.0f;
  float duration = 0.0f;    // seconds of the path walked from its start; 0: all of it
  uint64_t pool_bytes = 0;  // 0: pool_fraction of the scene's full texture memory
  double pool_fraction = 0.25;
  bool all_frames = false;       // write every frame's PNG for every variant
  double bus_bytes_per_s = 1e9;  // the modelled transfer's bus
  // Variants walked besides gold (their names, comma-separated); empty: every one.
  std::string variants;
  // Butteraugli scores every k-th frame of every variant against gold (frames 0, k, 2k, ...);
  // 0: kJudgeEvery.
  uint32_t judge_every = 0;
  // Each variant run as a game at `fps`: after its frame, the wait until 1/fps after the
  // frame began goes to its streaming (Runtime::idle). Off: the next frame follows at once.
  bool pace = false;
};

// The default k: the smallest that keeps Butteraugli's time within a third of the rest of a
// comparison's (measured on the demo's gallery walk, docs/evaluation.md).
inline constexpr uint32_t kJudgeEvery = 25;

// Exit status of the tool (0, or 1 with the error printed).
int run_compare(const CompareOptions& options, const platform::GlInfo& gl);

}  // namespace triage::eval
