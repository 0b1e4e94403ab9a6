// Triage's public API for a fixed-budget game build (docs/api.md): create the renderer from an
// engine description and a pack, then every frame set the camera and draw; read every
// budget's limit, use and peak and the allocator's figures at any time; switch the texture
// policy and mode between frames. No GL type appears here: the caller's platform layer makes a
// GLES 3 context current before create() (platform::HeadlessGl headless, or the game's own
// window), and the renderer draws into its own off-screen target, which read_pixels copies
// out and present() puts into the caller's framebuffer (a window's). Everything is allocated
// in create(); no call after it allocates. Caller mistakes come back as named errors, never
// as a crash.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>

#include "triage/camera_path.h"
#include "triage/engine_desc.h"
#include "triage/error.h"
#include "triage/texture_manager.h"

namespace triage {

// What draw() shows (docs/viewer.md): the shaded scene, or a debug view of it.
enum class RendererView : uint8_t {
  Shaded,
  // Per pixel, the resident finest level of its texture against the level the gold standard
  // samples there: two or more levels short, one short, exact, one extra, two or more extra
  // (kAccuracyViewColours); untextured surfaces grey.
  Accuracy,
  Ids,  // one colour per draw pair (object, texture), as the TextureIDMap records them
  // Glossy objects by the environment map they reflect: their own, the shared fallback, none
  // (kEnvMapViewColours); diffuse surfaces grey.
  EnvMaps,
  // Green where the resident level is the one the gold standard samples, red where the budget
  // cut it (docs/texture-manager.md).
  Mip,
};
// The env-map view's colours (linear RGB, times the surface's shade): own map, fallback, none.
inline constexpr float kEnvMapViewColours[3][3] = {
    {0.15f, 0.85f, 0.30f}, {1.00f, 0.60f, 0.10f}, {0.90f, 0.10f, 0.10f}};
// The accuracy view's colours (linear RGB, times the surface's shade), short to extra.
inline constexpr float kAccuracyViewColours[5][3] = {{0.90f, 0.08f, 0.08f},
                                                     {1.00f, 0.55f, 0.05f},
                                                     {0.10f, 0.80f, 0.20f},
                                                     {0.10f, 0.65f, 0.95f},
                                                     {0.35f, 0.20f, 0.95f}};

// Who gets the environment-map slots (docs/envmaps.md): Auto is every glossy object under
// the gold standard and the perceptual decision under the other policies.
enum class EnvMapChoice : uint8_t { Auto, Perceptual, LargestFirst, All };

struct RendererDesc {
  EngineDesc engine{};              // budgets and arenas (zero fields: the defaults, docs/budgets.md)
  const char* pack_path = nullptr;  // a scene pack (triage-cook)
  uint32_t width = 640, height = 480;
  TexturePolicy policy = TexturePolicy::Perceptual;  // Gold: every level resident, no decisions
  ResidencyMode mode = ResidencyMode::FrameRate;
  double target_ms = 0;  // frame-time target of the environment maps' refresh (0: none)
  bool envmaps = true;   // glossy objects' environment maps
  // Pack formats textures may be resident in (bit c = pack::TextureFormat code c; the
  // context's own limit applies too).
  uint32_t format_mask = ~0u;
  // Fixed work per frame, not the clock: a run repeats decision for decision (the allocator
  // slice and the frame-time target set aside; gpu::ResidencyOptions::deterministic).
  bool deterministic = false;
  EnvMapChoice envmap_choice = EnvMapChoice::Auto;
  RendererView view = RendererView::Shaded;  // what draw() shows until set_view
  // The radiosity mesh: `elements` (0: the pack's count, capped by engine.max_elements) in
  // `criterion`'s order (-1: the pack's; 0 photometric, 1 perceptual).
  uint32_t elements = 0;
  int criterion = -1;
  // The frame loop's measuring and prediction options (docs/api.md#command-line-options; the
  // defaults are FrameLoopDefaults', the same in every program).
  uint32_t id_map_scale = FrameLoopDefaults::kIdMapScale;    // the ID map is 1/K of the frame each way
  uint32_t id_map_every = FrameLoopDefaults::kIdMapEvery;    // the ID pass every N frames
  float predict_frames = FrameLoopDefaults::kPredictFrames;  // the ID map's camera F frames ahead
  float guard_band = FrameLoopDefaults::kGuardBand;          // the ID map's field of view over the frame's
  // Each texture's coverage the most of the last K ID maps, the pass jittered (1: the latest).
  uint32_t coverage_history = FrameLoopDefaults::kCoverageHistory;
  bool hidden_recency = true;  // unsampled levels released least recently sampled first
  bool culling = true;         // objects outside the view frustum skipped
  bool finish_frames = false;  // glFinish ends each draw(), its time then includes the GPU's work
};

// One budget: what it may hold, holds now, and held at most since create().
struct BudgetStats {
  const char* name = "";
  uint64_t limit = 0, used = 0, peak = 0;
};

struct RendererStats {
  uint64_t frames = 0;  // frames drawn
  BudgetStats texture_pool, upload_per_frame, envmap_slots, elements;
  // The GPU memory account beside the texture pool (docs/budgets.md): cube maps, render
  // targets and renderbuffers, buffers; and every GL object's bytes together.
  BudgetStats envmap_bytes, render_target_bytes, buffer_bytes;
  uint64_t gpu_bytes = 0, gpu_bytes_peak = 0, gpu_bytes_limit = 0;
  // The last frame.
  double frame_ms = 0;        // draw()'s wall time (manager, streaming, draw, ID pass, finish)
  double manager_ms = 0;      // the texture manager's share (wall time)
  double manager_cpu_ms = 0;  // the same, the frame thread's own CPU time (CLOCK_THREAD_CPUTIME_ID)
  double idle_ms = 0;         // idle()'s runs after the frame (wall time; not in manager_ms)
  double idle_late_ms = 0;    // how far past the time given its last run ended (0: in time)
  uint32_t waits_late = 0;    // idle() calls that ended past their time
  double allocator_ms = 0;    // the last decision's allocator time
  double quality = 0;         // Q of the resident textures (0 = the gold standard's)
  double gap_bound = 0;       // how far the last decision may be from the optimum (METHOD.md §1)
  // The frame's upload budget's use: what the wait before it (idle()) and the frame uploaded.
  uint64_t uploaded_bytes = 0;
  uint32_t envmaps_shown = 0;
  // Since create().
  double allocator_ms_max = 0;
  uint32_t decisions = 0;
  uint32_t budget_violations = 0;  // frames with the resident textures above the pool (0 expected)
  // Frames whose texture work exceeded the allocator slice, by wall and by thread CPU time.
  uint32_t frames_over_slice = 0, frames_over_slice_cpu = 0;
  // Textures that came into view and reached their wanted level (each a latency sample), the
  // most frames one took; texture-frames on screen, and of them shown below the wanted level.
  uint64_t latency_samples = 0;
  uint32_t latency_max = 0;
  uint64_t visible_texture_frames = 0, pop_texture_frames = 0;
};

class Renderer {
 public:
  // Needs a current GLES 3 context. InvalidArgument (no pack, a zero size), the engine's and
  // the pack's own errors (InvalidDescription, FileNotFound, PackCorrupt, …), GlError. `detail`
  // (optional, `detail_size` bytes) receives a sentence on what failed.
  [[nodiscard]] static Error create(const RendererDesc& desc, std::unique_ptr<Renderer>* out,
                                    char* detail = nullptr, size_t detail_size = 0);
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  // The camera of the next draw (InvalidArgument: not finite, or position = look_at).
  [[nodiscard]] Error set_camera(const CameraPose& pose);
  // One frame from the camera: texture manager, streaming, environment maps, ID pass, draw.
  // InvalidState before set_camera.
  [[nodiscard]] Error draw();
  // Between frames, while the loop waits for its display (a game at a set rate): for up to
  // `seconds` (at most an hour) the streaming takes each read as it arrives and issues its
  // upload, so that the next draw() samples it, and the ID map the last frame rendered is
  // treated and decided. The time is the caller's, apart from the frame's slice: the runs stop
  // 0.5 ms before it is up (one begun before then may end past it: stats().idle_late_ms) and
  // count in the last frame's idle_ms, not its manager_ms; it sleeps between runs and returns
  // early once nothing is under way. Its uploads are the next frame's: in that frame's upload
  // budget and its uploaded_bytes. Nothing before the first draw(), in deterministic runs, or
  // for gold. InvalidArgument: negative or not finite.
  [[nodiscard]] Error idle(double seconds);
  // The display's wait of a game at a set rate: idle(seconds), then a sleep for what it leaves;
  // returns `seconds` (at most an hour, as idle()) after the call: the time of the loop's next
  // draw(). InvalidArgument as idle().
  [[nodiscard]] Error pace(double seconds);
  // The last frame, RGBA8 top row first (`bytes` >= width·height·4, else InvalidArgument).
  [[nodiscard]] Error read_pixels(uint8_t* rgba, size_t bytes) const;
  // The last frame into the caller's framebuffer (GL name; 0: the window's default one),
  // scaled to its `width` × `height` (a blit; an sRGB-capable framebuffer shows the same
  // colours as read_pixels). Leaves that framebuffer bound, for the caller's overlays.
  // InvalidArgument: a zero size.
  [[nodiscard]] Error present(uint32_t framebuffer, uint32_t width, uint32_t height) const;
  // The pool the texture decisions fit in, at most the texture pool of create() (the hard
  // budget, RendererStats::texture_pool): a budget's effect seen live, the textures moving to
  // it at the streaming's pace. InvalidArgument: 0 or above the hard budget.
  [[nodiscard]] Error set_texture_pool_target(uint64_t bytes);
  uint64_t texture_pool_target() const;
  // Streaming paused: the decisions go on, nothing more is read or uploaded until resumed.
  void set_streaming_paused(bool paused);
  bool streaming_paused() const;
  // What the next draws show (Shaded at create()).
  void set_view(RendererView view);
  RendererView view() const;

  // Between frames. Gold cannot be switched to or from (InvalidArgument): it is a residency
  // of its own, chosen at create().
  [[nodiscard]] Error set_policy(TexturePolicy policy);
  [[nodiscard]] Error set_mode(ResidencyMode mode);
  TexturePolicy policy() const;
  ResidencyMode mode() const;

  const RendererStats& stats() const;

  // The pack's camera paths.
  uint32_t path_count() const;
  const char* path_name(uint32_t path) const;
  int32_t find_path(const char* name) const;  // -1 when absent
  float path_duration(uint32_t path) const;
  // A pose that frames the scene from its open +z side (a pack without paths: the Cornell box's
  // own camera), looking at its centre.
  CameraPose framing_pose() const;
  // The scene's size (the diagonal of its reflecting surfaces' bounds), for a camera's speed.
  float scene_size() const;
  // The pose at t seconds from the path's start (InvalidArgument: no such path).
  [[nodiscard]] Error path_pose(uint32_t path, float t, CameraPose* out) const;

  uint32_t width() const;
  uint32_t height() const;

  struct Impl;

 private:
  explicit Renderer(std::unique_ptr<Impl> impl);
  Error wait(double seconds, bool sleep);  // idle() (sleep false) and pace()
  std::unique_ptr<Impl> impl_;
};

}  // namespace triage
