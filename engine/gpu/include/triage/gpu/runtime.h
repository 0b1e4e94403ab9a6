// gpu::Runtime: the engine's frame as one object (docs/architecture.md, "One runtime"). It
// opens a pack, builds the scene, the residency controller (texture manager, streaming,
// environment maps) and the prediction camera from one RuntimeDesc whose defaults are
// resolved once (resolve_runtime_desc), and runs a frame for a camera pose. triage::Renderer
// (and through it triage-view and the game loop), triage-run's walk and still image, the
// comparison's variants and the mesh comparison all drive it; none of them wires the frame's
// parts itself.
#pragma once

#include <cstdint>
#include <string>

#include <glm/glm.hpp>

#include "triage/camera_path.h"
#include "triage/engine_core.h"
#include "triage/gpu/residency.h"
#include "triage/gpu/scene_gpu.h"
#include "triage/pack_reader.h"
#include "triage/platform/file.h"
#include "triage/platform/gl.h"
#include "triage/renderer.h"

namespace triage::gpu {

struct RuntimeDesc {
  EngineDesc engine{};    // budgets and arenas (zero fields: the engine's defaults)
  std::string pack_path;  // a scene pack (triage-cook)
  uint32_t width = 640, height = 480;
  // The radiosity mesh: `elements` (0: the pack's count, capped by the element budget) in
  // `criterion`'s order (-1: the pack's; 0 photometric, 1 perceptual).
  uint32_t elements = 0;
  int criterion = -1;
  // A fixed residency (residency.policy Gold): every texture from this level on (0: every
  // level, the gold standard; k: a uniform bias of k levels). Managed policies start from
  // their coarsest tails and the controller brings in what it decides.
  uint32_t drop_levels = 0;
  // false: the scene and its target only, no residency controller (the textures as loaded,
  // no environment maps): the mesh comparison, which reloads the mesh (reload_mesh).
  bool controller = true;
  // The ID map is 1/id_map_scale of the frame each way (ResidencyOptions::id_map_width and
  // height, when those are 0).
  uint32_t id_map_scale = FrameLoopDefaults::kIdMapScale;
  // The texture manager's and environment maps' options. Left 0, resolve_runtime_desc fills:
  // frame_width/height (the frame), id_map_width/height (the frame over id_map_scale),
  // pool_bytes (the engine's texture pool); id_map_fov_scale is always the prediction's.
  ResidencyOptions residency{};
  PredictionCamera::Options prediction{};  // the ID map's camera: frames ahead, guard band
};

// The environment maps' policy of a choice under a texture policy (Auto: every glossy object
// its map under the gold standard, the perceptual decision under the others).
EnvMapPolicy envmap_policy(EnvMapChoice choice, TexturePolicy textures);

// The runtime a RendererDesc describes: the Renderer's, and that of any program that parsed
// the shared options (triage/options.h) into one.
RuntimeDesc runtime_desc(const RendererDesc& desc);

// The scene's debug view that draws a RendererView.
DebugView debug_view(RendererView view);

// The desc with every default the runtime takes from elsewhere filled in (the one place they
// are resolved): see RuntimeDesc.
RuntimeDesc resolve_runtime_desc(const RuntimeDesc& desc);

class Runtime {
 public:
  Runtime() = default;
  Runtime(const Runtime&) = delete;
  Runtime& operator=(const Runtime&) = delete;

  // Needs a current GLES 3 context. InvalidArgument (no pack, a frame outside 1..8192, an
  // id_map_scale of 0), the engine's, the pack's and the scene's own errors, GlError; `detail`
  // (optional) says what failed.
  [[nodiscard]] Error open(const RuntimeDesc& desc, std::string* detail);
  // Load time, before the first frame: the texture manager primed from `first` (null: the
  // first pose of the pack's first path, else the framing view) and the environment maps made.
  [[nodiscard]] Error prime(const CameraPose* first = nullptr);
  // One frame from `pose` (null: the framing view): the controller's whole frame
  // (ResidencyController::run_frame) with the prediction camera's ID-map view; without a
  // controller, the scene drawn into the target.
  [[nodiscard]] Error frame(const CameraPose* pose, const ResidencyController::Draw& draw,
                            ResidencyFrame* out, SceneStats* stats = nullptr);
  // Between frames, while the loop waits for its display: ResidencyController::idle (nothing
  // without a controller). `out`: the last frame's.
  [[nodiscard]] Error idle(uint64_t until_ns, ResidencyFrame* out);
  // The display's wait of a loop at a set rate: idle() until `due_ns` (platform::monotonic_ns),
  // then a sleep for what it leaves; returns at `due_ns` (at once when that has passed).
  [[nodiscard]] Error pace(uint64_t due_ns, ResidencyFrame* out);
  // Without a controller only: the mesh at another count and order (InvalidState with one).
  [[nodiscard]] Error reload_mesh(uint32_t elements, int criterion, std::string* detail);

  const RuntimeDesc& desc() const { return desc_; }
  float aspect() const { return float(desc_.width) / float(desc_.height); }
  EngineCore& engine() { return engine_; }
  const EngineCore& engine() const { return engine_; }
  PackReader& pack() { return pack_; }
  const PackReader& pack() const { return pack_; }
  SceneGpu& scene() { return scene_; }
  const SceneGpu& scene() const { return scene_; }
  ResidencyController& residency() { return rc_; }
  const ResidencyController& residency() const { return rc_; }
  platform::RenderTarget& target() { return target_; }
  const platform::RenderTarget& target() const { return target_; }
  bool has_controller() const { return desc_.controller; }
  // The pose of path `path` at t seconds from its start (path < pack().path_count()).
  CameraPose path_pose(uint32_t path, float t) const;

 private:
  RuntimeDesc desc_{};
  EngineCore engine_;
  platform::FileSource source_;
  PackReader pack_;
  SceneGpu scene_;
  platform::RenderTarget target_;
  ResidencyController rc_;
  PredictionCamera predictor_;
};

}  // namespace triage::gpu
