#include "triage/gpu/runtime.h"

#include <algorithm>

#include "triage/platform/clock.h"

namespace triage::gpu {

EnvMapPolicy envmap_policy(EnvMapChoice choice, TexturePolicy textures) {
  switch (choice) {
    case EnvMapChoice::Perceptual: return EnvMapPolicy::Perceptual;
    case EnvMapChoice::LargestFirst: return EnvMapPolicy::LargestFirst;
    case EnvMapChoice::All: return EnvMapPolicy::All;
    case EnvMapChoice::Auto: break;
  }
  return textures == TexturePolicy::Gold ? EnvMapPolicy::All : EnvMapPolicy::Perceptual;
}

RuntimeDesc runtime_desc(const RendererDesc& desc) {
  RuntimeDesc rd;
  rd.engine = desc.engine;
  rd.pack_path = desc.pack_path ? desc.pack_path : "";
  rd.width = desc.width;
  rd.height = desc.height;
  rd.elements = desc.elements;
  rd.criterion = desc.criterion;
  rd.id_map_scale = desc.id_map_scale;
  rd.prediction.frames_ahead = desc.predict_frames;
  rd.prediction.fov_scale = desc.guard_band;
  ResidencyOptions& ro = rd.residency;
  ro.policy = desc.policy;
  ro.mode = desc.mode;
  ro.envmaps = desc.envmaps;
  ro.format_mask = desc.format_mask;
  ro.deterministic = desc.deterministic;
  ro.id_map_interval = desc.id_map_every;
  ro.coverage_history = desc.coverage_history;
  ro.hidden_recency = desc.hidden_recency;
  ro.culling = desc.culling;
  ro.finish_frames = desc.finish_frames;
  ro.envmap.policy = envmap_policy(desc.envmap_choice, desc.policy);
  ro.envmap.target_ms = desc.target_ms;
  return rd;
}

DebugView debug_view(RendererView view) {
  switch (view) {
    case RendererView::Accuracy: return DebugView::Accuracy;
    case RendererView::Ids: return DebugView::Ids;
    case RendererView::EnvMaps: return DebugView::EnvMaps;
    case RendererView::Mip: return DebugView::Mip;
    case RendererView::Shaded: break;
  }
  return DebugView::None;
}

RuntimeDesc resolve_runtime_desc(const RuntimeDesc& in) {
  RuntimeDesc d = in;
  ResidencyOptions& r = d.residency;
  if (!r.frame_width) r.frame_width = d.width;
  if (!r.frame_height) r.frame_height = d.height;
  if (d.id_map_scale) {
    if (!r.id_map_width) r.id_map_width = std::max(1u, d.width / d.id_map_scale);
    if (!r.id_map_height) r.id_map_height = std::max(1u, d.height / d.id_map_scale);
  }
  r.id_map_fov_scale = d.prediction.fov_scale;
  return d;
}

Error Runtime::open(const RuntimeDesc& desc, std::string* detail) {
  auto say = [&](const std::string& what) {
    if (detail && detail->empty()) *detail = what;
  };
  const ResidencyOptions& r = desc.residency;
  if (desc.pack_path.empty() || desc.width == 0 || desc.height == 0 || desc.width > 8192 ||
      desc.height > 8192 || desc.id_map_scale == 0 || desc.criterion < -1 || desc.criterion > 1 ||
      r.id_map_interval == 0 || r.coverage_history == 0 || r.coverage_history > kMaxCoverageHistory ||
      !(desc.prediction.frames_ahead >= 0 && desc.prediction.frames_ahead <= 30) ||
      !(desc.prediction.fov_scale >= 1 && desc.prediction.fov_scale <= 2) || !(r.envmap.target_ms >= 0)) {
    say("a pack path, a frame size in 1..8192 and the frame loop's options in their ranges "
        "(docs/api.md#command-line-options) are needed");
    return Error::InvalidArgument;
  }
  desc_ = resolve_runtime_desc(desc);
  if (Error e = engine_.init(desc_.engine, platform::monotonic_clock()); e != Error::Ok) {
    say("the engine description");
    return e;
  }
  if (Error e = source_.open(desc_.pack_path); e != Error::Ok) {
    say(desc_.pack_path);
    return e;
  }
  if (Error e = pack_.open(source_, engine_.persistent_arena(), engine_.desc()); e != Error::Ok) {
    say(desc_.pack_path);
    return e;
  }
  if (!desc_.residency.pool_bytes) desc_.residency.pool_bytes = engine_.texture_pool().limit();
  const bool managed = desc_.controller && desc_.residency.policy != TexturePolicy::Gold;
  if (Error e = scene_.load(engine_, pack_, desc_.elements, desc_.criterion, detail,
                            managed ? 64u : desc_.drop_levels, nullptr, desc_.residency.format_mask);
      e != Error::Ok) {
    say(desc_.pack_path);
    return e;
  }
  if (Error e = target_.create(int(desc_.width), int(desc_.height), true, &engine_.gpu()); e != Error::Ok) {
    say("the render target");
    return e;
  }
  predictor_ = PredictionCamera(desc_.prediction);
  if (desc_.controller) {
    if (Error e = rc_.init(engine_, pack_, scene_, desc_.residency, detail); e != Error::Ok) {
      say("the residency controller");
      return e;
    }
  }
  return Error::Ok;
}

CameraPose Runtime::path_pose(uint32_t path, float t) const {
  const CameraKey* keys = pack_.path_keys(path);
  return evaluate_path(keys, pack_.path_key_count(path), keys[0].t + t);
}

Error Runtime::prime(const CameraPose* first) {
  if (!desc_.controller) return Error::Ok;
  glm::mat4 pvp = framing_view_projection(scene_.bounds(), aspect());
  if (first || pack_.path_count() > 0) {
    const CameraPose pose = first ? *first : path_pose(0, 0.0f);
    pvp = prediction_view_projection(pose, desc_.prediction.fov_scale, scene_.bounds(), aspect());
  }
  return rc_.prime(pvp);
}

Error Runtime::frame(const CameraPose* pose, const ResidencyController::Draw& draw, ResidencyFrame* out,
                     SceneStats* stats) {
  const glm::mat4 vp = pose ? path_view_projection(*pose, scene_.bounds(), aspect())
                            : framing_view_projection(scene_.bounds(), aspect());
  if (!desc_.controller) {
    target_.bind();
    const SceneStats st = scene_.draw(vp, draw.culling, draw.edges, draw.debug);
    if (stats) *stats = st;
    if (desc_.residency.finish_frames) glFinish();
    return Error::Ok;
  }
  // The ID map's camera: where the viewer will be (the framing view: that view, as prime()).
  const glm::mat4 pvp = pose ? predictor_.view_projection(*pose, scene_.bounds(), aspect()) : vp;
  return rc_.run_frame(target_, vp, pvp, draw, out, stats);
}

Error Runtime::idle(uint64_t until_ns, ResidencyFrame* out) {
  if (!desc_.controller) return Error::Ok;
  return rc_.idle(until_ns, out);
}

Error Runtime::pace(uint64_t due_ns, ResidencyFrame* out) {
  if (Error e = idle(due_ns, out); e != Error::Ok) return e;
  platform::sleep_until_ns(due_ns);
  return Error::Ok;
}

Error Runtime::reload_mesh(uint32_t elements, int criterion, std::string* detail) {
  if (desc_.controller) return Error::InvalidState;
  desc_.elements = elements;
  desc_.criterion = criterion;
  return scene_.load(engine_, pack_, elements, criterion, detail, desc_.drop_levels, nullptr,
                     desc_.residency.format_mask);
}

}  // namespace triage::gpu
