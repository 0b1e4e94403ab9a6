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
    g.estimate.object = o;
    glossy_.push_back(g);
  }
  const uint32_t n = uint32_t(glossy_.size());
  candidates_.assign(n, envmap::Candidate{});
  choice_.assign(n, 1);
  order_.assign(n, 0);
  if (Error e = allocator_.init(engine.persistent_arena(), std::max(n, 1u)); e != Error::Ok) return e;
  if (Error e = slots_.init(engine, s, n); e != Error::Ok) {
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
    est.q_e = -est.coverage * envmap::envmap_error(options_.display, c.shading, c.spatial, c.elevation_mean);
    if (g.slot != kNone) c.coverage *= 1.0f + options_.keep_bonus;
    if (manager) manager->set_specular_light(g.object, g.rs * est.env_mean);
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
                                          choice_.data(), &r);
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
  // A new map first (the most missed), else the least recently refreshed one.
  uint32_t best = kNone;
  for (uint32_t k = 0; k < glossy_count(); ++k) {
    const Glossy& g = glossy_[k];
    if (g.slot == kNone) continue;
    if (best == kNone) {
      best = k;
      continue;
    }
    const Glossy& b = glossy_[best];
    const bool new_g = g.refreshed == 0, new_b = b.refreshed == 0;
    if (new_g != new_b ? new_g : new_g ? g.estimate.q_e < b.estimate.q_e : g.refreshed < b.refreshed)
      best = k;
  }
  job_ = best;
  job_step_ = 0;
  return best != kNone;
}

Error EnvMapController::step(bool wait, bool* waiting) {
  *waiting = false;
  if (job_ == kNone && !next_job()) return Error::Ok;
  Glossy& g = glossy_[job_];
  const Aabb& b = scene_->object_bounds(g.object);
  const GLuint cube = slots_.cube(g.slot);
  Error e = Error::Ok;
  if (job_step_ < 6) {
    e = capture_.capture_face(*scene_, 0.5f * (b.lo + b.hi), near_, far_, g.object, job_step_);
  } else if (job_step_ < 12) {
    e = prefilter_.run_face(capture_.cube(), capture_.size(), cube, g.size, g.level, g.phong, job_step_ - 6);
  } else if (job_step_ == 12) {
    e = reader_.start(cube, g.level, g.size);
  } else {
    if (!reader_.poll(wait)) {  // the GPU has not finished the map: next frame
      *waiting = true;
      return Error::Ok;
    }
    g.estimate.env_mean = envmap::mean_luminance(reader_.map());
    g.estimate.spatial = envmap::spatial_to_coarsest(reader_.map());
    g.refreshed = frame_;
    g.estimate.has_map = true;
    scene_->set_object_envmap(g.object, cube, float(g.level));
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
    // Frames alternate in cost (the ID pass runs every other frame): judge by the worse of
    // the last two.
    const double worst = std::max(last_frame_ms, previous_frame_ms_);
    previous_frame_ms_ = last_frame_ms;
    if (worst > options_.target_ms)
      allowance_ *= 0.5f;
    else if (worst < 0.8 * options_.target_ms)
      allowance_ = std::min(cap, allowance_ + 1.0f);
  }
  if (treated && manager && options_.policy != EnvMapPolicy::All)
    if (Error e = rank(manager, out); e != Error::Ok) return e;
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
  for (const Glossy& g : glossy_) {
    out->maps_shown += g.estimate.has_map ? 1 : 0;
    out->slots_used += g.slot != kNone ? 1 : 0;
  }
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
