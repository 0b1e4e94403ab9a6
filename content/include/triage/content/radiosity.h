// Hierarchical radiosity (Hanrahan, Salzman & Aupperle 1991) for the content tool: the
// paper's global-illumination process (§4.3, METHOD.md §5), computed offline. Each input
// polygon (quad or triangle) carries a quadtree of elements; links between elements carry
// form factors with visibility; gather, push-pull, iterate, refine. No GL and no OS calls:
// parallelism comes through an injected ParallelFor (platform/threads.h supplies one). Rays
// (links, visibility) go through Intel Embree 3 (content/src/ray_scene.h).
// The mesh it produces (polygons, the element quadtree) is the engine's: triage/mesh.h.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "triage/mesh.h"
#include "triage/parallel.h"

namespace triage::content::radiosity {

using mesh::Element;
using mesh::element_uv_bounds;
using mesh::InputPolygon;
using mesh::interpolate_corners;
using mesh::kNone;
using mesh::luma;
using mesh::polygon_area;
using mesh::polygon_normal;
using mesh::polygon_point;
using mesh::polygon_uv;

struct Scene {
  std::vector<InputPolygon> polygons;
};

// One interaction between two elements, both directions: a receives F_ab · vis · B_b and
// b receives F_ba · vis · B_a. Both form factors are integrated from their own receiver's
// samples, so that each receiver's links sum to its true solid-angle coverage (a closed box
// then conserves energy); reciprocity A_a F_ab = A_b F_ba holds to the sampling accuracy.
struct Interaction {
  uint32_t a = 0, b = 0;
  float f_ab = 0.0f;
  float f_ba = 0.0f;
  float visibility = 1.0f;
  // Spread (max - min) of the point form factor over each receiver's samples: how far the
  // link's "uniform over the receiver" assumption is off (the refinement oracle uses it).
  float spread_ab = 0.0f;
  float spread_ba = 0.0f;
  // [ours] A Monte Carlo link (Params::linking == Rays): f_ab and f_ba are the fractions of
  // each side's cosine-distributed rays that hit the other (visibility included, so
  // `visibility` is 1 and the spreads 0); it is never refined.
  bool sampled = false;
};

struct Progress {
  // "linking" (rays cast for the initial links), "refining" (the initial links' refinement,
  // one call per level) or "solving" (one call per solver iteration).
  const char* stage = "solving";
  float fraction = 0.0f;   // of the stage (linking: polygons done; else 0)
  uint32_t pass = 0;       // refinement pass
  uint32_t iteration = 0;  // solver iteration within the pass
  size_t links = 0;        // interactions
  size_t elements = 0;     // leaves
  float residual = 0.0f;   // max change of B this iteration, relative to the largest B
};

// How the initial links are found. AllPairs evaluates every pair of root polygons that face
// each other: exact, but O(n²) in the polygon count. Rays (for scenes of thousands of
// polygons) casts `link_rays` cosine-distributed rays from each polygon: the pairs a ray
// connects are the only candidates; a pair whose unoccluded form factor (from either
// polygon's centre) would take at least `exact_link_rays` of the R rays is evaluated and
// refined like any other (such a pair is found all but surely), the rest stay Monte Carlo
// links at the root level (unbiased, visibility included, each receiver's form factors
// summing to the fraction of its rays that hit something). Emitters are always linked to
// every polygon they face, as in AllPairs: direct light gets exact form factors and shadows.
enum class Linking : uint32_t { AllPairs = 0, Rays = 1 };

struct Params {
  // Refine a link while the error of treating it as uniform over its receiver,
  //   A_r · Y(B_s) · (spread of F over the receiver's samples + 2 F min(vis, 1 - vis)),
  // exceeds bf_epsilon × the scene's emitted power (a BF criterion on the link's error
  // rather than its total: gradients and shadow boundaries refine, uniform transfers do
  // not), and the receiver exceeds min_area × the scene's total area. Relative, so one
  // setting serves any scene scale.
  float bf_epsilon = 2e-5f;
  float min_area = 2e-5f;
  uint32_t refine_passes = 4;        // refinement passes, each followed by a solve
  uint32_t max_iterations = 60;      // per solve
  float tolerance = 1e-4f;           // solve converged when the relative residual is below it
  uint32_t form_factor_samples = 2;  // per axis per element: 2 -> 2x2 points on each side
  Linking linking = Linking::AllPairs;
  uint32_t link_rays = 256;       // per root polygon (Linking::Rays)
  float exact_link_rays = 16.0f;  // (Linking::Rays) see Linking
  uint32_t seed = 1;              // of the rays; the same seed gives the same solution
  // Each pass after the first updates a leaf's closure by the links its ancestors gained and
  // lost; true recomputes every leaf in full (slower: the reference the update is tested by).
  bool closure_from_scratch = false;
  ParallelFor parallel{};
  void (*progress)(const Progress&, void* user) = nullptr;
  void* progress_user = nullptr;
};

struct Solution {
  std::vector<Element> elements;  // elements[i] for i < polygon count are the roots
  uint32_t root_count = 0;
  size_t leaf_count = 0;
  size_t link_count = 0;
  size_t sampled_links = 0;  // of link_count, Monte Carlo links (Linking::Rays)
  uint64_t link_rays_cast = 0;
  uint32_t passes = 0;
  uint32_t iterations = 0;  // total solver iterations
  float residual = 0.0f;
  std::vector<glm::vec3> irradiance;  // per element: H, so B = E + rho H (for energy checks)
  std::vector<Interaction> links;     // the final link set
  std::string error;                  // not empty: the solve could not run (the ray tracer did not start)
};

// Form factor from element a to element b; `spread` (optional) receives max - min of the
// point form factor over a's samples.
// Form factor from element a to element b (fraction of the energy leaving a that arrives at
// b), without visibility: the mean over samples × samples points of a of the exact
// point-to-polygon form factor to b (Lambert's contour integral, b clipped to the sample's
// hemisphere). [ours] It replaces METHOD.md's disc approximation
// cosθ_a cosθ_b A_b / (π r² + A_b): exact per point, it sums to 1 over a closed scene.
float form_factor(const Scene& scene, const Element& a, const Element& b, uint32_t samples,
                  float* spread = nullptr);

Solution solve(const Scene& scene, const Params& params = {});

}  // namespace triage::content::radiosity
