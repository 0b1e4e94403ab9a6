// triage::Renderer (engine/gpu/include/triage/renderer.h) on the GPU side: the public face of
// one gpu::Runtime (engine, pack, scene, residency controller, off-screen target, prediction
// camera), made in create().
#include "triage/renderer.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>

#include "triage/gpu/runtime.h"
#include "triage/platform/clock.h"
#include "triage/platform/gl.h"

namespace triage {

struct Renderer::Impl {
  gpu::Runtime rt;  // engine, pack, scene, residency controller, target, prediction camera
  RendererDesc desc{};
  CameraPose pose{};
  bool have_camera = false;
  RendererView view = RendererView::Shaded;
  RendererStats stats{};
  gpu::ResidencyFrame last{};  // the last draw's, which idle() adds to
};

namespace {

BudgetStats budget_stats(const Budget& b) { return BudgetStats{b.name(), b.limit(), b.used(), b.peak()}; }

void gpu_stats(const GpuMemory& g, RendererStats& s) {
  s.envmap_bytes = budget_stats(g.pool(GpuBudget::EnvMaps));
  s.render_target_bytes = budget_stats(g.pool(GpuBudget::RenderTargets));
  s.buffer_bytes = budget_stats(g.pool(GpuBudget::Buffers));
  s.gpu_bytes = g.used();
  s.gpu_bytes_peak = g.peak();
  s.gpu_bytes_limit = g.limit();
}

// Every budget's limit, use and peak into the stats (create() and each draw()).
void engine_stats(EngineCore& engine, RendererStats& s) {
  s.texture_pool = budget_stats(engine.texture_pool());
  s.upload_per_frame = budget_stats(engine.upload());
  s.envmap_slots = budget_stats(engine.envmap_slots());
  s.elements = budget_stats(engine.elements());
  gpu_stats(engine.gpu(), s);
}

void set_detail(char* detail, size_t size, const std::string& text) {
  if (!detail || size == 0) return;
  std::snprintf(detail, size, "%s", text.c_str());
}

bool finite(const glm::vec3& v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }

}  // namespace

Renderer::Renderer(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Renderer::~Renderer() = default;

Error Renderer::create(const RendererDesc& desc, std::unique_ptr<Renderer>* out, char* detail,
                       size_t detail_size) {
  if (!out) return Error::InvalidArgument;
  out->reset();
  // (the description's ranges are the runtime's to check: Runtime::open, InvalidArgument)
  auto impl = std::make_unique<Impl>();
  Impl& m = *impl;
  m.desc = desc;
  m.view = desc.view;
  const gpu::RuntimeDesc rd = gpu::runtime_desc(desc);
  std::string text;
  if (Error e = m.rt.open(rd, &text); e != Error::Ok) {
    set_detail(detail, detail_size, text);
    return e;
  }
  engine_stats(m.rt.engine(), m.stats);
  // Load time: the first pose of the first path primes the texture manager and makes the
  // environment maps (a level's loading screen); a pack without paths primes from its framing.
  if (Error e = m.rt.prime(); e != Error::Ok) {
    set_detail(detail, detail_size, "priming the texture manager");
    return e;
  }
  if (!platform::gl_check_error("Renderer::create", __FILE__, __LINE__)) return Error::GlError;
  out->reset(new Renderer(std::move(impl)));
  return Error::Ok;
}

Error Renderer::set_camera(const CameraPose& pose) {
  if (!finite(pose.position) || !finite(pose.look_at) || glm::length(pose.look_at - pose.position) <= 0.0f)
    return Error::InvalidArgument;
  impl_->pose = pose;
  impl_->have_camera = true;
  return Error::Ok;
}

Error Renderer::draw() {
  Impl& m = *impl_;
  if (!m.have_camera) return Error::InvalidState;
  const uint64_t t0 = platform::monotonic_ns();
  gpu::ResidencyFrame rf;
  gpu::ResidencyController::Draw draw;
  draw.culling = m.desc.culling;
  draw.debug = gpu::debug_view(m.view);
  if (Error e = m.rt.frame(&m.pose, draw, &rf); e != Error::Ok) return e;
  m.last = rf;
  RendererStats& s = m.stats;
  ++s.frames;
  s.frame_ms = double(platform::monotonic_ns() - t0) / 1e6;
  s.manager_ms = rf.manager_ms;
  s.manager_cpu_ms = rf.manager_cpu_ms;
  s.idle_ms = 0;
  s.idle_late_ms = 0;
  s.frames_over_slice += rf.over_slice ? 1 : 0;
  s.frames_over_slice_cpu += rf.over_slice_cpu ? 1 : 0;
  s.latency_samples += rf.latency_samples;
  s.latency_max = std::max(s.latency_max, rf.latency_max);
  s.visible_texture_frames += rf.visible_textures;
  s.pop_texture_frames += rf.below_wanted;
  s.quality = rf.quality;
  s.gap_bound = rf.gap_bound;
  s.uploaded_bytes = rf.stream.uploaded_bytes;
  s.envmaps_shown = rf.env.maps_shown;
  if (rf.decided) {
    s.allocator_ms = rf.allocator_ms;
    s.allocator_ms_max = std::max(s.allocator_ms_max, rf.allocator_ms);
    ++s.decisions;
  }
  s.budget_violations += rf.over_pool ? 1 : 0;
  engine_stats(m.rt.engine(), s);
  return platform::gl_check_error("Renderer::draw", __FILE__, __LINE__) ? Error::Ok : Error::GlError;
}

Error Renderer::idle(double seconds) { return wait(seconds, false); }

Error Renderer::pace(double seconds) { return wait(seconds, true); }

Error Renderer::wait(double seconds, bool sleep) {
  Impl& m = *impl_;
  if (!std::isfinite(seconds) || seconds < 0) return Error::InvalidArgument;
  const uint64_t until = platform::monotonic_ns() + uint64_t(std::min(seconds, 3600.0) * 1e9);
  if (m.stats.frames == 0) {
    if (sleep) platform::sleep_until_ns(until);
    return Error::Ok;
  }
  gpu::ResidencyFrame& rf = m.last;
  const double late = rf.idle_late_ms;
  const bool over_pool = rf.over_pool;
  if (Error e = sleep ? m.rt.pace(until, &rf) : m.rt.idle(until, &rf); e != Error::Ok) return e;
  RendererStats& s = m.stats;  // the last frame's wait, its runs apart from its slice
  s.idle_ms = rf.idle_ms;
  s.idle_late_ms = rf.idle_late_ms;
  s.waits_late += rf.idle_late_ms > late ? 1 : 0;
  s.budget_violations += rf.over_pool && !over_pool ? 1 : 0;  // (a frame counted once)
  return platform::gl_check_error("Renderer::idle", __FILE__, __LINE__) ? Error::Ok : Error::GlError;
}

Error Renderer::read_pixels(uint8_t* rgba, size_t bytes) const {
  const size_t need = size_t(impl_->desc.width) * impl_->desc.height * 4;
  if (!rgba || bytes < need) return Error::InvalidArgument;
  if (Error e = impl_->rt.target().read_rgba_into(rgba, need); e != Error::Ok) return e;
  return Error::Ok;
}

Error Renderer::present(uint32_t framebuffer, uint32_t width, uint32_t height) const {
  if (width == 0 || height == 0) return Error::InvalidArgument;
  return impl_->rt.target().blit_to(GLuint(framebuffer), int(width), int(height));
}

Error Renderer::set_texture_pool_target(uint64_t bytes) {
  return impl_->rt.residency().set_pool_bytes(bytes);
}
uint64_t Renderer::texture_pool_target() const { return impl_->rt.residency().options().pool_bytes; }
void Renderer::set_streaming_paused(bool paused) { impl_->rt.residency().set_streaming_paused(paused); }
bool Renderer::streaming_paused() const { return impl_->rt.residency().streaming_paused(); }

void Renderer::set_view(RendererView view) { impl_->view = view; }
RendererView Renderer::view() const { return impl_->view; }

Error Renderer::set_policy(TexturePolicy policy) {
  if (policy == TexturePolicy::Gold || impl_->desc.policy == TexturePolicy::Gold)
    return Error::InvalidArgument;
  return impl_->rt.residency().set_policy(policy);
}

Error Renderer::set_mode(ResidencyMode mode) { return impl_->rt.residency().set_mode(mode); }
TexturePolicy Renderer::policy() const { return impl_->rt.residency().options().policy; }
ResidencyMode Renderer::mode() const { return impl_->rt.residency().options().mode; }
const RendererStats& Renderer::stats() const { return impl_->stats; }
uint32_t Renderer::path_count() const { return impl_->rt.pack().path_count(); }
const char* Renderer::path_name(uint32_t p) const {
  return p < path_count() ? impl_->rt.pack().path_name(p) : "";
}
int32_t Renderer::find_path(const char* name) const { return name ? impl_->rt.pack().find_path(name) : -1; }

float Renderer::path_duration(uint32_t p) const {
  if (p >= path_count()) return 0.0f;
  return triage::path_duration(impl_->rt.pack().path_keys(p), impl_->rt.pack().path_key_count(p));
}

Error Renderer::path_pose(uint32_t p, float t, CameraPose* out) const {
  if (p >= path_count() || !out || !std::isfinite(t)) return Error::InvalidArgument;
  const CameraKey* keys = impl_->rt.pack().path_keys(p);
  *out = evaluate_path(keys, impl_->rt.pack().path_key_count(p), keys[0].t + t);
  return Error::Ok;
}

CameraPose Renderer::framing_pose() const {
  // framing_view_projection's pose, at the path projection's 60° field of view.
  return gpu::framing_pose(impl_->rt.scene().bounds(), float(impl_->desc.width) / float(impl_->desc.height),
                           glm::radians(60.0f));
}

float Renderer::scene_size() const {
  const Aabb& b = impl_->rt.scene().bounds();
  return glm::length(b.hi - b.lo);
}

uint32_t Renderer::width() const { return impl_->desc.width; }
uint32_t Renderer::height() const { return impl_->desc.height; }

}  // namespace triage
