// The content tool's global-illumination step: a scene (the built-in Cornell box, or any
// OBJ) is solved with hierarchical radiosity, its collapse orders are computed for both
// constraint-based criteria, and the result goes into the pack (docs/pack-format.md).
#pragma once

#include <string>
#include <vector>

#include "triage/elevation.h"
#include "triage/error.h"
#include "triage/image.h"
#include "triage/radiosity.h"
#include "triage/shading.h"
#include "triage/simplify.h"

namespace triage::cook {

// A scene ready for radiosity: polygons with texture indices into `textures`.
struct SceneSource {
  radiosity::Scene scene;
  std::vector<std::string> objects;
  struct Texture {
    std::string name;
    ImageF image;  // linear, level 0
  };
  std::vector<Texture> textures;
  // Per polygon (optional: empty means rd = 1, rs = 0, n = 1, the geometric normal).
  std::vector<SurfaceShading> shading;
};

// The built-in `cornell` scene: the real Cornell box (CornellBox-Original from
// `content_dir`/cornellbox/) with a wallpaper on the back wall and a carpet on the floor.
// The boxes' MTL gives them a specular colour only; this diffuse-only step takes it as their
// diffuse reflectance.
Error build_cornell(const std::string& content_dir, SceneSource& out, std::string* detail);
// Any OBJ + MTL: map_Kd textures are looked up case-insensitively beside the OBJ.
Error build_obj(const std::string& path, SceneSource& out, std::string* detail);

enum class SimplifyCriterion : uint32_t { Photometric = 0, Perceptual = 1, Threshold = 2 };

struct RadiosityCook {
  radiosity::Params solver{};
  uint32_t elements = 0;  // default element count stored in the pack; 0 = every leaf
  SimplifyCriterion criterion = SimplifyCriterion::Perceptual;
  float threshold = 0.0f;  // for Threshold
};

struct CookedRadiosity {
  std::vector<radiosity::InputPolygon> polygons;
  std::vector<SurfaceShading> shading;  // one per polygon
  std::vector<std::string> objects;
  std::vector<radiosity::Element> elements;
  size_t leaf_count = 0;
  std::vector<uint32_t> order[2];  // collapse orders: [0] photometric, [1] perceptual
  std::vector<float> keys[2];
  float exposure = 1.0f;                 // radiosity -> display value
  uint32_t default_elements = 0;         // the element count the pack loads by default
  simplify::DisplayedMesh default_mesh;  // those elements with their corner radiosities
  SimplifyCriterion criterion = SimplifyCriterion::Perceptual;
  float threshold = 0.0f;
  double solve_seconds = 0, simplify_seconds = 0;
  radiosity::Solution stats;  // counts and residual of the solve (elements moved out)
};

// `elevation0[t]` is the level-0 elevation map of texture t (for the perceptual criterion).
Error cook_radiosity(const SceneSource& source, const std::vector<GreyImage>& elevation0,
                     const RadiosityCook& params, CookedRadiosity& out, std::string* detail);

// The element count the pack's default criterion gives at `target` (or the threshold).
size_t collapses_for(const CookedRadiosity& r, uint32_t target);

}  // namespace triage::cook
