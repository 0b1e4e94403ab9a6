// The content tool's global-illumination step: a scene (the built-in Cornell box, or any
// OBJ) is solved with hierarchical radiosity, its collapse orders are computed for both
// constraint-based criteria, and the result goes into the pack (docs/pack-format.md).
#pragma once

#include <string>
#include <vector>

#include "triage/content/elevation.h"
#include "triage/content/image.h"
#include "triage/content/radiosity.h"
#include "triage/content/simplify.h"
#include "triage/error.h"
#include "triage/shading.h"

namespace triage::content {

// A scene ready for radiosity: polygons with texture indices into `textures`.
struct SceneSource {
  radiosity::Scene scene;
  std::vector<std::string> objects;
  struct Texture {
    std::string name;
    ImageF image;      // linear, level 0
    std::string file;  // the image file it was read from ("" for a procedural texture)
  };
  std::vector<Texture> textures;
  // Every other file the scene was read from (the scene file, OBJs, MTLs), for a build's
  // depfile (triage-cook --depfile); the textures' files are in `textures`.
  std::vector<std::string> inputs;
  // Per polygon (optional: empty means rd = 1, rs = 0, n = 1, the geometric normal).
  std::vector<SurfaceShading> shading;
  // The scene's own radiosity refinement threshold, where it has one (0: the cook's default;
  // --radiosity-eps overrides it). A scene JSON's is in its radiosity block (SceneDoc).
  float bf_epsilon = 0.0f;
};

// The built-in `cornell` scene: the real Cornell box (CornellBox-Original from
// `content_dir`/cornellbox/) with a wallpaper on the back wall and a carpet on the floor.
// The boxes' MTL gives them a specular colour only; this diffuse-only step takes it as their
// diffuse reflectance. Its refinement: bf_epsilon = kCornellEpsilon, about 40 000 leaf
// elements (the paper's Figure 18).
inline constexpr float kCornellEpsilon = 3.8e-6f;
Error build_cornell(const std::string& content_dir, SceneSource& out, std::string* detail);
struct ObjScene;
// The OBJ's map_Kd textures appended to `textures`, one per file however many materials name
// it (looked up case-insensitively beside `obj_path`); of_material[m] is material m's index
// into `textures`, or -1. FileNotFound naming the material and the texture, or the image's
// own error naming the file.
Error load_obj_textures(const ObjScene& obj, const std::string& obj_path,
                        std::vector<SceneSource::Texture>& textures, std::vector<int32_t>& of_material,
                        std::string* detail);
// Any OBJ + MTL: map_Kd textures are looked up case-insensitively beside the OBJ.
Error build_obj(const std::string& path, SceneSource& out, std::string* detail);

// `name` (as an MTL or a scene writes it) in `dir`, matched case-insensitively where the
// exact name is absent (MTL files written on Windows often disagree with the files' case,
// as Sponza's do); "" when there is no such file.
std::string find_file_case_insensitive(const std::string& dir, const std::string& name);

enum class SimplifyCriterion : uint32_t { Photometric = 0, Perceptual = 1, Threshold = 2 };

// The texture masking the perceptual criterion gives a node's error (simplify.h, M_I).
// Band [ours, issue 21]: the texture's elevation in the band of the error, the mean over the
// node of the elevation map of level j = clamp(⌊log2(s / 2√2)⌋, 0, last), s the node's size in
// level-0 texels: the error of a collapse changes over the node's extent (about one cycle over
// s texels), and level j's finest band sits at 1/(2√2) cycles per level-j texel; detail finer
// than the error masks it little. Level0: the paper's, the mean level-0 elevation (every band of
// the texture's detail, whatever the error's size). None: no masking.
enum class CriterionMasking : uint32_t { Band = 0, Level0 = 1, None = 2 };

struct RadiosityCook {
  radiosity::Params solver{};
  uint32_t elements = 0;  // default element count stored in the pack; 0 = every leaf
  SimplifyCriterion criterion = SimplifyCriterion::Perceptual;
  float threshold = 0.0f;  // for Threshold
  // The share of the lit leaves (by count) at or below the luminance shown at 0.9: 0.99 shows
  // nearly everything unclipped; a scene seen from the shade (an atrium whose sunlit roof
  // and outer walls the camera never sees) takes less, and its sunlit patches clip.
  float exposure_percentile = 0.99f;
  // The perceptual criterion's terms (simplify::PerceptualInputs; the paper's form is
  // Level0, false, false, 1). docs/radiosity.md measures each.
  CriterionMasking masking = CriterionMasking::None;
  bool area_weighted = true;
  bool leaf_error = true;
  float pooling_beta = simplify::PerceptualInputs::kPoolingBeta;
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

// `elevation[t]` holds texture t's elevation maps, level 0 first (for the perceptual
// criterion; fewer levels than the texture has: the band masking stops at the last given).
Error cook_radiosity(const SceneSource& source, const std::vector<std::vector<GreyImage>>& elevation,
                     const RadiosityCook& params, CookedRadiosity& out, std::string* detail);

// cook_radiosity's second step: everything after the solve (exposure, collapse orders, the
// default mesh) from a solution computed or read back from the cook's cache (cook_cache.h),
// which took `solve_seconds`. InvalidArgument when the solution's roots are not the scene's
// polygons. cook_radiosity = radiosity::solve, then this.
Error finish_radiosity(const SceneSource& source, const std::vector<std::vector<GreyImage>>& elevation,
                       const RadiosityCook& params, radiosity::Solution&& solution, double solve_seconds,
                       CookedRadiosity& out, std::string* detail);

// Makes `criterion` (Photometric or Perceptual) the pack's default and rebuilds the default
// mesh for it at the same target count (triage-cook --criterion auto, after measuring both).
void set_default_criterion(CookedRadiosity& r, SimplifyCriterion criterion, uint32_t target);

// The collapses the pack's default criterion makes for `target` elements (or the
// threshold); a target below the polygon count gives the roots alone.
size_t collapses_for(const CookedRadiosity& r, uint32_t target);

}  // namespace triage::content
