// The environment maps of a scene's glossy objects at run time (METHOD.md §3): which objects
// get one of the engine's preallocated map slots (ranked by the ResourceAllocator on
// q_E = −α·ε_E from the latest treated ID map, or a baseline), each map captured from its
// object's centre and prefiltered for its lobe in time slices of one cube face per step, the
// number of steps per frame adapting so that a target frame time holds, and the shared static
// fallback map that an object without a slot shows instead. The diffuse texture estimate
// learns each glossy object's specular light (its TVI sees both lobes).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "triage/allocator.h"
#include "triage/engine_core.h"
#include "triage/error.h"
#include "triage/gpu/envmap_gpu.h"
#include "triage/gpu/scene_gpu.h"
#include "triage/pack_reader.h"
#include "triage/perception.h"
#include "triage/texture_manager.h"

namespace triage::gpu {

enum class EnvMapPolicy : uint8_t {
  All,           // every glossy object its own map (the gold standard; slots sized to fit)
  Perceptual,    // the paper: the maps whose absence would show least give way first
  LargestFirst,  // baseline: the objects largest on screen get the slots
};
const char* envmap_policy_name(EnvMapPolicy p);

struct EnvMapOptions {
  EnvMapPolicy policy = EnvMapPolicy::Perceptual;
  uint32_t face_size = 32;  // of the slots, the capture and the fallback (the finest lobe level)
  double target_ms = 0;     // frame-time target the refresh steps adapt to (0: no target)
  // Steps per frame at most: a map is 14 steps (6 capture faces, 6 filtered faces, the
  // read-back started, the read-back consumed once its fence has signalled).
  uint32_t max_steps_per_frame = 14;
  float keep_bonus = 0.5f;  // [ours] an object holding a map ranks as if (1 + this) × its coverage
  // One decision with the textures [ours, issue 20]: each glossy object is an action of the
  // texture manager's allocator (TextureManager::set_extra_action; the manager needs room for
  // glossy_count() of them), its approximations a map of the face size its lobe needs, half
  // and a quarter of it, or none (the fallback), costing the cube's bytes in the texture pool
  // and ranked with the textures by quality lost per byte. The engine's slot count stays as a
  // cap on the maps held, inside the decision (TextureManagerOptions::extra_cap: the maps it
  // removes give their bytes back to the textures; the gap bound covers it). The cubes are made at the chosen
  // size when they fit the pool (a replacement is made while the old map is shown), not preallocated. Needs a
  // manager: Perceptual only.
  bool joint = false;
  perception::DisplayModel display{};
};

// One glossy object's standing in the latest ranking (DIR/estimates.jsonl).
struct EnvMapEstimate {
  uint32_t object = 0;
  float coverage = 0;    // α: share of the ID map's pixels
  float q_d = 0;         // its diffuse texture's quality at the texture's coarsest level (0 untextured)
  float q_e = 0;         // −α·ε_E: what showing the fallback instead of its own map costs
  float env_mean = 0;    // F̄_e of its map (or of the fallback before it had one)
  float spatial = 0;     // ε_E's spatial term of that map
  bool has_map = false;  // its own map is complete and shown
  bool has_slot = false;
};

struct EnvMapFrame {
  uint32_t steps = 0;           // refresh steps run this frame
  uint32_t allowance = 0;       // the steps the frame-time controller allowed
  uint32_t maps_completed = 0;  // maps whose last step ran this frame
  uint32_t maps_shown = 0;      // glossy objects drawn with their own map
  uint32_t slots_used = 0;
  bool ranked = false;       // a new ranking from a treated ID map
  double ms = 0;             // CPU time of update() (submission; llvmpipe renders at glFinish)
  double gap_bound = 0;      // split mode: the slots ranking's (joint: 0, the texture decision's covers both)
  uint64_t bytes = 0;        // joint: the maps' cubes in the texture pool (shown and being made)
  uint32_t face_texels = 0;  // Σ face size of the maps shown (their sharpness, beside their number)
};

class EnvMapController {
 public:
  ~EnvMapController() { release(); }
  // After the scene is loaded (its textures at their first residency). Creates the slots
  // (the engine's envmap_slots budget), the capture cube and the fallback; nothing after.
  [[nodiscard]] Error init(EngineCore& engine, PackReader& pack, SceneGpu& scene,
                           const EnvMapOptions& options, std::string* detail);
  void release();
  // Load time: the fallback captured from the glossy objects' centre and filtered; then,
  // ranked from `manager`'s treated ID map when given (else every object in slot order),
  // the chosen maps made at once.
  [[nodiscard]] Error prime(TextureManager* manager);
  // Every frame before drawing: a new ranking when `treated` (the manager has a new ID map),
  // then refresh steps within the allowance set from the previous frame's time.
  [[nodiscard]] Error update(TextureManager* manager, bool treated, double last_frame_ms, EnvMapFrame* out);
  // Joint: after the manager's first decision at load time, the maps it chose made at once.
  [[nodiscard]] Error settle(TextureManager* manager);
  // Joint: the quality the slot cap took from the latest decision (≥ 0; the manager's gap
  // bound covers it).
  double cap_loss() const { return cap_loss_; }
  bool joint() const { return options_.joint; }
  // Joint: the cubes' bytes held in the texture pool now.
  uint64_t pool_bytes() const { return pool_bytes_; }

  uint32_t glossy_count() const { return uint32_t(glossy_.size()); }
  const EnvMapEstimate& estimate(uint32_t k) const { return glossy_[k].estimate; }
  uint32_t slot_capacity() const { return slots_.capacity(); }
  const EnvMapOptions& options() const { return options_; }
  GLuint fallback_cube() const { return fallback_; }

 private:
  struct Glossy {
    uint32_t object = 0;
    float rs = 0, phong = 1;
    uint32_t texture = pack::kNoIndex;
    uint32_t level = 0, size = 0;  // the slot level (and its size) filtered for the lobe
    uint32_t slot = kNone;
    uint64_t refreshed = 0;  // frame of the last completed map (0: never)
    EnvMapEstimate estimate;
    // Joint: the approximations' face sizes (finest first; "none" follows them), each one's
    // spatial term against the finest (from the latest read-back), the map shown (cube, at
    // cube_size) and the one being made (next), the size the decision wants (0: none).
    uint32_t sizes[3] = {}, size_count = 0;
    float size_spatial[3] = {};
    GLuint cube = 0, next = 0;
    uint32_t cube_size = 0, next_size = 0, want = 0;
    bool slot_held = false;
  };
  static constexpr uint32_t kNone = 0xffffffffu;
  static constexpr uint32_t kStepsPerMap = 14;
  Error rank(TextureManager* manager, EnvMapFrame* out);
  // One step of the current job, choosing the next job when idle. The read-back's second
  // step waits for its fence: *waiting (the frame's steps stop) unless `wait` blocks for it.
  Error step(bool wait, bool* waiting);
  bool next_job();
  void drop_slot(Glossy& g);
  Error measure(Glossy& g, GLuint cube, uint32_t level, uint32_t size);
  void measure_sizes(Glossy& g, const envmap::CubeMap& map);
  // Joint: the manager's latest choices (capped by the slots there); the cubes they need.
  void apply_joint(TextureManager& manager);
  void make_cubes();
  void count_pool_bytes();
  void release_joint(Glossy& g);
  uint32_t approx_held(const Glossy& g) const;

  EngineCore* engine_ = nullptr;
  PackReader* pack_ = nullptr;
  SceneGpu* scene_ = nullptr;
  EnvMapOptions options_{};
  EnvMapSlots slots_;
  CubeCapture capture_;
  CubePrefilter prefilter_;
  CubeReader reader_;
  GLuint fallback_ = 0;
  ResourceAllocator allocator_;
  std::vector<Glossy> glossy_;
  std::vector<envmap::Candidate> candidates_;
  std::vector<uint32_t> choice_, order_;
  uint32_t job_ = kNone, job_step_ = 0;
  GLuint job_target_ = 0;  // the cube the job fills (a job whose target changed starts again)
  uint64_t seen_decisions_ = ~0ull;
  double cap_loss_ = 0;
  uint64_t pool_bytes_ = 0;

  float allowance_ = 0;
  double previous_frame_ms_ = 0;
  uint64_t frame_ = 0;
  float near_ = 0.01f, far_ = 100.0f;
};

// Appends one JSON line per glossy object of `env`'s latest ranking to `out` (the runner's
// DIR/estimates.jsonl): {"frame", "object" (its name), "material" {rd, rs, phong},
// "coverage", "q_d", "q_e", "has_map", "has_slot", "env_mean", "spatial"}.
void append_estimates(std::string& out, uint32_t frame, const PackReader& pack, const SceneGpu& scene,
                      const EnvMapController& env);

}  // namespace triage::gpu
