#include "triage/content/scene_json.h"

#include <cmath>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <set>

#include "triage/content/image_import.h"
#include "triage/content/obj_import.h"
#include "triage/content/procedural.h"
#include "triage/engine_desc.h"
#include "triage/platform/file.h"
#include "triage/platform/threads.h"

namespace triage::content {

using glm::vec2;
using glm::vec3;
using nlohmann::json;

namespace {

// Carries the file name for messages; the first error wins.
struct Ctx {
  std::string file;
  std::vector<std::string>* warnings = nullptr;
  std::string error;
  bool fail(const std::string& field, const std::string& what) {
    if (error.empty()) error = file + ": " + field + ": " + what;
    return false;
  }
  void warn(const std::string& field, const std::string& what) {
    if (warnings) warnings->push_back(file + ": " + field + ": " + what);
  }
};

void check_fields(const json& j, std::initializer_list<const char*> known, const std::string& where, Ctx& c) {
  for (auto it = j.begin(); it != j.end(); ++it) {
    bool ok = false;
    for (const char* k : known) ok = ok || it.key() == k;
    if (!ok) c.warn(where + "." + it.key(), "unknown field, ignored");
  }
}

bool number(const json& j, const std::string& field, float& out, Ctx& c) {
  if (!j.is_number()) return c.fail(field, "must be a number");
  const double v = j.get<double>();
  if (!std::isfinite(v)) return c.fail(field, "must be finite");
  out = float(v);
  return true;
}

template <int N>
bool vec(const json& j, const std::string& field, glm::vec<N, float>& out, Ctx& c) {
  if (!j.is_array() || j.size() != size_t(N))
    return c.fail(field, "must be an array of " + std::to_string(N) + " numbers");
  for (int i = 0; i < N; ++i)
    if (!number(j[size_t(i)], field + "[" + std::to_string(i) + "]", out[i], c)) return false;
  return true;
}

bool optional_number(const json& obj, const char* key, const std::string& where, float& out, float lo,
                     float hi, Ctx& c) {
  if (!obj.contains(key)) return true;
  const std::string field = where + "." + key;
  if (!number(obj[key], field, out, c)) return false;
  if (out < lo || out > hi)
    return c.fail(field, "must be in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
  return true;
}

bool unsigned_int(const json& j, const std::string& field, uint64_t lo, uint64_t hi, uint64_t& out, Ctx& c) {
  if (!j.is_number_integer()) return c.fail(field, "must be an integer");
  if (!j.is_number_unsigned() && j.get<int64_t>() < 0) return c.fail(field, "must not be negative");
  out = j.get<uint64_t>();
  if (out < lo || out > hi)
    return c.fail(field, "must be in " + std::to_string(lo) + ".." + std::to_string(hi));
  return true;
}

struct Builder {
  SceneDoc& doc;
  Ctx& c;
  void add(const vec3* p, const vec2* uv, const vec3* n, uint32_t count, uint32_t object, uint32_t material) {
    radiosity::InputPolygon poly;
    poly.vertex_count = count;
    for (uint32_t k = 0; k < count; ++k) {
      poly.p[k] = p[k];
      poly.uv[k] = uv[k];
    }
    poly.object = object;
    const SceneMaterial& m = doc.materials[material];
    poly.texture = m.texture < 0 ? radiosity::kNone : uint32_t(m.texture);
    poly.emission = m.emission;
    if (radiosity::polygon_area(poly) <= 1e-12f) return;  // degenerate: carries no light
    const vec3 geo = radiosity::polygon_normal(poly);
    doc.source.scene.polygons.push_back(poly);
    doc.polygon_material.push_back(material);
    for (uint32_t k = 0; k < 4; ++k)
      doc.vertex_normals.push_back(n && k < count ? glm::normalize(n[k]) : geo);
  }
  // A quad: kept as one polygon when planar and convex, else two triangles.
  void quad(const vec3* p, const vec2* uv, const vec3* n, uint32_t object, uint32_t material) {
    const vec3 nn = glm::cross(p[1] - p[0], p[2] - p[0]);
    const float len = glm::length(nn);
    const bool planar =
        len > 0 && std::fabs(glm::dot(p[3] - p[0], nn / len)) < 1e-4f * glm::length(p[2] - p[0]);
    if (planar) {
      add(p, uv, n, 4, object, material);
      return;
    }
    const vec3 a[3] = {p[0], p[1], p[2]}, b[3] = {p[0], p[2], p[3]};
    const vec2 ua[3] = {uv[0], uv[1], uv[2]}, ub[3] = {uv[0], uv[2], uv[3]};
    vec3 na[3], nb[3];
    if (n) {
      na[0] = n[0], na[1] = n[1], na[2] = n[2];
      nb[0] = n[0], nb[1] = n[2], nb[2] = n[3];
    }
    add(a, ua, n ? na : nullptr, 3, object, material);
    add(b, ub, n ? nb : nullptr, 3, object, material);
  }
};

bool parse_polygons(const json& j, const std::string& where, uint32_t object, uint32_t material, Builder& b) {
  Ctx& c = b.c;
  if (!j.is_array() || j.empty()) return c.fail(where, "must be a non-empty array of polygons");
  for (size_t i = 0; i < j.size(); ++i) {
    const std::string at = where + "[" + std::to_string(i) + "]";
    const json& pj = j[i];
    if (!pj.is_object()) return c.fail(at, "must be an object with \"p\" (and optional \"uv\", \"n\")");
    check_fields(pj, {"p", "uv", "n"}, at, c);
    if (!pj.contains("p")) return c.fail(at + ".p", "missing (3 or 4 corners)");
    const json& pp = pj["p"];
    if (!pp.is_array() || (pp.size() != 3 && pp.size() != 4))
      return c.fail(at + ".p", "must list 3 or 4 corners, got " +
                                   (pp.is_array() ? std::to_string(pp.size()) : "no array"));
    const uint32_t n = uint32_t(pp.size());
    vec3 p[4];
    vec2 uv[4] = {};
    vec3 nn[4];
    for (uint32_t k = 0; k < n; ++k)
      if (!vec<3>(pp[k], at + ".p[" + std::to_string(k) + "]", p[k], c)) return false;
    if (pj.contains("uv")) {
      if (!pj["uv"].is_array() || pj["uv"].size() != n)
        return c.fail(at + ".uv", "must have one [u, v] per corner");
      for (uint32_t k = 0; k < n; ++k)
        if (!vec<2>(pj["uv"][k], at + ".uv[" + std::to_string(k) + "]", uv[k], c)) return false;
    }
    const bool has_n = pj.contains("n");
    if (has_n) {
      if (!pj["n"].is_array() || pj["n"].size() != n)
        return c.fail(at + ".n", "must have one normal per corner");
      for (uint32_t k = 0; k < n; ++k) {
        if (!vec<3>(pj["n"][k], at + ".n[" + std::to_string(k) + "]", nn[k], c)) return false;
        if (glm::length(nn[k]) < 1e-6f)
          return c.fail(at + ".n[" + std::to_string(k) + "]", "must not be zero");
      }
    }
    if (n == 4) {
      b.quad(p, uv, has_n ? nn : nullptr, object, material);
    } else {
      b.add(p, uv, has_n ? nn : nullptr, 3, object, material);
    }
  }
  return true;
}

bool parse_box(const json& j, const std::string& where, uint32_t object, uint32_t material, Builder& b) {
  Ctx& c = b.c;
  if (!j.is_object()) return c.fail(where, "must be an object with \"min\" and \"max\"");
  check_fields(j, {"min", "max", "inward", "uv_scale"}, where, c);
  vec3 lo, hi;
  if (!j.contains("min") || !j.contains("max")) return c.fail(where, "needs \"min\" and \"max\"");
  if (!vec<3>(j["min"], where + ".min", lo, c) || !vec<3>(j["max"], where + ".max", hi, c)) return false;
  if (!(hi.x > lo.x && hi.y > lo.y && hi.z > lo.z)) return c.fail(where, "max must exceed min on every axis");
  float scale = 1.0f;
  if (!optional_number(j, "uv_scale", where, scale, 1e-6f, 1e6f, c)) return false;
  bool inward = false;
  if (j.contains("inward")) {
    if (!j["inward"].is_boolean()) return c.fail(where + ".inward", "must be true or false");
    inward = j["inward"].get<bool>();
  }
  // Six faces, counter-clockwise seen from outside (reversed when the box is a room).
  const vec3 v[8] = {{lo.x, lo.y, lo.z}, {hi.x, lo.y, lo.z}, {hi.x, hi.y, lo.z}, {lo.x, hi.y, lo.z},
                     {lo.x, lo.y, hi.z}, {hi.x, lo.y, hi.z}, {hi.x, hi.y, hi.z}, {lo.x, hi.y, hi.z}};
  const int faces[6][4] = {{4, 5, 6, 7}, {1, 0, 3, 2}, {5, 1, 2, 6},
                           {0, 4, 7, 3}, {7, 6, 2, 3}, {0, 1, 5, 4}};
  for (const auto& f : faces) {
    vec3 p[4];
    vec2 uv[4];
    for (int k = 0; k < 4; ++k) p[k] = v[f[inward ? 3 - k : k]];
    const vec3 n = glm::abs(glm::cross(p[1] - p[0], p[3] - p[0]));
    const int drop = n.x >= n.y && n.x >= n.z ? 0 : (n.y >= n.z ? 1 : 2);
    for (int k = 0; k < 4; ++k) uv[k] = vec2(p[k][drop == 0 ? 2 : 0], p[k][drop == 1 ? 2 : 1]) * scale;
    b.add(p, uv, nullptr, 4, object, material);
  }
  return true;
}

bool parse_revolution(const json& j, const std::string& where, uint32_t object, uint32_t material,
                      Builder& b) {
  Ctx& c = b.c;
  if (!j.is_object()) return c.fail(where, "must be an object with \"profile\" and \"segments\"");
  check_fields(j, {"profile", "segments", "base"}, where, c);
  if (!j.contains("profile") || !j["profile"].is_array() || j["profile"].size() < 2)
    return c.fail(where + ".profile", "must list at least 2 [radius, height] points");
  uint64_t segments = 0;
  if (!j.contains("segments")) return c.fail(where + ".segments", "missing");
  if (!unsigned_int(j["segments"], where + ".segments", 3, 1024, segments, c)) return false;
  vec3 base(0.0f);
  if (j.contains("base") && !vec<3>(j["base"], where + ".base", base, c)) return false;
  std::vector<vec2> prof(j["profile"].size());
  for (size_t i = 0; i < prof.size(); ++i) {
    if (!vec<2>(j["profile"][i], where + ".profile[" + std::to_string(i) + "]", prof[i], c)) return false;
    if (prof[i].x < 0)
      return c.fail(where + ".profile[" + std::to_string(i) + "]", "radius must not be negative");
  }
  // Smooth normals from the profile's tangent (interpolated across each ring).
  std::vector<vec2> pn(prof.size());
  for (size_t i = 0; i < prof.size(); ++i) {
    const vec2 d = prof[std::min(i + 1, prof.size() - 1)] - prof[i == 0 ? 0 : i - 1];
    pn[i] = glm::length(d) > 0 ? glm::normalize(vec2(d.y, -d.x)) : vec2(1, 0);
  }
  const float kTwoPi = 6.28318530718f;
  for (uint64_t s = 0; s < segments; ++s) {
    const float a0 = kTwoPi * float(s) / float(segments), a1 = kTwoPi * float(s + 1) / float(segments);
    for (size_t i = 0; i + 1 < prof.size(); ++i) {
      auto at = [&](size_t k, float a) {
        return base + vec3(prof[k].x * std::cos(a), prof[k].y, -prof[k].x * std::sin(a));
      };
      auto nat = [&](size_t k, float a) {
        return vec3(pn[k].x * std::cos(a), pn[k].y, -pn[k].x * std::sin(a));
      };
      const vec3 p[4] = {at(i, a0), at(i, a1), at(i + 1, a1), at(i + 1, a0)};
      const vec3 n[4] = {nat(i, a0), nat(i, a1), nat(i + 1, a1), nat(i + 1, a0)};
      const vec2 uv[4] = {{float(s) / float(segments), prof[i].y},
                          {float(s + 1) / float(segments), prof[i].y},
                          {float(s + 1) / float(segments), prof[i + 1].y},
                          {float(s) / float(segments), prof[i + 1].y}};
      if (prof[i + 1].x == 0) {  // apex: a triangle
        b.add(p, uv, n, 3, object, material);
      } else if (prof[i].x == 0) {
        const vec3 q[3] = {p[0], p[2], p[3]};
        const vec3 qn[3] = {n[0], n[2], n[3]};
        const vec2 qu[3] = {uv[0], uv[2], uv[3]};
        b.add(q, qu, qn, 3, object, material);
      } else {
        b.quad(p, uv, n, object, material);
      }
    }
  }
  return true;
}

bool parse_mesh(const json& j, const std::string& where, uint32_t object, uint32_t material, Builder& b) {
  Ctx& c = b.c;
  if (!j.is_object()) return c.fail(where, "must be an object with \"positions\" and \"triangles\"");
  check_fields(j, {"positions", "normals", "uvs", "triangles"}, where, c);
  if (!j.contains("positions") || !j["positions"].is_array() || j["positions"].size() < 3)
    return c.fail(where + ".positions", "must list at least 3 [x, y, z] points");
  const size_t nv = j["positions"].size();
  std::vector<vec3> pos(nv), nor;
  std::vector<vec2> uvs(nv, vec2(0.0f));
  for (size_t i = 0; i < nv; ++i)
    if (!vec<3>(j["positions"][i], where + ".positions[" + std::to_string(i) + "]", pos[i], c)) return false;
  if (j.contains("normals")) {
    if (!j["normals"].is_array() || j["normals"].size() != nv)
      return c.fail(where + ".normals", "must have one normal per position");
    nor.resize(nv);
    for (size_t i = 0; i < nv; ++i)
      if (!vec<3>(j["normals"][i], where + ".normals[" + std::to_string(i) + "]", nor[i], c)) return false;
  }
  if (j.contains("uvs")) {
    if (!j["uvs"].is_array() || j["uvs"].size() != nv)
      return c.fail(where + ".uvs", "must have one [u, v] per position");
    for (size_t i = 0; i < nv; ++i)
      if (!vec<2>(j["uvs"][i], where + ".uvs[" + std::to_string(i) + "]", uvs[i], c)) return false;
  }
  if (!j.contains("triangles") || !j["triangles"].is_array() || j["triangles"].empty())
    return c.fail(where + ".triangles", "must list [i, j, k] index triples");
  for (size_t t = 0; t < j["triangles"].size(); ++t) {
    const std::string at = where + ".triangles[" + std::to_string(t) + "]";
    const json& tj = j["triangles"][t];
    if (!tj.is_array() || tj.size() != 3) return c.fail(at, "must be [i, j, k]");
    vec3 p[3], n[3];
    vec2 uv[3];
    for (int k = 0; k < 3; ++k) {
      uint64_t idx = 0;
      if (!unsigned_int(tj[size_t(k)], at + "[" + std::to_string(k) + "]", 0, nv - 1, idx, c)) return false;
      p[k] = pos[idx];
      uv[k] = uvs[idx];
      if (!nor.empty()) n[k] = nor[idx];
    }
    b.add(p, uv, nor.empty() ? nullptr : n, 3, object, material);
  }
  return true;
}

// "import": {"obj": FILE, "prefix": P}: the OBJ's groups become objects named "P.GROUP" (P
// defaults to the file's stem), its MTL materials materials (Kd the colour, map_Kd the
// texture, looked up case-insensitively beside the OBJ and loaded once per file, Ke the
// emission; rd 1, rs 0), its faces polygons with their texture coordinates. Bump and normal
// maps are ignored, with a warning.
template <class Resolve>
Error import_obj(const json& j, const Resolve& resolve, std::map<std::string, int>& texture_index,
                 std::set<std::string>& object_names, Builder& b) {
  Ctx& c = b.c;
  SceneDoc& out = b.doc;
  if (!j.is_object() || !j.contains("obj") || !j["obj"].is_string()) {
    c.fail("import", "must be an object with \"obj\": FILE");
    return Error::SceneInvalid;
  }
  check_fields(j, {"obj", "prefix"}, "import", c);
  const std::string path = resolve(j["obj"].get<std::string>());
  std::string prefix = std::filesystem::path(path).stem().string();
  if (j.contains("prefix")) {
    if (!j["prefix"].is_string() || j["prefix"].get<std::string>().size() > 24) {
      c.fail("import.prefix", "must be a string of at most 24 bytes");
      return Error::SceneInvalid;
    }
    prefix = j["prefix"].get<std::string>();
  }
  ObjScene obj;
  std::string why;
  if (Error e = load_obj(path, obj, &why); e != Error::Ok) {
    c.fail("import.obj", std::string(error_message(e)) + " (" + why + ")");
    return e;
  }
  out.source.inputs.insert(out.source.inputs.end(), obj.files.begin(), obj.files.end());
  const size_t first_texture = out.source.textures.size();
  std::vector<int32_t> texture_of;
  if (Error e = load_obj_textures(obj, path, out.source.textures, texture_of, &why); e != Error::Ok) {
    c.fail("import.obj", std::string(error_message(e)) + " (" + why + ")");
    return e;
  }
  for (size_t t = first_texture; t < out.source.textures.size(); ++t) {
    const std::string& name = out.source.textures[t].name;
    if (!texture_index.emplace(name, int(t)).second) {
      c.fail("import.obj", "texture '" + name + "' clashes with a scene texture");
      return Error::SceneInvalid;
    }
  }
  std::vector<uint32_t> material_of(obj.materials.size());
  size_t bumps = 0;
  for (size_t m = 0; m < obj.materials.size(); ++m) {
    const ObjMaterial& om = obj.materials[m];
    SceneMaterial mat;
    mat.name = prefix + "." + om.name;
    mat.color = glm::clamp(om.diffuse, vec3(0.0f), vec3(1.0f));
    mat.emission = glm::max(om.emission, vec3(0.0f));
    mat.texture = texture_of[m];
    bumps += om.has_bump ? 1 : 0;
    material_of[m] = uint32_t(out.materials.size());
    out.materials.push_back(mat);
  }
  if (bumps)
    c.warn("import.obj", std::to_string(bumps) +
                             " materials name bump or normal maps: ignored (surfaces are shaded by the "
                             "radiosity solution and the colour map)");
  if (!obj.warnings.empty()) c.warn("import.obj", obj.warnings);
  const uint32_t first_object = uint32_t(out.source.objects.size());
  for (const std::string& name : obj.objects) {
    const std::string full = (prefix + "." + name).substr(0, 39);
    if (!object_names.insert(full).second) {
      c.fail("import", "object '" + full + "' is already used by another object");
      return Error::SceneInvalid;
    }
    out.source.objects.push_back(full);
  }
  for (size_t i = 0; i < obj.polygons.size(); ++i) {
    const radiosity::InputPolygon& p = obj.polygons[i];
    b.add(p.p, p.uv, nullptr, p.vertex_count, first_object + p.object, material_of[obj.polygon_material[i]]);
  }
  return Error::Ok;
}

// An emitter that casts no shadow: the sky over the scene's top, the sun far along its
// direction.
void add_light(Builder& b, const std::string& name, const vec3* p, const vec3& emission,
               std::set<std::string>& object_names) {
  SceneDoc& out = b.doc;
  SceneMaterial mat;
  mat.name = name;
  mat.color = vec3(0.0f);
  mat.rd = 0.0f;
  mat.emission = emission;
  out.materials.push_back(mat);
  object_names.insert(name);
  out.source.objects.push_back(name);
  const vec2 uv[4] = {};
  b.add(p, uv, nullptr, 4, uint32_t(out.source.objects.size() - 1), uint32_t(out.materials.size() - 1));
  out.source.scene.polygons.back().occludes = false;
}

// "sky": {"radiance": RGB}: a uniform sky, as a Lambertian emitter of radiosity π·L
// stretched over the top of the scene's bounding box, facing down (whatever light enters
// through an opening in the roof then has radiance L). "sun": {"direction", "irradiance",
// "angular_diameter" (degrees, 0.53), "distance" (metres, 50 × the scene's diagonal)}: a
// square emitter of the sun's solid angle, far along `direction`, bright enough that a
// surface facing it receives `irradiance`.
bool add_sky_and_sun(const json& root, std::set<std::string>& object_names, Builder& b) {
  Ctx& c = b.c;
  SceneDoc& out = b.doc;
  if (!root.contains("sky") && !root.contains("sun")) return true;
  if (out.source.scene.polygons.empty()) return c.fail("sky", "needs a scene to cover");
  vec3 lo(1e30f), hi(-1e30f);
  for (const radiosity::InputPolygon& p : out.source.scene.polygons)
    for (uint32_t k = 0; k < p.vertex_count; ++k) {
      lo = glm::min(lo, p.p[k]);
      hi = glm::max(hi, p.p[k]);
    }
  const float diagonal = std::max(glm::length(hi - lo), 1e-3f);
  for (const char* name : {"sky", "sun"})
    if (root.contains(name) && object_names.count(name))
      return c.fail(name, std::string("the object name '") + name + "' is already used");
  if (root.contains("sky")) {
    const json& j = root["sky"];
    if (!j.is_object() || !j.contains("radiance"))
      return c.fail("sky", "must be an object with \"radiance\": [r, g, b]");
    check_fields(j, {"radiance"}, "sky", c);
    vec3 radiance;
    if (!vec<3>(j["radiance"], "sky.radiance", radiance, c)) return false;
    if (glm::any(glm::lessThan(radiance, vec3(0.0f)))) return c.fail("sky.radiance", "must not be negative");
    const float m = 1e-3f * diagonal, y = hi.y + m;
    const vec3 p[4] = {vec3(lo.x - m, y, lo.z - m), vec3(hi.x + m, y, lo.z - m), vec3(hi.x + m, y, hi.z + m),
                       vec3(lo.x - m, y, hi.z + m)};  // counter-clockwise seen from below
    add_light(b, "sky", p, 3.14159265f * radiance, object_names);
  }
  if (root.contains("sun")) {
    const json& j = root["sun"];
    if (!j.is_object() || !j.contains("direction") || !j.contains("irradiance"))
      return c.fail("sun", "must be an object with \"direction\" and \"irradiance\"");
    check_fields(j, {"direction", "irradiance", "angular_diameter", "distance"}, "sun", c);
    vec3 dir, irradiance;
    // 50 diagonals away the sun's direction and distance vary by about 1 % over the scene.
    float degrees = 0.53f, distance = 50.0f * diagonal;
    if (!vec<3>(j["direction"], "sun.direction", dir, c) ||
        !vec<3>(j["irradiance"], "sun.irradiance", irradiance, c) ||
        !optional_number(j, "angular_diameter", "sun", degrees, 0.05f, 20.0f, c) ||
        !optional_number(j, "distance", "sun", distance, 0.75f * diagonal, 1e6f, c))
      return false;
    if (glm::length(dir) < 1e-6f) return c.fail("sun.direction", "must not be zero");
    if (glm::any(glm::lessThan(irradiance, vec3(0.0f))))
      return c.fail("sun.irradiance", "must not be negative");
    dir = glm::normalize(dir);
    const vec3 centre = 0.5f * (lo + hi) + distance * dir;
    const vec3 helper = std::fabs(dir.y) < 0.9f ? vec3(0, 1, 0) : vec3(1, 0, 0);
    const vec3 u = glm::normalize(glm::cross(helper, dir)), v = glm::cross(dir, u);
    // A square of the disc's area: side sqrt(π)·D·tan(θ/2).
    const float h = 0.5f * std::sqrt(3.14159265f) * distance * std::tan(0.5f * glm::radians(degrees));
    const float area = 4.0f * h * h;
    vec3 p[4] = {centre - h * u - h * v, centre - h * u + h * v, centre + h * u + h * v,
                 centre + h * u - h * v};
    if (glm::dot(glm::cross(p[1] - p[0], p[2] - p[0]), dir) > 0) std::swap(p[1], p[3]);  // face the scene
    // Form factor from a surface facing it: A / (π D² + A).
    const vec3 emission = irradiance * (3.14159265f * distance * distance + area) / area;
    add_light(b, "sun", p, emission, object_names);
  }
  return true;
}

}  // namespace

Error parse_scene(const std::string& text, const std::string& file, SceneDoc& out, std::string* detail,
                  std::vector<std::string>* warnings, const std::string& content_dir) {
  Ctx c{file, warnings, {}};
  auto bad = [&]() {
    if (detail) *detail = c.error;
    return Error::SceneInvalid;
  };
  json root;
  try {
    root = json::parse(text);
  } catch (const json::exception& e) {
    // parse_error for the syntax, out_of_range for a number past a double (1e999).
    c.fail("(syntax)", std::string("not valid JSON: ") + e.what());
    return bad();
  }
  if (!root.is_object()) {
    c.fail("(top level)", "must be an object");
    return bad();
  }
  out = SceneDoc{};
  check_fields(
      root,
      {"scene", "textures", "materials", "objects", "import", "sky", "sun", "paths", "budgets", "radiosity"},
      "(top level)", c);
  if (root.contains("scene")) {
    if (!root["scene"].is_string()) {
      c.fail("scene", "must be a string");
      return bad();
    }
    out.name = root["scene"].get<std::string>();
  }
  const std::filesystem::path dir = std::filesystem::path(file).parent_path();
  // A file named in the scene: relative to the scene file, or "content:REL" in the shared
  // content directory.
  auto resolve = [&](const std::string& name) -> std::string {
    if (name.rfind("content:", 0) != 0) return (dir / name).string();
    std::string base = content_dir;
    if (base.empty())
      if (const char* env = std::getenv("TRIAGE_CONTENT_DIR")) base = env;
    return (std::filesystem::path(base) / name.substr(8)).string();
  };
  std::map<std::string, int> texture_index, material_index;
  struct Pending {
    size_t index;
    content::TextureKind kind;
    uint32_t size;
    uint64_t seed;
  };
  std::vector<Pending> pending;  // procedural textures, generated in parallel below

  if (root.contains("textures")) {
    const json& tj = root["textures"];
    if (!tj.is_object()) {
      c.fail("textures", "must be an object of name: texture");
      return bad();
    }
    for (auto it = tj.begin(); it != tj.end(); ++it) {
      const std::string at = "textures." + it.key();
      const json& t = it.value();
      if (!t.is_object()) {
        c.fail(at, "must be an object with \"procedural\" or \"file\"");
        return bad();
      }
      if (it.key().empty() || it.key().size() > 39) {
        c.fail(at, "a texture name must be 1..39 bytes");
        return bad();
      }
      check_fields(t, {"procedural", "size", "seed", "file"}, at, c);
      SceneSource::Texture tex;
      tex.name = it.key();
      if (t.contains("procedural") == t.contains("file")) {
        c.fail(at, "needs exactly one of \"procedural\" and \"file\"");
        return bad();
      }
      if (t.contains("procedural")) {
        if (!t["procedural"].is_string()) {
          c.fail(at + ".procedural", "must be a string");
          return bad();
        }
        const auto kind = content::texture_kind_from_name(t["procedural"].get<std::string>());
        if (!kind) {
          c.fail(at + ".procedural",
                 "unknown kind '" + t["procedural"].get<std::string>() +
                     "' (tiles, marble, wood_tiles, plain_wood, wallpaper, carpet, brick, fabric, painting)");
          return bad();
        }
        uint64_t size = 512, seed = 1;
        if (t.contains("size") && !unsigned_int(t["size"], at + ".size", 1, 16384, size, c)) return bad();
        if (t.contains("seed") && !unsigned_int(t["seed"], at + ".seed", 0, UINT32_MAX, seed, c))
          return bad();
        pending.push_back({out.source.textures.size(), *kind, uint32_t(size), seed});
      } else {
        if (!t["file"].is_string()) {
          c.fail(at + ".file", "must be a string");
          return bad();
        }
        const std::filesystem::path p = resolve(t["file"].get<std::string>());
        tex.file = p.string();
        std::string why;
        if (Error e = load_image(p.string(), tex.image, nullptr, &why); e != Error::Ok) {
          if (detail) *detail = file + ": " + at + ".file: " + error_message(e) + " (" + why + ")";
          return e;
        }
      }
      texture_index[it.key()] = int(out.source.textures.size());
      out.source.textures.push_back(std::move(tex));
    }
  }

  // Procedural textures are pure functions of (kind, size, seed): generate them on every core.
  struct GenCtx {
    std::vector<Pending>* pending;
    std::vector<SceneSource::Texture>* textures;
  } gen{&pending, &out.source.textures};
  platform::parallel_for()(
      pending.size(),
      [](void* ctx, size_t begin, size_t end) {
        auto* g = static_cast<GenCtx*>(ctx);
        for (size_t i = begin; i < end; ++i) {
          const Pending& p = (*g->pending)[i];
          (*g->textures)[p.index].image = content::make_texture(p.kind, p.size, p.seed);
        }
      },
      &gen);

  const bool imports = root.contains("import");
  if (root.contains("materials") ? !root["materials"].is_object() || root["materials"].empty() : !imports) {
    c.fail("materials", "must be a non-empty object of name: material");
    return bad();
  }
  const json no_materials = json::object();
  const json& materials = root.contains("materials") ? root["materials"] : no_materials;
  for (auto it = materials.begin(); it != materials.end(); ++it) {
    const std::string at = "materials." + it.key();
    const json& m = it.value();
    if (!m.is_object()) {
      c.fail(at, "must be an object");
      return bad();
    }
    check_fields(m, {"texture", "color", "rd", "rs", "phong", "emission"}, at, c);
    SceneMaterial mat;
    mat.name = it.key();
    if (m.contains("texture")) {
      if (!m["texture"].is_string() || !texture_index.count(m["texture"].get<std::string>())) {
        c.fail(at + ".texture", "unknown texture " + m["texture"].dump());
        return bad();
      }
      mat.texture = texture_index[m["texture"].get<std::string>()];
    }
    if (m.contains("color")) {
      if (!vec<3>(m["color"], at + ".color", mat.color, c)) return bad();
      if (glm::any(glm::lessThan(mat.color, vec3(0.0f))) ||
          glm::any(glm::greaterThan(mat.color, vec3(1.0f)))) {
        c.fail(at + ".color", "components must be in [0, 1]");
        return bad();
      }
    }
    if (!optional_number(m, "rd", at, mat.rd, 0, 1, c) || !optional_number(m, "rs", at, mat.rs, 0, 1, c) ||
        !optional_number(m, "phong", at, mat.phong, 0.001f, 1e6f, c))
      return bad();
    if (!m.contains("rs") && !m.contains("rd")) mat.rd = 1.0f;
    if (m.contains("rs") && !m.contains("rd")) mat.rd = 1.0f - mat.rs;
    if (mat.rd + mat.rs > 1.0f + 1e-6f) {
      c.fail(at, "rd + rs must not exceed 1 (energy conservation), got " + std::to_string(mat.rd + mat.rs));
      return bad();
    }
    if (m.contains("emission")) {
      if (!vec<3>(m["emission"], at + ".emission", mat.emission, c)) return bad();
      if (glm::any(glm::lessThan(mat.emission, vec3(0.0f)))) {
        c.fail(at + ".emission", "must not be negative");
        return bad();
      }
    }
    material_index[it.key()] = int(out.materials.size());
    out.materials.push_back(mat);
  }

  if (root.contains("objects") ? !root["objects"].is_array() || root["objects"].empty() : !imports) {
    c.fail("objects", "must be a non-empty array of objects");
    return bad();
  }
  Builder b{out, c};
  std::set<std::string> object_names;
  if (imports) {
    if (Error e = import_obj(root["import"], resolve, texture_index, object_names, b); e != Error::Ok) {
      if (detail) *detail = c.error;
      return e;
    }
  }
  const json no_objects = json::array();
  const json& objects = root.contains("objects") ? root["objects"] : no_objects;
  for (size_t i = 0; i < objects.size(); ++i) {
    const std::string at = "objects[" + std::to_string(i) + "]";
    const json& o = objects[i];
    if (!o.is_object()) {
      c.fail(at, "must be an object");
      return bad();
    }
    check_fields(o, {"name", "material", "polygons", "box", "revolution", "mesh"}, at, c);
    std::string name = "object" + std::to_string(i);
    if (o.contains("name")) {
      if (!o["name"].is_string() || o["name"].get<std::string>().empty() ||
          o["name"].get<std::string>().size() > 39) {
        c.fail(at + ".name", "must be a string of 1..39 bytes");
        return bad();
      }
      name = o["name"].get<std::string>();
    }
    if (!object_names.insert(name).second) {
      c.fail(at + ".name", "'" + name + "' is already used by another object");
      return bad();
    }
    if (!o.contains("material") || !o["material"].is_string() ||
        !material_index.count(o["material"].get<std::string>())) {
      c.fail(at + ".material",
             o.contains("material") ? "unknown material " + o["material"].dump() : "missing");
      return bad();
    }
    const uint32_t mat = uint32_t(material_index[o["material"].get<std::string>()]);
    const uint32_t obj = uint32_t(out.source.objects.size());
    out.source.objects.push_back(name);
    int shapes = 0;
    for (const char* k : {"polygons", "box", "revolution", "mesh"}) shapes += o.contains(k) ? 1 : 0;
    if (shapes != 1) {
      c.fail(at, "needs exactly one of \"polygons\", \"box\", \"revolution\", \"mesh\"");
      return bad();
    }
    const size_t before = out.source.scene.polygons.size();
    bool ok = true;
    if (o.contains("polygons")) ok = parse_polygons(o["polygons"], at + ".polygons", obj, mat, b);
    if (o.contains("box")) ok = parse_box(o["box"], at + ".box", obj, mat, b);
    if (o.contains("revolution")) ok = parse_revolution(o["revolution"], at + ".revolution", obj, mat, b);
    if (o.contains("mesh")) ok = parse_mesh(o["mesh"], at + ".mesh", obj, mat, b);
    if (!ok) return bad();
    if (out.source.scene.polygons.size() == before) {
      c.fail(at, "has no polygon of non-zero area");
      return bad();
    }
  }
  if (!add_sky_and_sun(root, object_names, b)) return bad();
  // Reflectance for the radiosity step: rd × colour × the texture's mean.
  for (size_t i = 0; i < out.source.scene.polygons.size(); ++i) {
    radiosity::InputPolygon& p = out.source.scene.polygons[i];
    const SceneMaterial& m = out.materials[out.polygon_material[i]];
    vec3 mean(1.0f);
    if (m.texture >= 0) {
      float mm[4];
      mean_rgba(out.source.textures[size_t(m.texture)].image, mm);
      mean = vec3(mm[0], mm[1], mm[2]);
    }
    p.reflectance = glm::min(m.rd * m.color * mean, vec3(0.999f));
  }
  // What the display needs besides: the lobes' shares, the Phong exponent, corner normals.
  out.source.shading.resize(out.source.scene.polygons.size());
  for (size_t i = 0; i < out.source.shading.size(); ++i) {
    const SceneMaterial& m = out.materials[out.polygon_material[i]];
    SurfaceShading& sh = out.source.shading[i];
    sh.rd = m.rd;
    sh.rs = m.rs;
    sh.phong = m.phong;
    for (size_t k = 0; k < 4; ++k) sh.normal[k] = out.vertex_normals[i * 4 + k];
  }

  if (root.contains("paths")) {
    const json& pj = root["paths"];
    if (!pj.is_object()) {
      c.fail("paths", "must be an object of name: [keys]");
      return bad();
    }
    for (auto it = pj.begin(); it != pj.end(); ++it) {
      const std::string at = "paths." + it.key();
      if (it.key().empty() || it.key().size() > 39) {
        c.fail(at, "a path name must be 1..39 bytes");
        return bad();
      }
      if (!it.value().is_array() || it.value().empty()) {
        c.fail(at, "must be a non-empty array of keys {\"t\", \"position\", \"look_at\"}");
        return bad();
      }
      CameraPathDesc path;
      path.name = it.key();
      for (size_t k = 0; k < it.value().size(); ++k) {
        const std::string kat = at + "[" + std::to_string(k) + "]";
        const json& kj = it.value()[k];
        if (!kj.is_object() || !kj.contains("t") || !kj.contains("position") || !kj.contains("look_at")) {
          c.fail(kat, "must be an object with \"t\", \"position\" and \"look_at\"");
          return bad();
        }
        check_fields(kj, {"t", "position", "look_at"}, kat, c);
        PathKey key;
        if (!number(kj["t"], kat + ".t", key.t, c) ||
            !vec<3>(kj["position"], kat + ".position", key.position, c) ||
            !vec<3>(kj["look_at"], kat + ".look_at", key.look_at, c))
          return bad();
        if (!path.keys.empty() && !(key.t > path.keys.back().t)) {
          c.fail(kat + ".t", "times must increase from key to key");
          return bad();
        }
        if (key.t < 0) {
          c.fail(kat + ".t", "must not be negative");
          return bad();
        }
        if (glm::length(key.look_at - key.position) < 1e-6f) {
          c.fail(kat + ".look_at", "must differ from the position");
          return bad();
        }
        path.keys.push_back(key);
      }
      out.paths.push_back(std::move(path));
    }
  }

  if (root.contains("budgets")) {
    const json& bj = root["budgets"];
    if (!bj.is_object()) {
      c.fail("budgets", "must be an object");
      return bad();
    }
    check_fields(bj, {"texture_pool_mib", "upload_mib_per_frame", "envmap_slots", "max_elements"}, "budgets",
                 c);
    uint64_t v = 0;
    if (bj.contains("texture_pool_mib")) {
      if (!unsigned_int(bj["texture_pool_mib"], "budgets.texture_pool_mib", 1,
                        EngineLimits::kMaxTexturePoolBytes >> 20, v, c))
        return bad();
      out.budgets.texture_pool_mib = v;
    }
    if (bj.contains("upload_mib_per_frame")) {
      if (!unsigned_int(bj["upload_mib_per_frame"], "budgets.upload_mib_per_frame", 1,
                        EngineLimits::kMaxUploadBytesPerFrame >> 20, v, c))
        return bad();
      out.budgets.upload_mib_per_frame = v;
    }
    if (bj.contains("envmap_slots")) {
      if (!unsigned_int(bj["envmap_slots"], "budgets.envmap_slots", 0, EngineLimits::kMaxEnvmapSlots, v, c))
        return bad();
      out.budgets.envmap_slots = uint32_t(v);
    }
    if (bj.contains("max_elements")) {
      if (!unsigned_int(bj["max_elements"], "budgets.max_elements", 1, EngineLimits::kMaxElements, v, c))
        return bad();
      out.budgets.max_elements = uint32_t(v);
    }
  }

  if (root.contains("radiosity")) {
    const json& rj = root["radiosity"];
    if (!rj.is_object()) {
      c.fail("radiosity", "must be an object");
      return bad();
    }
    check_fields(
        rj, {"epsilon", "min_area", "elements", "criterion", "linking", "link_rays", "exposure_percentile"},
        "radiosity", c);
    if (!optional_number(rj, "epsilon", "radiosity", out.radiosity.solver.bf_epsilon, 1e-9f, 1.0f, c) ||
        !optional_number(rj, "min_area", "radiosity", out.radiosity.solver.min_area, 1e-9f, 1.0f, c) ||
        !optional_number(rj, "exposure_percentile", "radiosity", out.radiosity.exposure_percentile, 0.01f,
                         1.0f, c))
      return bad();
    uint64_t n = 0;
    if (rj.contains("linking")) {
      const std::string l = rj["linking"].is_string() ? rj["linking"].get<std::string>() : "";
      if (l == "rays") {
        out.radiosity.solver.linking = radiosity::Linking::Rays;
      } else if (l == "all-pairs") {
        out.radiosity.solver.linking = radiosity::Linking::AllPairs;
      } else {
        c.fail("radiosity.linking", "must be \"all-pairs\" or \"rays\"");
        return bad();
      }
    }
    if (rj.contains("link_rays")) {
      if (!unsigned_int(rj["link_rays"], "radiosity.link_rays", 16, 65536, n, c)) return bad();
      out.radiosity.solver.link_rays = uint32_t(n);
    }
    if (rj.contains("elements")) {
      if (!unsigned_int(rj["elements"], "radiosity.elements", 1, EngineLimits::kMaxElements, n, c))
        return bad();
      out.radiosity.elements = uint32_t(n);
    }
    if (rj.contains("criterion")) {
      const std::string crit = rj["criterion"].is_string() ? rj["criterion"].get<std::string>() : "";
      if (crit == "perceptual") {
        out.radiosity.criterion = SimplifyCriterion::Perceptual;
      } else if (crit == "photometric") {
        out.radiosity.criterion = SimplifyCriterion::Photometric;
      } else {
        c.fail("radiosity.criterion", "must be \"perceptual\" or \"photometric\"");
        return bad();
      }
    }
  }
  return Error::Ok;
}

Error load_scene(const std::string& path, SceneDoc& out, std::string* detail,
                 std::vector<std::string>* warnings, const std::string& content_dir) {
  std::vector<uint8_t> bytes;
  if (Error e = platform::read_file(path, bytes); e != Error::Ok) {
    if (detail) *detail = path;
    return e;
  }
  const Error e =
      parse_scene(std::string(bytes.begin(), bytes.end()), path, out, detail, warnings, content_dir);
  if (e == Error::Ok) out.source.inputs.insert(out.source.inputs.begin(), path);
  return e;
}

}  // namespace triage::content
