// After initialisation the frame loop makes no heap allocation (STYLE.md §4, §11). The
// counter interposes operator new and malloc in this test binary.
#include <gtest/gtest.h>

#include "support/alloc_counter.h"
#include "support/test_images.h"
#include "triage/containers.h"
#include "triage/engine_core.h"
#include "triage/pack_reader.h"
#include "triage/platform/clock.h"
#include "triage/scheduler.h"

using namespace triage;
using namespace triage::content;
using triage::test::AllocCounter;

namespace {
// Makes the pointer escape so the optimiser cannot elide a new/delete or malloc/free pair.
void escape(void* p) { asm volatile("" : : "g"(p) : "memory"); }

struct BusyTask : TimeSliceTask {
  uint64_t work = 0;
  TaskStatus step(const SliceContext& ctx) override {
    for (int i = 0; i < 64 && ctx.has_time(); ++i) work += uint64_t(i);
    return TaskStatus::Continue;
  }
};
}  // namespace

TEST(AllocCounter, SeesAnAllocationAddedOnPurpose) {
  AllocCounter::start();
  int* p = new int(42);
  escape(p);
  delete p;
  EXPECT_GE(AllocCounter::stop(), 1u);
  if (AllocCounter::counts_malloc()) {
    AllocCounter::start();
    void* m = std::malloc(64);
    escape(m);
    std::free(m);
    EXPECT_GE(AllocCounter::stop(), 1u);
  }
}

TEST(AllocCounter, SeesAHiddenVectorGrowth) {
  std::vector<int> v;
  AllocCounter::start();
  for (int i = 0; i < 100; ++i) v.push_back(i);
  EXPECT_GE(AllocCounter::stop(), 1u);
}

TEST(FrameLoop, SteadyStateMakesNoHeapAllocation) {
  const std::vector<uint8_t> pack_bytes = test::make_pack({{64, 64}, {37, 19}});
  ASSERT_FALSE(pack_bytes.empty());
  EngineDesc desc;
  desc.frame_arena_bytes = 1 << 20;
  desc.persistent_arena_bytes = 2 << 20;
  desc.texture_pool_bytes = 1 << 20;
  desc.upload_bytes_per_frame = 64 << 10;
  EngineCore engine;
  ASSERT_EQ(engine.init(desc, platform::monotonic_clock()), Error::Ok);
  MemorySource source(pack_bytes.data(), pack_bytes.size());
  PackReader pack;
  ASSERT_EQ(pack.open(source, engine.persistent_arena(), engine.desc()), Error::Ok);
  BusyTask task;
  TimeSliceScheduler scheduler;  // the frame's time-sliced work, as the residency controller runs it
  scheduler.init(engine.clock(), uint64_t(engine.desc().allocator_slice_us) * 1000u);
  ASSERT_EQ(scheduler.add(&task), Error::Ok);

  // Warm-up frame (anything lazily initialised happens here), then the counted frames.
  uint64_t checksum = 0;
  auto frame = [&](int f) {
    engine.begin_frame();
    LinearArena& fa = engine.frame_arena();
    FixedArray<uint32_t> visible;
    ASSERT_EQ(visible.init(fa, 256), Error::Ok);
    BinaryHeap<float> heap;
    ASSERT_EQ(heap.init(fa, 256), Error::Ok);
    HashMap<uint32_t, float> coverage;
    ASSERT_EQ(coverage.init(fa, 256), Error::Ok);
    for (uint32_t i = 0; i < 200; ++i) {
      ASSERT_EQ(visible.push_back(i), Error::Ok);
      ASSERT_EQ(heap.push(float((i * 7919u + uint32_t(f)) % 1000)), Error::Ok);
      ASSERT_EQ(coverage.insert(i * 13u, float(i)), Error::Ok);
    }
    while (!heap.empty()) checksum += uint64_t(heap.pop());
    // Stream one level per frame from the pack under the budgets.
    const uint32_t tex = uint32_t(f) % pack.texture_count();
    const uint32_t level = uint32_t(f) % pack.texture(tex).level_count;
    const pack::LevelRecord& lv = pack.level(tex, level);
    ASSERT_EQ(engine.upload().take(lv.raw_bytes), Error::Ok);
    ASSERT_EQ(engine.texture_pool().take(lv.raw_bytes), Error::Ok);
    void* dst = fa.allocate(lv.raw_bytes, 16);
    ASSERT_NE(dst, nullptr);
    ASSERT_EQ(pack.read_level(tex, level, dst, lv.raw_bytes, fa), Error::Ok);
    checksum += static_cast<uint8_t*>(dst)[0];
    engine.texture_pool().give(lv.raw_bytes);
    scheduler.run_frame();
    engine.end_frame();
  };
  frame(0);
  AllocCounter::start();
  for (int f = 1; f <= 500; ++f) frame(f);
  const uint64_t allocations = AllocCounter::stop();
  EXPECT_EQ(allocations, 0u) << "the frame loop allocated from the heap";
  EXPECT_GT(checksum, 0u);
  EXPECT_EQ(engine.frame_index(), 501u);
}
