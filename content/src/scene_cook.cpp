#include "triage/content/scene_cook.h"

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <filesystem>

#include "triage/content/image_import.h"
#include "triage/content/obj_import.h"
#include "triage/content/procedural.h"

namespace triage::content {

using glm::vec2;
using glm::vec3;

namespace {

vec3 mean_rgb(const ImageF& img) {
  float m[4];
  mean_rgba(img, m);
  return vec3(m[0], m[1], m[2]);
}

// Planar texture coordinates: the two world axes across the polygon's dominant normal,
// one repeat per `repeat` world units.
void planar_uv(radiosity::InputPolygon& p, float repeat) {
  const vec3 n = glm::abs(radiosity::polygon_normal(p));
  const int drop = n.x >= n.y && n.x >= n.z ? 0 : (n.y >= n.z ? 1 : 2);
  const int ua = drop == 0 ? 2 : 0, va = drop == 1 ? 2 : 1;
  for (uint32_t k = 0; k < p.vertex_count; ++k) p.uv[k] = vec2(p.p[k][ua], p.p[k][va]) / repeat;
}

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  return s;
}

Error from_obj(const ObjScene& obj, SceneSource& out) {
  out.scene.polygons = obj.polygons;
  out.objects = obj.objects;
  return Error::Ok;
}

}  // namespace

std::string find_file_case_insensitive(const std::string& dir_name, const std::string& name) {
  const std::filesystem::path dir(dir_name);
  const std::filesystem::path direct = dir / name;
  std::error_code ec;
  if (std::filesystem::is_regular_file(direct, ec)) return direct.string();
  const std::string want = lower(std::filesystem::path(name).filename().string());
  for (const auto& e : std::filesystem::directory_iterator(dir, ec))
    if (lower(e.path().filename().string()) == want) return e.path().string();
  return "";
}

Error load_obj_textures(const ObjScene& obj, const std::string& obj_path,
                        std::vector<SceneSource::Texture>& textures, std::vector<int32_t>& of_material,
                        std::string* detail) {
  const std::string dir = std::filesystem::path(obj_path).parent_path().string();
  of_material.assign(obj.materials.size(), -1);
  std::vector<std::string> files;  // one texture per file, however many materials share it
  const size_t first = textures.size();
  for (size_t m = 0; m < obj.materials.size(); ++m) {
    const std::string& name = obj.materials[m].diffuse_texture;
    if (name.empty()) continue;
    const std::string file = find_file_case_insensitive(dir, name);
    if (file.empty()) {
      if (detail)
        *detail = obj_path + ": material '" + obj.materials[m].name + "' names texture '" + name +
                  "', not found (looked up case-insensitively in " + dir + ")";
      return Error::FileNotFound;
    }
    const auto known = std::find(files.begin(), files.end(), file);
    if (known != files.end()) {
      of_material[m] = int32_t(first + size_t(known - files.begin()));
      continue;
    }
    files.push_back(file);
    SceneSource::Texture t;
    t.name = std::filesystem::path(file).stem().string().substr(0, 39);
    t.file = file;
    if (Error e = load_image(file, t.image, nullptr, detail); e != Error::Ok) {
      if (detail) *detail = file + ": " + *detail;
      return e;
    }
    of_material[m] = int32_t(textures.size());
    textures.push_back(std::move(t));
  }
  return Error::Ok;
}

Error build_cornell(const std::string& content_dir, SceneSource& out, std::string* detail) {
  const std::string path = content_dir + "/cornellbox/CornellBox-Original.obj";
  ObjScene obj;
  if (Error e = load_obj(path, obj, detail); e != Error::Ok) return e;
  out = SceneSource{};
  from_obj(obj, out);
  out.inputs = obj.files;
  out.bf_epsilon = kCornellEpsilon;
  out.textures.push_back(
      {"cornell_wallpaper", content::make_texture(content::TextureKind::Wallpaper, 512, 7), ""});
  out.textures.push_back({"cornell_carpet", content::make_texture(content::TextureKind::Carpet, 512, 7), ""});
  const vec3 wall_mean = mean_rgb(out.textures[0].image), carpet_mean = mean_rgb(out.textures[1].image);
  for (size_t i = 0; i < out.scene.polygons.size(); ++i) {
    radiosity::InputPolygon& p = out.scene.polygons[i];
    const ObjMaterial& m = obj.materials[obj.polygon_material[i]];
    if (m.diffuse == vec3(0.0f) && m.specular != vec3(0.0f)) p.reflectance = m.specular;
    if (m.name == "backWall") {
      p.texture = 0;
      p.reflectance = wall_mean * m.diffuse / std::max(m.diffuse.g, 1e-6f);  // texture × material tint
      planar_uv(p, 1.0f);
    } else if (m.name == "floor") {
      p.texture = 1;
      p.reflectance = carpet_mean * m.diffuse / std::max(m.diffuse.g, 1e-6f);
      planar_uv(p, 1.0f);
    }
  }
  return Error::Ok;
}

Error build_obj(const std::string& path, SceneSource& out, std::string* detail) {
  ObjScene obj;
  if (Error e = load_obj(path, obj, detail); e != Error::Ok) return e;
  out = SceneSource{};
  from_obj(obj, out);
  out.inputs = obj.files;
  std::vector<int32_t> tex_of_material;
  if (Error e = load_obj_textures(obj, path, out.textures, tex_of_material, detail); e != Error::Ok) return e;
  for (size_t i = 0; i < out.scene.polygons.size(); ++i) {
    const int32_t t = tex_of_material[obj.polygon_material[i]];
    if (t < 0) continue;
    radiosity::InputPolygon& p = out.scene.polygons[i];
    p.texture = uint32_t(t);
    p.reflectance *= mean_rgb(out.textures[size_t(t)].image);
    if (!obj.has_uv[i]) planar_uv(p, 1.0f);
  }
  return Error::Ok;
}

void set_default_criterion(CookedRadiosity& r, SimplifyCriterion criterion, uint32_t target) {
  r.criterion = criterion;
  const size_t k = collapses_for(r, target);
  r.default_elements = uint32_t(r.leaf_count - 3 * k);
  const uint32_t crit = criterion == SimplifyCriterion::Perceptual ? 1 : 0;
  r.default_mesh = simplify::vertex_radiosity(r.elements, r.polygons,
                                              simplify::displayed_elements(r.elements, r.order[crit], k));
}

size_t collapses_for(const CookedRadiosity& r, uint32_t target) {
  if (r.criterion == SimplifyCriterion::Threshold)
    return simplify::collapses_for_threshold(r.keys[0], r.threshold);
  // No fewer elements than the polygons' roots: every internal element can collapse once.
  return std::min(simplify::collapses_for(r.leaf_count, target), r.order[0].size());
}

Error cook_radiosity(const SceneSource& src, const std::vector<std::vector<GreyImage>>& elevation,
                     const RadiosityCook& params, CookedRadiosity& out, std::string* detail) {
  if (src.scene.polygons.empty()) {
    if (detail) *detail = "the scene has no polygons";
    return Error::InvalidArgument;
  }
  const auto t0 = std::chrono::steady_clock::now();
  radiosity::Solution sol = radiosity::solve(src.scene, params.solver);
  const auto t1 = std::chrono::steady_clock::now();
  if (!sol.error.empty()) {
    if (detail) *detail = sol.error;
    return Error::RayTracerFailed;
  }
  return finish_radiosity(src, elevation, params, std::move(sol),
                          std::chrono::duration<double>(t1 - t0).count(), out, detail);
}

Error finish_radiosity(const SceneSource& src, const std::vector<std::vector<GreyImage>>& elevation,
                       const RadiosityCook& params, radiosity::Solution&& sol, double solve_seconds,
                       CookedRadiosity& out, std::string* detail) {
  if (sol.root_count != src.scene.polygons.size() || sol.elements.size() < sol.root_count) {
    if (detail)
      *detail = "the solution is not of this scene (" + std::to_string(sol.root_count) + " roots, " +
                std::to_string(src.scene.polygons.size()) + " polygons)";
    return Error::InvalidArgument;
  }
  for (const radiosity::Element& e : sol.elements)
    if (e.polygon >= src.scene.polygons.size()) {
      if (detail)
        *detail = "the solution names polygon " + std::to_string(e.polygon) + " of " +
                  std::to_string(src.scene.polygons.size());
      return Error::InvalidArgument;
    }
  const auto t1 = std::chrono::steady_clock::now();
  out = CookedRadiosity{};
  out.polygons = src.scene.polygons;
  if (!src.shading.empty() && src.shading.size() != out.polygons.size()) {
    if (detail)
      *detail = "shading given for " + std::to_string(src.shading.size()) + " of " +
                std::to_string(out.polygons.size()) + " polygons";
    return Error::InvalidArgument;
  }
  out.shading = src.shading;
  if (out.shading.empty()) {  // diffuse, flat
    out.shading.resize(out.polygons.size());
    for (size_t i = 0; i < out.polygons.size(); ++i)
      for (glm::vec3& n : out.shading[i].normal) n = radiosity::polygon_normal(out.polygons[i]);
  }
  out.objects = src.objects;
  out.elements = std::move(sol.elements);
  out.leaf_count = sol.leaf_count;
  out.stats = std::move(sol);

  // Exposure: the 99th (or params.exposure_percentile) percentile of the lit (non-emitting)
  // leaves' luminance shows at 0.9.
  std::vector<float> lum;
  for (const radiosity::Element& e : out.elements)
    if (e.leaf() && radiosity::luma(out.polygons[e.polygon].emission) == 0.0f)
      lum.push_back(radiosity::luma(e.radiosity));
  if (!lum.empty()) {
    const size_t k =
        std::min(lum.size() - 1, size_t(double(params.exposure_percentile) * double(lum.size())));
    std::nth_element(lum.begin(), lum.begin() + long(k), lum.end());
    out.exposure = lum[k] > 0 ? 0.9f / lum[k] : 1.0f;
  }

  // Per texture, per level: the elevation map's box means.
  std::vector<std::vector<PeriodicBoxMean>> boxes(elevation.size());
  for (size_t t = 0; t < elevation.size(); ++t)
    for (const GreyImage& g : elevation[t]) boxes[t].emplace_back(g);
  simplify::PerceptualInputs in;
  in.exposure = out.exposure;
  in.area_weighted = params.area_weighted;
  in.leaf_error = params.leaf_error;
  in.pooling_beta = params.pooling_beta;
  const std::vector<radiosity::InputPolygon>& polys = out.polygons;
  const CriterionMasking masking = params.masking;
  in.elevation = [&](uint32_t polygon, const radiosity::Element& node) -> float {
    const radiosity::InputPolygon& p = polys[polygon];
    if (masking == CriterionMasking::None || p.texture == radiosity::kNone || p.texture >= boxes.size() ||
        boxes[p.texture].empty())
      return 1.0f;
    // The node's texture-space box: its corners' UVs, interpolated like its positions.
    vec2 lo, hi;
    radiosity::element_uv_bounds(p, node, &lo, &hi);
    const std::vector<PeriodicBoxMean>& levels = boxes[p.texture];
    size_t j = 0;
    if (masking == CriterionMasking::Band) {
      const GreyImage& g0 = elevation[p.texture][0];
      const float s = std::max((hi.x - lo.x) * float(g0.width), (hi.y - lo.y) * float(g0.height));
      const float band = std::floor(std::log2(std::max(s, 1.0f) / (2.0f * std::sqrt(2.0f))));
      j = size_t(std::clamp(band, 0.0f, float(levels.size() - 1)));
    }
    return levels[j].mean(lo.x, lo.y, hi.x, hi.y);
  };
  out.order[0] =
      simplify::collapse_order(out.elements, simplify::photometric_criterion(out.elements), &out.keys[0]);
  out.order[1] =
      simplify::collapse_order(out.elements, simplify::perceptual_criterion(out.elements, in), &out.keys[1]);
  out.threshold = params.threshold;
  set_default_criterion(out, params.criterion, params.elements ? params.elements : uint32_t(out.leaf_count));
  const auto t2 = std::chrono::steady_clock::now();
  out.solve_seconds = solve_seconds;
  out.simplify_seconds = std::chrono::duration<double>(t2 - t1).count();
  return Error::Ok;
}

}  // namespace triage::content
