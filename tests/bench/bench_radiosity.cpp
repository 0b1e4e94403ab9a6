// Radiosity cook and mesh simplification on the built-in cornell scene (targets: cook the
// ~40 000-element scene in under 60 s on this 2-core machine; simplify 40 000 elements to
// any N in under 50 ms). Needs ../shared/content/cornellbox.
#include <benchmark/benchmark.h>

#include <memory>

#include "scene_cook.h"
#include "triage/platform/threads.h"

using namespace triage;

namespace {
std::unique_ptr<cook::CookedRadiosity> g_cornell;

const cook::CookedRadiosity* cornell(benchmark::State& state) {
  if (g_cornell) return g_cornell.get();
  cook::SceneSource src;
  std::string detail;
  if (cook::build_cornell(TRIAGE_SHARED_CONTENT_DIR, src, &detail) != Error::Ok) {
    state.SkipWithError(("no Cornell box: " + detail).c_str());
    return nullptr;
  }
  std::vector<GreyImage> elev;
  for (const auto& t : src.textures) elev.push_back(elevation_map(luminance_image(t.image)));
  cook::RadiosityCook params;
  params.solver.bf_epsilon = 3.8e-6f;
  params.solver.parallel = platform::parallel_for();
  g_cornell = std::make_unique<cook::CookedRadiosity>();
  cook::cook_radiosity(src, elev, params, *g_cornell, &detail);
  return g_cornell.get();
}

void BM_CookCornell(benchmark::State& state) {
  for (auto _ : state) {
    g_cornell.reset();
    const cook::CookedRadiosity* r = cornell(state);
    if (!r) return;
    state.counters["leaves"] = double(r->leaf_count);
    state.counters["links"] = double(r->stats.link_count);
  }
}

void BM_SimplifyTo(benchmark::State& state) {
  const cook::CookedRadiosity* r = cornell(state);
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
}  // namespace

BENCHMARK(BM_CookCornell)->Iterations(1)->Unit(benchmark::kSecond)->UseRealTime();
BENCHMARK(BM_SimplifyTo)->Arg(10000)->Arg(1000)->Arg(30000)->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
