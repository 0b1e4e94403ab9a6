#include "triage/gpu/envmap_control.h"

#include <algorithm>
#include <cmath>

#include <nlohmann/json.hpp>

#include "triage/envmap.h"
#include "triage/platform/clock.h"
#include "triage/platform/gl.h"

namespace triage::gpu {

const char* envmap_policy_name(EnvMapPolicy p) {
  switch (p) {
    case EnvMapPolicy::All: return "all";
    case EnvMapPolicy::Perceptual: return "perceptual";
    case EnvMapPolicy::LargestFirst: return "largest-first";
  }
  return "?";
}

void EnvMapController::release() {
  if (scene_)
    for (const Glossy& g : glossy_) scene_->set_object_envmap(g.object, 0, 0.0f);
  for (Glossy& g : glossy_) release_joint(g);
  if (scene_) scene_->set_fallback_envmap(0, 0);
  slots_.release();
  capture_.release();
  prefilter_.release();
  reader_.release();
  delete_cube(fallback_, engine_ ? &engine_->gpu() : nullptr);
  glossy_.clear();
  scene_ = nullptr;
  job_ = kNone;
}

Error EnvMapController::init(EngineCore& engine, PackReader& pack, SceneGpu& scene,
                             const EnvMapOptions& options, std::string* detail) {
  release();
  engine_ = &engine;
  pack_ = &pack;
  scene_ = &scene;
  options_ = options;
  const uint32_t s = options_.face_size;
  if (s < 4 || s > 256 || (s & (s - 1)) != 0 || !(options_.target_ms >= 0)) {
    if (detail) *detail = "the environment-map face size must be a power of two in 4..256";
    return Error::InvalidArgument;
  }
  for (uint32_t o = 0; o < scene.object_count(); ++o) {
    const ObjectMaterial& m = scene.material(o);
    if (!(m.rs > 0.0f)) continue;
    Glossy g;
    g.object = o;
    g.rs = m.rs;
    g.phong = m.phong;
    g.texture = m.texture;
    g.size = envmap::face_size_for_lobe(m.phong, 1, s);
    g.level = uint32_t(std::lround(std::log2(float(s) / float(g.size))));
    for (uint32_t z = g.size; z >= std::max(1u, g.size / 4) && g.size_count < 3; z /= 2) {
      g.sizes[g.size_count++] = z;
      if (z == 1) break;
    }
    g.estimate.object = o;
    glossy_.push_back(g);
  }
  const uint32_t n = uint32_t(glossy_.size());
  candidates_.assign(n, envmap::Candidate{});
  choice_.assign(n, 1);
  order_.assign(n, 0);
  seen_decisions_ = ~0ull;
  cap_loss_ = 0;
  pool_bytes_ = 0;
  if (Error e = allocator_.init(engine.persistent_arena(), std::max(n, 1u)); e != Error::Ok) return e;
  if (Error e = options_.joint ? Error::Ok : slots_.init(engine, s, n); e != Error::Ok) {
    if (detail) *detail = "the environment-map slots could not be created";
    return e;
  }
  if (Error e = capture_.init(s, &engine.gpu()); e != Error::Ok) {
    if (detail) *detail = "the environment maps' capture cube does not fit the GPU budgets";
    return e;
  }
  if (Error e = prefilter_.init(); e != Error::Ok) return e;
  if (Error e = reader_.init(s, &engine.gpu()); e != Error::Ok) {
    if (detail) *detail = "the environment maps' read-back buffer does not fit the buffers GPU budget";
    return e;
  }
  Error fe = Error::Ok;
  fallback_ = create_cube(s, cube_level_count(s), &engine.gpu(), &fe);
  if (!fallback_) {
    if (detail) *detail = "the fallback environment map does not fit the envmaps GPU budget";
    return fe;
  }
  const float size = std::max(glm::length(scene.bounds().hi - scene.bounds().lo), 1e-3f);
  near_ = 0.001f * size;
  far_ = 2.0f * size;
  allowance_ = options_.target_ms > 0 ? 1.0f : float(options_.max_steps_per_frame);
  frame_ = 1;  // refreshed == 0 means never: load time counts as frame 1
  if (!platform::gl_check_error("EnvMapController::init", __FILE__, __LINE__)) return Error::GlError;
  return Error::Ok;
}

Error EnvMapController::measure(Glossy& g, GLuint cube, uint32_t level, uint32_t size) {
  if (Error e = reader_.read(cube, level, size); e != Error::Ok) return e;
  g.estimate.env_mean = envmap::mean_luminance(reader_.map());
  g.estimate.spatial = envmap::spatial_to_coarsest(reader_.map());
  measure_sizes(g, reader_.map());
  return Error::Ok;
}

void EnvMapController::measure_sizes(Glossy& g, const envmap::CubeMap& map) {
  // The loss of making the map at size z instead of the finest s0, from a read-back at size m:
  // against its own box-filtered blocks where z < m; each octave between m and s0 that the
  // read-back cannot show is taken to lose as much as its finest octave does [ours].
  const uint32_t m = std::max(map.size, 1u), s0 = g.sizes[0];
  const float per_octave = envmap::spatial_to_coarser(map, 2);
  const float missing = m < s0 ? std::log2(float(s0) / float(m)) : 0.0f;
  for (uint32_t i = 0; i < g.size_count; ++i) {
    const uint32_t z = g.sizes[i];
    g.size_spatial[i] = z >= m ? std::log2(float(s0) / float(z)) * per_octave
                               : envmap::spatial_to_coarser(map, m / z) + missing * per_octave;
  }
  g.size_spatial[0] = 0.0f;
}

uint32_t EnvMapController::approx_held(const Glossy& g) const {
  for (uint32_t i = 0; i < g.size_count; ++i)
    if (g.cube && g.cube_size == g.sizes[i]) return i;
  return g.size_count;  // none
}

void EnvMapController::release_joint(Glossy& g) {
  GpuMemory* gpu = engine_ ? &engine_->gpu() : nullptr;
  if (g.cube || g.next) {
    if (scene_) scene_->set_object_envmap(g.object, 0, 0.0f);
    delete_cube(g.cube, gpu);
    delete_cube(g.next, gpu);
    g.cube_size = g.next_size = 0;
  }
  if (g.slot_held && engine_) engine_->envmap_slots().give(1);
  g.slot_held = false;
  g.estimate.has_map = g.estimate.has_slot = false;
  g.refreshed = 0;
}

void EnvMapController::apply_joint(TextureManager& manager) {
  // The slot count is the decision's cap (TextureManagerOptions::extra_cap): what it took is
  // in the decision's gap bound; here it is only reported.
  cap_loss_ = manager.extra_cap_loss();
  for (uint32_t k = 0; k < glossy_count(); ++k) {
    Glossy& g = glossy_[k];
    const uint32_t a = manager.extra_choice(k);  // a size, or size_count: none
    g.want = a < g.size_count ? g.sizes[a] : 0;
    if (g.want == 0) {
      if (job_ == k) job_ = kNone;
      release_joint(g);
    }
  }
}

void EnvMapController::make_cubes() {
  GpuMemory& gpu = engine_->gpu();
  for (uint32_t k = 0; k < glossy_count(); ++k) {
    Glossy& g = glossy_[k];
    if (g.want == 0) continue;
    if (g.cube && g.cube_size == g.want) {  // what is shown is wanted: no replacement
      if (g.next) {
        if (job_ == k) job_ = kNone;
        delete_cube(g.next, &gpu);
        g.next_size = 0;
      }
      continue;
    }
    if (g.next && g.next_size == g.want) continue;  // being made
    if (g.next) {
      if (job_ == k) job_ = kNone;
      delete_cube(g.next, &gpu);
      g.next_size = 0;
    }
    if (!g.slot_held) {
      if (engine_->envmap_slots().take(1) != Error::Ok) continue;  // the cap: wait for a slot
      g.slot_held = true;
      g.estimate.has_slot = true;
    }
    Error e = Error::Ok;
    g.next = create_cube(g.want, 1, &gpu, &e, GpuBudget::Textures);
    g.next_size = g.next ? g.want : 0;  // not in the pool yet: tried again next frame
  }
  count_pool_bytes();
}

void EnvMapController::count_pool_bytes() {
  const GpuMemory& gpu = engine_->gpu();
  pool_bytes_ = 0;
  for (const Glossy& g : glossy_)
    pool_bytes_ += (g.cube ? gpu.bytes_of(GpuKind::Texture, g.cube) : 0) +
                   (g.next ? gpu.bytes_of(GpuKind::Texture, g.next) : 0);
}

Error EnvMapController::settle(TextureManager* manager) {
  if (!options_.joint || !manager || glossy_.empty()) return Error::Ok;
  seen_decisions_ = manager->decisions();
  apply_joint(*manager);
  make_cubes();
  for (uint32_t guard = 0; guard < kStepsPerMap * (glossy_.size() + 1); ++guard) {
    if (job_ == kNone && !next_job()) break;
    bool pending = false;
    for (const Glossy& g : glossy_) pending = pending || g.next != 0;
    if (!pending) break;
    bool waiting = false;
    if (Error e = step(true, &waiting); e != Error::Ok) return e;
  }
  count_pool_bytes();  // the old maps the new ones replaced are gone
  return Error::Ok;
}

Error EnvMapController::prime(TextureManager* manager) {
  if (glossy_.empty()) return Error::Ok;
  // The fallback: one capture from the centre of the glossy objects, each level of its mip
  // chain filtered for the lobes that read that level (their median exponent).
  Aabb box;
  for (const Glossy& g : glossy_) {
    box.add(scene_->object_bounds(g.object).lo);
    box.add(scene_->object_bounds(g.object).hi);
  }
  if (Error e = capture_.capture(*scene_, 0.5f * (box.lo + box.hi), near_, far_, pack::kNoIndex);
      e != Error::Ok)
    return e;
  const uint32_t s = options_.face_size;
  for (uint32_t level = 0, size = s; size >= 1; ++level, size /= 2) {
    std::vector<float> exps;  // load time
    for (const Glossy& g : glossy_)
      if (g.level == level) exps.push_back(g.phong);
    float n;
    if (!exps.empty()) {
      std::nth_element(exps.begin(), exps.begin() + exps.size() / 2, exps.end());
      n = exps[exps.size() / 2];
    } else {  // no lobe reads this level: the exponent whose half-width spans 4/3 texels
      const float half = 3.14159265f / (0.75f * float(size));
      n = std::log(0.5f) / std::log(std::cos(std::min(half, 1.5f)));
    }
    if (Error e = prefilter_.run(capture_.cube(), s, fallback_, size, n, level); e != Error::Ok) return e;
    if (size == 1) break;
  }
  scene_->set_fallback_envmap(fallback_, s);
  for (Glossy& g : glossy_)
    if (Error e = measure(g, fallback_, g.level, g.size); e != Error::Ok) return e;
  EnvMapFrame ignored;
  if (Error e = rank(manager, &ignored); e != Error::Ok) return e;
  if (options_.joint && manager) return Error::Ok;  // made by settle() once the manager has decided
  // The chosen maps made at once (a loading screen's work).
  for (uint32_t guard = 0; guard < kStepsPerMap * (glossy_.size() + 1); ++guard) {
    if (job_ == kNone) {
      bool pending = false;
      for (const Glossy& g : glossy_) pending = pending || (g.slot != kNone && g.refreshed == 0);
      if (!pending) break;
    }
    bool waiting = false;
    if (Error e = step(true, &waiting); e != Error::Ok) return e;
  }
  return Error::Ok;
}

void EnvMapController::drop_slot(Glossy& g) {
  if (g.slot == kNone) return;
  slots_.give_back(g.slot);
  scene_->set_object_envmap(g.object, 0, 0.0f);
  if (job_ != kNone && &glossy_[job_] == &g) job_ = kNone;
  g.slot = kNone;
  g.refreshed = 0;
  g.estimate.has_map = g.estimate.has_slot = false;
}

Error EnvMapController::rank(TextureManager* manager, EnvMapFrame* out) {
  const uint32_t n = glossy_count();
  const float total = manager ? float(std::max(manager->frame_pixels(), 1u)) : 1.0f;
  for (uint32_t k = 0; k < n; ++k) {
    Glossy& g = glossy_[k];
    EnvMapEstimate& est = g.estimate;
    envmap::Candidate& c = candidates_[k];
    est.coverage = manager ? float(manager->object_pixels(g.object)) / total : 0.0f;
    // The ID map's I already carries rd (the radiosity's reflectance): rd = 1 here.
    c.shading =
        envmap::Shading{1.0f, g.rs, 1.0f, manager ? manager->object_light(g.object) : 0.0f, est.env_mean};
    c.spatial = est.spatial;
    c.elevation_mean = 1.0f;
    est.q_d = 0.0f;
    if (g.texture != pack::kNoIndex && scene_->streamer().used(g.texture)) {
      const uint32_t level =
          std::min(scene_->streamer().resident_first(g.texture), pack_->texture(g.texture).level_count - 1);
      c.elevation_mean = std::max(1.0f, pack_->level(g.texture, level).elevation_mean);
      if (manager) est.q_d = manager->quality(g.texture, manager->tail_level(g.texture));
    }
    c.coverage = est.coverage;
    // On the textures' scale: pooled as the manager pools pixels (its p).
    const float pooling = manager ? manager->error_pooling() : 1.0f;
    est.q_e = envmap::map_quality(
        est.coverage, envmap::envmap_error(options_.display, c.shading, c.spatial, c.elevation_mean),
        pooling);
    if (g.slot != kNone) c.coverage *= 1.0f + options_.keep_bonus;
    if (manager) manager->set_specular_light(g.object, g.rs * est.env_mean);
    if (options_.joint && manager) {
      // Its approximations for the texture manager's decision: the sizes, then none.
      uint64_t cost[4];
      float q[4];
      const float held = g.cube ? 1.0f + options_.keep_bonus : 1.0f;  // the same keep bonus
      for (uint32_t i = 0; i < g.size_count; ++i) {
        cost[i] = cube_bytes(g.sizes[i], 1);
        q[i] = held * envmap::map_quality(est.coverage,
                                          envmap::envmap_error(options_.display, c.shading, g.size_spatial[i],
                                                               c.elevation_mean),
                                          pooling);
      }
      cost[g.size_count] = 0;  // none: the fallback, what split mode's q_E measures
      q[g.size_count] = std::min(held * est.q_e, g.size_count ? q[g.size_count - 1] : 0.0f);
      // An object out of view has its map made for nothing: none alone is allowed, unless it
      // holds one (kept while the pool has room, the first to go; as a texture's resident levels).
      const uint32_t first = !(est.coverage > 0) && !g.cube && !g.next ? g.size_count : 0;
      if (Error e = manager->set_extra_action(k, first, g.size_count + 1, cost, q, approx_held(g));
          e != Error::Ok)
        return e;
    }
  }
  if (options_.joint && manager) {
    out->ranked = true;
    return Error::Ok;
  }
  const uint32_t capacity = slots_.capacity();
  switch (options_.policy) {
    case EnvMapPolicy::All:
      for (uint32_t k = 0; k < n; ++k) choice_[k] = 0;
      break;
    case EnvMapPolicy::Perceptual: {
      if (!manager) {  // nothing seen yet: slot order
        for (uint32_t k = 0; k < n; ++k) choice_[k] = k < capacity ? 0 : 1;
        break;
      }
      AllocationResult r;
      const Error e = envmap::choose_maps(allocator_, options_.display, candidates_.data(), n, capacity,
                                          choice_.data(), &r, manager->error_pooling());
      if (e != Error::Ok && e != Error::BudgetExceeded) return e;
      out->gap_bound = r.gap_bound;
      break;
    }
    case EnvMapPolicy::LargestFirst: {
      for (uint32_t k = 0; k < n; ++k) order_[k] = k;
      // std::sort with the index as tie-break: deterministic, and no temporary buffer
      // (std::stable_sort may allocate one).
      std::sort(order_.begin(), order_.end(), [&](uint32_t a, uint32_t b) {
        return candidates_[a].coverage != candidates_[b].coverage
                   ? candidates_[a].coverage > candidates_[b].coverage
                   : a < b;
      });
      for (uint32_t r = 0; r < n; ++r)
        choice_[order_[r]] = r < capacity && (!manager || glossy_[order_[r]].estimate.coverage > 0) ? 0 : 1;
      break;
    }
  }
  // Chosen objects without a slot, most missed first, take free slots, then those of holders
  // that were not chosen (the least missed first); unchosen holders keep theirs otherwise.
  uint32_t want = 0;
  for (uint32_t k = 0; k < n; ++k)
    if (choice_[k] == 0 && glossy_[k].slot == kNone) order_[want++] = k;
  std::sort(order_.begin(), order_.begin() + want, [&](uint32_t a, uint32_t b) {
    const float qa = glossy_[a].estimate.q_e, qb = glossy_[b].estimate.q_e;
    return qa != qb ? qa < qb : a < b;
  });
  for (uint32_t w = 0; w < want; ++w) {
    Glossy& g = glossy_[order_[w]];
    uint32_t slot = kNone;
    if (slots_.acquire(&slot) != Error::Ok) {
      uint32_t victim = kNone;
      for (uint32_t k = 0; k < n; ++k)
        if (choice_[k] == 1 && glossy_[k].slot != kNone &&
            (victim == kNone || glossy_[k].estimate.q_e > glossy_[victim].estimate.q_e))
          victim = k;
      if (victim == kNone) break;  // every slot holds a chosen map
      drop_slot(glossy_[victim]);
      if (slots_.acquire(&slot) != Error::Ok) break;
    }
    g.slot = slot;
    g.refreshed = 0;
    g.estimate.has_slot = true;
    g.estimate.has_map = false;
  }
  out->ranked = true;
  return Error::Ok;
}

bool EnvMapController::next_job() {
  // A new map first (the most missed), else the least recently refreshed one. Joint: a map
  // being made (into next) is new.
  uint32_t best = kNone;
  const bool joint = options_.joint;
  for (uint32_t k = 0; k < glossy_count(); ++k) {
    const Glossy& g = glossy_[k];
    if (joint ? !g.cube && !g.next : g.slot == kNone) continue;
    if (best == kNone) {
      best = k;
      continue;
    }
    const Glossy& b = glossy_[best];
    const bool new_g = joint ? g.next != 0 : g.refreshed == 0, new_b = joint ? b.next != 0 : b.refreshed == 0;
    if (new_g != new_b ? new_g : new_g ? g.estimate.q_e < b.estimate.q_e : g.refreshed < b.refreshed)
      best = k;
  }
  job_ = best;
  job_step_ = 0;
  job_target_ = 0;
  return best != kNone;
}

Error EnvMapController::step(bool wait, bool* waiting) {
  *waiting = false;
  if (job_ == kNone && !next_job()) return Error::Ok;
  Glossy& g = glossy_[job_];
  const Aabb& b = scene_->object_bounds(g.object);
  const bool joint = options_.joint;
  const GLuint cube = joint ? (g.next ? g.next : g.cube) : slots_.cube(g.slot);
  const uint32_t level = joint ? 0 : g.level, size = joint ? (g.next ? g.next_size : g.cube_size) : g.size;
  if (joint && cube != job_target_) {  // a new job, or its target was replaced: from the start
    job_target_ = cube;
    job_step_ = 0;
  }
  Error e = Error::Ok;
  if (job_step_ < 6) {
    e = capture_.capture_face(*scene_, 0.5f * (b.lo + b.hi), near_, far_, g.object, job_step_);
  } else if (job_step_ < 12) {
    e = prefilter_.run_face(capture_.cube(), capture_.size(), cube, size, level, g.phong, job_step_ - 6);
  } else if (job_step_ == 12) {
    e = reader_.start(cube, level, size);
  } else {
    if (!reader_.poll(wait)) {  // the GPU has not finished the map: next frame
      *waiting = true;
      return Error::Ok;
    }
    g.estimate.env_mean = envmap::mean_luminance(reader_.map());
    g.estimate.spatial = envmap::spatial_to_coarsest(reader_.map());
    if (joint) measure_sizes(g, reader_.map());
    g.refreshed = frame_;
    g.estimate.has_map = true;
    if (joint && g.next) {  // the replacement is ready: shown, and the old map goes
      delete_cube(g.cube, &engine_->gpu());
      g.cube = g.next;
      g.cube_size = g.next_size;
      g.next = 0;
      g.next_size = 0;
    }
    scene_->set_object_envmap(g.object, cube, float(level));
  }
  if (e != Error::Ok) return e;
  if (++job_step_ == kStepsPerMap) job_ = kNone;
  return Error::Ok;
}

Error EnvMapController::update(TextureManager* manager, bool treated, double last_frame_ms,
                               EnvMapFrame* out) {
  const uint64_t t0 = platform::monotonic_ns();
  *out = EnvMapFrame{};
  ++frame_;
  if (glossy_.empty()) return Error::Ok;
  // The frame-time target: one more step while frames stay under 80 % of the target, half as
  // many once one is over (additive increase, multiplicative decrease).
  const float cap = float(options_.max_steps_per_frame);
  if (options_.target_ms > 0 && last_frame_ms > 0) {
    // Frames may alternate in cost (with --id-map-every 2 the ID pass runs every other frame):
    // judge by the worse of the last two.
    const double worst = std::max(last_frame_ms, previous_frame_ms_);
    previous_frame_ms_ = last_frame_ms;
    if (worst > options_.target_ms)
      allowance_ *= 0.5f;
    else if (worst < 0.8 * options_.target_ms)
      allowance_ = std::min(cap, allowance_ + 1.0f);
  }
  if (treated && manager && options_.policy != EnvMapPolicy::All)
    if (Error e = rank(manager, out); e != Error::Ok) return e;
  if (options_.joint && manager) {
    if (manager->decisions() != seen_decisions_) {
      seen_decisions_ = manager->decisions();
      apply_joint(*manager);  // (its gap bound is the decision's: ResidencyFrame::gap_bound)
    }
    make_cubes();
  }
  out->allowance = uint32_t(allowance_);
  for (uint32_t s = 0; s < out->allowance; ++s) {
    const bool had_job = job_ != kNone || next_job();
    if (!had_job) break;
    const bool last = job_step_ + 1 == kStepsPerMap;
    bool waiting = false;
    if (Error e = step(false, &waiting); e != Error::Ok) return e;
    if (waiting) break;
    ++out->steps;
    if (last) ++out->maps_completed;
  }
  if (options_.joint) count_pool_bytes();  // the old maps completed replacements gave back
  for (const Glossy& g : glossy_) {
    const bool shown = options_.joint ? g.cube != 0 : g.estimate.has_map;
    out->maps_shown += shown ? 1 : 0;
    out->slots_used += (options_.joint ? g.slot_held : g.slot != kNone) ? 1 : 0;
    out->face_texels += shown ? (options_.joint ? g.cube_size : g.size) : 0;
  }
  out->bytes = pool_bytes_;
  out->ms = double(platform::monotonic_ns() - t0) / 1e6;
  return Error::Ok;
}

void append_estimates(std::string& out, uint32_t frame, const PackReader& pack, const SceneGpu& scene,
                      const EnvMapController& env) {
  for (uint32_t k = 0; k < env.glossy_count(); ++k) {
    const EnvMapEstimate& e = env.estimate(k);
    const ObjectMaterial& m = scene.material(e.object);
    const nlohmann::json line = {
        {"frame", frame},
        {"object", e.object < pack.object_count() ? pack.object_name(e.object) : std::to_string(e.object)},
        {"material", {{"rd", m.rd}, {"rs", m.rs}, {"phong", m.phong}}},
        {"coverage", e.coverage},
        {"q_d", e.q_d},
        {"q_e", e.q_e},
        {"has_map", e.has_map},
        {"has_slot", e.has_slot},
        {"env_mean", e.env_mean},
        {"spatial", e.spatial},
    };
    out += line.dump();
    out += '\n';
  }
}

}  // namespace triage::gpu
