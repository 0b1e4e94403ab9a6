// The scene format (docs/scene-format.md): a JSON description of textures, materials,
// objects (polygons, boxes, surfaces of revolution, indexed meshes with normals), emitters,
// named camera paths and default budgets, read with nlohmann-json. Every error names the
// file, the field and what is wrong; unknown fields are warnings.
#pragma once

#include <string>
#include <vector>

#include "triage/content/scene_cook.h"
#include "triage/error.h"

namespace triage::content {

struct SceneMaterial {
  std::string name;
  int texture = -1;            // index into SceneSource::textures, -1 for none
  glm::vec3 color{1.0f};       // diffuse colour (times the texture)
  float rd = 1.0f, rs = 0.0f;  // diffuse and specular shares, rd + rs <= 1
  float phong = 1.0f;          // Phong exponent of the specular lobe
  glm::vec3 emission{0.0f};
};

struct PathKey {
  float t = 0;
  glm::vec3 position{0.0f};
  glm::vec3 look_at{0.0f, 0.0f, -1.0f};
};

struct CameraPathDesc {
  std::string name;
  std::vector<PathKey> keys;  // strictly increasing t
};

struct SceneBudgets {
  uint64_t texture_pool_mib = 0, upload_mib_per_frame = 0;
  uint32_t envmap_slots = 0, max_elements = 0;  // 0 = the engine's default
};

struct SceneDoc {
  std::string name;
  SceneSource source;  // polygons (texture index set), objects, textures
  std::vector<SceneMaterial> materials;
  std::vector<uint32_t> polygon_material;  // per polygon
  std::vector<glm::vec3> vertex_normals;   // per polygon corner (4 per polygon), interpolated
  std::vector<CameraPathDesc> paths;
  SceneBudgets budgets;
  RadiosityCook radiosity;  // solver epsilon, default element count, criterion
};

// Parses `text` (read from `file`, which names the errors and anchors relative texture
// paths). SceneInvalid with "file: field: what is wrong" in `detail`; warnings (unknown
// fields) are appended to `warnings`.
// A file name starting with "content:" (an imported OBJ, a texture) is looked up in
// `content_dir` (the shared third-party content; empty: TRIAGE_CONTENT_DIR).
Error parse_scene(const std::string& text, const std::string& file, SceneDoc& out, std::string* detail,
                  std::vector<std::string>* warnings = nullptr, const std::string& content_dir = "");
// Reads and parses a scene file: FileNotFound / FileReadFailed, then as parse_scene.
Error load_scene(const std::string& path, SceneDoc& out, std::string* detail,
                 std::vector<std::string>* warnings = nullptr, const std::string& content_dir = "");

}  // namespace triage::content
