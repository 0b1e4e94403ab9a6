// The texture manager's per-frame costs (issue targets, one core): the allocator's decision
// for 1 000 and 10 000 textures × 11 levels (0.1 ms and 2 ms), from the gold standard and
// incrementally from the previous decision with slightly changed qualities; and the
// treatment of a 256×192 ID map (0.2 ms), with and without the quality estimate.
#include <benchmark/benchmark.h>

#include <cstdio>
#include <cstring>
#include <random>
#include <vector>

#include "triage/allocator.h"
#include "triage/content/pack_writer.h"
#include "triage/content/procedural.h"
#include "triage/pack_reader.h"
#include "triage/texture_manager.h"

using namespace triage;
using namespace triage::content;

namespace {

constexpr uint32_t kLevels = 11;  // 1024² down to 1²

struct Instances {
  std::vector<uint64_t> cost;               // [n][kLevels]
  std::vector<std::vector<float>> quality;  // variants, each [n][kLevels]
  uint64_t budget = 0;
};

// Sub-pyramid bytes of 1024² RGBA8; quality loss grows by a random factor per level above
// a random finest visible level; a quarter of the textures are invisible.
Instances make_instances(uint32_t n, uint32_t variants) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> w(0.1f, 2.0f), growth(1.5f, 3.5f), jitter(0.95f, 1.05f);
  std::uniform_int_distribution<uint32_t> finest(0, 5);
  Instances in;
  in.cost.resize(size_t(n) * kLevels);
  std::vector<float> base(size_t(n) * kLevels, 0.0f);
  uint64_t total = 0;
  for (uint32_t t = 0; t < n; ++t) {
    uint64_t c = 0;
    for (int j = int(kLevels) - 1; j >= 0; --j) {
      const uint64_t s = 1024u >> j;
      c += s * s * 4;
      in.cost[size_t(t) * kLevels + size_t(j)] = c;
    }
    total += in.cost[size_t(t) * kLevels];
    if (t % 4 == 3) continue;  // invisible
    const uint32_t v = finest(rng);
    const float a = w(rng) * 1e-4f, g = growth(rng);
    float loss = 0, step = a;
    for (uint32_t j = v + 1; j < kLevels; ++j) {
      loss += step;
      step *= g;
      base[size_t(t) * kLevels + j] = -loss;
    }
  }
  in.budget = total / 16;  // tight: visible levels must give way too
  for (uint32_t k = 0; k < variants; ++k) {
    std::vector<float> q = base;
    for (float& x : q) x *= jitter(rng);
    in.quality.push_back(std::move(q));
  }
  return in;
}

struct Arena {
  std::vector<uint8_t> memory;
  LinearArena arena;
  explicit Arena(size_t bytes) : memory(bytes) { arena.reset_memory(memory.data(), memory.size()); }
};

void decide(ResourceAllocator& a, const Instances& in, const std::vector<float>& q, uint32_t n,
            const uint32_t* seed, uint32_t* choice, AllocationResult* r) {
  (void)a.begin(n);
  for (uint32_t t = 0; t < n; ++t)
    (void)a.set_action(t, 0, kLevels, in.cost.data() + size_t(t) * kLevels, q.data() + size_t(t) * kLevels);
  (void)a.decide(in.budget, seed, choice, r);
}

void BM_AllocatorFromGold(benchmark::State& state) {
  const uint32_t n = uint32_t(state.range(0));
  const Instances in = make_instances(n, 1);
  Arena mem(size_t(n) * 512 + (1 << 20));
  ResourceAllocator a;
  (void)a.init(mem.arena, n);
  std::vector<uint32_t> choice(n);
  AllocationResult r;
  for (auto _ : state) {
    decide(a, in, in.quality[0], n, nullptr, choice.data(), &r);
    benchmark::DoNotOptimize(choice.data());
  }
  state.counters["heap_ops"] = r.heap_ops;
  state.counters["gap_bound"] = r.gap_bound;
  state.counters["Q"] = r.quality;
}

void BM_AllocatorIncremental(benchmark::State& state) {
  const uint32_t n = uint32_t(state.range(0));
  const Instances in = make_instances(n, 16);
  Arena mem(size_t(n) * 512 + (1 << 20));
  ResourceAllocator a;
  (void)a.init(mem.arena, n);
  std::vector<uint32_t> choice(n);
  AllocationResult r;
  decide(a, in, in.quality[0], n, nullptr, choice.data(), &r);
  size_t k = 0;
  uint64_t ops = 0, decisions = 0;
  for (auto _ : state) {
    decide(a, in, in.quality[++k % in.quality.size()], n, choice.data(), choice.data(), &r);
    ops += r.heap_ops;
    ++decisions;
    benchmark::DoNotOptimize(choice.data());
  }
  state.counters["heap_ops"] = double(ops) / double(decisions ? decisions : 1);
}

// A pack of 64 textures of 128² (8 levels) and a 256×192 ID map over 4 objects each.
struct TreatFixture {
  std::vector<uint8_t> bytes;
  MemorySource src{nullptr, 0};
  Arena mem{16 << 20};
  PackReader reader;
  std::vector<DrawPair> pairs;
  std::vector<uint32_t> px;
  TreatFixture() {
    content::PackBuilder b;
    for (uint32_t t = 0; t < 64; ++t) {
      content::CookedTexture ct;
      char name[16];
      std::snprintf(name, sizeof name, "t%u", t);
      (void)content::cook_texture(name, content::make_texture(content::kAllTextureKinds[t % 9], 128, t), ct);
      (void)b.add_texture(std::move(ct));
    }
    bytes = b.build();
    src = MemorySource(bytes.data(), bytes.size());
    EngineDesc d;
    (void)reader.open(src, mem.arena, resolve_desc(d).value);
    for (uint32_t o = 0; o < 256; ++o) pairs.push_back(DrawPair{o % 64, o});
    std::mt19937 rng(1);
    px.resize(size_t(256) * 192 * 4);
    for (uint32_t i = 0; i < 256 * 192; ++i) {
      const uint32_t pair = (i / 37 + (i / 256) / 11) % 256;  // patches
      const float level = float((i / 512) % 6) + 0.3f, light = 0.2f + 0.001f * float(i % 300);
      px[i * 4 + 0] = pair + 1;
      px[i * 4 + 1] = pair + 1;
      std::memcpy(&px[i * 4 + 2], &level, 4);
      std::memcpy(&px[i * 4 + 3], &light, 4);
    }
  }
};

void BM_IdMapTreatment(benchmark::State& state) {
  static TreatFixture f;
  TextureManager m;
  TextureManagerOptions o;
  o.pool_bytes = 1 << 20;
  (void)m.init(f.mem.arena, f.reader, f.pairs.data(), uint32_t(f.pairs.size()), 256, o);
  const bool estimate = state.range(0) != 0;
  for (auto _ : state) {
    (void)m.treat(f.px.data(), 256 * 192);
    if (estimate) m.estimate_quality();
    benchmark::DoNotOptimize(m.view(0).pixels);
  }
  state.SetLabel(estimate ? "treat + quality estimate, 64 textures on 256 objects" : "treat, 256 pairs");
}

}  // namespace

BENCHMARK(BM_AllocatorFromGold)->Arg(1000)->Arg(10000)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_AllocatorIncremental)->Arg(1000)->Arg(10000)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_IdMapTreatment)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);
BENCHMARK_MAIN();
