// The texture manager's per-frame pipeline on the GPU (METHOD.md §2, §4): the ID map pass
// from the prediction camera with its asynchronous read-back, then, in stages that stop
// once the engine's allocator slice is spent, or in the loop's wait between frames its time
// (treatment; quality estimate; decision), the policy's residency decision, applied by the
// TextureStreamer within the upload budget.
// Every policy goes through this one class, so the comparison is fair: gold (no budget,
// nothing to decide), visible-lru, screen-size and perceptual.
#pragma once

#include <algorithm>
#include <cstdint>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "triage/engine_core.h"
#include "triage/gpu/envmap_control.h"
#include "triage/gpu/id_map.h"
#include "triage/gpu/scene_gpu.h"
#include "triage/platform/gl.h"
#include "triage/scheduler.h"
#include "triage/texture_manager.h"
#include "triage/view_latency.h"

namespace triage::gpu {

struct ResidencyOptions {
  TexturePolicy policy = TexturePolicy::Perceptual;
  ResidencyMode mode = ResidencyMode::FrameRate;
  uint64_t pool_bytes = 0;     // the budget decisions fit in (gold: only measured against it)
  uint32_t format_mask = ~0u;  // pack formats the run allows (bit c = code c; the context's too)
  // The ID map's pixels over the frame's field of view (default: a quarter of the frame each
  // way). With a prediction camera whose tan(fov/2) is id_map_fov_scale times the frame's
  // (PredictionCamera), the map is that much larger each way, so the frame's part of it keeps
  // this density, and its levels are biased by exactly -log2(id_map_fov_scale).
  uint32_t id_map_width = 0;
  uint32_t id_map_height = 0;
  float id_map_fov_scale = 1.0f;
  // The ID pass jittered and its coverage kept over this many maps (TextureManagerOptions::
  // coverage_history, IdMapPass::set_jitter): surfaces below one ID-map pixel are seen. 1: off.
  uint32_t coverage_history = FrameLoopDefaults::kCoverageHistory;
  // Unsampled levels (hidden textures', visible ones' finer than the map samples) released
  // least recently sampled first, before any texture on screen loses quality
  // (TextureManagerOptions::hidden_recency). false: in no useful order (the paper).
  bool hidden_recency = true;
  uint32_t frame_width = 0;
  uint32_t frame_height = 0;
  bool culling = true;
  // The ID pass runs every this many frames (acquisition amortised; FrameLoopDefaults, which
  // RendererDesc and so every program's --id-map-every take too).
  uint32_t id_map_interval = FrameLoopDefaults::kIdMapEvery;
  // Fixed work per frame instead of the clock: the manager's stages never stop for the
  // allocator slice and the environment maps ignore their frame-time target, so a run repeats
  // bit for bit (decisions and images; docs/robustness.md). Frame times are still measured.
  bool deterministic = false;
  bool envmaps = true;  // glossy objects' environment maps (METHOD.md §3), if any
  EnvMapOptions envmap{};
  // The environment maps as actions of the texture decision, their cubes in the texture pool
  // (EnvMapOptions::joint), where both policies are Perceptual; else each map takes one of the
  // slots created at init in the envmaps budget.
  bool joint_envmaps = true;
  // run_frame ends with glFinish, so that a frame's time includes the GPU's work on it (a
  // measuring option: llvmpipe renders on the CPU threads only once asked to, and the frame
  // time then shows it). Off, a frame only submits; the ID map's and the environment maps'
  // fences say when their read-backs are ready (docs/robustness.md).
  bool finish_frames = false;
  // A measuring option [ours, issue 36]: each frame a second ID pass from the frame's own
  // camera (no prediction, no guard band, no jitter; the ID map's density), read back
  // asynchronously, tells which textures the player had on screen; ViewLatency counts the
  // latency and pop from that view (ResidencyFrame::view_*, view_latency()). It costs that
  // pass, its read-back and a scan of its pixels each frame (view_probe_ms). Off: neither.
  bool view_probe = false;
};

// What one frame of the manager did and cost. Each stage's time is given twice (the ID pass's
// is wall only): wall (_ms) and the frame thread's own CPU time (_cpu_ms, CLOCK_THREAD_CPUTIME_ID), which
// leaves out what other threads (llvmpipe's rasterizer, the upload thread) took the core for meanwhile.
struct ResidencyFrame {
  double treat_ms = 0, estimate_ms = 0, allocator_ms = 0, stream_ms = 0;
  double treat_cpu_ms = 0, estimate_cpu_ms = 0, allocator_cpu_ms = 0, stream_cpu_ms = 0;
  double manager_ms = 0, manager_cpu_ms = 0;  // update(): the four above and the bookkeeping around them
  double pump_ms = 0, pump_cpu_ms = 0;        // of manager_ms: the runs after the draw (run_frame's pump)
  // idle()'s runs while the loop waits after the frame: the caller's time, not the frame's slice
  // (not in manager_ms); how far past the time given its last run ended (0: in time).
  double idle_ms = 0, idle_cpu_ms = 0, idle_late_ms = 0;
  // What the wait uploaded: from the next frame's upload budget, in the next frame's
  // stream.uploaded_bytes (not in this frame's).
  uint64_t idle_uploaded_bytes = 0;
  // Levels the upload thread finished after the update, while the ID pass rendered, applied
  // just before the draw, which samples them (in stream.levels_completed too).
  uint32_t levels_before_draw = 0;
  double io_busy_ms = 0;      // the I/O workers' reading and decompressing since the last frame (all of them)
  double upload_busy_ms = 0;  // the upload thread's GL work since the last frame (0 when it runs inline)
  // The ID pass's submission and read-back start. On llvmpipe glReadPixels into a buffer
  // first finishes the rendering submitted before it (the pass comes before the frame's draw:
  // the environment maps' steps, and what of the last frame was not done), so this includes
  // that; the pass's real cost is the frame time against a run without it (gold).
  double id_pass_ms = 0;
  bool decided = false;  // a new decision this frame (the stages may have spanned frames)
  StreamStats stream;
  uint64_t resident_bytes = 0;  // the textures' (joint environment maps: env.bytes beside them)
  double quality = 0;           // Q of the resident state under the latest treated ID map
  double gap_bound = 0;         // of the latest decision
  bool over_pool = false;       // resident bytes above the pool (a budget violation)
  bool treated = false;         // a new ID map was treated this frame
  // With treated: frames from the one whose ID pass rendered the map to the one that finished
  // treating it (0: its own, after its draw or in the wait after it, so that the next frame
  // streams by it; 1: the next frame's update).
  uint32_t treated_map_age = 0;
  EnvMapFrame env;  // the environment maps' share of the frame
  // manager_ms is the frame thread's texture work (summary.json's texture_main_ms: treatment,
  // estimate, decision, the streaming it issues; not the draw). Over the allocator slice, the
  // frame counts as one over it, by wall time and by the thread's CPU time.
  bool over_slice = false, over_slice_cpu = false;
  // Latency [ours]: textures whose wanted level became resident this frame, each a sample of
  // the frames since the frame whose ID map first showed it (the feedback's delay, the
  // decision's and the streaming's); every one is counted in the controller's histogram
  // (ResidencyController::latency_histogram), none dropped. The frame's count and largest.
  uint32_t latency_samples = 0, latency_max = 0;
  // Pop [ours]: the textures the latest ID map shows, and those of them resident coarser than
  // the level the policy wants (shown below it this frame: what a player sees sharpen later).
  uint32_t visible_textures = 0, below_wanted = 0;
  // The same from the frame's own view (ResidencyOptions::view_probe): textures that reached
  // their level this frame, counted from the frame that first had them on screen, and their
  // largest; of the frames observed now (their read-backs arrive frames late; view_observed:
  // how many, mostly 1), the textures on screen and those drawn below their wanted level.
  // view_probe_ms: the probe's pass, read-back and bookkeeping (wall time, not in manager_ms).
  uint32_t view_samples = 0, view_latency_max = 0, view_visible = 0, view_below = 0, view_observed = 0;
  double view_probe_ms = 0;
};

class ResidencyController {
 public:
  // The scene must be loaded (SceneGpu::load) with any initial residency; the controller
  // brings every used texture to at least its coarsest tail at once.
  [[nodiscard]] Error init(EngineCore& engine, PackReader& pack, SceneGpu& scene,
                           const ResidencyOptions& options, std::string* detail);
  // Load time, before the first frame (a level's loading screen): one ID map from the first
  // pose rendered and read back synchronously, decided, and applied at once, outside any
  // upload budget; then the environment maps' fallback and the chosen maps made. Without it
  // the first frames show only the coarsest tails.
  [[nodiscard]] Error prime(const glm::mat4& prediction_view_projection);
  // Start of a frame, before drawing: consume a finished ID map, decide, stream.
  [[nodiscard]] Error update(ResidencyFrame* out);
  // After update(), before the frame's draw (its map is then back by the wait after the frame,
  // idle()): the ID map pass from the prediction camera (not for gold). Leaves the ID map's
  // frame buffer bound.
  // True when the pass ran this frame (every options.id_map_interval frames).
  bool render_id_map(const glm::mat4& prediction_view_projection, ResidencyFrame* out);

  // One whole frame as the engine runs it: begin_frame, update(), the environment maps'
  // ranking and refresh steps (their allowance set from the previous run_frame's time), the ID
  // pass from `prediction_view_projection`, what the upload thread finished meanwhile applied,
  // the scene drawn into `target` from `view_projection`, the view probe, the pump, end_frame
  // (and glFinish with options.finish_frames, before the pump). The walkthrough, the comparison
  // and the tests all run this.
  struct Draw {
    bool culling = true, edges = false;
    DebugView debug = DebugView::None;
  };
  [[nodiscard]] Error run_frame(platform::RenderTarget& target, const glm::mat4& view_projection,
                                const glm::mat4& prediction_view_projection, const Draw& draw,
                                ResidencyFrame* out, SceneStats* stats = nullptr);

  // Between frames, while the loop waits for its display (a game at a set rate): until
  // `until_ns` (platform::monotonic_ns), the ID map the frame rendered is treated and decided
  // once it is back, and the streaming takes each read as it arrives and issues its upload, so
  // that it is applied by the next frame. The wait is the caller's time, not the frame's slice:
  // its runs go on until 0.5 ms before `until_ns` (a unit begun before then may end past it:
  // out->idle_late_ms), and their time is out->idle_ms / idle_cpu_ms, apart from the frame's
  // manager_ms. Returns once nothing is under way, or 0.5 ms before `until_ns` (the rest is
  // the loop's); sleeps between runs. Its uploads are the next frame's: taken from the next
  // frame's upload budget (EngineCore::start_upload_period) and counted in that frame's
  // stream.uploaded_bytes, and here in out->idle_uploaded_bytes.
  // Nothing in deterministic runs or for gold.
  [[nodiscard]] Error idle(uint64_t until_ns, ResidencyFrame* out);

  // Between frames: the next decision follows the new policy or mode. Gold is chosen at init
  // (it has no ID map and no decisions): InvalidArgument to switch to or from it.
  [[nodiscard]] Error set_policy(TexturePolicy policy);
  [[nodiscard]] Error set_mode(ResidencyMode mode);
  // Between frames: the pool the decisions fit in, at most the pool given to init (the hard
  // budget); the textures move to it at the streaming's pace. InvalidArgument: 0 or above it.
  // A frame counts as over the pool (ResidencyFrame::over_pool) against the init pool only.
  [[nodiscard]] Error set_pool_bytes(uint64_t bytes);
  // Streaming paused: decisions go on, nothing more is read or uploaded until it resumes.
  void set_streaming_paused(bool paused) { streaming_paused_ = paused; }
  bool streaming_paused() const { return streaming_paused_; }
  const TextureManager& manager() const { return manager_; }
  const EnvMapController& envmaps() const { return envmaps_; }
  IdMapPass& id_map() { return id_map_; }
  const uint32_t* target() const { return target_.data(); }
  const ResidencyOptions& options() const { return options_; }
  uint64_t init_pool_bytes() const { return init_pool_bytes_; }
  // Every latency sample since init (ResidencyFrame::latency_samples) by its frames: bin k
  // counts the samples of k frames, the last bin those of kLatencyBins - 1 frames or more.
  static constexpr uint32_t kLatencyBins = 1024;
  const uint32_t* latency_histogram() const { return latency_hist_.data(); }
  // The latency and pop from the frame's own view (ResidencyOptions::view_probe; nullptr
  // without it, or in a scene without textures).
  const ViewLatency* view_latency() const { return probing_ ? &view_ : nullptr; }

 private:
  // The frame's one time slice (triage/scheduler.h, EngineDesc::allocator_slice_us): the
  // manager's pipeline, the streaming and the environment maps' refresh are its tasks, each
  // stepping in bounded units while the slice has time and resuming next frame where it
  // stopped. Before the draws the pipeline and the streaming run, then the environment maps in
  // a run of their own: their steps are GPU work (captures, filters), as many as the frame-time
  // controller's allowance (EnvMapOptions::target_ms) gives, whatever the CPU slice holds; the
  // scheduler counts their CPU time against the slice. After the draws (the pump) the pipeline
  // (the frame's own ID map, where its read-back is in) and the streaming run again in what the
  // frame's runs left, and in the wait after the frame (idle()) both again, in the wait's own
  // time (TimeSliceScheduler::run_until).
  enum Phase : uint32_t { kBeforeDraw = 1u, kEnvMaps = 2u, kAfterDraw = 4u, kIdle = 8u };
  enum class Stage : uint8_t { Idle, Treating, Estimating, Deciding };
  struct PipelineTask final : TimeSliceTask {
    ResidencyController* c = nullptr;
    TaskStatus step(const SliceContext& ctx) override;
  };
  struct StreamTask final : TimeSliceTask {
    ResidencyController* c = nullptr;
    TaskStatus step(const SliceContext& ctx) override;
  };
  struct EnvMapTask final : TimeSliceTask {
    ResidencyController* c = nullptr;
    TaskStatus step(const SliceContext& ctx) override;
  };
  // The Perceptual policy's order of the reads: the estimate's quality (gain per byte).
  struct LevelGain final : LevelValue {
    const TextureManager* m = nullptr;
    float quality(uint32_t texture, uint32_t format, uint32_t level) const override;
  };
  LevelGain level_gain_;
  Error pipeline_step(const SliceContext& slice);
  // After the frame's draw (the ID pass was before it), in what is left of the slice (part of
  // manager_ms): the frame's ID map treated and decided where it is back, and the uploads of
  // what arrived meanwhile.
  Error pump(ResidencyFrame* out);
  Error stream_step(const SliceContext& ctx);
  // One run of `phase` after the frame's draw: the pump, in what the frame's slice left, or
  // (`wait`) the wait, until `deadline_ns` on the scheduler's clock. Its time and CPU time are
  // added to *ms and *cpu_ms, and, the pump's, to the frame's texture work, its slice marks
  // (over_slice, over_slice_cpu) made again; the pool marks (resident_bytes, over_pool) made
  // again after either; the tasks' first error.
  Error run_after_draw(uint32_t phase, ResidencyFrame* out, double* ms, double* cpu_ms, bool wait = false,
                       uint64_t deadline_ns = 0);
  // A decision's stages under way, or an ID map back to be treated: the pipeline has a step.
  bool pipeline_ready() const;
  // Streaming under way, a decision's stages under way or an ID map's read-back pending (no
  // GL call: it is asked at every poll of the wait).
  bool has_work() const;
  // The treated map's stamp, between the start of a treatment and its end.
  uint64_t treating_stamp_ = 0;
  PipelineTask pipeline_task_;
  StreamTask stream_task_;
  EnvMapTask envmap_task_;
  TimeSliceScheduler scheduler_;
  ResidencyFrame* frame_out_ = nullptr;  // the frame update() fills, for the tasks
  Error task_error_ = Error::Ok;         // the first error a task met this frame
  uint64_t io_busy_ns_ = 0;              // the workers' busy time at the last frame
  uint64_t upload_busy_ns_ = 0;          // the upload thread's, likewise
  // The policy's decision from the treated ID map; coarser targets evicted at once, finer
  // ones loaded at once when `at_once` (steady mode, priming), else left to streaming.
  Error decide_and_apply(bool at_once, ResidencyFrame* out);
  // idle()'s runs and sleeps until `until_ns`.
  Error wait_until(uint64_t until_ns, ResidencyFrame* out);
  // A decision's target applied: evictions now; with `at_once` the loads too.
  Error apply_decision(bool at_once, ResidencyFrame* out);
  // Textures below their target into order_, most valuable first; returns how many.
  uint32_t order_uploads();
  // VisibleLru: the manager's target (visible at its level, kNotVisible) made a whole state
  // within the pool by evicting the least recently used to their tails.

  EngineCore* engine_ = nullptr;
  PackReader* pack_ = nullptr;
  SceneGpu* scene_ = nullptr;
  ResidencyOptions options_{};
  uint64_t init_pool_bytes_ = 0;  // the pool at init: over_pool is measured against it
  bool streaming_paused_ = false;
  TextureManager manager_;
  EnvMapController envmaps_;
  bool joint_ = false;  // the environment maps in the texture decision (ResidencyOptions::joint_envmaps)
  double last_frame_ms_ = 0;
  IdMapPass id_map_;
  Stage stage_ = Stage::Idle;
  bool have_stats_ = false;
  bool unranked_map_ = false;  // a map treated since the environment maps' last step
  double gap_bound_ = 0;
  uint64_t id_frames_ = 0;
  // Sized once at init; the frame loop only indexes them.
  std::vector<uint32_t> target_, current_, order_;
  std::vector<float> priority_;
  // Latency: per texture the frame whose ID map first showed it (kNotVisible: not waiting),
  // whether a decision has seen it since, and whether the last treated map showed it.
  std::vector<uint64_t> visible_since_;
  std::vector<uint8_t> decided_since_, shown_;
  std::vector<uint32_t> latency_hist_;  // [kLatencyBins]
  uint64_t frame_ = 0;
  // The frame being drawn, after update() has counted it.
  uint64_t drawn_frame() const { return frame_ > 0 ? frame_ - 1 : 0; }
  void track_latency(uint64_t map_frame, ResidencyFrame* out);
  // The state the policy wants of texture t now (gold: every level), or kNotVisible; and
  // whether that level is resident (false when none is wanted).
  uint32_t wanted_state(uint32_t t) const { return options_.policy == TexturePolicy::Gold ? 0u : target_[t]; }
  bool at_wanted_level(uint32_t t) const;
  // The view probe (options_.view_probe): after the draw, this frame's residency recorded
  // and its pass rendered from `vp` into a free one of kViewPasses (none free: the frame is not
  // observed), its read-back not started; after the ID pass — whose read-back has just made
  // llvmpipe finish what was submitted — the read-backs of the passes rendered since, then
  // (or when no pass would be free next frame) those that have arrived observed in frame order.
  static constexpr uint32_t kViewPasses = 4;
  bool probing_ = false;  // options_.view_probe, in a scene with textures
  IdMapPass view_passes_[kViewPasses];
  ViewLatency view_;
  std::vector<uint8_t> view_ok_, view_on_;  // [textures]
  void probe_view(const glm::mat4& vp, bool culling, ResidencyFrame* out);
  void read_view(bool id_pass_ran, ResidencyFrame* out);
  // Just before the draw: what the upload thread finished since the update (while the ID pass
  // rendered) applies, so this frame's draw samples it; its time is the texture work's
  // (manager_ms). Nothing in deterministic runs or for gold (the update waited for every upload).
  void apply_before_draw(ResidencyFrame* out);
  // over_slice / over_slice_cpu from the frame's texture work so far (manager_ms, manager_cpu_ms).
  void mark_over_slice(ResidencyFrame* out) const;
};

}  // namespace triage::gpu
