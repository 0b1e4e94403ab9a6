// The diffuse texture manager (METHOD.md §2, §4): the treatment of the TextureIDMap, the
// quality estimate of every sub-pyramid, and the residency decision of each policy. No GL:
// the GPU pass that produces the ID map and the streaming that applies a decision live in
// the engine's GPU side (engine/gpu); both meet here through plain arrays.
//
// ID map pixel (4 × uint32, as read back from the RGBA32UI target):
//   [0] object index + 1 (0: background), [1] draw pair index + 1 (0: untextured),
//   [2] float bits of the level λ the gold standard's sampler computes (fractional, >= 0),
//   [3] float bits of the illumination I (linear luminance of exposure × radiosity).
// A draw pair is one (object, texture) range of the scene; see TextureManager::init.
//
// Approximations: a texture is resident as one of its pack formats (index f into
// PackReader::texture(t).formats, 0 = the best stored) from one first level j: the pair
// (f, j), one integer (approx()). Every state array of the manager and the streamer holds
// these; with one format they are plain first levels.
#pragma once

#include <algorithm>
#include <cstdint>

#include "triage/allocator.h"
#include "triage/arena.h"
#include "triage/error.h"
#include "triage/pack_reader.h"
#include "triage/perception.h"

namespace triage {

enum class TexturePolicy : uint8_t {
  Gold,        // every level resident, no budget: the reference
  VisibleLru,  // classical: load what is visible at the sampled level, evict least recently used
  ScreenSize,  // current engines: the ID map's level, then one uniform bias until the pool fits
  Perceptual,  // this paper: the allocator on perceived quality per byte
};
enum class ResidencyMode : uint8_t {
  FrameRate,  // the upload budget holds every frame; the state may change a lot
  Steady,     // hysteresis in the decision; a decision's uploads are applied at once
};
const char* policy_name(TexturePolicy p);
const char* mode_name(ResidencyMode m);
bool parse_policy(const char* s, TexturePolicy* out);
bool parse_mode(const char* s, ResidencyMode* out);

// (format index, first level) as one integer, and back.
constexpr uint32_t approx(uint32_t format, uint32_t level) { return format << 16 | level; }
constexpr uint32_t approx_level(uint32_t a) { return a & 0xffffu; }
constexpr uint32_t approx_format(uint32_t a) { return a >> 16; }

struct DrawPair {
  uint32_t texture;  // pack texture index
  uint32_t object;
};

struct TextureManagerOptions {
  TexturePolicy policy = TexturePolicy::Perceptual;
  ResidencyMode mode = ResidencyMode::FrameRate;
  uint64_t pool_bytes = 0;         // the hard budget the decision fits in
  uint32_t tail_max_size = 8;      // levels of at most this many texels a side stay resident
  float steady_hysteresis = 0.5f;  // Steady: weight of the cost of leaving the current state
  // Formats the decisions may use: bit c set = format code c allowed (pack::TextureFormat),
  // e.g. what the GL context can sample and what the run allows (--texture-formats).
  uint32_t format_mask = ~0u;
  // Coverage over the last this many treated ID maps [ours, docs/texture-manager.md]: a draw
  // pair (or object) the latest map saw has the latest map's counts; one it did not see has,
  // per level, the largest count any map of the history saw, at their mean illumination.
  // With the ID pass jittered by a quarter pixel between maps (IdMapPass), a surface smaller
  // than one ID-map pixel that any of them sampled keeps its coverage, and what the latest
  // map sees is never stale. An object the latest map did not draw (outside its frustum:
  // treat's `drawn`) has none: the jitter cannot have hidden it. 1: the latest map alone. At
  // most kMaxCoverageHistory.
  uint32_t coverage_history = 1;
  // Actions of other resources held in the same pool [ours, issue 20]: room for this many
  // (the environment maps of the glossy objects), ranked with the textures by the Perceptual
  // decision (set_extra_action); the other policies leave them out.
  uint32_t extra_actions = 0;
  // At most this many extra actions held at a costly approximation (the environment-map slot
  // count): the decision narrows the cheapest losses to their last approximation and decides
  // again while more are (the gap bound against the uncapped optimum).
  uint32_t extra_cap = ~0u;
  // Unseen levels released least recently sampled first [ours, docs/texture-manager.md]: the
  // resident levels no map of the coverage history samples (every level of a hidden texture,
  // the levels finer than v_i of a visible one) lose nothing on screen (q = 0, the paper: they
  // go first, among themselves in no useful order); with this, the Perceptual decision gives
  // each level a loss of kRecencyPerByte per byte over (1 + maps since one sampled it), far
  // below what any level on screen loses: they still go before any texture on screen gives up
  // quality, the level sampled longest ago first, as an LRU cache of levels would.
  bool hidden_recency = false;
  perception::DisplayModel display{};
};
inline constexpr uint32_t kMaxCoverageHistory = 8;

// Per-texture results of one treated ID map.
struct TextureView {
  uint32_t pixels = 0;             // A_i
  uint32_t finest = 0;             // v_i (meaningful when pixels > 0)
  uint32_t level_pixels[16] = {};  // A_i,m
  float level_light[16] = {};      // Ī_i,m: mean illumination over those pixels (0 if none)
  uint32_t latest_pixels = 0;      // of those, what the latest map itself saw (no history)
};

class TextureManager {
 public:
  static constexpr uint32_t kMaxLevels = 16;
  static constexpr uint32_t kMaxFormats = pack::kMaxFormats;
  static constexpr uint32_t kMaxApprox = kMaxLevels * kMaxFormats;
  static constexpr uint32_t kNotVisible = 0xffffffffu;

  // `pairs`: the scene's (object, texture) draw ranges, indexed as the ID map's pair ids.
  // `used` (optional): used[t] = the scene shows texture t; the others cost nothing.
  // FormatUnsupported when a used texture has no format that options.format_mask allows.
  [[nodiscard]] Error init(LinearArena& arena, const PackReader& pack, const DrawPair* pairs,
                           uint32_t pair_count, uint32_t object_count, const TextureManagerOptions& options,
                           const uint8_t* used = nullptr);
  const TextureManagerOptions& options() const { return options_; }
  // Between frames: the next decision follows the new policy / mode (nothing to reallocate).
  void set_policy(TexturePolicy p) { options_.policy = p; }
  void set_mode(ResidencyMode m) { options_.mode = m; }
  // The pool the next decisions fit in (a target within the engine's hard texture budget).
  void set_pool_bytes(uint64_t bytes) { options_.pool_bytes = bytes; }
  uint32_t texture_count() const { return texture_count_; }

  // Treatment (METHOD.md §4): coverage per pair, per level, mean illumination per level,
  // per object coverage, per texture A_i, A_i,m and v_i. `pixels` words = 4 × count.
  // InvalidArgument: a pixel names a pair or object the scene does not have.
  // `drawn` (optional, [objects]): nonzero for each object the ID pass drew (inside the map's
  // frustum); the coverage history counts no row of an object the latest map did not draw.
  // nullptr: every object drawn.
  [[nodiscard]] Error treat(const uint32_t* pixels, uint32_t count, const uint8_t* drawn = nullptr);

  // The same three stages in steps that resume (the controller's time-sliced pipeline,
  // METHOD.md §2 "Amortise"): begin, then step(units) until it returns true, units being
  // pixels (treatment), draw pairs (estimate) and textures (decision). What the rest of the
  // manager reads (views, object coverage, quality; the caller's target) changes only when a
  // stage completes, so a stage in progress leaves every published result as it was.
  // `pixels` (and `drawn`) must stay valid until the treatment completes. *status: the treatment's error
  // (InvalidArgument for a pixel naming a pair or object the scene does not have), the
  // decision's as decide() returns it.
  [[nodiscard]] Error treat_begin(const uint32_t* pixels, uint32_t count, const uint8_t* drawn = nullptr);
  bool treat_step(uint32_t pixels, Error* status);
  void estimate_begin();
  bool estimate_step(uint32_t pairs);
  void decide_begin(const uint32_t* current);
  bool decide_step(uint32_t textures, uint32_t* target, AllocationResult* result, Error* status);
  uint32_t frame_pixels() const { return frame_pixels_; }
  // The exponent the decision pools pixels with (the pack's; 1 before init): another
  // resource's loss competes with the textures' on this scale (envmap::map_quality).
  float error_pooling() const { return pooling_; }
  const TextureView& view(uint32_t t) const { return views_[t]; }
  uint32_t object_pixels(uint32_t o) const { return object_pixels_[o]; }
  bool object_visible(uint32_t o) const { return object_pixels_[o] != 0; }
  // Mean illumination I (linear, exposure × radiosity) over object o's pixels (0 if none).
  float object_light(uint32_t o) const {
    return object_pixels_[o] ? object_light_[o] / float(object_pixels_[o]) : 0.0f;
  }
  // The specular lobe's mean linear light rs·F̄_e on object o (0: a diffuse surface; the
  // environment maps set it, METHOD.md §3): the diffuse estimate's TVI then sees both lobes,
  // f = L_d / TVI(L_d + L_s).
  void set_specular_light(uint32_t o, float linear) {
    if (o < object_count_) specular_light_[o] = linear >= 0.0f && linear < 1e30f ? linear : 0.0f;
  }
  float specular_light(uint32_t o) const { return specular_light_[o]; }

  // Quality q_i(f, j) <= 0 of every approximation of every texture under the last treatment
  // (METHOD.md §2), the maximum error over the objects that show the texture. Each level's
  // pixels count their threshold-scaled error to the power p of the pack's tables
  // (PackReader::spatial_pooling) [ours]: −Σ_m (A_m/A)·(L̄/TVI · S_f(m, j))^p, the frame's
  // p-norm of per-pixel error to the p-th (p = 1: METHOD.md's sum).
  void estimate_quality();
  float quality(uint32_t t, uint32_t format, uint32_t j) const { return quality_[slot(t, format, j)]; }
  float quality(uint32_t t, uint32_t j) const { return quality(t, 0, j); }
  float approx_quality(uint32_t t, uint32_t a) const {
    return quality(t, approx_format(a), std::min<uint32_t>(approx_level(a), levels_[t] - 1u));
  }
  // What the Perceptual decision weighs: q_i(f, j), and with hidden_recency less
  // kRecencyPerByte · Σ_{m < j} b_f(m) / (1 + maps_unseen(t, m)), b_f(m) the bytes of level m
  // (levels never sampled: no term).
  static constexpr float kRecencyPerByte = 1e-15f;
  float decision_quality(uint32_t t, uint32_t format, uint32_t j) const;
  // Treated maps since one last sampled level m of texture t, that is saw t with v_i <= m
  // (kNeverSeen: none has); without m, since one last saw t at all.
  static constexpr uint32_t kNeverSeen = 0xffffffffu;
  uint32_t maps_unseen(uint32_t t, uint32_t m) const {
    return unseen_[size_t(t) * kMaxLevels + std::min<uint32_t>(m, kMaxLevels - 1u)];
  }
  uint32_t maps_unseen(uint32_t t) const { return maps_unseen(t, levels_[t] - 1u); }
  // Σ_i q_i(state[i]): the utility of a residency state (approx() per texture).
  double utility(const uint32_t* state) const;

  // The policy's wanted residency: target[i] = the approximation of texture i (approx()).
  // Gold: the best allowed format, level 0. VisibleLru (the classical streaming engine, all
  // of it here): the visible textures at their sampled level in the best allowed format (a
  // finer resident one kept), the others as `current` holds them; then, while the pool cannot
  // hold that, the least recently visible texture goes to its coarsest tail, visible or not
  // (without `current`: the visible ones, kNotVisible for the others). ScreenSize: the ID map's level in one
  // format for every texture, then one uniform bias and coarser format (bias first, then format) until the
  // pool fits. Perceptual: the allocator over every allowed (format, level) pair. `current` is what is
  // resident now (the incremental seed and the hysteresis' anchor). Perceptual never asks for
  // a level finer than both the finest visible one and what is resident in that format:
  // invisible levels are not loaded, and resident ones are the first to go.
  // With `current`, ScreenSize and Perceptual leave room in the pool for the transient of
  // the change (result->reserved, docs/budgets.md).
  [[nodiscard]] Error decide(const uint32_t* current, uint32_t* target, AllocationResult* result);

  // Another resource's action in the pool (k < options().extra_actions), for the next
  // Perceptual decision: `count` approximations (0 = the best, count − 1 = the cheapest;
  // at most kMaxExtraApprox), each with its bytes and quality q <= 0, of which first..count−1
  // are allowed (as ResourceAllocator::set_action: e.g. only the last, free one for something
  // not worth making now), and `current` the one held now (the seed, and the transient
  // reserve's old storage). An action never set is one approximation of 0 bytes and q = 0.
  // InvalidArgument: k, count, first or current out of range (current < first included).
  static constexpr uint32_t kMaxExtraApprox = 8;
  [[nodiscard]] Error set_extra_action(uint32_t k, uint32_t first, uint32_t count, const uint64_t* cost,
                                       const float* quality, uint32_t current);
  // The approximation the latest completed decision chose for extra action k.
  uint32_t extra_choice(uint32_t k) const { return extra_choice_[k]; }
  float extra_quality(uint32_t k, uint32_t a) const { return extra_q_[k * kMaxExtraApprox + a]; }
  uint64_t extra_bytes(uint32_t k, uint32_t a) const { return extra_cost_[k * kMaxExtraApprox + a]; }
  // What the cap took in the latest decision: Σ over the actions it narrowed of their quality
  // at the approximation the uncapped decision gave them less at their last one (≥ 0).
  double extra_cap_loss() const { return extra_cap_loss_; }
  // Completed decisions so far (a consumer of extra_choice() sees a new one by this).
  uint64_t decisions() const { return decisions_; }

  // Upload order: value per byte of bringing texture t from `resident` to `target`.
  float upload_priority(uint32_t t, uint32_t resident, uint32_t target) const;

  uint32_t tail_level(uint32_t t) const { return tail_[t]; }
  uint32_t level_count(uint32_t t) const { return levels_[t]; }
  // The best format index the decisions may use for texture t.
  uint32_t best_format(uint32_t t) const { return best_[t]; }
  bool format_allowed(uint32_t t, uint32_t format) const { return (allowed_[t] >> format) & 1u; }
  // Bytes of texture t resident as approximation a (0 for a texture the scene does not show).
  uint64_t approx_bytes(uint32_t t, uint32_t a) const {
    return cost_[slot(t, approx_format(a), std::min<uint32_t>(approx_level(a), levels_[t] - 1u))];
  }

 private:
  Error decide_within(const uint32_t* current, uint32_t* target, uint64_t budget, AllocationResult* result);
  // VisibleLru's target: the visible at their level, the rest as resident, then the least
  // recently visible to their tails until `budget` holds it (decide()'s comment); its bytes.
  uint64_t visible_lru(const uint32_t* current, uint32_t* target, uint64_t budget);
  // Perceptual: action t's list of (format, level) approximations for the allocator.
  Error set_perceptual_action(uint32_t t, const uint32_t* current);
  // The extra actions into the allocator after the textures' (Perceptual).
  Error set_extra_actions();
  // The allocator's decision over the actions set, within `budget` (Perceptual).
  Error perceptual_decide(const uint32_t* current, uint32_t* target, uint64_t budget, AllocationResult* r);
  // The transient reserve (decide()): decides again with less budget while state + transient
  // would not fit. `decide_once` runs one decision within a budget.
  template <class DecideOnce>
  Error decide_with_reserve(const uint32_t* current, uint32_t* target, AllocationResult* result,
                            DecideOnce&& decide_once);
  void treat_flush_runs();
  void treat_finish();
  static size_t slot(uint32_t t, uint32_t f, uint32_t j) {
    return (size_t(t) * kMaxFormats + f) * kMaxLevels + j;
  }

  const PackReader* pack_ = nullptr;
  float pooling_ = 1.0f;
  TextureManagerOptions options_{};
  uint32_t texture_count_ = 0, pair_count_ = 0, object_count_ = 0, frame_pixels_ = 0;
  const DrawPair* pairs_ = nullptr;
  uint8_t* pair_last_level_ = nullptr;     // [pairs]: the texture's coarsest level index
  uint32_t* pair_pixels_ = nullptr;        // [pairs] (over the coverage history)
  uint32_t* pair_level_pixels_ = nullptr;  // [pairs][kMaxLevels] (over the coverage history)
  float* pair_level_light_ = nullptr;      // [pairs][kMaxLevels], sum of I (idem)
  uint32_t* object_pixels_ = nullptr;      // [objects] (published)
  float* object_light_ = nullptr;          // [objects], sum of I (published)
  // One treated map per slot of the coverage history (a ring; the treatment in progress
  // writes slot history_next_): [slot][pairs][kMaxLevels] and [slot][objects].
  uint32_t* history_level_pixels_ = nullptr;
  float* history_level_light_ = nullptr;
  uint32_t* history_object_pixels_ = nullptr;
  float* history_object_light_ = nullptr;
  uint32_t history_ = 1, history_next_ = 0, history_filled_ = 0;
  const uint8_t* treat_drawn_ = nullptr;   // [objects]: what the map under treatment drew (or all)
  uint32_t* work_level_pixels_ = nullptr;  // the slot being treated
  float* work_level_light_ = nullptr;
  uint32_t* object_pixels_work_ = nullptr;
  float* object_light_work_ = nullptr;
  float* quality_work_ = nullptr;  // [textures][kMaxFormats][kMaxLevels]: the estimate in progress
  // Stage progress.
  const uint32_t* treat_px_ = nullptr;
  uint32_t treat_count_ = 0, treat_pos_ = 0, estimate_pos_ = 0, decide_pos_ = 0;
  Error treat_status_ = Error::Ok;
  const uint32_t* decide_current_ = nullptr;
  size_t run_slot_ = ~size_t(0);
  uint32_t run_n_ = 0, run_obj_ = ~0u, run_obj_n_ = 0;
  float run_light_ = 0.0f, run_obj_light_ = 0.0f;
  float* specular_light_ = nullptr;  // [objects], rs·F̄_e
  TextureView* views_ = nullptr;     // [textures]
  float* quality_ = nullptr;         // [textures][kMaxFormats][kMaxLevels]
  uint32_t* unseen_ = nullptr;       // [textures][kMaxLevels]: treated maps since level last sampled
  uint64_t* cost_ = nullptr;         // [textures][kMaxFormats][kMaxLevels], c_i(f, j)
  float* rel_luminance_ = nullptr;   // [textures][kMaxLevels], T̄_m / T̄_0
  float* scratch_q_ = nullptr;       // [kMaxFormats][kMaxLevels]
  uint32_t* by_cost_ = nullptr;      // [textures][kMaxApprox]: approx() by cost, descending
  uint8_t* by_cost_n_ = nullptr;     // [textures]
  uint32_t* choices_ = nullptr;      // [textures][kMaxApprox]: the allocator's list
  uint64_t* list_cost_ = nullptr;    // [kMaxApprox]
  float* list_q_ = nullptr;          // [kMaxApprox]
  uint32_t* pick_ = nullptr;         // [textures]: the allocator's choice / its seed
  uint8_t* levels_ = nullptr;        // [textures]
  uint8_t* tail_ = nullptr;          // [textures]
  uint8_t* shown_ = nullptr;         // [textures]: the scene shows it (init's `used`)
  // [textures]: VisibleLru's recency, a counter advanced for each texture a decision sees (in
  // texture order within a decision), the smallest evicted first.
  uint64_t* lru_stamp_ = nullptr;
  uint64_t lru_clock_ = 0;
  uint8_t* formats_ = nullptr;  // [textures]: formats in the pack
  uint8_t* allowed_ = nullptr;  // [textures]: bit f = format index f allowed
  uint8_t* best_ = nullptr;     // [textures]: the first allowed format index
  // Extra actions [options_.extra_actions][kMaxExtraApprox]: bytes, quality; their counts,
  // the state held, and the latest decision's choice.
  uint64_t* extra_cost_ = nullptr;
  float* extra_q_ = nullptr;
  uint8_t* extra_n_ = nullptr;
  uint8_t* extra_first_ = nullptr;
  uint8_t* extra_current_ = nullptr;
  uint8_t* extra_choice_ = nullptr;
  uint32_t extra_count_ = 0;
  uint64_t decisions_ = 0;
  double extra_cap_loss_ = 0;
  uint32_t* lagrange_pick_ = nullptr;       // [textures + extras]: the penalised decision's choice
  float lagrange_q_[kMaxExtraApprox] = {};  // one extra action's penalised qualities
  ResourceAllocator allocator_;
};

}  // namespace triage
