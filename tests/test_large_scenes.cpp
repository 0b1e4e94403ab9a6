// What a real scene of thousands of polygons needs from the global-illumination step
// (docs/radiosity.md): initial links found by rays instead of all pairs, a sun and a sky, and
// an OBJ imported into a scene file. CPU only, small scenes with known answers.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>

#include "support/radiosity_scenes.h"
#include "support/tool_run.h"
#include "triage/content/image.h"
#include "triage/content/radiosity.h"
#include "triage/content/scene_json.h"
#include "triage/platform/png.h"
#include "triage/platform/threads.h"

using namespace triage;
using namespace triage::content;
using namespace triage::content::radiosity;
using glm::vec3;
using triage::content::SceneDoc;

namespace {

using triage::test::tiled_box;

Params params(Linking linking, uint32_t rays = 256, uint32_t seed = 1) {
  Params p;
  p.bf_epsilon = 1e-3f;
  p.min_area = 1e-3f;
  p.linking = linking;
  p.link_rays = rays;
  p.seed = seed;
  p.parallel = platform::parallel_for();
  return p;
}

// Area-weighted mean leaf luminance of each of the box's six faces.
std::vector<double> face_means(const Scene& scene, const Solution& s) {
  std::vector<double> sum(6, 0.0), area(6, 0.0);
  for (const Element& e : s.elements) {
    if (!e.leaf()) continue;
    const uint32_t f = scene.polygons[e.polygon].object;
    sum[f] += luma(e.radiosity) * e.area;
    area[f] += e.area;
  }
  for (int f = 0; f < 6; ++f) sum[size_t(f)] /= area[size_t(f)];
  return sum;
}

}  // namespace

TEST(RayLinking, AgreesWithAllPairsAndKeepsTheEnergyBalance) {
  const Scene scene = tiled_box(6, vec3(4.0f));  // 216 polygons, 36 of them emitting
  const Solution exact = solve(scene, params(Linking::AllPairs));
  const Solution rays = solve(scene, params(Linking::Rays));
  EXPECT_GT(rays.sampled_links, 0u) << "the minor links are Monte Carlo links";
  EXPECT_EQ(rays.link_rays_cast, 180u * 256u) << "every reflector casts its rays, emitters none";
  const std::vector<double> a = face_means(scene, exact), b = face_means(scene, rays);
  for (int f = 0; f < 6; ++f) EXPECT_NEAR(b[size_t(f)], a[size_t(f)], 0.03 * a[size_t(f)]) << "face " << f;
  // Every receiver's Monte Carlo form factors sum to the share of its rays that hit, so in a
  // closed box what is absorbed is what is emitted, up to the estimate's noise.
  for (int c = 0; c < 3; ++c) {
    const triage::test::PowerBalance pb = triage::test::power_balance(scene, rays, c);
    EXPECT_NEAR(pb.absorbed, pb.emitted, 0.02 * pb.emitted) << "channel " << c;
  }
  for (const Interaction& l : rays.links) {
    if (l.sampled) {
      EXPECT_EQ(l.visibility, 1.0f) << "a Monte Carlo link's visibility is in its form factors";
    }
  }
}

TEST(RayLinking, EvaluatesFarFewerPairsThanAllPairs) {
  const Scene scene = tiled_box(10, vec3(4.0f));  // 600 polygons
  Params pa = params(Linking::AllPairs), pr = params(Linking::Rays, 64);
  pa.refine_passes = pr.refine_passes = 1;
  pa.bf_epsilon = pr.bf_epsilon = 1.0f;  // no refinement: count the initial links only
  const Solution exact = solve(scene, pa), rays = solve(scene, pr);
  // All pairs: every polygon with all 500 it faces (those not on its own face), emitters included.
  EXPECT_GT(exact.link_count, 600u * 500u / 2u - 1000u);
  // Rays: at most 64 partners a reflector, plus the emitters' exact links.
  EXPECT_LT(rays.link_count, 500u * 64u + 100u * 600u);
  EXPECT_LT(double(rays.link_count), 0.6 * double(exact.link_count));
  // And still the same light on the floor (the emitters' links are exact).
  EXPECT_NEAR(face_means(scene, rays)[2], face_means(scene, exact)[2], 0.03 * face_means(scene, exact)[2]);
}

TEST(RayLinking, TheSameSeedGivesTheSameSolution) {
  const Scene scene = tiled_box(4, vec3(4.0f));
  const Solution a = solve(scene, params(Linking::Rays, 128, 7));
  const Solution b = solve(scene, params(Linking::Rays, 128, 7));
  const Solution c = solve(scene, params(Linking::Rays, 128, 8));
  ASSERT_EQ(a.elements.size(), b.elements.size());
  bool differs = a.elements.size() != c.elements.size();
  for (size_t i = 0; i < a.elements.size(); ++i) {
    ASSERT_EQ(a.elements[i].radiosity, b.elements[i].radiosity) << i;
    if (!differs && i < c.elements.size()) differs = a.elements[i].radiosity != c.elements[i].radiosity;
  }
  EXPECT_TRUE(differs) << "another seed draws other rays";
}

TEST(RayLinking, TheSolutionDoesNotDependOnTheThreadCount) {
  const Scene scene = tiled_box(4, vec3(4.0f));
  Params serial = params(Linking::Rays, 128, 7);
  serial.parallel = {};
  const Solution a = solve(scene, serial);
  const Solution b = solve(scene, params(Linking::Rays, 128, 7));
  ASSERT_EQ(a.elements.size(), b.elements.size());
  ASSERT_EQ(a.link_count, b.link_count);
  for (size_t i = 0; i < a.elements.size(); ++i)
    ASSERT_EQ(a.elements[i].radiosity, b.elements[i].radiosity) << i;
}

// The closure after the first pass is updated by the links that changed; computed again in
// full at every pass it gives the same radiosities (to the rounding of a reordered sum).
TEST(RayLinking, TheClosureUpdatedAcrossPassesEqualsTheClosureComputedAgain) {
  const Scene scene = tiled_box(6, vec3(4.0f));
  Params p = params(Linking::Rays, 128, 3);
  p.bf_epsilon = 2e-4f;
  p.min_area = 2e-4f;
  const Solution updated = solve(scene, p);
  p.closure_from_scratch = true;
  const Solution again = solve(scene, p);
  ASSERT_GE(updated.passes, 3u) << "the scene must refine over several passes to test the update";
  ASSERT_EQ(updated.elements.size(), again.elements.size());
  double worst = 0;
  for (size_t i = 0; i < updated.elements.size(); ++i) {
    const double x = luma(updated.elements[i].radiosity), y = luma(again.elements[i].radiosity);
    worst = std::max(worst, std::fabs(x - y) / std::max(y, 1e-6));
  }
  EXPECT_LT(worst, 1e-5);
}

namespace {
// A ground square (8 x 8, reflectance 0.5) with a 2 x 2 roof 1.5 above its centre, and
// whatever `lights` adds.
SceneDoc outdoor(const std::string& lights) {
  const std::string text = R"({
    "materials": {"stone": {"color": [0.5, 0.5, 0.5]}},
    "objects": [
      {"name": "ground", "material": "stone",
       "polygons": [{"p": [[-4, 0, -4], [-4, 0, 4], [4, 0, 4], [4, 0, -4]]}]},
      {"name": "roof", "material": "stone",
       "polygons": [{"p": [[-1, 1.5, -1], [-1, 1.5, 1], [1, 1.5, 1], [1, 1.5, -1]]}]}
    ])" + lights + "}";
  SceneDoc doc;
  std::string detail;
  EXPECT_EQ(content::parse_scene(text, "outdoor.json", doc, &detail), Error::Ok) << detail;
  return doc;
}
Solution solve_outdoor(const SceneDoc& doc) {
  Params p;
  p.bf_epsilon = 2e-4f;
  p.min_area = 2e-4f;
  p.parallel = platform::parallel_for();
  return solve(doc.source.scene, p);
}
// Mean leaf luminance of the ground within [x0, x1] x [z0, z1].
double ground_mean(const SceneDoc& doc, const Solution& s, float x0, float x1, float z0, float z1) {
  double sum = 0, area = 0;
  for (const Element& e : s.elements)
    if (e.leaf() && doc.source.scene.polygons[e.polygon].object == 0 && e.centre.x > x0 && e.centre.x < x1 &&
        e.centre.z > z0 && e.centre.z < z1) {
      sum += luma(e.radiosity) * e.area;
      area += e.area;
    }
  EXPECT_GT(area, 0.0) << "no ground element in [" << x0 << ", " << x1 << "] x [" << z0 << ", " << z1 << "]";
  return area > 0 ? sum / area : 0.0;
}
}  // namespace

TEST(SunAndSky, TheSunLightsByItsCosineAndCastsTheRoofsShadowWhereItFalls) {
  // Sun along (0, 2, 1)/√5: cos θ = 0.894 on the ground; the roof's shadow is the roof moved
  // 1.5 · (1/2) = 0.75 towards -z: z in [-1.75, 0.25].
  const SceneDoc doc = outdoor(R"(, "sun": {"direction": [0, 2, 1], "irradiance": [4, 4, 4]})");
  ASSERT_EQ(doc.source.objects.back(), "sun");
  EXPECT_FALSE(doc.source.scene.polygons.back().occludes);
  const Solution s = solve_outdoor(doc);
  const double lit = 0.5 * 4.0 * 2.0 / std::sqrt(5.0);
  EXPECT_NEAR(ground_mean(doc, s, 2.5f, 3.5f, 2.5f, 3.5f), lit, 0.02 * lit) << "in the open";
  EXPECT_NEAR(ground_mean(doc, s, -0.6f, 0.6f, 0.55f, 0.95f), lit, 0.03 * lit)
      << "under the roof's +z edge, but the sun comes from +z: lit";
  EXPECT_LT(ground_mean(doc, s, -0.6f, 0.6f, -1.4f, -0.1f), 0.05 * lit) << "the shadow";
}

TEST(SunAndSky, TheSkyLightsByItsRadianceAndLetsTheSunThrough) {
  // Flat ground alone: the sky's square lies just above it and covers its whole hemisphere,
  // so B = ρ π L (within 2 %, away from the edges).
  SceneDoc flat;
  std::string detail;
  ASSERT_EQ(content::parse_scene(R"({"materials": {"stone": {"color": [0.5, 0.5, 0.5]}},
      "objects": [{"name": "ground", "material": "stone",
                   "polygons": [{"p": [[-4, 0, -4], [-4, 0, 4], [4, 0, 4], [4, 0, -4]]}]}],
      "sky": {"radiance": [0.2, 0.2, 0.2]}})",
                                 "flat.json", flat, &detail),
            Error::Ok)
      << detail;
  const double expect = 0.5 * 3.14159265 * 0.2;
  EXPECT_NEAR(ground_mean(flat, solve_outdoor(flat), -2.0f, 2.0f, -2.0f, 2.0f), expect, 0.02 * expect);
  // Under the roof the ground sees less sky than in the open.
  const SceneDoc sky = outdoor(R"(, "sky": {"radiance": [0.2, 0.2, 0.2]})");
  const Solution s_sky = solve_outdoor(sky);
  const double open = ground_mean(sky, s_sky, 2.0f, 3.0f, -0.5f, 0.5f);
  EXPECT_LT(ground_mean(sky, s_sky, -0.3f, 0.3f, -0.3f, 0.3f), 0.85 * open) << "the roof hides the sky";
  // Sun and sky together: the light adds up, in the open and in the roof's shadow (the
  // sky's polygon casts no shadow on the sun's light).
  const SceneDoc sun = outdoor(R"(, "sun": {"direction": [0, 2, 1], "irradiance": [4, 4, 4]})");
  const SceneDoc both = outdoor(R"(, "sky": {"radiance": [0.2, 0.2, 0.2]},
                                       "sun": {"direction": [0, 2, 1], "irradiance": [4, 4, 4]})");
  const Solution s_sun = solve_outdoor(sun), s_both = solve_outdoor(both);
  for (const float z : {0.0f, -1.0f}) {
    const double sum = ground_mean(sky, s_sky, 2.0f, 3.0f, z - 0.4f, z + 0.4f) +
                       ground_mean(sun, s_sun, 2.0f, 3.0f, z - 0.4f, z + 0.4f);
    EXPECT_NEAR(ground_mean(both, s_both, 2.0f, 3.0f, z - 0.4f, z + 0.4f), sum, 0.02 * sum) << z;
  }
  const double shade = ground_mean(sky, s_sky, -0.5f, 0.5f, -1.3f, -0.5f);
  EXPECT_NEAR(ground_mean(both, s_both, -0.5f, 0.5f, -1.3f, -0.5f), shade, 0.05 * shade + 0.01)
      << "in the roof's shadow only the sky lights the ground";
}

TEST(SunAndSky, BadLightsGetSpecificErrors) {
  const std::string base = R"({"materials": {"m": {}}, "objects": [{"material": "m",
      "polygons": [{"p": [[0, 0, 0], [0, 0, 1], [1, 0, 1], [1, 0, 0]]}]}])";
  struct Case {
    std::string lights, message;
  } cases[] = {
      {R"("sun": {"direction": [0, 0, 0], "irradiance": [1, 1, 1]})", "sun.direction: must not be zero"},
      {R"("sun": {"direction": [0, 1, 0]})", "sun: must be an object with \"direction\" and \"irradiance\""},
      {R"("sun": {"direction": [0, 1, 0], "irradiance": [1, -1, 1]})",
       "sun.irradiance: must not be negative"},
      {R"("sun": {"direction": [0, 1, 0], "irradiance": [1, 1, 1], "angular_diameter": 90})",
       "sun.angular_diameter: must be in"},
      {R"("sky": {"radiance": [1, 1]})", "sky.radiance: must be an array of 3 numbers"},
      {R"("sky": 3)", "sky: must be an object with \"radiance\""},
      {R"("radiosity": {"linking": "some"})", "radiosity.linking: must be \"all-pairs\" or \"rays\""},
      {R"("radiosity": {"link_rays": 3})", "radiosity.link_rays: must be in 16..65536"},
  };
  for (const Case& c : cases) {
    SceneDoc doc;
    std::string detail;
    EXPECT_EQ(content::parse_scene(base + ", " + c.lights + "}", "l.json", doc, &detail), Error::SceneInvalid)
        << c.lights;
    EXPECT_NE(detail.find("l.json: " + c.message), std::string::npos) << detail;
  }
}

TEST(ObjImportInAScene, MaterialsTexturesAndObjectsComeAcrossAndNamesMatchAnyCase) {
  triage::test::TempDir dir;
  // Two materials share one texture, named in another case than the file; one has a bump map.
  std::ofstream(dir / "hall.mtl") << "newmtl wall\nKd 0.8 0.6 0.4\nmap_Kd BRICK.PNG\nmap_bump brick-nml.png\n"
                                  << "newmtl floor\nKd 0.5 0.5 0.5\nmap_Kd brick.PNG\n";
  std::ofstream(dir / "hall.obj") << "mtllib hall.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\n"
                                  << "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n"
                                  << "g wall\nusemtl wall\nf 1/1 2/2 3/3 4/4\n"
                                  << "g floor\nusemtl floor\nf 1/1 5/2 6/3 2/4\n";
  const uint8_t px[4 * 3] = {200, 100, 50, 200, 100, 50, 100, 50, 25, 100, 50, 25};
  ASSERT_EQ(platform::write_png(dir / "brick.png", 2, 2, 3, px), Error::Ok);
  const std::string text = R"({"scene": "hall", "import": {"obj": "hall.obj", "prefix": "h"},
                               "sky": {"radiance": [0.1, 0.1, 0.1]}})";
  SceneDoc doc;
  std::string detail;
  std::vector<std::string> warnings;
  ASSERT_EQ(content::parse_scene(text, dir / "hall.json", doc, &detail, &warnings), Error::Ok) << detail;
  ASSERT_EQ(doc.source.textures.size(), 1u) << "one texture per file";
  EXPECT_EQ(doc.source.textures[0].name, "brick");
  const std::vector<std::string> objects = {"h.wall", "h.floor", "sky"};
  EXPECT_EQ(doc.source.objects, objects);
  ASSERT_EQ(doc.source.scene.polygons.size(), 3u);
  EXPECT_EQ(doc.source.scene.polygons[0].texture, 0u);
  EXPECT_EQ(doc.source.scene.polygons[1].texture, 0u);
  // Reflectance: Kd × the texture's mean (linear), as for the scene's own materials.
  EXPECT_GT(doc.source.scene.polygons[0].reflectance.r, doc.source.scene.polygons[0].reflectance.b);
  bool bump_warned = false;
  for (const std::string& w : warnings)
    bump_warned = bump_warned || w.find("bump or normal maps") != std::string::npos;
  EXPECT_TRUE(bump_warned);

  // A missing OBJ and a missing texture: their own errors, naming the file.
  std::ofstream(dir / "bad.mtl") << "newmtl m\nmap_Kd nothere.jpg\n";
  std::ofstream(dir / "bad.obj") << "mtllib bad.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\nusemtl m\nf 1 2 3\n";
  EXPECT_EQ(content::parse_scene(R"({"import": {"obj": "nope.obj"}})", dir / "a.json", doc, &detail),
            Error::FileNotFound);
  EXPECT_NE(detail.find("nope.obj"), std::string::npos) << detail;
  EXPECT_EQ(content::parse_scene(R"({"import": {"obj": "bad.obj"}})", dir / "b.json", doc, &detail),
            Error::FileNotFound);
  EXPECT_NE(detail.find("nothere.jpg"), std::string::npos) << detail;
  // "content:" names resolve in the content directory given.
  EXPECT_EQ(content::parse_scene(R"({"import": {"obj": "content:hall.obj"}})", "/elsewhere/c.json", doc,
                                 &detail, nullptr, dir.path.string()),
            Error::Ok)
      << detail;
}

TEST(CookRadiosity, AnElementTargetBelowThePolygonCountGivesTheRoots) {
  // Found on the Sponza (12 854 polygons) cooked with --elements 12000: the pack claimed
  // 12 000 default elements and showed 12 854, and the reader refused it as corrupt.
  const SceneDoc doc = outdoor(R"(, "sun": {"direction": [0, 2, 1], "irradiance": [4, 4, 4]})");
  content::RadiosityCook params;
  params.solver.bf_epsilon = 2e-4f;
  params.solver.parallel = platform::parallel_for();
  params.elements = 1;
  content::CookedRadiosity r;
  std::string detail;
  ASSERT_EQ(content::cook_radiosity(doc.source, {}, params, r, &detail), Error::Ok) << detail;
  ASSERT_GT(r.leaf_count, doc.source.scene.polygons.size()) << "the sun's shadow refined the ground";
  EXPECT_EQ(r.default_elements, doc.source.scene.polygons.size());
  EXPECT_EQ(r.default_mesh.elements.size(), size_t(r.default_elements));
}
