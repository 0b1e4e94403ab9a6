// Foundation: arena, pools, budgets, containers, scheduler, engine description.
#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <unordered_map>
#include <vector>

#include "triage/arena.h"
#include "triage/budget.h"
#include "triage/containers.h"
#include "triage/engine_core.h"
#include "triage/engine_desc.h"
#include "triage/pool.h"
#include "triage/scheduler.h"

using namespace triage;

namespace {
struct FakeClock {
  uint64_t t = 0;
  static uint64_t now(void* self) { return static_cast<FakeClock*>(self)->t; }
  Clock clock() { return Clock{&FakeClock::now, this}; }
};
}  // namespace

TEST(Arena, AlignsAndRefusesWhenFull) {
  alignas(64) uint8_t mem[256];
  LinearArena a(mem, sizeof mem);
  void* p = a.allocate(1, 1);
  ASSERT_NE(p, nullptr);
  void* q = a.allocate(8, 64);
  ASSERT_NE(q, nullptr);
  EXPECT_EQ(reinterpret_cast<uintptr_t>(q) % 64, 0u);
  EXPECT_EQ(a.used(), 72u);
  const size_t before = a.used();
  EXPECT_EQ(a.allocate(1000), nullptr) << "a full arena returns nullptr";
  EXPECT_EQ(a.used(), before) << "a failed allocation changes nothing";
  EXPECT_NE(a.allocate(a.remaining(), 1), nullptr) << "exactly the remaining bytes fit";
  EXPECT_EQ(a.remaining(), 0u);
  EXPECT_EQ(a.allocate(1, 1), nullptr);
  a.reset();
  EXPECT_EQ(a.used(), 0u);
  EXPECT_EQ(a.peak(), 256u) << "the peak survives a reset";
}

TEST(Arena, ScopeRewinds) {
  alignas(16) uint8_t mem[1024];
  LinearArena a(mem, sizeof mem);
  ASSERT_NE(a.allocate(100), nullptr);
  const size_t outer = a.used();
  {
    ArenaScope s(a);
    ASSERT_NE(a.allocate(500), nullptr);
    EXPECT_GT(a.used(), outer);
  }
  EXPECT_EQ(a.used(), outer);
}

TEST(Arena, ArrayIsValueInitialisedAndOverflowSafe) {
  alignas(16) uint8_t mem[1024];
  std::fill(std::begin(mem), std::end(mem), uint8_t(0xAB));
  LinearArena a(mem, sizeof mem);
  int* v = a.allocate_array<int>(16);
  ASSERT_NE(v, nullptr);
  for (int i = 0; i < 16; ++i) EXPECT_EQ(v[i], 0);
  EXPECT_EQ(a.allocate_array<uint64_t>(SIZE_MAX / 4), nullptr) << "size overflow is refused";
}

struct Thing {
  int value = 0;
};
struct ThingTag {};

TEST(Pool, PoolOfThreeRejectsTheFourth) {
  alignas(16) uint8_t mem[4096];
  LinearArena a(mem, sizeof mem);
  Pool<Thing, ThingTag> pool;
  ASSERT_EQ(pool.init(a, 3), Error::Ok);
  Result<Handle<ThingTag>> h[4];
  for (int i = 0; i < 3; ++i) {
    h[i] = pool.acquire();
    ASSERT_TRUE(h[i].ok());
    EXPECT_TRUE(h[i].value.valid());
  }
  h[3] = pool.acquire();
  EXPECT_EQ(h[3].error, Error::PoolFull);
  EXPECT_FALSE(h[3].value.valid()) << "a full pool gives the invalid handle";
  EXPECT_EQ(pool.live(), 3u);
}

TEST(Pool, ReuseBumpsGenerationAndStaleHandleIsRejected) {
  alignas(16) uint8_t mem[4096];
  LinearArena a(mem, sizeof mem);
  Pool<Thing, ThingTag> pool;
  ASSERT_EQ(pool.init(a, 1), Error::Ok);
  const Handle<ThingTag> first = pool.acquire().value;
  pool.get(first)->value = 7;
  ASSERT_EQ(pool.release(first), Error::Ok);
  const Handle<ThingTag> second = pool.acquire().value;
  EXPECT_EQ(first.slot(), second.slot()) << "the freed slot is reused";
  EXPECT_EQ(second.generation(), first.generation() + 1);
  EXPECT_NE(first, second);
  EXPECT_EQ(pool.get(first), nullptr) << "a stale handle is never dereferenced";
  EXPECT_EQ(pool.release(first), Error::StaleHandle);
  ASSERT_NE(pool.get(second), nullptr);
  EXPECT_EQ(pool.get(second)->value, 0) << "a reused slot starts fresh";
  EXPECT_EQ(pool.get(Handle<ThingTag>{}), nullptr) << "handle 0 is invalid";
  EXPECT_EQ(pool.release(second), Error::Ok);
  EXPECT_EQ(pool.release(second), Error::StaleHandle) << "double release is caught";
}

TEST(Pool, GenerationWrapsWithoutProducingHandleZero) {
  alignas(16) uint8_t mem[4096];
  LinearArena a(mem, sizeof mem);
  Pool<Thing, ThingTag> pool;
  ASSERT_EQ(pool.init(a, 1), Error::Ok);
  for (int i = 0; i < 70000; ++i) {
    Handle<ThingTag> h = pool.acquire().value;
    ASSERT_TRUE(h.valid());
    ASSERT_NE(h.generation(), 0u);
    ASSERT_EQ(pool.release(h), Error::Ok);
  }
}

TEST(Pool, InitRefusesImpossibleSizes) {
  alignas(16) uint8_t mem[64];
  LinearArena a(mem, sizeof mem);
  Pool<Thing, ThingTag> pool;
  EXPECT_EQ(pool.init(a, 0), Error::InvalidArgument);
  EXPECT_EQ(pool.init(a, 70000), Error::InvalidArgument);
  EXPECT_EQ(pool.init(a, 1000), Error::ArenaFull);
}

TEST(Budget, TakeOverLimitFailsAndLeavesStateUnchanged) {
  Budget b("texture_pool_bytes", 100, Error::TexturePoolFull);
  EXPECT_EQ(b.take(60), Error::Ok);
  EXPECT_EQ(b.take(41), Error::TexturePoolFull);
  EXPECT_EQ(b.used(), 60u);
  EXPECT_EQ(b.peak(), 60u);
  EXPECT_EQ(b.take(40), Error::Ok) << "exactly the limit fits";
  EXPECT_EQ(b.used(), 100u);
  EXPECT_EQ(b.take(1), Error::TexturePoolFull);
  EXPECT_EQ(b.take(UINT64_MAX), Error::TexturePoolFull) << "no overflow on a huge take";
  b.give(70);
  EXPECT_EQ(b.used(), 30u);
  EXPECT_EQ(b.peak(), 100u) << "the peak is kept";
  EXPECT_STREQ(b.name(), "texture_pool_bytes");
}

TEST(Budget, PerFrameResetKeepsPeak) {
  Budget up("upload_bytes_per_frame", 10, Error::UploadBudgetExceeded);
  EXPECT_EQ(up.take(9), Error::Ok);
  up.reset_use();
  EXPECT_EQ(up.used(), 0u);
  EXPECT_EQ(up.peak(), 9u);
  EXPECT_EQ(up.take(11), Error::UploadBudgetExceeded);
}

TEST(FixedArray, RefusesPastCapacity) {
  alignas(16) uint8_t mem[1024];
  LinearArena a(mem, sizeof mem);
  FixedArray<int> v;
  ASSERT_EQ(v.init(a, 3), Error::Ok);
  EXPECT_EQ(v.push_back(1), Error::Ok);
  EXPECT_EQ(v.push_back(2), Error::Ok);
  EXPECT_EQ(v.push_back(3), Error::Ok);
  EXPECT_EQ(v.push_back(4), Error::ContainerFull);
  EXPECT_EQ(v.size(), 3u);
  v.swap_remove(0);
  EXPECT_EQ(v.size(), 2u);
  EXPECT_EQ(v[0], 3);
}

TEST(BinaryHeap, PopsInOrderAgainstSort) {
  alignas(16) uint8_t mem[1 << 16];
  LinearArena a(mem, sizeof mem);
  BinaryHeap<int> h;
  ASSERT_EQ(h.init(a, 1000), Error::Ok);
  std::mt19937 rng(3);
  std::vector<int> ref;
  for (int i = 0; i < 1000; ++i) {
    const int v = int(rng() % 500);
    ASSERT_EQ(h.push(v), Error::Ok);
    ref.push_back(v);
  }
  EXPECT_EQ(h.push(1), Error::ContainerFull);
  std::sort(ref.begin(), ref.end(), std::greater<int>());
  for (int v : ref) ASSERT_EQ(h.pop(), v);
  EXPECT_TRUE(h.empty());
}

TEST(BinaryHeap, BulkBuildPopsInOrder) {
  alignas(16) uint8_t mem[1 << 16];
  LinearArena a(mem, sizeof mem);
  BinaryHeap<int> h;
  ASSERT_EQ(h.init(a, 777), Error::Ok);
  std::mt19937 rng(4);
  std::vector<int> ref;
  for (int i = 0; i < 777; ++i) {
    const int v = int(rng() % 300);
    ASSERT_EQ(h.push_unordered(v), Error::Ok);
    ref.push_back(v);
  }
  EXPECT_EQ(h.push_unordered(1), Error::ContainerFull);
  h.make_heap();
  std::sort(ref.begin(), ref.end(), std::greater<int>());
  for (int v : ref) ASSERT_EQ(h.pop(), v);
}

TEST(BinaryHeap, CustomOrderGivesMinHeap) {
  alignas(16) uint8_t mem[4096];
  LinearArena a(mem, sizeof mem);
  BinaryHeap<float, std::greater<float>> h;
  ASSERT_EQ(h.init(a, 8), Error::Ok);
  for (float v : {3.f, 1.f, 2.f}) ASSERT_EQ(h.push(v), Error::Ok);
  EXPECT_EQ(h.pop(), 1.f);
  EXPECT_EQ(h.pop(), 2.f);
}

TEST(HashMap, MatchesStdUnorderedMapUnderChurn) {
  std::vector<uint8_t> mem(1 << 20);
  LinearArena a(mem.data(), mem.size());
  HashMap<uint32_t, uint32_t> m;
  ASSERT_EQ(m.init(a, 500), Error::Ok);
  std::unordered_map<uint32_t, uint32_t> ref;
  std::mt19937 rng(7);
  for (int i = 0; i < 20000; ++i) {
    const uint32_t k = rng() % 700;
    if (rng() % 3 == 0) {
      EXPECT_EQ(m.erase(k), ref.erase(k) == 1);
    } else if (ref.size() < 500 || ref.count(k)) {
      ASSERT_EQ(m.insert(k, uint32_t(i)), Error::Ok);
      ref[k] = uint32_t(i);
    }
    ASSERT_EQ(m.size(), ref.size());
  }
  for (uint32_t k = 0; k < 700; ++k) {
    const uint32_t* v = m.find(k);
    auto it = ref.find(k);
    ASSERT_EQ(v != nullptr, it != ref.end()) << "key " << k;
    if (v) {
      EXPECT_EQ(*v, it->second);
    }
  }
}

TEST(HashMap, RefusesInsertPastCapacity) {
  std::vector<uint8_t> mem(1 << 16);
  LinearArena a(mem.data(), mem.size());
  HashMap<uint64_t, int> m;
  ASSERT_EQ(m.init(a, 10), Error::Ok);
  size_t inserted = 0;
  Error last = Error::Ok;
  for (uint64_t k = 0; k < 1000 && last == Error::Ok; ++k) {
    last = m.insert(k, 1);
    if (last == Error::Ok) ++inserted;
  }
  EXPECT_EQ(last, Error::ContainerFull);
  EXPECT_GE(inserted, 10u);
  EXPECT_EQ(inserted, m.max_items());
  EXPECT_EQ(m.insert(0, 5), Error::Ok) << "overwriting an existing key still works when full";
  EXPECT_EQ(*m.find(0), 5);
}

namespace {
// Wants `units` units of work, each costing `unit_ns` of fake time.
struct CountingTask : TimeSliceTask {
  FakeClock* clock;
  int units;
  uint64_t unit_ns;
  int steps = 0;
  CountingTask(FakeClock* c, int u, uint64_t ns) : clock(c), units(u), unit_ns(ns) {}
  TaskStatus step(const SliceContext& ctx) override {
    ++steps;
    do {
      clock->t += unit_ns;
      if (--units == 0) return TaskStatus::Done;
    } while (ctx.has_time());
    return TaskStatus::Continue;
  }
};
}  // namespace

TEST(Scheduler, TaskThatWantsTenSlicesGetsTenFrames) {
  FakeClock fc;
  TimeSliceScheduler s;
  s.init(fc.clock(), 1000);
  CountingTask t(&fc, 10, 1000);  // each unit is a whole slice
  ASSERT_EQ(s.add(&t), Error::Ok);
  int frames = 0;
  while (s.active_tasks() > 0 && frames < 100) {
    s.run_frame();
    ++frames;
  }
  EXPECT_EQ(frames, 10);
  EXPECT_EQ(t.steps, 10);
  EXPECT_EQ(s.stats().overrun_frames, 0u);
  EXPECT_EQ(s.stats().max_frame_ns, 1000u);
}

TEST(Scheduler, CheapUnitsShareOneSliceAndTimeIsCapped) {
  FakeClock fc;
  TimeSliceScheduler s;
  s.init(fc.clock(), 1000);
  CountingTask t(&fc, 35, 100);  // 10 units fit a slice
  ASSERT_EQ(s.add(&t), Error::Ok);
  int frames = 0;
  while (s.active_tasks() > 0) {
    s.run_frame();
    ++frames;
    EXPECT_LE(s.stats().last_frame_ns, 1000u);
  }
  EXPECT_EQ(frames, 4);  // 10 + 10 + 10 + 5
}

TEST(Scheduler, SecondTaskRunsNextFrameWhenFirstUsesTheSlice) {
  FakeClock fc;
  TimeSliceScheduler s;
  s.init(fc.clock(), 1000);
  CountingTask a(&fc, 100, 1000), b(&fc, 100, 1000);
  ASSERT_EQ(s.add(&a), Error::Ok);
  ASSERT_EQ(s.add(&b), Error::Ok);
  for (int f = 0; f < 10; ++f) s.run_frame();
  EXPECT_EQ(a.steps, 5) << "round robin: the tasks alternate";
  EXPECT_EQ(b.steps, 5);
  EXPECT_EQ(s.stats().overrun_frames, 0u);
}

TEST(Scheduler, UnitLongerThanSliceIsMeasuredAsOverrun) {
  FakeClock fc;
  TimeSliceScheduler s;
  s.init(fc.clock(), 1000);
  CountingTask t(&fc, 2, 5000);
  ASSERT_EQ(s.add(&t), Error::Ok);
  s.run_frame();
  EXPECT_EQ(s.stats().overrun_frames, 1u);
  EXPECT_EQ(s.stats().last_frame_ns, 5000u);
}

// One slice over a frame's several runs (issue 36: the residency controller runs its
// pipeline, streaming and environment maps before the draws and the streaming again after them,
// on one scheduler): each run steps only its phase's tasks, in what the frame's earlier runs
// left; time spent between the runs (the draws) is not the tasks'; each task's time is reported.
TEST(Scheduler, ThePhasesOfAFrameShareOneSlice) {
  constexpr uint32_t kBefore = 1, kAfter = 2;
  FakeClock fc;
  TimeSliceScheduler s;
  s.init(fc.clock(), 1000, /*ordered=*/true);
  CountingTask pipeline(&fc, 1000, 100), stream(&fc, 1000, 100);
  ASSERT_EQ(s.add(&pipeline, kBefore), Error::Ok);
  ASSERT_EQ(s.add(&stream, kBefore | kAfter), Error::Ok);
  s.begin_frame();
  s.run(kBefore);  // the pipeline takes the whole slice: the stream waits
  EXPECT_EQ(pipeline.steps, 1);
  EXPECT_EQ(stream.steps, 0);
  EXPECT_EQ(s.left_ns(), 0u);
  fc.t += 50'000;  // the draws
  s.run(kAfter);   // the first task of a run always steps once (one unit: no time left)
  EXPECT_EQ(pipeline.steps, 1) << "not in this phase";
  EXPECT_EQ(stream.steps, 1);
  s.end_frame();
  EXPECT_EQ(s.stats().last_frame_ns, 1100u) << "the draws are not the tasks' time";
  EXPECT_EQ(s.task_ns(&pipeline), 1000u);
  EXPECT_EQ(s.task_ns(&stream), 100u);
  // A task sees the phase it is stepped in (the residency pipeline dates a map by it); outside a
  // run there is none.
  struct PhaseSeen : TimeSliceTask {
    const TimeSliceScheduler* s = nullptr;
    uint32_t seen = 0;
    TaskStatus step(const SliceContext&) override {
      seen = s->running_phase();
      return TaskStatus::Continue;
    }
  } seer;
  TimeSliceScheduler p;
  p.init(fc.clock(), 1000);
  seer.s = &p;
  ASSERT_EQ(p.add(&seer, kBefore | kAfter), Error::Ok);
  p.begin_frame();
  p.run(kBefore);
  EXPECT_EQ(seer.seen, kBefore);
  EXPECT_EQ(p.running_phase(), 0u);
  p.run_until(kAfter, fc.t + 1000);
  EXPECT_EQ(seer.seen, kAfter);
  p.end_frame();
  EXPECT_EQ(p.running_phase(), 0u);
  // A cheap first run leaves the rest of the slice to the run after the draws.
  CountingTask cheap(&fc, 1000, 100);
  TimeSliceScheduler t;
  t.init(fc.clock(), 1000, true);
  struct OneUnit : TimeSliceTask {
    FakeClock* clock;
    explicit OneUnit(FakeClock* c) : clock(c) {}
    TaskStatus step(const SliceContext&) override {
      clock->t += 300;
      return TaskStatus::Continue;
    }
  } decide(&fc);
  ASSERT_EQ(t.add(&decide, kBefore), Error::Ok);
  ASSERT_EQ(t.add(&cheap, kAfter), Error::Ok);
  t.begin_frame();
  t.run(kBefore);
  EXPECT_EQ(t.left_ns(), 700u);
  fc.t += 50'000;
  t.run(kAfter);
  t.end_frame();
  EXPECT_EQ(t.task_ns(&cheap), 700u) << "7 units of 100 in the 700 left";
  EXPECT_EQ(t.stats().last_frame_ns, 1000u);
  EXPECT_EQ(t.stats().overrun_frames, 0u);
}

// The loop's wait for its display (ResidencyController::idle): a run with its own deadline, the
// caller's time, after the frame's slice is spent: its tasks step until that deadline, and its
// time is neither spent from the slice nor counted as an overrun.
TEST(Scheduler, ARunUntilADeadlineIsTheCallersTimeNotTheSlices) {
  constexpr uint32_t kFrame = 1, kWait = 2;
  FakeClock fc;
  TimeSliceScheduler s;
  s.init(fc.clock(), 1000, /*ordered=*/true);
  CountingTask work(&fc, 1000, 100);
  ASSERT_EQ(s.add(&work, kFrame | kWait), Error::Ok);
  s.begin_frame();
  s.run(kFrame);
  s.end_frame();
  EXPECT_EQ(s.left_ns(), 0u);
  EXPECT_EQ(work.units, 990);
  s.run_until(kWait, fc.t + 5000);  // 5 us of wait: 50 units
  EXPECT_EQ(work.units, 940);
  EXPECT_EQ(s.left_ns(), 0u) << "the slice is as the frame left it";
  EXPECT_EQ(s.stats().last_frame_ns, 1000u);
  EXPECT_EQ(s.stats().overrun_frames, 0u);
  s.begin_frame();
  EXPECT_EQ(s.left_ns(), 1000u);
}

TEST(Scheduler, RefusesSeventeenthTask) {
  FakeClock fc;
  TimeSliceScheduler s;
  s.init(fc.clock(), 1000);
  std::vector<CountingTask> tasks(TimeSliceScheduler::kMaxTasks + 1, CountingTask(&fc, 1, 1));
  for (uint32_t i = 0; i < TimeSliceScheduler::kMaxTasks; ++i) ASSERT_EQ(s.add(&tasks[i]), Error::Ok);
  EXPECT_EQ(s.add(&tasks.back()), Error::SchedulerFull);
  EXPECT_EQ(s.add(nullptr), Error::InvalidArgument);
}

TEST(EngineDesc, ZeroMeansDocumentedDefault) {
  Result<EngineDesc> d = resolve_desc(EngineDesc{});
  ASSERT_TRUE(d.ok());
  EXPECT_EQ(d.value.texture_pool_bytes, EngineLimits::kDefaultTexturePoolBytes);
  EXPECT_EQ(d.value.upload_bytes_per_frame, EngineLimits::kDefaultUploadBytesPerFrame);
  EXPECT_EQ(d.value.envmap_slots, EngineLimits::kDefaultEnvmapSlots);
  EXPECT_EQ(d.value.max_elements, EngineLimits::kDefaultMaxElements);
  EXPECT_EQ(d.value.frame_arena_bytes, EngineLimits::kDefaultFrameArenaBytes);
  EXPECT_EQ(d.value.allocator_slice_us, EngineLimits::kDefaultAllocatorSliceUs);
  // The GPU budgets' defaults follow the slots and the element budget.
  EXPECT_EQ(d.value.envmap_bytes, 10 * EngineLimits::kDefaultEnvmapBytesPerCube);
  EXPECT_EQ(d.value.render_target_bytes, EngineLimits::kDefaultRenderTargetBytes);
  EXPECT_EQ(d.value.buffer_bytes, 262144ull * 360 + (64ull << 20));
  EngineDesc big;
  big.max_elements = 1u << 22;
  big.envmap_slots = 64;
  Result<EngineDesc> b = resolve_desc(big);
  ASSERT_TRUE(b.ok());
  EXPECT_EQ(b.value.buffer_bytes, (1ull << 22) * 360 + (64ull << 20))
      << "room for the vertex buffer it sizes";
  EXPECT_EQ(b.value.envmap_bytes, 66 * EngineLimits::kDefaultEnvmapBytesPerCube);
}

TEST(EngineDesc, AbsurdValuesAreRefused) {
  EngineDesc d;
  d.texture_pool_bytes = EngineLimits::kMaxTexturePoolBytes + 1;
  EXPECT_EQ(resolve_desc(d).error, Error::InvalidDescription);
  d = {};
  d.envmap_slots = 100000;
  EXPECT_EQ(resolve_desc(d).error, Error::InvalidDescription);
  d = {};
  d.frame_arena_bytes = 16;
  EXPECT_EQ(resolve_desc(d).error, Error::InvalidDescription);
  d = {};
  d.max_textures = 70000;
  EXPECT_EQ(resolve_desc(d).error, Error::InvalidDescription);
  for (uint64_t EngineDesc::*f :
       {&EngineDesc::envmap_bytes, &EngineDesc::render_target_bytes, &EngineDesc::buffer_bytes}) {
    d = {};
    d.*f = EngineLimits::kMaxGpuBytes + 1;
    EXPECT_EQ(resolve_desc(d).error, Error::InvalidDescription);
  }
}

TEST(EngineCore, InitSizesArenasAndBudgets) {
  FakeClock fc;
  EngineDesc d;
  d.texture_pool_bytes = 1 << 20;
  d.frame_arena_bytes = 128 << 10;
  d.persistent_arena_bytes = 2 << 20;
  d.envmap_slots = 3;
  EngineCore e;
  ASSERT_EQ(e.init(d, fc.clock()), Error::Ok);
  EXPECT_EQ(e.frame_arena().capacity(), 128u << 10);
  EXPECT_EQ(e.persistent_arena().capacity(), 2u << 20);
  EXPECT_EQ(e.texture_pool().limit(), 1u << 20);
  EXPECT_EQ(e.envmap_slots().limit(), 3u);
  for (int i = 0; i < 3; ++i) EXPECT_EQ(e.envmap_slots().take(1), Error::Ok);
  EXPECT_EQ(e.envmap_slots().take(1), Error::EnvmapSlotsFull);
  EXPECT_EQ(e.init(d, fc.clock()), Error::InvalidArgument) << "initialise once";
  ASSERT_NE(e.frame_arena().allocate(1000), nullptr);
  ASSERT_EQ(e.upload().take(10), Error::Ok);
  e.begin_frame();
  EXPECT_EQ(e.frame_arena().used(), 0u);
  EXPECT_EQ(e.upload().used(), 0u);
}

// The upload budget is per frame, and a frame's runs from the wait before its draw: after a frame
// that spent its budget, the wait (start_upload_period) has the next frame's whole budget, and
// that frame's begin_frame() keeps what the wait took. A frame with no wait before it starts
// its own.
TEST(EngineCore, TheWaitAfterADrawUploadsInTheNextFramesBudget) {
  FakeClock fc;
  EngineDesc d;
  d.upload_bytes_per_frame = 1000;
  EngineCore e;
  ASSERT_EQ(e.init(d, fc.clock()), Error::Ok);
  e.begin_frame();
  ASSERT_EQ(e.upload().take(1000), Error::Ok);  // the frame spends its budget
  EXPECT_EQ(e.upload().take(1), Error::UploadBudgetExceeded);
  e.end_frame();
  e.start_upload_period();  // the wait after its draw
  EXPECT_EQ(e.upload().used(), 0u);
  ASSERT_EQ(e.upload().take(600), Error::Ok);
  e.start_upload_period();  // once per frame: a second call changes nothing
  EXPECT_EQ(e.upload().used(), 600u);
  e.begin_frame();  // the next frame: what the wait took is in its budget
  EXPECT_EQ(e.upload().used(), 600u);
  EXPECT_EQ(e.upload().take(401), Error::UploadBudgetExceeded) << "one budget for the wait and the frame";
  EXPECT_EQ(e.upload().take(400), Error::Ok);
  e.end_frame();
  e.begin_frame();  // no wait before this one: its own budget
  EXPECT_EQ(e.upload().used(), 0u);
  EXPECT_EQ(e.upload().peak(), 1000u);
}

// The GPU memory account: each object in one budget, every take checked against it, the
// total and its peak across all four, never above their sum.
TEST(GpuMemory, ChargesEachObjectToItsBudgetAndRefusesWhatDoesNotFit) {
  FakeClock fc;
  EngineDesc d;
  d.texture_pool_bytes = 1000;
  d.envmap_bytes = 600;
  d.render_target_bytes = 300;
  d.buffer_bytes = 200;
  EngineCore e;
  ASSERT_EQ(e.init(d, fc.clock()), Error::Ok);
  GpuMemory& g = e.gpu();
  EXPECT_EQ(g.limit(), 2100u);
  EXPECT_EQ(g.charge(GpuKind::Texture, 7, GpuBudget::Textures, 400), Error::Ok);
  EXPECT_EQ(e.texture_pool().used(), 400u) << "the textures are the engine's pool";
  EXPECT_EQ(g.charge(GpuKind::Texture, 7, GpuBudget::Textures, 300), Error::Ok) << "a texture grows";
  EXPECT_EQ(g.bytes_of(GpuKind::Texture, 7), 700u);
  EXPECT_EQ(g.charge(GpuKind::Texture, 8, GpuBudget::Textures, 301), Error::TexturePoolFull);
  EXPECT_EQ(g.bytes_of(GpuKind::Texture, 8), 0u) << "a refused take records nothing";
  EXPECT_EQ(g.charge(GpuKind::Texture, 9, GpuBudget::EnvMaps, 600), Error::Ok);
  EXPECT_EQ(g.charge(GpuKind::Renderbuffer, 7, GpuBudget::RenderTargets, 300), Error::Ok)
      << "the same name of another kind is another object";
  EXPECT_EQ(g.charge(GpuKind::Buffer, 1, GpuBudget::Buffers, 201), Error::GpuMemoryFull);
  EXPECT_EQ(g.charge(GpuKind::Buffer, 1, GpuBudget::Buffers, 200), Error::Ok);
  EXPECT_EQ(g.used(), 1800u);
  EXPECT_EQ(g.peak(), 1800u);
  EXPECT_FALSE(g.fits(GpuBudget::EnvMaps, 1));
  g.credit(GpuKind::Texture, 7, 500);  // levels freed
  EXPECT_EQ(g.bytes_of(GpuKind::Texture, 7), 200u);
  EXPECT_EQ(e.texture_pool().used(), 200u);
  g.release(GpuKind::Texture, 9);  // deleted: all its bytes back, its record gone
  EXPECT_EQ(g.pool(GpuBudget::EnvMaps).used(), 0u);
  EXPECT_EQ(g.object_count(), 3u);
  EXPECT_EQ(g.used(), 700u);
  EXPECT_EQ(g.peak(), 1800u);
  EXPECT_LE(g.peak(), g.limit());
  EXPECT_EQ(g.charge(GpuKind::Buffer, 0, GpuBudget::Buffers, 1), Error::InvalidArgument)
      << "name 0 is no object";
  EXPECT_STREQ(gpu_budget_name(GpuBudget::RenderTargets), "render_targets");
}

TEST(GpuMemory, TheTableIsFixedAtInit) {
  LinearArena arena;
  std::vector<uint8_t> mem(4096);
  arena.reset_memory(mem.data(), mem.size());
  Budget pool("texture_pool_bytes", 1 << 20, Error::TexturePoolFull);
  GpuMemory g;
  ASSERT_EQ(g.init(arena, 3, &pool, 100, 100, 100), Error::Ok);
  for (uint32_t n = 1; n <= 3; ++n)
    EXPECT_EQ(g.charge(GpuKind::Texture, n, GpuBudget::Textures, 10), Error::Ok);
  EXPECT_EQ(g.charge(GpuKind::Texture, 4, GpuBudget::Textures, 10), Error::ContainerFull);
  EXPECT_EQ(pool.used(), 30u) << "nothing taken for the refused object";
  g.release(GpuKind::Texture, 2);
  EXPECT_EQ(g.bytes_of(GpuKind::Texture, 3), 10u) << "the record moved into its place is still found";
  EXPECT_EQ(g.bytes_of(GpuKind::Texture, 2), 0u);
  EXPECT_EQ(g.charge(GpuKind::Texture, 4, GpuBudget::Textures, 10), Error::Ok) << "its place is free again";
  EXPECT_EQ(g.charge(GpuKind::Texture, 3, GpuBudget::Textures, 5), Error::Ok);
  EXPECT_EQ(g.bytes_of(GpuKind::Texture, 3), 15u);
  EXPECT_EQ(pool.used(), 35u) << "1, 3 (15) and 4";
}

TEST(Errors, EveryCodeHasNameAndMessage) {
  EXPECT_STREQ(error_name(Error::PackTruncated), "PackTruncated");
  EXPECT_STREQ(error_name(Error::TexturePoolFull), "TexturePoolFull");
  for (int i = 0; i <= int(Error::SceneInvalid); ++i) {
    EXPECT_STRNE(error_name(Error(i)), "UnknownError");
    EXPECT_GT(std::string(error_message(Error(i))).size(), 5u);
  }
}
