// Radiosity cook and mesh simplification on the built-in cornell scene (targets: cook the
// ~40 000-element scene in under 60 s on this 2-core machine; simplify 40 000 elements to
// any N in under 50 ms). Needs ../shared/content/cornellbox. And initial linking, all pairs
// against rays, as the polygon count grows (the tiled box): all pairs grows as n², rays as n.
#include <benchmark/benchmark.h>

#include <memory>

#include "support/radiosity_scenes.h"
#include "triage/content/scene_cook.h"
#include "triage/platform/threads.h"

using namespace triage;
using namespace triage::content;

namespace {
std::unique_ptr<content::CookedRadiosity> g_cornell;

const content::CookedRadiosity* cornell(benchmark::State& state) {
  if (g_cornell) return g_cornell.get();
  content::SceneSource src;
  std::string detail;
  if (content::build_cornell(TRIAGE_SHARED_CONTENT_DIR, src, &detail) != Error::Ok) {
    state.SkipWithError(("no Cornell box: " + detail).c_str());
    return nullptr;
  }
  std::vector<std::vector<GreyImage>> elev;  // level 0 only: the band masking stops there
  for (const auto& t : src.textures) elev.push_back({elevation_map(luminance_image(t.image))});
  content::RadiosityCook params;
  params.solver.bf_epsilon = 3.8e-6f;
  params.solver.parallel = platform::parallel_for();
  g_cornell = std::make_unique<content::CookedRadiosity>();
  content::cook_radiosity(src, elev, params, *g_cornell, &detail);
  return g_cornell.get();
}

void BM_CookCornell(benchmark::State& state) {
  for (auto _ : state) {
    g_cornell.reset();
    const content::CookedRadiosity* r = cornell(state);
    if (!r) return;
    state.counters["leaves"] = double(r->leaf_count);
    state.counters["links"] = double(r->stats.link_count);
  }
}

void BM_SimplifyTo(benchmark::State& state) {
  const content::CookedRadiosity* r = cornell(state);
  if (!r) return;
  const size_t n = size_t(state.range(0));
  for (auto _ : state) {
    const size_t k = simplify::collapses_for(r->leaf_count, n);
    std::vector<uint32_t> shown = simplify::displayed_elements(r->elements, r->order[1], k);
    simplify::DisplayedMesh mesh = simplify::vertex_radiosity(r->elements, r->polygons, shown);
    benchmark::DoNotOptimize(mesh.corner_radiosity.data());
  }
  state.counters["leaves"] = double(r->leaf_count);
}
// Initial linking and one solve, no refinement: range(0) = 0 all pairs, 1 rays (256 a
// polygon); range(1) = tiles per box edge (6 k² polygons).
void BM_InitialLinking(benchmark::State& state) {
  const radiosity::Scene scene = test::tiled_box(uint32_t(state.range(1)), glm::vec3(4.0f));
  radiosity::Params p;
  p.bf_epsilon = 1.0f;
  p.refine_passes = 1;
  p.linking = state.range(0) ? radiosity::Linking::Rays : radiosity::Linking::AllPairs;
  p.parallel = platform::parallel_for();
  for (auto _ : state) {
    const radiosity::Solution s = radiosity::solve(scene, p);
    state.counters["polygons"] = double(scene.polygons.size());
    state.counters["links"] = double(s.link_count);
  }
}
}  // namespace

BENCHMARK(BM_InitialLinking)
    ->Args({0, 8})
    ->Args({1, 8})
    ->Args({0, 16})
    ->Args({1, 16})
    ->Iterations(1)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_CookCornell)->Iterations(1)->Unit(benchmark::kSecond)->UseRealTime();
BENCHMARK(BM_SimplifyTo)->Arg(10000)->Arg(1000)->Arg(30000)->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
