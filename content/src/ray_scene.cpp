#include "ray_scene.h"

#include <embree3/rtcore.h>

#include <cmath>
#include <limits>

#include <glm/geometric.hpp>

namespace triage::content::radiosity {
namespace {

// A query's context: Embree's, then the polygons its filter rejects.
struct SkipContext {
  RTCIntersectContext base;
  const uint32_t* polygon;
  uint32_t skip_a, skip_b;
};

// Both for intersection and occlusion: a hit on a skipped polygon is not a hit.
void skip_filter(const RTCFilterFunctionNArguments* args) {
  const auto* c = reinterpret_cast<const SkipContext*>(args->context);
  for (unsigned i = 0; i < args->N; ++i) {
    if (args->valid[i] != -1) continue;
    const uint32_t p = c->polygon[RTCHitN_primID(args->hit, args->N, i)];
    if (p == c->skip_a || p == c->skip_b) args->valid[i] = 0;
  }
}

void on_error(void* user, RTCError code, const char* what) {
  auto* error = static_cast<std::string*>(user);
  if (error->empty())
    *error = "Embree error " + std::to_string(int(code)) + (what ? std::string(": ") + what : std::string());
}

RTCScene scene_of(void* s) { return static_cast<RTCScene>(s); }

}  // namespace

RayScene::RayScene(const Scene& scene) {
  size_t tris = 0;
  for (const InputPolygon& p : scene.polygons)
    if (p.occludes) tris += p.vertex_count == 4 ? 2 : 1;
  // One thread: the build runs on the caller's thread (tens of milliseconds for the atrium's
  // 25 708 triangles), so the cook's threads stay the ones its job count says, and no
  // thread pool of TBB's outlives the solve.
  RTCDevice device = rtcNewDevice("threads=1,verbose=0");
  if (!device) {
    error_ = "Embree could not start (rtcNewDevice: error " +
             std::to_string(int(rtcGetDeviceError(nullptr))) + ")";
    return;
  }
  device_ = device;
  rtcSetDeviceErrorFunction(device, on_error, &error_);
  if (tris == 0) return;  // nothing occludes: every query misses

  RTCGeometry g = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE);
  const size_t verts = tris * 3;
  auto* v = static_cast<float*>(
      rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), verts));
  auto* idx = static_cast<unsigned*>(
      rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(unsigned), tris));
  if (!v || !idx) {
    rtcReleaseGeometry(g);
    if (error_.empty()) error_ = "Embree could not allocate the geometry";
    return;
  }
  polygon_.reserve(tris);
  normal_.reserve(tris);
  size_t t = 0;
  auto add = [&](uint32_t polygon, const glm::vec3& a, const glm::vec3& b, const glm::vec3& c) {
    const glm::vec3 corner[3] = {a, b, c};
    for (int k = 0; k < 3; ++k) {
      v[(3 * t + k) * 3 + 0] = corner[k].x;
      v[(3 * t + k) * 3 + 1] = corner[k].y;
      v[(3 * t + k) * 3 + 2] = corner[k].z;
      idx[3 * t + k] = unsigned(3 * t + k);
    }
    polygon_.push_back(polygon);
    normal_.push_back(glm::cross(b - a, c - a));
    ++t;
  };
  for (uint32_t i = 0; i < scene.polygons.size(); ++i) {
    const InputPolygon& p = scene.polygons[i];
    if (!p.occludes) continue;
    add(i, p.p[0], p.p[1], p.p[2]);
    if (p.vertex_count == 4) add(i, p.p[0], p.p[2], p.p[3]);
  }
  rtcSetGeometryIntersectFilterFunction(g, skip_filter);
  rtcSetGeometryOccludedFilterFunction(g, skip_filter);
  rtcCommitGeometry(g);
  RTCScene s = rtcNewScene(device);
  // Robust: rays through a shared edge or vertex hit one of its triangles (no leaks between
  // the two halves of a quad or between adjacent polygons).
  rtcSetSceneFlags(s, RTC_SCENE_FLAG_ROBUST);
  rtcSetSceneBuildQuality(s, RTC_BUILD_QUALITY_HIGH);
  rtcAttachGeometry(s, g);
  rtcReleaseGeometry(g);
  rtcCommitScene(s);
  if (!error_.empty()) {
    rtcReleaseScene(s);
    return;
  }
  scene_ = s;
  // Queries run on many threads at once: none may write error_ (a query cannot fail on a
  // committed scene with finite rays).
  rtcSetDeviceErrorFunction(device, nullptr, nullptr);
}

RayScene::~RayScene() {
  if (scene_) rtcReleaseScene(scene_of(scene_));
  if (device_) rtcReleaseDevice(static_cast<RTCDevice>(device_));
}

namespace {
// A query's ray from o along d over [t_near, t_far], all masks.
RTCRay make_ray(const glm::vec3& o, const glm::vec3& d, float t_near, float t_far) {
  RTCRay r{};
  r.org_x = o.x;
  r.org_y = o.y;
  r.org_z = o.z;
  r.dir_x = d.x;
  r.dir_y = d.y;
  r.dir_z = d.z;
  r.tnear = t_near;
  r.tfar = t_far;
  r.mask = ~0u;
  return r;
}
SkipContext skip_context(const uint32_t* polygon, uint32_t skip_a, uint32_t skip_b) {
  SkipContext ctx;
  rtcInitIntersectContext(&ctx.base);
  ctx.polygon = polygon;
  ctx.skip_a = skip_a;
  ctx.skip_b = skip_b;
  return ctx;
}
}  // namespace

bool RayScene::occluded(const glm::vec3& from, const glm::vec3& to, uint32_t skip_a, uint32_t skip_b) const {
  if (!scene_) return false;
  SkipContext ctx = skip_context(polygon_.data(), skip_a, skip_b);
  RTCRay r = make_ray(from, to - from, 1e-4f, 1.0f - 1e-4f);
  rtcOccluded1(scene_of(scene_), &ctx.base, &r);
  return r.tfar == -std::numeric_limits<float>::infinity();
}

uint32_t RayScene::nearest(const glm::vec3& o, const glm::vec3& d, float t_min, float t_max, uint32_t skip,
                           bool* front) const {
  if (!scene_) return kNone;
  SkipContext ctx = skip_context(polygon_.data(), skip, skip);
  RTCRayHit rh{};
  rh.ray = make_ray(o, d, t_min, t_max);
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
  rtcIntersect1(scene_of(scene_), &ctx.base, &rh);
  if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return kNone;
  *front = glm::dot(normal_[rh.hit.primID], d) < 0.0f;
  return polygon_[rh.hit.primID];
}

}  // namespace triage::content::radiosity
