// OBJ + MTL import (tinyobjloader, Debian's libtinyobjloader) into radiosity input
// polygons. Quads stay quads when planar and convex (so they subdivide into quadtrees);
// other faces become triangles (fans). Kd is the diffuse reflectance, Ke the emission.
#pragma once

#include <string>
#include <vector>

#include "triage/content/radiosity.h"
#include "triage/error.h"

namespace triage::content {

struct ObjMaterial {
  std::string name;
  glm::vec3 diffuse{0.0f};      // Kd
  glm::vec3 specular{0.0f};     // Ks
  glm::vec3 emission{0.0f};     // Ke
  std::string diffuse_texture;  // map_Kd, as written in the MTL
  bool has_bump = false;        // names a bump or normal map (not used by Triage)
};

struct ObjScene {
  std::vector<radiosity::InputPolygon> polygons;  // reflectance/emission from the material
  std::vector<uint32_t> polygon_material;         // per polygon, index into materials
  std::vector<uint8_t> has_uv;                    // per polygon: the OBJ gave texture coordinates
  std::vector<ObjMaterial> materials;
  std::vector<std::string> objects;  // InputPolygon::object indexes these
  std::string warnings;
  std::vector<std::string> files;  // load_obj: the OBJ and the MTL files it names that exist
};

// FileNotFound, or InvalidArgument with tinyobjloader's message for a malformed file.
Error load_obj(const std::string& path, ObjScene& out, std::string* detail);
// The same from the OBJ and MTL texts (no file access; the fuzz target's entry point).
Error parse_obj(const std::string& obj_text, const std::string& mtl_text, ObjScene& out, std::string* detail);

}  // namespace triage::content
