#include "triage/gpu/residency.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <thread>

#include "triage/platform/clock.h"
#include "triage/platform/gl.h"

namespace triage::gpu {

namespace {
double ms_since(uint64_t t0) { return double(platform::monotonic_ns() - t0) / 1e6; }
// A stage's wall time and the frame thread's own CPU time over it.
struct Stopwatch {
  uint64_t wall = platform::monotonic_ns(), cpu = platform::thread_cpu_ns();
  double ms() const { return double(platform::monotonic_ns() - wall) / 1e6; }
  double cpu_ms() const { return double(platform::thread_cpu_ns() - cpu) / 1e6; }
};
// A read that failed: counted in the frame's stream stats; the texture keeps what it has.
bool is_read_error(Error e) {
  return e == Error::FileReadFailed || e == Error::PackTruncated || e == Error::PackChecksumMismatch ||
         e == Error::PackLevelSizeMismatch || e == Error::DecompressFailed;
}
}  // namespace

Error ResidencyController::init(EngineCore& engine, PackReader& pack, SceneGpu& scene,
                                const ResidencyOptions& options, std::string* detail) {
  engine_ = &engine;
  pack_ = &pack;
  scene_ = &scene;
  options_ = options;
  init_pool_bytes_ = options.pool_bytes;
  streaming_paused_ = false;
  if (!options_.frame_width || !options_.frame_height) return Error::InvalidArgument;
  if (!options_.id_map_width)
    options_.id_map_width = std::max(1u, options_.frame_width / FrameLoopDefaults::kIdMapScale);
  if (!options_.id_map_height)
    options_.id_map_height = std::max(1u, options_.frame_height / FrameLoopDefaults::kIdMapScale);
  const uint32_t nt = pack.texture_count();
  const std::vector<uint8_t>& used = scene.textures_used();
  TextureManagerOptions mo;
  mo.policy = options_.policy;
  mo.mode = options_.mode;
  mo.pool_bytes = options_.pool_bytes;
  mo.format_mask = options_.format_mask & scene.format_mask();
  mo.coverage_history = options_.coverage_history;
  mo.hidden_recency = options_.hidden_recency;
  joint_ = options_.envmaps && options_.joint_envmaps && options_.policy == TexturePolicy::Perceptual &&
           options_.envmap.policy == EnvMapPolicy::Perceptual;
  if (joint_) {
    for (uint32_t o = 0; o < scene.object_count(); ++o)
      mo.extra_actions += scene.material(o).rs > 0.0f ? 1 : 0;
    mo.extra_cap = uint32_t(engine.envmap_slots().limit());
  }
  if (Error e = manager_.init(engine.persistent_arena(), pack, scene.pairs().data(),
                              uint32_t(scene.pairs().size()), scene.object_count(), mo, used.data());
      e != Error::Ok) {
    if (detail && e == Error::FormatUnsupported)
      *detail =
          "no texture format both stored in the pack and allowed (by the context and --texture-formats)";
    return e;
  }
  const float guard = options_.id_map_fov_scale;
  if (!(guard >= 1.0f && guard <= 4.0f)) return Error::InvalidArgument;
  const uint32_t idw = std::max(1u, uint32_t(std::lround(float(options_.id_map_width) * guard)));
  const uint32_t idh = std::max(1u, uint32_t(std::lround(float(options_.id_map_height) * guard)));
  if (Error e = id_map_.init(idw, idh, options_.frame_width, &engine.gpu(), guard); e != Error::Ok) {
    if (detail) *detail = "the ID map pass could not be set up";
    return e;
  }
  id_map_.set_jitter(options_.coverage_history > 1);
  id_map_.set_object_count(scene.object_count());
  probing_ = options_.view_probe && nt > 0;  // (a scene without textures: nothing to measure)
  if (probing_) {
    for (IdMapPass& p : view_passes_) {
      if (Error e = p.init(std::max(1u, options_.id_map_width), std::max(1u, options_.id_map_height),
                           options_.frame_width, &engine.gpu());
          e != Error::Ok) {
        if (detail) *detail = "the view probe's passes could not be set up";
        return e;
      }
    }
    if (Error e = view_.init(nt); e != Error::Ok) return e;
    view_ok_.assign(nt, 0);
    view_on_.assign(nt, 0);
  }
  target_.assign(nt, 0);
  current_.assign(nt, 0);
  order_.assign(nt, 0);
  priority_.assign(nt, 0.0f);
  visible_since_.assign(nt, ~0ull);
  decided_since_.assign(nt, 0);
  shown_.assign(nt, 0);
  latency_hist_.assign(kLatencyBins, 0);
  frame_ = 0;
  TextureStreamer& st = scene.streamer();
  if (options_.policy != TexturePolicy::Gold) {
    // Nothing is ever unbound: every coarsest tail is resident from the start.
    StreamStats ignored;
    for (uint32_t t = 0; t < nt; ++t) {
      if (!st.used(t)) continue;
      if (st.resident_first(t) > manager_.tail_level(t) ||
          !manager_.format_allowed(t, st.resident_format(t))) {
        const uint32_t tail =
            approx(manager_.format_allowed(t, st.resident_format(t)) ? st.resident_format(t)
                                                                     : manager_.best_format(t),
                   manager_.tail_level(t));
        if (Error e = st.load_now(t, tail, &ignored); e != Error::Ok) {
          if (detail) *detail = "the pool cannot hold every texture's coarsest levels";
          return e;
        }
      }
    }
  }
  for (uint32_t t = 0; t < nt; ++t) target_[t] = st.used(t) ? st.resident(t) : 0;
  stage_ = Stage::Idle;
  // The frame's time slice: the pipeline and the streaming share it (deterministic: no limit,
  // each does its whole step every frame).
  scheduler_ = TimeSliceScheduler{};
  // The tasks get 90 % of the slice: the rest covers the bookkeeping after them and a last
  // unit that runs a little long.
  // Ordered: the pipeline first, so that a decision's reads are planned in the frame it is made.
  scheduler_.init(engine.clock(),
                  options_.deterministic ? ~0ull / 4 : uint64_t(engine.desc().allocator_slice_us) * 900,
                  true);
  pipeline_task_.c = this;
  stream_task_.c = this;
  envmap_task_.c = this;
  level_gain_.m = &manager_;
  if (options_.policy != TexturePolicy::Gold) {
    // Both also run after the draws (the pump) and in idle(), the loop's wait for its display:
    // the frame's ID pass is rendered before its draws, so its map can be treated and decided
    // there, and its reads uploaded as they arrive.
    if (Error e = scheduler_.add(&pipeline_task_, kBeforeDraw | kAfterDraw | kIdle); e != Error::Ok) return e;
    if (Error e = scheduler_.add(&stream_task_, kBeforeDraw | kAfterDraw | kIdle); e != Error::Ok) return e;
  }
  io_busy_ns_ = scene.streamer().io().busy_ns();
  upload_busy_ns_ = scene.streamer().uploader().busy_ns();
  if (options_.envmaps) {
    EnvMapOptions eo = options_.envmap;
    if (options_.deterministic) eo.target_ms = 0;
    eo.joint = joint_;
    if (Error e = envmaps_.init(engine, pack, scene, eo, detail); e != Error::Ok) return e;
    if (Error e = scheduler_.add(&envmap_task_, kEnvMaps); e != Error::Ok) return e;
  }
  return Error::Ok;
}

Error ResidencyController::set_policy(TexturePolicy policy) {
  if (policy == TexturePolicy::Gold || options_.policy == TexturePolicy::Gold) return Error::InvalidArgument;
  if (policy == options_.policy) return Error::Ok;
  options_.policy = policy;
  manager_.set_policy(policy);
  for (uint32_t t = 0; t < manager_.texture_count(); ++t)  // no stale targets of the old policy
    target_[t] = scene_->streamer().used(t) ? scene_->streamer().resident(t) : 0;
  if (stage_ != Stage::Treating && have_stats_) {  // decide again from the last ID map
    manager_.estimate_begin();
    stage_ = Stage::Estimating;
  }
  return Error::Ok;
}

Error ResidencyController::set_mode(ResidencyMode mode) {
  if (mode != ResidencyMode::FrameRate && mode != ResidencyMode::Steady) return Error::InvalidArgument;
  options_.mode = mode;
  manager_.set_mode(mode);
  return Error::Ok;
}

Error ResidencyController::set_pool_bytes(uint64_t bytes) {
  if (bytes == 0 || bytes > init_pool_bytes_) return Error::InvalidArgument;
  options_.pool_bytes = bytes;
  manager_.set_pool_bytes(bytes);
  return Error::Ok;
}

uint32_t ResidencyController::order_uploads() {
  TextureStreamer& st = scene_->streamer();
  uint32_t n = 0;
  for (uint32_t t = 0; t < manager_.texture_count(); ++t) {
    if (!st.used(t) || target_[t] == TextureManager::kNotVisible) continue;
    const uint32_t have = st.resident(t), want = target_[t];
    if (have == want) continue;
    // A shrink that had to wait, or a change to a smaller format, frees room for the others:
    // first. Then value per byte.
    priority_[t] = manager_.approx_bytes(t, want) < manager_.approx_bytes(t, have)
                       ? 1e30f
                       : manager_.upload_priority(t, have, want);
    order_[n++] = t;
  }
  std::sort(order_.begin(), order_.begin() + n, [&](uint32_t a, uint32_t b) {
    return priority_[a] != priority_[b] ? priority_[a] > priority_[b] : a < b;
  });
  return n;
}

Error ResidencyController::decide_and_apply(bool at_once, ResidencyFrame* out) {
  TextureStreamer& st = scene_->streamer();
  const uint32_t nt = manager_.texture_count();
  const Stopwatch t0;
  for (uint32_t t = 0; t < nt; ++t) current_[t] = st.used(t) ? st.resident(t) : 0;
  AllocationResult r;
  const Error e = manager_.decide(current_.data(), target_.data(), &r);
  if (e != Error::Ok && e != Error::BudgetExceeded) return e;
  for (uint32_t t = 0; t < nt; ++t) decided_since_[t] = 1;
  out->allocator_ms = t0.ms();
  out->allocator_cpu_ms = t0.cpu_ms();
  gap_bound_ = r.gap_bound;
  out->decided = true;
  const Stopwatch s0;
  if (Error ae = apply_decision(at_once, out); ae != Error::Ok) return ae;
  out->stream_ms += s0.ms();
  out->stream_cpu_ms += s0.cpu_ms();
  return Error::Ok;
}

Error ResidencyController::apply_decision(bool at_once, ResidencyFrame* out) {
  TextureStreamer& st = scene_->streamer();
  const uint32_t nt = manager_.texture_count();
  for (uint32_t t = 0; t < nt; ++t)  // coarser targets in the same format free their levels now
    if (st.used(t) && approx_format(target_[t]) == st.resident_format(t) &&
        approx_level(target_[t]) > st.resident_first(t))
      // Streaming (not at once): stream()'s shrink passes shrink them (copies or, without copy-image,
      // refills).
      if (at_once) (void)st.evict_to(t, approx_level(target_[t]), &out->stream);
  if (at_once && !streaming_paused_) {  // the whole change of state, most valuable first
    const uint32_t n = order_uploads();
    for (uint32_t k = 0; k < n; ++k) {
      const Error le = st.load_now(order_[k], target_[order_[k]], &out->stream);
      if (le != Error::Ok && le != Error::TexturePoolFull && !is_read_error(le)) return le;
    }
  }
  return Error::Ok;
}

// Units of a step: a few tenths of a millisecond each on a desktop core, so that a step
// stops close to the slice's end.
namespace {
constexpr uint32_t kTreatPixels = 16384, kEstimatePairs = 256, kDecideTextures = 512;
}  // namespace

Error ResidencyController::pipeline_step(const SliceContext& slice) {
  ResidencyFrame* out = frame_out_;
  // With streaming under way the pipeline leaves it half of what is left.
  const uint64_t now = slice.now_ns();
  const uint64_t half = slice.deadline_ns() > now ? now + (slice.deadline_ns() - now) / 2 : now;
  const SliceContext ctx(engine_->clock(), scene_->streamer().in_flight() && !options_.deterministic
                                               ? half
                                               : slice.deadline_ns());
  do {
    const Stopwatch t0;
    switch (stage_) {
      case Stage::Idle: {
        const uint32_t* px = id_map_.poll();
        if (!px) return Error::Ok;
        treating_stamp_ = id_map_.mapped_stamp();
        if (Error e = manager_.treat_begin(px, id_map_.width() * id_map_.height(), id_map_.mapped_drawn());
            e != Error::Ok)
          return e;
        stage_ = Stage::Treating;
        break;
      }
      case Stage::Treating: {  // the mapped ID map stays mapped until its treatment is done
        Error status = Error::Ok;
        const bool done = manager_.treat_step(kTreatPixels, &status);
        out->treat_ms += t0.ms();
        out->treat_cpu_ms += t0.cpu_ms();
        if (!done) break;
        id_map_.release_pixels();
        track_latency(treating_stamp_, nullptr);
        if (status != Error::Ok) {
          stage_ = Stage::Idle;
          return status;
        }
        out->treated = true;
        {  // (in the update, frame_ still counts the frames before this one)
          const uint64_t made = scheduler_.running_phase() == kBeforeDraw ? frame_ : drawn_frame();
          out->treated_map_age = uint32_t(made - std::min(made, treating_stamp_));
        }
        unranked_map_ = true;
        have_stats_ = true;
        manager_.estimate_begin();
        stage_ = Stage::Estimating;
        break;
      }
      case Stage::Estimating: {
        const bool done = manager_.estimate_step(kEstimatePairs);
        out->estimate_ms += t0.ms();
        out->estimate_cpu_ms += t0.cpu_ms();
        if (!done) break;
        TextureStreamer& st = scene_->streamer();
        for (uint32_t t = 0; t < manager_.texture_count(); ++t) current_[t] = st.used(t) ? st.resident(t) : 0;
        manager_.decide_begin(current_.data());
        stage_ = Stage::Deciding;
        break;
      }
      case Stage::Deciding: {
        // The target changes only when the decision is complete: until then the streaming
        // goes on toward the last one, so residency stays consistent with a whole decision.
        AllocationResult r;
        Error status = Error::Ok;
        const bool done = manager_.decide_step(kDecideTextures, target_.data(), &r, &status);
        out->allocator_ms += t0.ms();
        out->allocator_cpu_ms += t0.cpu_ms();
        if (!done) break;
        stage_ = Stage::Idle;
        if (status != Error::Ok && status != Error::BudgetExceeded) return status;
        for (uint32_t t = 0; t < manager_.texture_count(); ++t) decided_since_[t] = 1;
        gap_bound_ = r.gap_bound;
        out->decided = true;
        const Stopwatch s0;
        if (Error e = apply_decision(options_.mode == ResidencyMode::Steady, out); e != Error::Ok) return e;
        out->stream_ms += s0.ms();
        out->stream_cpu_ms += s0.cpu_ms();
        break;
      }
    }
  } while (ctx.has_time());
  return Error::Ok;
}

Error ResidencyController::pump(ResidencyFrame* out) {
  // The frame's own ID map, treated and decided where its read-back is in (its reads are then
  // planned a frame sooner than if the next update treated it: those that arrive before that
  // update are uploaded by it), and what the workers read during the draw uploaded, in what is
  // left of the frame's slice. Not in deterministic runs: what has arrived by now depends on the
  // clock.
  // The frame's slice: what the run before the draws left of it.
  if (options_.deterministic || options_.policy == TexturePolicy::Gold ||
      !(scene_->streamer().in_flight() || pipeline_ready()) || scheduler_.left_ns() == 0) {
    scheduler_.end_frame();
    return Error::Ok;
  }
  const Error e = run_after_draw(kAfterDraw, out, &out->pump_ms, &out->pump_cpu_ms);
  scheduler_.end_frame();
  return e;
}

Error ResidencyController::run_after_draw(uint32_t phase, ResidencyFrame* out, double* ms, double* cpu_ms,
                                          bool wait, uint64_t deadline_ns) {
  const Stopwatch t0;
  frame_out_ = out;
  task_error_ = Error::Ok;
  if (wait)
    scheduler_.run_until(phase, deadline_ns);
  else
    scheduler_.run(phase);
  frame_out_ = nullptr;
  const double wall = t0.ms(), cpu = t0.cpu_ms();
  *ms += wall;
  *cpu_ms += cpu;
  if (!wait) {  // the frame's slice (the wait's runs have their own time, the caller's)
    out->manager_ms += wall;
    out->manager_cpu_ms += cpu;
    mark_over_slice(out);
  }
  out->resident_bytes = scene_->streamer().resident_bytes();
  out->over_pool = out->resident_bytes + envmaps_.pool_bytes() > init_pool_bytes_;
  return task_error_;
}

bool ResidencyController::pipeline_ready() const { return stage_ != Stage::Idle || id_map_.ready(); }

bool ResidencyController::has_work() const {
  return scene_->streamer().in_flight() || stage_ != Stage::Idle || id_map_.frames_behind() > 0;
}

Error ResidencyController::idle(uint64_t until_ns, ResidencyFrame* out) {
  if (options_.deterministic || options_.policy == TexturePolicy::Gold) return Error::Ok;
  // The frame's draw is done and its pump ran: the wait uploads for the next frame's draw, in
  // the next frame's budget (which begin_frame() then keeps), and its bytes are counted there.
  engine_->start_upload_period();
  const uint64_t uploaded = out->stream.uploaded_bytes;
  const Error e = wait_until(until_ns, out);
  const uint64_t in_wait = out->stream.uploaded_bytes - uploaded;
  out->stream.uploaded_bytes = uploaded;
  out->idle_uploaded_bytes += in_wait;
  return e;
}

Error ResidencyController::wait_until(uint64_t until_ns, ResidencyFrame* out) {
  TextureStreamer& st = scene_->streamer();
  // How often the wait looks for a finished read, and how long before `until_ns` its runs stop
  // (a unit begun before then may run on past it: idle_late_ms); the last of it is the loop's.
  constexpr uint64_t kPollNs = 500000;
  bool stalled = false;
  uint64_t seen_ran = ~0ull, seen_done = ~0ull;  // (a first run: what the pump left)
  for (;;) {
    const uint64_t now = platform::monotonic_ns();
    if (now + kPollNs >= until_ns || !has_work()) return Error::Ok;
    // A run when there is something to do: the ID map back or a decision under way (whatever
    // is left of the upload budget: its reads are then planned and read during the wait); with
    // upload budget left, a read finished (its upload issued now, done by the next frame) or the
    // uploader further on since the last run (its staging is the workers' again; the room its
    // copies free comes back once they are done).
    const uint64_t ran = st.uploader().ran(), done = st.uploader().done();
    const bool head = st.io().head_ready();
    const bool pipeline = pipeline_ready();
    const bool streaming = (head && !stalled) || ran != seen_ran || done != seen_done;
    if (!head) stalled = false;
    if (pipeline || (streaming && engine_->upload().remaining() > 0)) {
      seen_ran = ran;
      seen_done = done;
      const uint32_t taken = st.io().taken(), queued = st.io().count();
      const Stage stage = stage_;
      // The wait is the caller's time, not the frame's slice: the runs go on until a poll
      // before `until_ns` (on the scheduler's clock).
      const uint64_t deadline = engine_->clock().now_ns() + (until_ns - kPollNs - now);
      if (Error e = run_after_draw(kIdle, out, &out->idle_ms, &out->idle_cpu_ms, true, deadline);
          e != Error::Ok)
        return e;
      const uint64_t end = platform::monotonic_ns();
      if (end > until_ns) out->idle_late_ms = std::max(out->idle_late_ms, double(end - until_ns) / 1e6);
      // Nothing taken and no stage moved (the head waits for room or for the budget): the
      // wait goes on without runs until the next read arrives.
      stalled =
          stage_ == stage && stage == Stage::Idle && st.io().taken() == taken && st.io().count() == queued;
      continue;
    }
    std::this_thread::sleep_for(
        std::chrono::nanoseconds(std::min<uint64_t>(until_ns - kPollNs - now, kPollNs)));
  }
}

Error ResidencyController::stream_step(const SliceContext& ctx) {
  if (options_.mode != ResidencyMode::FrameRate || streaming_paused_) return Error::Ok;
  ResidencyFrame* out = frame_out_;
  TextureStreamer& st = scene_->streamer();
  const Stopwatch s0;
  const uint32_t n = order_uploads();
  Error e = Error::Ok;
  // The perceptual policy reads the level worth most per byte first; the others one level of
  // each texture a round, in their order.
  st.set_level_value(options_.policy == TexturePolicy::Perceptual ? &level_gain_ : nullptr);
  if (n || st.in_flight())
    e = st.stream(target_.data(), order_.data(), n, &out->stream, options_.deterministic ? nullptr : &ctx,
                  options_.deterministic);
  st.set_level_value(nullptr);
  out->stream_ms += s0.ms();
  out->stream_cpu_ms += s0.cpu_ms();
  return e;
}

float ResidencyController::LevelGain::quality(uint32_t t, uint32_t f, uint32_t l) const {
  return m->quality(t, f, std::min(l, m->level_count(t) - 1u));
}

TaskStatus ResidencyController::PipelineTask::step(const SliceContext& ctx) {
  const Error e = c->pipeline_step(ctx);
  if (e != Error::Ok && c->task_error_ == Error::Ok) c->task_error_ = e;
  return TaskStatus::Continue;
}

TaskStatus ResidencyController::StreamTask::step(const SliceContext& ctx) {
  const Error e = c->stream_step(ctx);
  if (e != Error::Ok && c->task_error_ == Error::Ok) c->task_error_ = e;
  return TaskStatus::Continue;
}

TaskStatus ResidencyController::EnvMapTask::step(const SliceContext& ctx) {
  ResidencyFrame* out = c->frame_out_;
  TextureManager* seen = c->options_.policy == TexturePolicy::Gold ? nullptr : &c->manager_;
  (void)ctx;  // (bounded by the frame-time allowance, not the CPU slice: residency.h)
  // (a map treated in the wait after the last frame is this frame's to rank by)
  const Error e = c->envmaps_.update(seen, c->unranked_map_, c->last_frame_ms_, &out->env);
  c->unranked_map_ = false;
  if (e != Error::Ok && c->task_error_ == Error::Ok) c->task_error_ = e;
  return TaskStatus::Continue;
}

Error ResidencyController::update(ResidencyFrame* out) {
  TextureStreamer& st = scene_->streamer();
  // The texture work: the run but the environment maps' step (EnvMapFrame::ms), each clock read
  // around the texture work itself. Not the whole update less the env-map step: after a step of
  // hundreds of milliseconds the two differences of long readings are off by more than the
  // texture work takes (seen: 0.069 ms of CPU time in 0.019 ms of wall time after a 215 ms step;
  // on the CI machine 0.90 ms in 0.15 ms).
  const Stopwatch start;
  frame_out_ = out;
  task_error_ = Error::Ok;
  scheduler_.begin_frame();  // (ended by pump(), after the draws)
  scheduler_.run(kBeforeDraw);
  out->manager_ms = start.ms();
  out->manager_cpu_ms = start.cpu_ms();
  if (task_error_ == Error::Ok) scheduler_.run(kEnvMaps);
  const Stopwatch tail;
  frame_out_ = nullptr;
  if (task_error_ != Error::Ok) return task_error_;
  track_latency(~0ull, out);
  out->manager_ms += tail.ms();
  out->manager_cpu_ms += tail.cpu_ms();
  mark_over_slice(out);
  const uint64_t busy = st.io().busy_ns();
  out->io_busy_ms = double(busy - io_busy_ns_) / 1e6;
  io_busy_ns_ = busy;
  const uint64_t up = st.uploader().busy_ns();
  out->upload_busy_ms = double(up - upload_busy_ns_) / 1e6;
  upload_busy_ns_ = up;
  ++frame_;
  out->resident_bytes = st.resident_bytes();
  out->over_pool = out->resident_bytes + envmaps_.pool_bytes() > init_pool_bytes_;
  out->quality = have_stats_ ? manager_.utility(st.resident_states()) : 0.0;
  out->gap_bound = gap_bound_;
  return Error::Ok;
}

Error ResidencyController::prime(const glm::mat4& vp) {
  const bool envmaps = options_.envmaps && envmaps_.glossy_count() > 0;
  if (options_.policy == TexturePolicy::Gold) return envmaps ? envmaps_.prime(nullptr) : Error::Ok;
  // With jitter, one map per jitter position: the first frame starts with the coverage a
  // walk would have gathered.
  const uint32_t maps = std::min(options_.coverage_history, IdMapPass::kJitterPositions);
  for (uint32_t k = 0; k < maps; ++k) {
    const uint32_t* px = id_map_.render_now(*scene_, vp, options_.culling);
    if (!px) return Error::GlError;
    const Error te = manager_.treat(px, id_map_.width() * id_map_.height(), id_map_.mapped_drawn());
    id_map_.release_pixels();
    if (te != Error::Ok) return te;
  }
  track_latency(0, nullptr);  // what the first view shows is loaded now: not a latency sample
  for (uint64_t& v : visible_since_) v = ~0ull;
  have_stats_ = true;
  if (envmaps) {  // ranked on this ID map; the glossy objects' specular light known before the estimate
    if (Error e = envmaps_.prime(&manager_); e != Error::Ok) return e;
  }
  manager_.estimate_quality();
  ResidencyFrame ignored;
  if (Error e = decide_and_apply(true, &ignored); e != Error::Ok) return e;
  return envmaps ? envmaps_.settle(&manager_) : Error::Ok;
}

Error ResidencyController::run_frame(platform::RenderTarget& target, const glm::mat4& vp,
                                     const glm::mat4& pvp, const Draw& draw, ResidencyFrame* out,
                                     SceneStats* stats) {
  const uint64_t start = platform::monotonic_ns();
  engine_->begin_frame();
  *out = ResidencyFrame{};
  // The wait before this frame uploaded in its budget, which begin_frame() kept (the streamer
  // is the budget's one taker): those bytes are this frame's.
  out->stream.uploaded_bytes = engine_->upload().used();
  if (Error e = update(out); e != Error::Ok) return e;
  const bool id_pass_ran = render_id_map(pvp, out);
  apply_before_draw(out);
  target.bind();
  const SceneStats st = scene_->draw(vp, draw.culling, draw.edges, draw.debug);
  if (stats) *stats = st;
  if (probing_) probe_view(vp, draw.culling, out);
  if (probing_) read_view(id_pass_ran, out);
  target.bind();
  scene_->streamer().end_frame();
  if (options_.finish_frames)
    glFinish();  // (before the pump: its uploads then never share the CPU with llvmpipe)
  if (Error e = pump(out); e != Error::Ok) return e;
  engine_->end_frame();
  last_frame_ms_ = ms_since(start);
  return Error::Ok;
}

void ResidencyController::track_latency(uint64_t map_frame, ResidencyFrame* out) {
  const uint32_t nt = manager_.texture_count();
  TextureStreamer& st = scene_->streamer();
  if (!out) {  // a map was just treated: what it shows, from the frame it was rendered
    for (uint32_t t = 0; t < nt; ++t) {
      const bool shown = st.used(t) && manager_.view(t).pixels > 0;
      if (shown && !shown_[t]) {
        visible_since_[t] = map_frame;
        decided_since_[t] = 0;
      }
      if (!shown) visible_since_[t] = ~0ull;  // gone before its level came: not a sample
      shown_[t] = shown ? 1 : 0;
    }
    return;
  }
  for (uint32_t t = 0; t < nt; ++t) {
    const bool ready = at_wanted_level(t);
    if (shown_[t] && wanted_state(t) != TextureManager::kNotVisible) {  // on screen: below its level?
      ++out->visible_textures;
      out->below_wanted += ready ? 0 : 1;
    }
    if (visible_since_[t] == ~0ull || !decided_since_[t] || !ready) continue;
    const uint32_t frames = uint32_t(std::min<uint64_t>(frame_ - std::min(frame_, visible_since_[t]), ~0u));
    ++latency_hist_[std::min(frames, kLatencyBins - 1u)];
    ++out->latency_samples;
    out->latency_max = std::max(out->latency_max, frames);
    visible_since_[t] = ~0ull;
  }
}

bool ResidencyController::at_wanted_level(uint32_t t) const {
  const uint32_t want = wanted_state(t);
  return want != TextureManager::kNotVisible && scene_->streamer().resident_first(t) <= approx_level(want);
}

void ResidencyController::probe_view(const glm::mat4& vp, bool culling, ResidencyFrame* out) {
  const uint64_t t0 = platform::monotonic_ns();
  const uint64_t f = drawn_frame();
  const TextureStreamer& st = scene_->streamer();
  for (uint32_t t = 0; t < manager_.texture_count(); ++t) view_ok_[t] = st.used(t) && at_wanted_level(t);
  ViewLatency::Counts c;
  view_.record(f, view_ok_.data(), &c);
  out->view_samples += c.samples;
  out->view_latency_max = std::max(out->view_latency_max, c.max);
  for (IdMapPass& p : view_passes_) {
    if (!p.idle()) continue;
    p.render(*scene_, vp, culling, f, false);
    break;
  }
  out->view_probe_ms += ms_since(t0);
}

void ResidencyController::read_view(bool id_pass_ran, ResidencyFrame* out) {
  const uint64_t t0 = platform::monotonic_ns();
  bool free = false;
  for (const IdMapPass& p : view_passes_) free = free || p.idle();
  if (id_pass_ran || !free)
    for (IdMapPass& p : view_passes_) p.read_back();
  // The read-backs that have arrived, oldest frame first (a later one waits for an earlier).
  const std::vector<DrawPair>& pairs = scene_->pairs();
  ViewLatency::Counts c;
  for (;;) {
    IdMapPass* oldest = nullptr;
    for (IdMapPass& p : view_passes_)
      if (p.frames_behind() > 0 && (!oldest || p.pending_stamp() < oldest->pending_stamp())) oldest = &p;
    if (!oldest) break;
    const uint32_t* px = oldest->poll();
    if (!px) break;
    std::fill(view_on_.begin(), view_on_.end(), uint8_t(0));
    const uint32_t n = oldest->width() * oldest->height();
    for (uint32_t i = 0; i < n; ++i) {
      const uint32_t pair = px[4 * i + 1];
      if (pair && pair <= pairs.size()) view_on_[pairs[pair - 1].texture] = 1;
    }
    const uint64_t shown = oldest->mapped_stamp();
    oldest->release_pixels();
    (void)view_.observe(shown, view_on_.data(), &c);
  }
  out->view_samples += c.samples;
  out->view_latency_max = std::max(out->view_latency_max, c.max);
  out->view_visible = c.visible;
  out->view_below = c.below;
  out->view_observed = c.observed;
  out->view_probe_ms += ms_since(t0);
}

void ResidencyController::mark_over_slice(ResidencyFrame* out) const {
  const double slice_ms = double(engine_->desc().allocator_slice_us) / 1000.0;
  out->over_slice = out->manager_ms > slice_ms;
  out->over_slice_cpu = out->manager_cpu_ms > slice_ms;
}

void ResidencyController::apply_before_draw(ResidencyFrame* out) {
  if (options_.deterministic || options_.policy == TexturePolicy::Gold) return;
  const Stopwatch w;
  const uint32_t levels = out->stream.levels_completed;
  scene_->streamer().apply_done(&out->stream);
  out->levels_before_draw = out->stream.levels_completed - levels;
  out->manager_ms += w.ms();
  out->manager_cpu_ms += w.cpu_ms();
  mark_over_slice(out);
}

bool ResidencyController::render_id_map(const glm::mat4& vp, ResidencyFrame* out) {
  if (options_.policy == TexturePolicy::Gold) return false;
  if (id_frames_++ % std::max(1u, options_.id_map_interval) != 0) return false;
  const uint64_t t0 = platform::monotonic_ns();
  id_map_.render(*scene_, vp, options_.culling, drawn_frame());
  out->id_pass_ms = ms_since(t0);
  return true;
}

}  // namespace triage::gpu
