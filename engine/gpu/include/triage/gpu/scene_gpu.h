// A pack's radiosity mesh on the GPU: the displayed elements at N (capped by the element
// budget), one vertex buffer sorted by object then texture, every texture resident at the
// sub-pyramid the texture manager chooses (through a TextureStreamer),
// and per-object bounding boxes in a BVH for frustum culling. C = exposure · B · T / mean(T):
// the Gouraud-interpolated radiosity carries the texture's mean, the texture its detail.
#pragma once

#include <GLES3/gl3.h>

#include <cstdint>
#include <string>
#include <vector>

#include "triage/camera_path.h"
#include "triage/culling.h"
#include "triage/engine_core.h"
#include "triage/error.h"
#include "triage/gpu/streamer.h"
#include "triage/pack_reader.h"
#include "triage/texture_manager.h"

namespace triage::gpu {

struct SceneStats {
  uint32_t triangles = 0;
  uint32_t objects_drawn = 0;
  uint32_t objects_culled = 0;
};

enum class DebugView : uint8_t {
  None,
  Mip,  // green: the resident level is the one the gold standard samples; red: cut by the budget
  Ids,  // one colour per draw pair (object, texture), as the ID map records them
  // The resident finest level against the level the gold standard samples, in the colours of
  // kAccuracyViewColours (triage/renderer.h): two or more levels short, one short, exact, one
  // extra, two or more extra.
  Accuracy,
  // Glossy objects by the environment map they reflect (kEnvMapViewColours): their own, the
  // shared fallback, none; diffuse surfaces grey.
  EnvMaps,
};

// An object's material as the renderer shades it (the one most of its elements show).
struct ObjectMaterial {
  float rd = 1.0f, rs = 0.0f, phong = 1.0f;
  uint32_t texture = pack::kNoIndex;  // its diffuse texture, or kNoIndex
};

// The level of a cube map `face_size` texels a side filtered for a lobe of exponent `phong`
// (the level whose size envmap::face_size_for_lobe asks for).
float envmap_lod(float phong, uint32_t face_size);

class SceneGpu {
 public:
  struct Range {
    uint32_t texture;  // pack index, or kNoIndex
    uint32_t pair;     // draw-pair index (the ID map's), or kNoIndex when untextured
    uint32_t first, count;
  };

  ~SceneGpu();
  // elements 0 = the pack's default count; criterion -1 = the pack's. Every texture starts
  // with levels first..L resident: first = initial_first[t] when given, else drop_levels
  // (0: the gold standard, every level), in the best format that both the pack stores and
  // `format_mask` (bit c = pack format code c) and the context (texture_format_mask, gl_formats.h)
  // allow. FormatUnsupported, saying which texture, when a used texture has none.
  Error load(EngineCore& engine, PackReader& pack, uint32_t elements, int criterion, std::string* detail,
             uint32_t drop_levels = 0, const uint32_t* initial_first = nullptr, uint32_t format_mask = ~0u);
  // The formats this scene's textures may use: load's mask and the context's.
  uint32_t format_mask() const { return format_mask_; }
  void release();

  // Draws into the bound framebuffer (clears it). With culling, objects whose box is outside
  // the frustum are skipped (hierarchically); `skip_object` is never drawn (an environment
  // map's capture leaves out the object it is for). `specular`: glossy objects add rs·F_e(R)
  // from their environment map (their own, else the fallback; none set: diffuse only).
  SceneStats draw(const glm::mat4& view_projection, bool culling, bool edges,
                  DebugView debug = DebugView::None, uint32_t skip_object = pack::kNoIndex,
                  bool specular = true);
  // Texture t's width and height in texels and its last mip level (the ID pass's level).
  glm::vec3 texture_size(uint32_t t) const { return tex_size_[t]; }
  // The environment maps the draw reads: a shared fallback (0: none) and each object's own
  // (0: use the fallback), with the mip level filtered for its lobe.
  void set_fallback_envmap(GLuint cube, uint32_t face_size);
  void set_object_envmap(uint32_t object, GLuint cube, float lod);
  GLuint object_envmap(uint32_t object) const { return env_cube_[object]; }
  const ObjectMaterial& material(uint32_t object) const { return materials_[object]; }
  // Bounds of object o (for an environment map's centre).
  const Aabb& object_bounds(uint32_t o) const { return object_boxes_[o]; }
  // Calls f(object, range) for every range of every object in the frustum, with the
  // scene's vertex array bound (the ID map pass draws with its own program).
  template <class F>
  uint32_t for_each_range(const glm::mat4& view_projection, bool culling, F&& f) {
    const uint32_t count = visible_objects(view_projection, culling);
    glBindVertexArray(vao_);
    for (uint32_t k = 0; k < count; ++k)
      for (const Range& r : object_ranges_[visible_[k]]) f(visible_[k], r);
    return count;
  }

  TextureStreamer& streamer() { return streamer_; }
  // The (object, texture) draw ranges, indexed by the ID map's pair ids.
  const std::vector<DrawPair>& pairs() const { return pairs_; }
  // used[t]: some element shows texture t.
  const std::vector<uint8_t>& textures_used() const { return used_; }

  // Bounds of the scene's reflecting surfaces (pure emitters such as a far sun left out),
  // for framing and clip planes.
  const Aabb& bounds() const { return bounds_; }
  uint32_t elements_shown() const { return elements_shown_; }
  uint32_t elements_full() const { return elements_full_; }
  uint32_t object_count() const { return uint32_t(object_ranges_.size()); }
  uint64_t vertex_buffer_bytes() const { return vertex_buffer_bytes_; }

 private:
  uint32_t visible_objects(const glm::mat4& vp, bool culling);
  float fallback_lod(uint32_t object) const;
  EngineCore* engine_ = nullptr;
  GLuint program_ = 0, vao_ = 0, vbo_ = 0;
  TextureStreamer streamer_;
  std::vector<DrawPair> pairs_;
  std::vector<uint8_t> used_;
  const PackReader* pack_ = nullptr;
  uint32_t format_mask_ = ~0u;
  std::vector<glm::vec3> inv_mean_;
  std::vector<glm::vec3> tex_size_;                // width, height, last level
  std::vector<std::vector<Range>> object_ranges_;  // per object
  std::vector<Aabb> object_boxes_;
  std::vector<ObjectMaterial> materials_;
  std::vector<GLuint> env_cube_;
  std::vector<float> env_lod_;
  GLuint fallback_cube_ = 0;
  uint32_t fallback_size_ = 0;
  std::vector<BvhNode> bvh_nodes_;
  std::vector<uint32_t> bvh_order_, visible_;
  ObjectBvh bvh_;
  Aabb bounds_;
  uint64_t elements_taken_ = 0, vertex_buffer_bytes_ = 0;
  uint32_t elements_shown_ = 0, elements_full_ = 0;
  GLint u_mvp_ = -1, u_tex_ = -1, u_inv_mean_ = -1, u_textured_ = -1, u_edges_ = -1;
  GLint u_debug_ = -1, u_accuracy_ = -1, u_size_ = -1, u_resident_ = -1, u_block_ = -1, u_pair_ = -1;
  GLint u_env_ = -1, u_env_lod_ = -1, u_specular_ = -1, u_eye_ = -1, u_env_state_ = -1, u_env_colours_ = -1;
};

// A view that frames the scene from its open +z side (the Cornell box's own camera).
glm::mat4 framing_view_projection(const Aabb& bounds, float aspect);
// That view's pose for a vertical field of view `fovy` (radians), looking at the centre.
CameraPose framing_pose(const Aabb& bounds, float aspect, float fovy);
// The projection for a path pose: 60° vertical field of view, clip planes from the scene size.
glm::mat4 path_view_projection(const CameraPose& pose, const Aabb& bounds, float aspect);
// The TextureIDMap's prediction camera [ours, METHOD.md §4; docs/texture-manager.md]: where the
// viewer will be `frames_ahead` frames from now, extrapolated from its last two poses (the
// camera's velocity: the ID map's read-back, the decision and the streaming take about that
// many frames), seen with the vertical field of view widened so that tan(fov/2) is
// `fov_scale` times the viewer's (a guard band: what turns into view next is in the ID map).
// The wider angle makes every ID-map pixel cover fov_scale times more of the scene each way;
// the ID pass subtracts exactly log2(fov_scale) from the level it records
// (IdMapPass::init), so the guard band does not coarsen any wanted level. A jump of more than
// `max_step` of the scene's diagonal in one frame (a cut) is not extrapolated.
class PredictionCamera {
 public:
  struct Options {
    float frames_ahead = FrameLoopDefaults::kPredictFrames;
    float fov_scale = FrameLoopDefaults::kGuardBand;
    float max_step = 0.05f;
  };
  PredictionCamera() = default;
  explicit PredictionCamera(const Options& o) : options_(o) {}
  const Options& options() const { return options_; }
  // The predicted pose for this frame's `pose` (remembered for the next call).
  CameraPose predict(const CameraPose& pose, const Aabb& bounds);
  // predict(), projected with the widened field of view.
  glm::mat4 view_projection(const CameraPose& pose, const Aabb& bounds, float aspect);

 private:
  Options options_{};
  CameraPose last_{};
  bool have_last_ = false;
};
// The projection of the prediction camera at `pose` (no extrapolation): the path projection
// with tan(fov/2) scaled by fov_scale.
glm::mat4 prediction_view_projection(const CameraPose& pose, float fov_scale, const Aabb& bounds,
                                     float aspect);

}  // namespace triage::gpu
