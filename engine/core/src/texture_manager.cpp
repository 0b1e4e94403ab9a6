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
  if ((pair_count && !pairs) || options.tail_max_size == 0 || options.coverage_history == 0 ||
      options.coverage_history > kMaxCoverageHistory)
    return Error::InvalidArgument;
  for (uint32_t p = 0; p < pair_count; ++p)
    if (pairs[p].texture >= nt || pairs[p].object >= object_count) return Error::InvalidArgument;
  pack_ = &pack;
  pooling_ = pack.spatial_pooling();
  options_ = options;
  texture_count_ = nt;
  pair_count_ = pair_count;
  object_count_ = object_count;
  const size_t np = std::max<size_t>(pair_count, 1), n1 = std::max<size_t>(nt, 1);
  const size_t ntl = n1 * kMaxLevels, ntfl = n1 * kMaxFormats * kMaxLevels;
  DrawPair* pair_copy = arena.allocate_array<DrawPair>(np);
  pair_pixels_ = arena.allocate_array<uint32_t>(np);
  pair_level_pixels_ = arena.allocate_array<uint32_t>(np * kMaxLevels);
  pair_level_light_ = arena.allocate_array<float>(np * kMaxLevels);
  object_pixels_ = arena.allocate_array<uint32_t>(std::max<size_t>(object_count, 1));
  object_light_ = arena.allocate_array<float>(std::max<size_t>(object_count, 1));
  specular_light_ = arena.allocate_array<float>(std::max<size_t>(object_count, 1));
  history_ = options.coverage_history;
  history_next_ = history_filled_ = 0;
  const size_t no = std::max<size_t>(object_count, 1);
  history_level_pixels_ = arena.allocate_array<uint32_t>(history_ * np * kMaxLevels);
  history_level_light_ = arena.allocate_array<float>(history_ * np * kMaxLevels);
  history_object_pixels_ = arena.allocate_array<uint32_t>(history_ * no);
  history_object_light_ = arena.allocate_array<float>(history_ * no);
  if (!object_light_ || !specular_light_ || !history_level_pixels_ || !history_level_light_ ||
      !history_object_pixels_ || !history_object_light_)
    return Error::ArenaFull;
  std::memset(object_pixels_, 0, sizeof(uint32_t) * std::max<size_t>(object_count, 1));
  std::memset(object_light_, 0, sizeof(float) * std::max<size_t>(object_count, 1));
  for (uint32_t o = 0; o < std::max(object_count, 1u); ++o) specular_light_[o] = 0.0f;
  views_ = arena.allocate_array<TextureView>(n1);
  quality_ = arena.allocate_array<float>(ntfl);
  quality_work_ = arena.allocate_array<float>(ntfl);
  unseen_ = arena.allocate_array<uint32_t>(ntl);
  if (!quality_work_ || !unseen_) return Error::ArenaFull;
  for (size_t i = 0; i < ntl; ++i) unseen_[i] = kNeverSeen;
  cost_ = arena.allocate_array<uint64_t>(ntfl);
  rel_luminance_ = arena.allocate_array<float>(ntl);
  scratch_q_ = arena.allocate_array<float>(kMaxApprox);
  by_cost_ = arena.allocate_array<uint32_t>(n1 * kMaxApprox);
  by_cost_n_ = arena.allocate_array<uint8_t>(n1);
  choices_ = arena.allocate_array<uint32_t>(n1 * kMaxApprox);
  list_cost_ = arena.allocate_array<uint64_t>(kMaxApprox);
  list_q_ = arena.allocate_array<float>(kMaxApprox);
  extra_count_ = options.extra_actions;
  pick_ = arena.allocate_array<uint32_t>(n1 + extra_count_);
  lagrange_pick_ = arena.allocate_array<uint32_t>(n1 + extra_count_);
  if (!lagrange_pick_) return Error::ArenaFull;
  const size_t ne = std::max<size_t>(extra_count_, 1);
  extra_cost_ = arena.allocate_array<uint64_t>(ne * kMaxExtraApprox);
  extra_q_ = arena.allocate_array<float>(ne * kMaxExtraApprox);
  extra_n_ = arena.allocate_array<uint8_t>(ne);
  extra_first_ = arena.allocate_array<uint8_t>(ne);
  extra_current_ = arena.allocate_array<uint8_t>(ne);
  extra_choice_ = arena.allocate_array<uint8_t>(ne);
  if (!extra_cost_ || !extra_q_ || !extra_n_ || !extra_first_ || !extra_current_ || !extra_choice_)
    return Error::ArenaFull;
  for (size_t k = 0; k < ne; ++k) {
    extra_cost_[k * kMaxExtraApprox] = 0;
    extra_q_[k * kMaxExtraApprox] = 0.0f;
    extra_n_[k] = 1;
    extra_first_[k] = 0;
    extra_current_[k] = extra_choice_[k] = 0;
  }
  decisions_ = 0;
  levels_ = arena.allocate_array<uint8_t>(n1);
  tail_ = arena.allocate_array<uint8_t>(n1);
  formats_ = arena.allocate_array<uint8_t>(n1);
  allowed_ = arena.allocate_array<uint8_t>(n1);
  best_ = arena.allocate_array<uint8_t>(n1);
  shown_ = arena.allocate_array<uint8_t>(n1);
  lru_stamp_ = arena.allocate_array<uint64_t>(n1);
  lru_clock_ = 0;
  if (!pair_copy || !pair_pixels_ || !pair_level_pixels_ || !pair_level_light_ || !object_pixels_ ||
      !views_ || !quality_ || !cost_ || !rel_luminance_ || !scratch_q_ || !by_cost_ || !by_cost_n_ ||
      !choices_ || !list_cost_ || !list_q_ || !pick_ || !levels_ || !tail_ || !formats_ || !allowed_ ||
      !best_ || !shown_ || !lru_stamp_)
    return Error::ArenaFull;
  pair_last_level_ = arena.allocate_array<uint8_t>(np);
  if (!pair_last_level_) return Error::ArenaFull;
  std::memset(pair_level_pixels_, 0, sizeof(uint32_t) * np * kMaxLevels);
  std::memset(pair_level_light_, 0, sizeof(float) * np * kMaxLevels);
  std::memset(pair_pixels_, 0, sizeof(uint32_t) * np);

  if (pair_count) std::memcpy(pair_copy, pairs, sizeof(DrawPair) * pair_count);
  pairs_ = pair_copy;
  for (uint32_t p = 0; p < pair_count; ++p)
    pair_last_level_[p] = uint8_t(std::min(pack.texture(pairs[p].texture).level_count, kMaxLevels) - 1);
  for (uint32_t t = 0; t < nt; ++t) {
    const pack::TextureRecord& tr = pack.texture(t);
    const uint32_t n = std::min(tr.level_count, kMaxLevels);
    const uint32_t nf = std::min(tr.format_count, kMaxFormats);
    levels_[t] = uint8_t(n);
    formats_[t] = uint8_t(nf);
    allowed_[t] = 0;
    for (uint32_t f = 0; f < nf; ++f)
      if (tr.formats[f] < 32 && ((options.format_mask >> tr.formats[f]) & 1u))
        allowed_[t] |= uint8_t(1u << f);
    const bool shown = !used || used[t];
    shown_[t] = shown ? 1 : 0;
    lru_stamp_[t] = 0;
    if (!allowed_[t]) {
      if (shown) return Error::FormatUnsupported;
      allowed_[t] = 1;  // never resident: any format will do for the bookkeeping
    }
    best_[t] = 0;
    while (!((allowed_[t] >> best_[t]) & 1u)) ++best_[t];
    uint32_t tail = n - 1;  // the finest level with at most tail_max_size texels a side
    while (tail > 0) {
      const pack::LevelRecord& lv = pack.level(t, tail - 1);
      if (std::max(lv.width, lv.height) > options.tail_max_size) break;
      --tail;
    }
    tail_[t] = uint8_t(tail);
    const float y0 = std::max(pack.level(t, 0).luminance_mean, 1e-6f);
    for (uint32_t j = 0; j < kMaxLevels; ++j)
      rel_luminance_[size_t(t) * kMaxLevels + j] = pack.level(t, std::min(j, n - 1)).luminance_mean / y0;
    for (uint32_t f = 0; f < kMaxFormats; ++f)
      for (uint32_t j = 0; j < kMaxLevels; ++j) {
        const uint32_t ff = std::min(f, nf - 1), jj = std::min(j, n - 1);
        cost_[slot(t, f, j)] = shown ? pack.subpyramid_bytes(t, ff, jj) : 0;
        quality_[slot(t, f, j)] = 0.0f;
      }
    // Every (allowed format, level up to the tail) by cost, descending: the allocator's order.
    uint32_t k = 0;
    for (uint32_t f = 0; f < nf; ++f)
      if ((allowed_[t] >> f) & 1u)
        for (uint32_t j = 0; j <= tail; ++j) by_cost_[size_t(t) * kMaxApprox + k++] = approx(f, j);
    uint32_t* list = by_cost_ + size_t(t) * kMaxApprox;
    std::sort(list, list + k, [&](uint32_t a, uint32_t b) {
      const uint64_t ca = approx_bytes(t, a), cb = approx_bytes(t, b);
      return ca != cb ? ca > cb : a < b;  // equal bytes: the better format, then the finer level
    });
    by_cost_n_[t] = uint8_t(k);
    views_[t] = TextureView{};
  }
  if (Error e = allocator_.init(arena, std::max(nt + extra_count_, 1u), kMaxApprox); e != Error::Ok) return e;
  frame_pixels_ = 0;
  return Error::Ok;
}

Error TextureManager::treat(const uint32_t* px, uint32_t count, const uint8_t* drawn) {
  if (Error e = treat_begin(px, count, drawn); e != Error::Ok) return e;
  Error status = Error::Ok;
  while (!treat_step(~0u, &status)) {
  }
  return status;
}

Error TextureManager::treat_begin(const uint32_t* px, uint32_t count, const uint8_t* drawn) {
  if (!px && count) return Error::InvalidArgument;
  const size_t np = std::max<size_t>(pair_count_, 1), no = std::max<size_t>(object_count_, 1);
  treat_drawn_ = drawn;
  work_level_pixels_ = history_level_pixels_ + size_t(history_next_) * np * kMaxLevels;
  work_level_light_ = history_level_light_ + size_t(history_next_) * np * kMaxLevels;
  object_pixels_work_ = history_object_pixels_ + size_t(history_next_) * no;
  object_light_work_ = history_object_light_ + size_t(history_next_) * no;
  std::memset(work_level_pixels_, 0, sizeof(uint32_t) * np * kMaxLevels);
  std::memset(work_level_light_, 0, sizeof(float) * np * kMaxLevels);
  std::memset(object_pixels_work_, 0, sizeof(uint32_t) * no);
  std::memset(object_light_work_, 0, sizeof(float) * no);
  treat_px_ = px;
  treat_count_ = count;
  treat_pos_ = 0;
  treat_status_ = Error::Ok;
  run_slot_ = ~size_t(0);
  run_n_ = run_obj_n_ = 0;
  run_obj_ = ~0u;
  run_light_ = run_obj_light_ = 0.0f;
  return Error::Ok;
}

void TextureManager::treat_flush_runs() {
  if (run_obj_n_) {
    object_pixels_work_[run_obj_] += run_obj_n_;
    object_light_work_[run_obj_] += run_obj_light_;
  }
  if (run_n_) {
    work_level_pixels_[run_slot_] += run_n_;
    work_level_light_[run_slot_] += run_light_;
  }
  run_slot_ = ~size_t(0);
  run_obj_ = ~0u;
  run_n_ = run_obj_n_ = 0;
  run_light_ = run_obj_light_ = 0.0f;
}

bool TextureManager::treat_step(uint32_t units, Error* status) {
  // Neighbouring pixels mostly share object, pair and level: counts accumulate in runs, so
  // the loop does not wait on a store to the same counter pixel after pixel.
  const uint32_t end = treat_count_ - treat_pos_ > units ? treat_pos_ + units : treat_count_;
  const uint32_t* px = treat_px_ + size_t(treat_pos_) * 4;
  for (uint32_t i = treat_pos_; i < end; ++i, px += 4) {
    if (px[0] == 0) continue;  // background
    const uint32_t obj = px[0] - 1u;
    if (obj >= object_count_) {
      treat_status_ = Error::InvalidArgument;
      continue;
    }
    if (obj != run_obj_) {
      if (run_obj_n_) {
        object_pixels_work_[run_obj_] += run_obj_n_;
        object_light_work_[run_obj_] += run_obj_light_;
      }
      run_obj_ = obj;
      run_obj_n_ = 0;
      run_obj_light_ = 0.0f;
    }
    float lambda, light;
    std::memcpy(&light, &px[3], 4);
    light = light >= 0.0f && light < 1e30f ? light : 0.0f;  // NaN and negative values count as 0
    ++run_obj_n_;
    run_obj_light_ += light;
    if (px[1] == 0) continue;  // untextured
    const uint32_t pair = px[1] - 1u;
    if (pair >= pair_count_) {
      treat_status_ = Error::InvalidArgument;
      continue;
    }
    std::memcpy(&lambda, &px[2], 4);
    // The finest level the trilinear filter reads is floor(λ); a hair of tolerance absorbs
    // the 8-bit filtering of the level texture. (NaN and negative values count as 0.)
    uint32_t m = lambda > 0 ? uint32_t(std::min(lambda, 64.0f) + 1.0f / 64.0f) : 0u;
    m = std::min<uint32_t>(m, pair_last_level_[pair]);
    const size_t slot = size_t(pair) * kMaxLevels + m;
    if (slot != run_slot_) {
      if (run_n_) {
        work_level_pixels_[run_slot_] += run_n_;
        work_level_light_[run_slot_] += run_light_;
      }
      run_slot_ = slot;
      run_n_ = 0;
      run_light_ = 0.0f;
    }
    ++run_n_;
    run_light_ += light;
  }
  treat_flush_runs();
  treat_pos_ = end;
  if (treat_pos_ < treat_count_) return false;
  treat_finish();
  if (status) *status = treat_status_;
  return true;
}

void TextureManager::treat_finish() {
  frame_pixels_ = treat_count_;
  history_filled_ = std::min(history_filled_ + 1, history_);
  history_next_ = (history_next_ + 1) % history_;
  // Per row (a draw pair's levels, an object): what the latest map saw where it saw any of
  // the row; where it saw none, per entry the largest count any map of the history saw, at
  // the history's mean illumination, if the latest map drew the row's object (the jitter hides
  // surfaces inside its frustum, never one outside it); otherwise nothing.
  const size_t np = std::max<size_t>(pair_count_, 1), no = std::max<size_t>(object_count_, 1);
  const uint32_t latest = (history_next_ + history_ - 1) % history_;
  auto publish = [&](const uint32_t* counts, const float* lights, size_t stride, size_t row, uint32_t n,
                     uint32_t object, uint32_t* count_out, float* light_out) {
    const uint32_t* seen = counts + latest * stride + row;
    const bool latest_only = std::any_of(seen, seen + n, [](uint32_t c) { return c != 0; }) ||
                             (treat_drawn_ && !treat_drawn_[object]);
    for (size_t i = row; i < row + n; ++i) {
      if (latest_only) {
        count_out[i] = counts[latest * stride + i];
        light_out[i] = lights[latest * stride + i];
        continue;
      }
      uint32_t most = 0, sum = 0;
      float light = 0.0f;
      for (uint32_t k = 0; k < history_filled_; ++k) {
        most = std::max(most, counts[k * stride + i]);
        sum += counts[k * stride + i];
        light += lights[k * stride + i];
      }
      count_out[i] = most;
      light_out[i] = sum ? light / float(sum) * float(most) : 0.0f;
    }
  };
  for (uint32_t o = 0; o < object_count_; ++o)
    publish(history_object_pixels_, history_object_light_, no, o, 1, o, object_pixels_, object_light_);
  for (uint32_t p = 0; p < pair_count_; ++p) {
    const size_t row = size_t(p) * kMaxLevels;
    publish(history_level_pixels_, history_level_light_, np * kMaxLevels, row, kMaxLevels, pairs_[p].object,
            pair_level_pixels_, pair_level_light_);
    pair_pixels_[p] = 0;
    for (uint32_t m = 0; m < kMaxLevels; ++m) pair_pixels_[p] += pair_level_pixels_[row + m];
  }
  for (uint32_t t = 0; t < texture_count_; ++t) views_[t] = TextureView{};
  for (uint32_t p = 0; p < pair_count_; ++p) {
    if (!pair_pixels_[p]) continue;
    TextureView& v = views_[pairs_[p].texture];
    v.pixels += pair_pixels_[p];
    const uint32_t* seen = history_level_pixels_ + (latest * np + p) * kMaxLevels;  // the latest map's own
    for (uint32_t m = 0; m < kMaxLevels; ++m) {
      v.latest_pixels += seen[m];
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
    // A level is sampled where the map's level is it or finer (the filter reads the levels
    // from floor(λ) down): levels v_i.. were seen by this map, finer ones one map longer ago.
    uint32_t* unseen = unseen_ + size_t(t) * kMaxLevels;
    for (uint32_t m = 0; m < kMaxLevels; ++m) {
      if (v.pixels && m >= v.finest)
        unseen[m] = 0;
      else if (unseen[m] != kNeverSeen)
        ++unseen[m];
    }
  }
}

void TextureManager::estimate_quality() {
  estimate_begin();
  while (!estimate_step(~0u)) {
  }
}

void TextureManager::estimate_begin() {
  for (size_t i = 0; i < size_t(texture_count_) * kMaxFormats * kMaxLevels; ++i) quality_work_[i] = 0.0f;
  estimate_pos_ = 0;
}

bool TextureManager::estimate_step(uint32_t units) {
  const float total = float(std::max(frame_pixels_, 1u));
  const uint32_t end = pair_count_ - estimate_pos_ > units ? estimate_pos_ + units : pair_count_;
  for (uint32_t p = estimate_pos_; p < end; ++p) {
    if (!pair_pixels_[p]) continue;
    const uint32_t t = pairs_[p].texture, n = levels_[t], nf = formats_[t];
    // loss_p(f, j) = Σ_m (A_p,m / A) · (L̄/TVI(L̄) · S_f(m, j))^p, where S_f(m, j) for m >= j
    // is the format's own error at level m (0 for RGBA8), L̄/TVI(L̄) is taken through the
    // level's luminance quarters (envmap::diffuse_factor), and p is the tables' pooling
    // (p = 1: METHOD.md's α_p ε_p(f, j)).
    float* loss = scratch_q_;
    for (uint32_t i = 0; i < kMaxApprox; ++i) loss[i] = 0.0f;
    for (uint32_t m = 0; m < n; ++m) {
      const uint32_t am = pair_level_pixels_[size_t(p) * kMaxLevels + m];
      if (!am) continue;
      // I already carries rd (the radiosity's reflectance), so rd = 1 here; the specular
      // lobe comes in as its mean light rs·F̄_e (rs = 1, env_mean = that light).
      envmap::Shading sh;
      sh.rs = 1.0f;
      sh.env_mean = specular_light_[pairs_[p].object];
      sh.light = pair_level_light_[size_t(p) * kMaxLevels + m] / float(am);
      sh.texture_mean = rel_luminance_[size_t(t) * kMaxLevels + m];
      const float contribution =
          envmap::diffuse_factor(options_.display, sh, pack_->level(t, m).luminance_quartiles);
      const float share = float(am) / total;
      for (uint32_t f = 0; f < nf; ++f) {
        if (!((allowed_[t] >> f) & 1u)) continue;
        const bool compressed = pack::format_compressed(pack_->texture(t).formats[f]);
        for (uint32_t j = compressed ? 0 : m + 1; j < n; ++j)
          loss[f * kMaxLevels + j] +=
              share * perception::pooled_error(contribution * pack_->spatial(t, f, m, j), pooling_);
      }
    }
    // A texture on several objects: keep the largest error estimate.
    for (uint32_t f = 0; f < nf; ++f) {
      float* q = quality_work_ + slot(t, f, 0);
      for (uint32_t j = 0; j < n; ++j) q[j] = std::min(q[j], -loss[f * kMaxLevels + j]);
    }
  }
  estimate_pos_ = end;
  if (estimate_pos_ < pair_count_) return false;
  // Keep q non-increasing in j per format: a coarser sub-pyramid never looks better.
  for (uint32_t t = 0; t < texture_count_; ++t)
    for (uint32_t f = 0; f < formats_[t]; ++f) {
      float* q = quality_work_ + slot(t, f, 0);
      for (uint32_t j = 1; j < levels_[t]; ++j) q[j] = std::min(q[j], q[j - 1]);
    }
  std::swap(quality_, quality_work_);
  return true;
}

float TextureManager::decision_quality(uint32_t t, uint32_t format, uint32_t j) const {
  j = std::min<uint32_t>(j, levels_[t] - 1u);
  const float q = quality(t, format, j);
  if (!options_.hidden_recency) return q;
  // Each level m < j dropped: its bytes at kRecencyPerByte over 1 + maps since one sampled it
  // (levels no map has sampled: nothing).
  const uint32_t* unseen = unseen_ + size_t(t) * kMaxLevels;
  float recency = 0.0f;
  for (uint32_t m = 0; m < j; ++m)
    if (unseen[m] != kNeverSeen)
      recency += float(cost_[slot(t, format, m)] - cost_[slot(t, format, m + 1)]) / (1.0f + float(unseen[m]));
  return q - kRecencyPerByte * recency;
}

double TextureManager::utility(const uint32_t* state) const {
  double u = 0;
  for (uint32_t t = 0; t < texture_count_; ++t) u += double(approx_quality(t, state[t]));
  return u;
}

Error TextureManager::decide(const uint32_t* current, uint32_t* target, AllocationResult* result) {
  decide_begin(current);
  Error status = Error::Ok;
  while (!decide_step(~0u, target, result, &status)) {
  }
  return status;
}

void TextureManager::decide_begin(const uint32_t* current) {
  decide_current_ = current;
  decide_pos_ = 0;
}

bool TextureManager::decide_step(uint32_t units, uint32_t* target, AllocationResult* result, Error* status) {
  const uint32_t nt = texture_count_;
  const uint32_t* current = decide_current_;
  Error e = Error::Ok;
  if (options_.policy == TexturePolicy::Perceptual && nt + extra_count_ > 0) {
    // The actions, a range of textures a step; the allocator's decision is the last step.
    if (decide_pos_ == 0 && (e = allocator_.begin(nt + extra_count_)) != Error::Ok) {
      if (status) *status = e;
      return true;
    }
    const uint32_t end = nt - decide_pos_ > units ? decide_pos_ + units : nt;
    for (uint32_t t = decide_pos_; t < end; ++t)
      if ((e = set_perceptual_action(t, current)) != Error::Ok) {
        if (status) *status = e;
        return true;
      }
    decide_pos_ = end;
    if (decide_pos_ < nt) return false;
    e = decide_with_reserve(current, target, result, [&](uint64_t budget, AllocationResult* r) {
      return perceptual_decide(current, target, budget, r);
    });
  } else {
    e = decide_with_reserve(current, target, result, [&](uint64_t budget, AllocationResult* r) {
      return decide_within(current, target, budget, r);
    });
  }
  if (status) *status = e;
  ++decisions_;
  return true;
}

Error TextureManager::set_extra_action(uint32_t k, uint32_t first, uint32_t count, const uint64_t* cost,
                                       const float* quality, uint32_t current) {
  if (k >= extra_count_ || count == 0 || count > kMaxExtraApprox || first >= count || current >= count ||
      current < first || !cost || !quality)
    return Error::InvalidArgument;
  for (uint32_t a = 0; a < count; ++a) {
    extra_cost_[k * kMaxExtraApprox + a] = cost[a];
    extra_q_[k * kMaxExtraApprox + a] = std::min(quality[a], 0.0f);
  }
  extra_n_[k] = uint8_t(count);
  extra_first_[k] = uint8_t(first);
  extra_current_[k] = uint8_t(current);
  return Error::Ok;
}

Error TextureManager::set_extra_actions() {
  for (uint32_t k = 0; k < extra_count_; ++k) {
    pick_[texture_count_ + k] = extra_current_[k];
    if (Error e = allocator_.set_action(texture_count_ + k, extra_first_[k], extra_n_[k],
                                        extra_cost_ + k * kMaxExtraApprox, extra_q_ + k * kMaxExtraApprox);
        e != Error::Ok)
      return e;
  }
  return Error::Ok;
}

template <class DecideOnce>
Error TextureManager::decide_with_reserve(const uint32_t* current, uint32_t* target, AllocationResult* result,
                                          DecideOnce&& decide_once) {
  // A change of state holds the old and the new storage for a moment (the streamer makes new
  // storage, copies, frees the old; another format fills while the old is sampled): the
  // decision leaves room for the largest such moment, min(c_old, c_new) of any texture that
  // changes, deciding again with a smaller budget when the state and that transient would not
  // fit the pool together.
  uint64_t budget = options_.pool_bytes, reserve = 0;
  // The policies that leave the extra actions out decide within what those do not hold.
  if (options_.policy != TexturePolicy::Perceptual) {
    uint64_t held = 0;
    for (uint32_t k = 0; k < extra_count_; ++k) held += extra_cost_[k * kMaxExtraApprox + extra_current_[k]];
    budget = held < budget ? budget - held : 0;
  }
  const uint64_t pool = budget;
  Error e = Error::Ok;
  AllocationResult r;
  for (int pass = 0; pass < 4; ++pass) {
    e = decide_once(budget, &r);
    if ((e != Error::Ok && e != Error::BudgetExceeded) || !current ||
        options_.policy == TexturePolicy::Gold || options_.policy == TexturePolicy::VisibleLru)
      break;
    uint64_t h = 0;
    for (uint32_t t = 0; t < texture_count_; ++t) {
      if (current[t] == kNotVisible || target[t] == current[t]) continue;
      // Finer in the same format: the old is held for the copy; coarser, or another format:
      // the smaller of the two is the extra (without that room a shrink frees first and
      // re-reads its levels, which costs uploads).
      const uint64_t c_old = approx_bytes(t, current[t]), c_new = approx_bytes(t, target[t]);
      const bool finer = approx_format(target[t]) == approx_format(current[t]) &&
                         approx_level(target[t]) < approx_level(current[t]);
      h = std::max(h, finer ? c_old : std::min(c_old, c_new));
    }
    // An extra action's old storage is held until its replacement is ready.
    if (options_.policy == TexturePolicy::Perceptual)
      for (uint32_t k = 0; k < extra_count_; ++k)
        if (extra_choice_[k] != extra_current_[k] && extra_cost_[k * kMaxExtraApprox + extra_choice_[k]] > 0)
          h = std::max(h, extra_cost_[k * kMaxExtraApprox + extra_current_[k]]);
    reserve = h;
    if (r.cost + h <= pool || h >= pool || budget <= pool - h) break;
    budget = pool - h;
  }
  r.reserved = reserve;
  if (result) *result = r;
  return e;
}

Error TextureManager::set_perceptual_action(uint32_t t, const uint32_t* current) {
  const bool steady = options_.mode == ResidencyMode::Steady;
  const uint32_t cur = current ? current[t] : kNotVisible;
  const uint32_t cur_f = cur == kNotVisible ? kMaxFormats : approx_format(cur);
  const uint32_t cur_j = cur == kNotVisible ? kMaxLevels : approx_level(cur);
  const float qc =
      cur == kNotVisible ? 0.0f : decision_quality(t, cur_f, std::min<uint32_t>(cur_j, levels_[t] - 1u));
  // The gold standard keeps what is visible (j = v_i; invisible: the tail). Levels finer
  // than that are never loaded, but while resident (in that format) they stay eligible:
  // the first to go when room is needed (with hidden_recency, the least recently sampled first).
  const uint32_t wanted = views_[t].pixels ? views_[t].finest : tail_[t];
  // A texture the latest map did not see stays in the format it is resident in [ours]: another
  // format's levels would be read and uploaded again for no pixel on screen (each one a request
  // that the textures on screen wait behind), to save bytes its coarser levels in the resident
  // format save by a GPU copy. That holds for one the coverage history still counts, too (a
  // texture that has just left the view: after a cut, the whole previous room).
  const bool keep_format =
      !views_[t].latest_pixels && cur != kNotVisible && cur_f < formats_[t] && ((allowed_[t] >> cur_f) & 1u);
  const uint32_t* all = by_cost_ + size_t(t) * kMaxApprox;
  uint32_t* list = choices_ + size_t(t) * kMaxApprox;
  uint32_t n = 0;
  pick_[t] = 0;
  for (uint32_t k = 0; k < by_cost_n_[t]; ++k) {
    const uint32_t a = all[k], f = approx_format(a), j = approx_level(a);
    if (j < wanted && !(f == cur_f && j >= std::min(cur_j, wanted))) continue;
    if (keep_format && f != cur_f) continue;
    float q = decision_quality(t, f, j);
    if (steady && current)  // hysteresis [ours]: leaving the resident state costs h × its change
      q -= options_.steady_hysteresis * std::fabs(q - qc);
    const uint64_t c = approx_bytes(t, a);
    if (n > 0 && c == list_cost_[n - 1]) {  // same bytes: keep the better of the two
      if (q > list_q_[n - 1]) {
        list[n - 1] = a;
        list_q_[n - 1] = q;
      }
    } else {
      list[n] = a;
      list_cost_[n] = c;
      list_q_[n] = q;
      ++n;
    }
    if (list[n - 1] == cur) pick_[t] = n - 1;  // the seed: where the current state sits
  }
  if (n == 0) {  // nothing allowed finer than the tail: the tail of the best format
    list[0] = approx(best_[t], tail_[t]);
    list_cost_[0] = approx_bytes(t, list[0]);
    list_q_[0] = decision_quality(t, best_[t], tail_[t]);
    n = 1;
  }
  return allocator_.set_action(t, 0, n, list_cost_, list_q_);
}

Error TextureManager::perceptual_decide(const uint32_t* current, uint32_t* target, uint64_t budget,
                                        AllocationResult* result) {
  AllocationResult r;
  if (extra_count_)  // every extra action whole again (a cap below may have narrowed some)
    if (Error se = set_extra_actions(); se != Error::Ok) return se;
  Error e = allocator_.decide(budget, current ? pick_ : nullptr, pick_, &r);
  // The environment maps' slot cap (envmap::cap_slots, beside the maps' code): while more are
  // held than there are slots, the cheapest losses give way and the decision is made again.
  const uint32_t nt = texture_count_;
  extra_cap_loss_ = 0;
  if (extra_count_) {
    const envmap::SlotActions maps{nt,          extra_count_, kMaxExtraApprox, extra_q_,
                                   extra_cost_, extra_first_, extra_n_};
    if (Error ce = envmap::cap_slots(allocator_, budget, maps, options_.extra_cap, pick_, lagrange_pick_,
                                     lagrange_q_, &r, &e, &extra_cap_loss_);
        ce != Error::Ok)
      return ce;
  }
  for (uint32_t t = 0; t < nt; ++t) target[t] = choices_[size_t(t) * kMaxApprox + pick_[t]];
  r.quality = utility(target);  // the true utility, without the hysteresis term
  for (uint32_t k = 0; k < extra_count_; ++k) {
    extra_choice_[k] = uint8_t(pick_[nt + k]);
    r.quality += double(extra_q_[k * kMaxExtraApprox + extra_choice_[k]]);
  }
  if (result) *result = r;
  return e;
}

Error TextureManager::decide_within(const uint32_t* current, uint32_t* target, uint64_t budget,
                                    AllocationResult* result) {
  AllocationResult r;
  const uint32_t nt = texture_count_;
  if (nt == 0) {  // nothing to decide (a scene without textures)
    if (result) *result = r;
    return Error::Ok;
  }
  switch (options_.policy) {
    case TexturePolicy::Gold:
      for (uint32_t t = 0; t < nt; ++t) target[t] = approx(best_[t], 0);
      r.cost = 0;
      for (uint32_t t = 0; t < nt; ++t) r.cost += approx_bytes(t, target[t]);
      break;
    case TexturePolicy::VisibleLru: r.cost = visible_lru(current, target, budget); break;
    case TexturePolicy::ScreenSize: {
      // One bias and one format for every texture, as an engine that ships one format per
      // platform and biases its mips to fit: the bias first (finest), then the next coarser
      // format the texture has (ascending codes), until the pool holds the state.
      bool fits = false;
      for (uint32_t bias = 0; bias < kMaxLevels && !fits; ++bias) {
        for (uint32_t rank = 0; rank < kMaxFormats && !fits; ++rank) {
          uint64_t c = 0;
          for (uint32_t t = 0; t < nt; ++t) {
            uint32_t f = best_[t];  // the rank-th allowed format, or the coarsest allowed one
            for (uint32_t k = 0, seen = 0; k < formats_[t]; ++k)
              if ((allowed_[t] >> k) & 1u) {
                f = k;
                if (seen++ == rank) break;
              }
            const uint32_t wanted = views_[t].pixels ? views_[t].finest : tail_[t];
            target[t] = approx(f, std::min<uint32_t>(wanted + bias, tail_[t]));
            c += approx_bytes(t, target[t]);
          }
          r.cost = c;
          fits = c <= budget;
        }
      }
      r.fits = fits;
      r.quality = utility(target);
      if (result) *result = r;
      return fits ? Error::Ok : Error::BudgetExceeded;
    }
    case TexturePolicy::Perceptual: {
      if (Error e = allocator_.begin(nt + extra_count_); e != Error::Ok) return e;
      for (uint32_t t = 0; t < nt; ++t)
        if (Error e = set_perceptual_action(t, current); e != Error::Ok) return e;
      return perceptual_decide(current, target, budget, result);
    }
  }
  r.quality = utility(target);
  if (result) *result = r;
  return Error::Ok;
}

uint64_t TextureManager::visible_lru(const uint32_t* current, uint32_t* target, uint64_t budget) {
  const uint32_t nt = texture_count_;
  uint64_t total = 0;
  for (uint32_t t = 0; t < nt; ++t) {
    const bool seen = views_[t].pixels != 0;
    if (!shown_[t] || (!current && !seen)) {
      target[t] = kNotVisible;
      continue;
    }
    uint32_t want = current ? current[t] : kNotVisible;
    if (seen) {
      lru_stamp_[t] = ++lru_clock_;
      const uint32_t visible = approx(best_[t], std::min<uint32_t>(views_[t].finest, tail_[t]));
      if (want == kNotVisible || approx_format(want) != best_[t] ||
          approx_level(want) > approx_level(visible))
        want = visible;
    }
    target[t] = want;
    total += approx_bytes(t, want);
  }
  if (!current) return total;
  while (total > budget) {
    uint32_t victim = kNotVisible;
    for (uint32_t v = 0; v < nt; ++v)
      if (target[v] != kNotVisible && approx_level(target[v]) < tail_[v] &&
          (victim == kNotVisible || lru_stamp_[v] < lru_stamp_[victim]))
        victim = v;
    if (victim == kNotVisible) break;
    const uint32_t tail = approx(approx_format(target[victim]), tail_[victim]);
    total -= approx_bytes(victim, target[victim]) - approx_bytes(victim, tail);
    target[victim] = tail;
  }
  return total;
}

float TextureManager::upload_priority(uint32_t t, uint32_t resident, uint32_t target) const {
  if (target == kNotVisible || resident == target) return 0.0f;
  const uint64_t have = approx_bytes(t, resident), want = approx_bytes(t, target);
  const uint64_t bytes = want > have && approx_format(resident) == approx_format(target) ? want - have : want;
  const float coverage = float(views_[t].pixels) / float(std::max(frame_pixels_, 1u));
  if (options_.policy == TexturePolicy::Perceptual) {
    const float gain = approx_quality(t, target) - approx_quality(t, resident);
    return (gain + 1e-9f * coverage) / float(std::max<uint64_t>(bytes, 1));
  }
  return coverage / float(std::max<uint64_t>(bytes, 1));
}

}  // namespace triage
