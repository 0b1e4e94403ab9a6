// Perception precomputation cost: the elevation maps of every level plus the full S(m, j)
// table of one texture, as the content tool runs it per texture (issue: < 100 ms for 1024²
// on one core). The texture is made once, outside the timed loop.
#include <benchmark/benchmark.h>

#include "triage/content/elevation.h"
#include "triage/content/mip.h"
#include "triage/content/procedural.h"

using namespace triage;
using namespace triage::content;

namespace {
std::vector<ImageF> stored_chain(content::TextureKind kind, uint32_t size) {
  std::vector<ImageF> out;
  for (const ImageF& l : build_mip_chain(content::make_texture(kind, size, 1))) {
    const std::vector<uint8_t> enc = encode_srgb8(l);
    out.push_back(decode_srgb8(enc.data(), l.width, l.height));
  }
  return out;
}

void BM_SpatialTable(benchmark::State& state) {
  const auto kind = content::TextureKind(state.range(0));
  const uint32_t size = uint32_t(state.range(1));
  const std::vector<ImageF> chain = stored_chain(kind, size);
  for (auto _ : state) {
    SpatialTable t = compute_spatial_table(chain);
    benchmark::DoNotOptimize(t.spatial.data());
  }
  state.SetLabel(std::string(content::texture_kind_name(kind)) + " " + std::to_string(size) + "^2");
  state.counters["texels"] =
      benchmark::Counter(double(size) * size, benchmark::Counter::kIsIterationInvariantRate);
}

void BM_ElevationMapLevel0(benchmark::State& state) {
  const uint32_t size = uint32_t(state.range(0));
  const GreyImage lum = luminance_image(content::make_texture(content::TextureKind::Marble, size, 1));
  for (auto _ : state) {
    GreyImage e = elevation_map(lum);
    benchmark::DoNotOptimize(e.v.data());
  }
}
}  // namespace

BENCHMARK(BM_SpatialTable)
    ->Args({int(content::TextureKind::Tiles), 1024})
    ->Args({int(content::TextureKind::Painting), 1024})
    ->Args({int(content::TextureKind::Tiles), 512})
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ElevationMapLevel0)->Arg(1024)->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
