#include "triage/texture_manager.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "triage/assert.h"
#include "triage/envmap.h"

namespace triage {

const char* policy_name(TexturePolicy p) {
  switch (p) {
    case TexturePolicy::Gold: return "gold";
    case TexturePolicy::VisibleLru: return "visible-lru";
    case TexturePolicy::ScreenSize: return "screen-size";
    case TexturePolicy::Perceptual: return "perceptual";
  }
  return "?";
}

const char* mode_name(ResidencyMode m) { return m == ResidencyMode::Steady ? "steady" : "frame-rate"; }

bool parse_policy(const char* s, TexturePolicy* out) {
  for (TexturePolicy p :
       {TexturePolicy::Gold, TexturePolicy::VisibleLru, TexturePolicy::ScreenSize, TexturePolicy::Perceptual})
    if (std::strcmp(s, policy_name(p)) == 0) {
      *out = p;
      return true;
    }
  return false;
}

bool parse_mode(const char* s, ResidencyMode* out) {
  for (ResidencyMode m : {ResidencyMode::FrameRate, ResidencyMode::Steady})
    if (std::strcmp(s, mode_name(m)) == 0) {
      *out = m;
      return true;
    }
  return false;
}

Error TextureManager::init(LinearArena& arena, const PackReader& pack, const DrawPair* pairs,
                           uint32_t pair_count, uint32_t object_count, const TextureManagerOptions& options,
                           const uint8_t* used) {
  const uint32_t nt = pack.texture_count();
  // A scene without textures has nothing to decide, but is managed all the same.
  if ((pair_count && !pairs) || options.tail_max_size == 0) return Error::InvalidArgument;
  for (uint32_t p = 0; p < pair_count; ++p)
    if (pairs[p].texture >= nt || pairs[p].object >= object_count) return Error::InvalidArgument;
  pack_ = &pack;
  options_ = options;
  texture_count_ = nt;
  pair_count_ = pair_count;
  object_count_ = object_count;
  const size_t np = std::max<size_t>(pair_count, 1), ntl = std::max<size_t>(nt, 1) * kMaxLevels;
  DrawPair* pair_copy = arena.allocate_array<DrawPair>(np);
  pair_pixels_ = arena.allocate_array<uint32_t>(np);
  pair_level_pixels_ = arena.allocate_array<uint32_t>(np * kMaxLevels);
  pair_level_light_ = arena.allocate_array<float>(np * kMaxLevels);
  object_pixels_ = arena.allocate_array<uint32_t>(std::max<size_t>(object_count, 1));
  object_light_ = arena.allocate_array<float>(std::max<size_t>(object_count, 1));
  specular_light_ = arena.allocate_array<float>(std::max<size_t>(object_count, 1));
  if (!object_light_ || !specular_light_) return Error::ArenaFull;
  for (uint32_t o = 0; o < std::max(object_count, 1u); ++o) specular_light_[o] = 0.0f;
  views_ = arena.allocate_array<TextureView>(std::max<size_t>(nt, 1));
  quality_ = arena.allocate_array<float>(ntl);
  cost_ = arena.allocate_array<uint64_t>(ntl);
  rel_luminance_ = arena.allocate_array<float>(ntl);
  scratch_q_ = arena.allocate_array<float>(kMaxLevels);
  levels_ = arena.allocate_array<uint8_t>(std::max<size_t>(nt, 1));
  tail_ = arena.allocate_array<uint8_t>(std::max<size_t>(nt, 1));
  if (!pair_copy || !pair_pixels_ || !pair_level_pixels_ || !pair_level_light_ || !object_pixels_ ||
      !views_ || !quality_ || !cost_ || !rel_luminance_ || !scratch_q_ || !levels_ || !tail_)
    return Error::ArenaFull;
  pair_last_level_ = arena.allocate_array<uint8_t>(np);
  if (!pair_last_level_) return Error::ArenaFull;
  if (pair_count) std::memcpy(pair_copy, pairs, sizeof(DrawPair) * pair_count);
  pairs_ = pair_copy;
  for (uint32_t p = 0; p < pair_count; ++p)
    pair_last_level_[p] = uint8_t(std::min(pack.texture(pairs[p].texture).level_count, kMaxLevels) - 1);
  for (uint32_t t = 0; t < nt; ++t) {
    const pack::TextureRecord& tr = pack.texture(t);
    const uint32_t n = std::min(tr.level_count, kMaxLevels);
    levels_[t] = uint8_t(n);
    uint32_t tail = n - 1;  // the finest level with at most tail_max_size texels a side
    while (tail > 0) {
      const pack::LevelRecord& lv = pack.level(t, tail - 1);
      if (std::max(lv.width, lv.height) > options.tail_max_size) break;
      --tail;
    }
    tail_[t] = uint8_t(tail);
    const float y0 = std::max(pack.level(t, 0).luminance_mean, 1e-6f);
    for (uint32_t j = 0; j < kMaxLevels; ++j) {
      const uint32_t jj = std::min(j, n - 1);
      cost_[size_t(t) * kMaxLevels + j] = !used || used[t] ? pack.subpyramid_bytes(t, jj) : 0;
      rel_luminance_[size_t(t) * kMaxLevels + j] = pack.level(t, jj).luminance_mean / y0;
      quality_[size_t(t) * kMaxLevels + j] = 0.0f;
    }
    views_[t] = TextureView{};
  }
  if (Error e = allocator_.init(arena, std::max(nt, 1u)); e != Error::Ok) return e;
  frame_pixels_ = 0;
  return Error::Ok;
}

Error TextureManager::treat(const uint32_t* px, uint32_t count) {
  if (!px && count) return Error::InvalidArgument;
  std::memset(pair_pixels_, 0, sizeof(uint32_t) * std::max<size_t>(pair_count_, 1));
  std::memset(pair_level_pixels_, 0, sizeof(uint32_t) * std::max<size_t>(pair_count_, 1) * kMaxLevels);
  std::memset(pair_level_light_, 0, sizeof(float) * std::max<size_t>(pair_count_, 1) * kMaxLevels);
  std::memset(object_pixels_, 0, sizeof(uint32_t) * std::max<size_t>(object_count_, 1));
  std::memset(object_light_, 0, sizeof(float) * std::max<size_t>(object_count_, 1));
  frame_pixels_ = count;
  Error status = Error::Ok;
  // Neighbouring pixels mostly share object, pair and level: counts accumulate in runs, so
  // the loop does not wait on a store to the same counter pixel after pixel.
  constexpr size_t kNoSlot = ~size_t(0);
  size_t run_slot = kNoSlot;
  uint32_t run_n = 0, run_obj = ~0u, run_obj_n = 0;
  float run_light = 0.0f, run_obj_light = 0.0f;
  for (uint32_t i = 0; i < count; ++i, px += 4) {
    if (px[0] == 0) continue;  // background
    const uint32_t obj = px[0] - 1u;
    if (obj >= object_count_) {
      status = Error::InvalidArgument;
      continue;
    }
    if (obj != run_obj) {
      if (run_obj_n) {
        object_pixels_[run_obj] += run_obj_n;
        object_light_[run_obj] += run_obj_light;
      }
      run_obj = obj;
      run_obj_n = 0;
      run_obj_light = 0.0f;
    }
    float lambda, light;
    std::memcpy(&light, &px[3], 4);
    light = light >= 0.0f && light < 1e30f ? light : 0.0f;  // NaN and negative values count as 0
    ++run_obj_n;
    run_obj_light += light;
    if (px[1] == 0) continue;  // untextured
    const uint32_t pair = px[1] - 1u;
    if (pair >= pair_count_) {
      status = Error::InvalidArgument;
      continue;
    }
    std::memcpy(&lambda, &px[2], 4);
    // The finest level the trilinear filter reads is floor(λ); a hair of tolerance absorbs
    // the 8-bit filtering of the level texture. (NaN and negative values count as 0.)
    uint32_t m = lambda > 0 ? uint32_t(std::min(lambda, 64.0f) + 1.0f / 64.0f) : 0u;
    m = std::min<uint32_t>(m, pair_last_level_[pair]);
    const size_t slot = size_t(pair) * kMaxLevels + m;
    if (slot != run_slot) {
      if (run_n) {
        pair_level_pixels_[run_slot] += run_n;
        pair_level_light_[run_slot] += run_light;
      }
      run_slot = slot;
      run_n = 0;
      run_light = 0.0f;
    }
    ++run_n;
    run_light += light;
  }
  if (run_obj_n) {
    object_pixels_[run_obj] += run_obj_n;
    object_light_[run_obj] += run_obj_light;
  }
  if (run_n) {
    pair_level_pixels_[run_slot] += run_n;
    pair_level_light_[run_slot] += run_light;
  }
  for (uint32_t p = 0; p < pair_count_; ++p)
    for (uint32_t m = 0; m < kMaxLevels; ++m)
      pair_pixels_[p] += pair_level_pixels_[size_t(p) * kMaxLevels + m];
  for (uint32_t t = 0; t < texture_count_; ++t) views_[t] = TextureView{};
  for (uint32_t p = 0; p < pair_count_; ++p) {
    if (!pair_pixels_[p]) continue;
    TextureView& v = views_[pairs_[p].texture];
    v.pixels += pair_pixels_[p];
    for (uint32_t m = 0; m < kMaxLevels; ++m) {
      v.level_pixels[m] += pair_level_pixels_[size_t(p) * kMaxLevels + m];
      v.level_light[m] += pair_level_light_[size_t(p) * kMaxLevels + m];  // a sum until below
    }
  }
  for (uint32_t t = 0; t < texture_count_; ++t) {
    TextureView& v = views_[t];
    for (uint32_t m = 0; m < kMaxLevels; ++m)
      v.level_light[m] = v.level_pixels[m] ? v.level_light[m] / float(v.level_pixels[m]) : 0.0f;
    v.finest = 0;
    while (v.pixels && v.finest + 1 < kMaxLevels && v.level_pixels[v.finest] == 0) ++v.finest;
  }
  return status;
}

void TextureManager::estimate_quality() {
  const float total = float(std::max(frame_pixels_, 1u));
  for (size_t i = 0; i < size_t(texture_count_) * kMaxLevels; ++i) quality_[i] = 0.0f;
  for (uint32_t p = 0; p < pair_count_; ++p) {
    if (!pair_pixels_[p]) continue;
    const uint32_t t = pairs_[p].texture, n = levels_[t];
    // loss_p(j) = α_p ε_p(j) = Σ_{m<j} (A_p,m / A) · L̄/TVI(L̄) · S(m, j)
    float* loss = scratch_q_;
    for (uint32_t j = 0; j < kMaxLevels; ++j) loss[j] = 0.0f;
    for (uint32_t m = 0; m + 1 < n; ++m) {
      const uint32_t am = pair_level_pixels_[size_t(p) * kMaxLevels + m];
      if (!am) continue;
      // I already carries rd (the radiosity's reflectance), so rd = 1 here; the specular
      // lobe comes in as its mean light rs·F̄_e (rs = 1, env_mean = that light).
      envmap::Shading sh;
      sh.rs = 1.0f;
      sh.env_mean = specular_light_[pairs_[p].object];
      sh.light = pair_level_light_[size_t(p) * kMaxLevels + m] / float(am);
      sh.texture_mean = rel_luminance_[size_t(t) * kMaxLevels + m];
      const float contribution = envmap::diffuse_factor(options_.display, sh);
      const float w = float(am) / total * contribution;
      for (uint32_t j = m + 1; j < n; ++j) loss[j] += w * pack_->spatial(t, m, j);
    }
    // A texture on several objects: keep the largest error estimate.
    float* q = quality_ + size_t(t) * kMaxLevels;
    for (uint32_t j = 0; j < n; ++j) q[j] = std::min(q[j], -loss[j]);
  }
  // Keep q non-increasing in j per texture: a coarser sub-pyramid never looks better.
  for (uint32_t t = 0; t < texture_count_; ++t) {
    float* q = quality_ + size_t(t) * kMaxLevels;
    for (uint32_t j = 1; j < levels_[t]; ++j) q[j] = std::min(q[j], q[j - 1]);
  }
}

double TextureManager::utility(const uint32_t* first) const {
  double u = 0;
  for (uint32_t t = 0; t < texture_count_; ++t)
    u += double(quality_[size_t(t) * kMaxLevels + std::min<uint32_t>(first[t], levels_[t] - 1u)]);
  return u;
}

Error TextureManager::decide(const uint32_t* current, uint32_t* target, AllocationResult* result) {
  AllocationResult r;
  const uint32_t nt = texture_count_;
  if (nt == 0) {  // nothing to decide (a scene without textures)
    if (result) *result = r;
    return Error::Ok;
  }
  switch (options_.policy) {
    case TexturePolicy::Gold:
      for (uint32_t t = 0; t < nt; ++t) target[t] = 0;
      r.cost = 0;
      for (uint32_t t = 0; t < nt; ++t) r.cost += cost_[size_t(t) * kMaxLevels];
      break;
    case TexturePolicy::VisibleLru:
      for (uint32_t t = 0; t < nt; ++t) target[t] = views_[t].pixels ? views_[t].finest : kNotVisible;
      break;
    case TexturePolicy::ScreenSize: {
      bool fits = false;
      for (uint32_t bias = 0; bias < kMaxLevels && !fits; ++bias) {
        uint64_t c = 0;
        for (uint32_t t = 0; t < nt; ++t) {
          const uint32_t wanted = views_[t].pixels ? views_[t].finest : tail_[t];
          target[t] = std::min<uint32_t>(wanted + bias, tail_[t]);
          c += cost_[size_t(t) * kMaxLevels + target[t]];
        }
        r.cost = c;
        fits = c <= options_.pool_bytes;
      }
      r.fits = fits;
      r.quality = utility(target);
      if (result) *result = r;
      return fits ? Error::Ok : Error::BudgetExceeded;
    }
    case TexturePolicy::Perceptual: {
      if (Error e = allocator_.begin(nt); e != Error::Ok) return e;
      const bool steady = options_.mode == ResidencyMode::Steady;
      for (uint32_t t = 0; t < nt; ++t) {
        const float* q = quality_ + size_t(t) * kMaxLevels;
        const float* qa = q;
        if (steady && current) {
          // Hysteresis [ours]: leaving the resident state costs h × its quality change.
          const float qc = q[std::min<uint32_t>(current[t], tail_[t])];
          for (uint32_t j = 0; j <= tail_[t]; ++j)
            scratch_q_[j] = q[j] - options_.steady_hysteresis * std::fabs(q[j] - qc);
          qa = scratch_q_;
        }
        // The gold standard keeps what is visible (j = v_i; invisible: the tail). Levels finer
        // than that are never loaded, but while resident they stay eligible: a free step,
        // the first to go when room is needed.
        const uint32_t wanted = views_[t].pixels ? views_[t].finest : tail_[t];
        const uint32_t first = std::min<uint32_t>(current ? std::min(current[t], wanted) : wanted, tail_[t]);
        if (Error e = allocator_.set_action(t, first, tail_[t] + 1u, cost_ + size_t(t) * kMaxLevels, qa);
            e != Error::Ok)
          return e;
      }
      const Error e = allocator_.decide(options_.pool_bytes, current, target, &r);
      r.quality = utility(target);  // the true utility, without the hysteresis term
      if (result) *result = r;
      return e;
    }
  }
  r.quality = utility(target);
  if (result) *result = r;
  return Error::Ok;
}

float TextureManager::upload_priority(uint32_t t, uint32_t resident) const {
  if (resident == 0 || resident >= kMaxLevels) return 0.0f;
  const uint64_t bytes =
      cost_[size_t(t) * kMaxLevels + resident - 1] - cost_[size_t(t) * kMaxLevels + resident];
  const float coverage = float(views_[t].pixels) / float(std::max(frame_pixels_, 1u));
  if (options_.policy == TexturePolicy::Perceptual) {
    const float gain = quality(t, resident - 1) - quality(t, resident);
    return (gain + 1e-9f * coverage) / float(std::max<uint64_t>(bytes, 1));
  }
  return coverage / float(std::max<uint64_t>(bytes, 1));
}

}  // namespace triage
