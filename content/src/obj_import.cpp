#include "triage/content/obj_import.h"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <tiny_obj_loader.h>

#include <cmath>

#include "triage/platform/file.h"

namespace triage::content {

using glm::vec2;
using glm::vec3;

namespace {
bool planar_convex_quad(const vec3* p) {
  const vec3 n = glm::normalize(glm::cross(p[1] - p[0], p[2] - p[0]));
  const float size = glm::length(p[2] - p[0]);
  if (std::fabs(glm::dot(p[3] - p[0], n)) > 1e-3f * size) return false;
  for (int i = 0; i < 4; ++i) {
    const vec3 c = glm::cross(p[(i + 1) % 4] - p[i], p[(i + 2) % 4] - p[(i + 1) % 4]);
    if (glm::dot(c, n) <= 0) return false;
  }
  return true;
}
Error convert(const tinyobj::ObjReader& reader, const std::string& path, ObjScene& out, std::string* detail);
}  // namespace

Error load_obj(const std::string& path, ObjScene& out, std::string* detail) {
  if (!platform::file_exists(path)) {
    if (detail) *detail = path;
    return Error::FileNotFound;
  }
  tinyobj::ObjReaderConfig cfg;
  cfg.triangulate = false;
  cfg.vertex_color = false;
  tinyobj::ObjReader reader;
  if (!reader.ParseFromFile(path, cfg)) {
    if (detail) *detail = path + ": " + reader.Error();
    return Error::InvalidArgument;
  }
  if (Error e = convert(reader, path, out, detail); e != Error::Ok) return e;
  // The files read, for a build's depfile: the OBJ, and each `mtllib` beside it that exists
  // (tinyobjloader looks them up in the OBJ's directory).
  out.files.assign(1, path);
  std::ifstream f(path);
  const std::filesystem::path dir = std::filesystem::path(path).parent_path();
  for (std::string line; std::getline(f, line);) {
    size_t at = line.find_first_not_of(" \t");
    if (at == std::string::npos || line.compare(at, 7, "mtllib ") != 0) continue;
    std::istringstream names(line.substr(at + 7));
    for (std::string name; names >> name;) {
      const std::string mtl = (dir / name).string();
      if (platform::file_exists(mtl) && std::find(out.files.begin(), out.files.end(), mtl) == out.files.end())
        out.files.push_back(mtl);
    }
  }
  return Error::Ok;
}

Error parse_obj(const std::string& obj_text, const std::string& mtl_text, ObjScene& out,
                std::string* detail) {
  tinyobj::ObjReaderConfig cfg;
  cfg.triangulate = false;
  cfg.vertex_color = false;
  tinyobj::ObjReader reader;
  if (!reader.ParseFromString(obj_text, mtl_text, cfg)) {
    if (detail) *detail = reader.Error();
    return Error::InvalidArgument;
  }
  return convert(reader, "the OBJ text", out, detail);
}

namespace {
Error convert(const tinyobj::ObjReader& reader, const std::string& path, ObjScene& out, std::string* detail) {
  out = ObjScene{};
  out.warnings = reader.Warning();
  const tinyobj::attrib_t& at = reader.GetAttrib();
  for (const tinyobj::material_t& m : reader.GetMaterials()) {
    ObjMaterial om;
    om.name = m.name;
    om.diffuse = vec3(m.diffuse[0], m.diffuse[1], m.diffuse[2]);
    om.specular = vec3(m.specular[0], m.specular[1], m.specular[2]);
    om.emission = vec3(m.emission[0], m.emission[1], m.emission[2]);
    om.diffuse_texture = m.diffuse_texname;
    om.has_bump = !m.bump_texname.empty() || !m.normal_texname.empty() || !m.displacement_texname.empty();
    out.materials.push_back(om);
  }
  if (out.materials.empty())
    out.materials.push_back(ObjMaterial{"default", vec3(0.5f), vec3(0.0f), vec3(0.0f), "", false});
  const size_t nv = at.vertices.size() / 3, nt = at.texcoords.size() / 2;
  for (const tinyobj::shape_t& shape : reader.GetShapes()) {
    const uint32_t object = uint32_t(out.objects.size());
    out.objects.push_back(shape.name.empty() ? "object" + std::to_string(object) : shape.name);
    size_t offset = 0;
    for (size_t f = 0; f < shape.mesh.num_face_vertices.size(); ++f) {
      const uint32_t n = shape.mesh.num_face_vertices[f];
      std::vector<vec3> p(n);
      std::vector<vec2> uv(n, vec2(0.0f));
      bool uv_ok = true;
      for (uint32_t k = 0; k < n; ++k) {
        const tinyobj::index_t idx = shape.mesh.indices[offset + k];
        if (idx.vertex_index < 0 || size_t(idx.vertex_index) >= nv) {
          if (detail)
            *detail =
                path + ": face " + std::to_string(f) + " of '" + shape.name + "' has a bad vertex index";
          return Error::InvalidArgument;
        }
        p[k] = vec3(at.vertices[3 * idx.vertex_index], at.vertices[3 * idx.vertex_index + 1],
                    at.vertices[3 * idx.vertex_index + 2]);
        if (idx.texcoord_index >= 0 && size_t(idx.texcoord_index) < nt)
          uv[k] = vec2(at.texcoords[2 * idx.texcoord_index], 1.0f - at.texcoords[2 * idx.texcoord_index + 1]);
        else
          uv_ok = false;
      }
      offset += n;
      int mat = f < shape.mesh.material_ids.size() ? shape.mesh.material_ids[f] : -1;
      if (mat < 0 || size_t(mat) >= out.materials.size()) mat = 0;
      auto emit = [&](const vec3* q, const vec2* t, uint32_t count) {
        radiosity::InputPolygon poly;
        poly.vertex_count = count;
        for (uint32_t k = 0; k < count; ++k) {
          poly.p[k] = q[k];
          poly.uv[k] = t[k];
        }
        poly.reflectance = out.materials[size_t(mat)].diffuse;
        poly.emission = out.materials[size_t(mat)].emission;
        poly.object = object;
        // Degenerate faces (zero area) carry no light; skip them.
        if (radiosity::polygon_area(poly) <= 1e-12f) return;
        out.polygons.push_back(poly);
        out.polygon_material.push_back(uint32_t(mat));
        out.has_uv.push_back(uv_ok ? 1 : 0);
      };
      if (n == 4 && planar_convex_quad(p.data())) {
        emit(p.data(), uv.data(), 4);
      } else {
        for (uint32_t k = 1; k + 1 < n; ++k) {
          const vec3 q[3] = {p[0], p[k], p[k + 1]};
          const vec2 t[3] = {uv[0], uv[k], uv[k + 1]};
          emit(q, t, 3);
        }
      }
    }
  }
  if (out.polygons.empty()) {
    if (detail) *detail = path + ": no faces";
    return Error::InvalidArgument;
  }
  return Error::Ok;
}
}  // namespace

}  // namespace triage::content
