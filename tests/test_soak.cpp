// Soak (docs/robustness.md): 20 000 frames (more while the GL driver still compiles) of
// random camera motion through the texture manager's test scene at a tight texture budget,
// with its two glossy objects' environment maps for one slot: no budget violation, no C++ heap
// allocation after warm-up, and memory flat: the floor of the heap in use with the GL work
// finished, sampled every 1 000 frames, the same over the last 5 000 frames as over the first
// after the driver's last shader compile, and the peak RSS within the GL driver's transient
// (printed). Labelled `soak` (release builds only: under the sanitizers it would take an hour).
#include <gtest/gtest.h>

#include <GLES3/gl3.h>
#include <fcntl.h>
#include <malloc.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <random>
#include <string>

#include "support/alloc_counter.h"
#include "support/residency_world.h"
#include "support/test_scene.h"
#include "support/watchdog.h"
#include "triage/platform/egl_context.h"

using namespace triage;

namespace {
// Peak resident set (VmHWM) and current (VmRSS) of this process, KiB.
// From /proc/self/status with plain reads into a stack buffer: no C++ allocation, so that it
// can run inside the counted frames.
void rss_kib(long* peak, long* now) {
  char buf[8192];
  const int fd = ::open("/proc/self/status", O_RDONLY);
  if (fd < 0) return;
  const ssize_t n = ::read(fd, buf, sizeof buf - 1);
  ::close(fd);
  if (n <= 0) return;
  buf[n] = 0;
  if (const char* p = std::strstr(buf, "VmHWM:")) *peak = std::strtol(p + 6, nullptr, 10);
  if (const char* p = std::strstr(buf, "VmRSS:")) *now = std::strtol(p + 6, nullptr, 10);
}
// The C heap in use (every arena, mmapped chunks included), KiB.
long heap_kib() {
  const struct mallinfo2 m = mallinfo2();
  return static_cast<long>((m.uordblks + m.hblkhd) >> 10);
}
// Memory once the frame's GL work is done: llvmpipe bins each frame's triangles into 64 KiB
// blocks it mallocs and frees per scene (about 23 a frame here, more when one scene holds more
// geometry or its rasteriser threads fall behind), so between frames the heap holds a
// transient the driver sizes. After glFinish it holds what is kept, which still depends on the
// state (the driver's copies of the textures and maps resident then, its upload staging): a
// leak raises its floor, the state moves it about it (±3 MiB measured).
struct Settled {
  long rss = 0, heap = 0;
};
Settled settled() {
  glFinish();
  malloc_trim(0);  // the free memory glibc keeps back given to the system: the RSS that stays
  Settled s;
  long peak = 0;
  rss_kib(&peak, &s.rss);
  s.heap = heap_kib();
  return s;
}
}  // namespace

TEST(Soak, TwentyThousandFramesOfRandomMotionAtATightBudget) {
  // Two minutes without progress (the cook and the set-up take seconds, a frame milliseconds):
  // every thread's stack, then abort. Ticks with the frame index, from the first frame on.
  test::Watchdog watchdog("soak", 120);
  platform::HeadlessGl gl;
  ASSERT_EQ(gl.create(), Error::Ok) << "no headless GLES 3 context";
  const std::string pack = test::cooked_pack();
  ASSERT_FALSE(pack.empty());
  constexpr uint32_t kW = 160, kH = 120;
  constexpr uint64_t kPool = 1 << 20, kUpload = 256 << 10;  // the scene has ~7 MiB of textures
  test::ResidencyWorld w;
  w.open(pack, kPool, kUpload, false, kW, kH, 1);
  gpu::ResidencyController rc;
  gpu::ResidencyOptions o;
  o.id_map_interval = 1;  // the ID pass every frame (the engine's default too)
  o.policy = TexturePolicy::Perceptual;
  o.pool_bytes = kPool;
  o.frame_width = kW;
  o.frame_height = kH;
  o.envmap.max_steps_per_frame = 2;
  std::string detail;
  ASSERT_EQ(rc.init(w.engine, w.pack, w.scene, o, &detail), Error::Ok) << detail;
  ASSERT_EQ(rc.envmaps().glossy_count(), 2u);
  // Smooth random motion: the eye and the target glide towards new random points.
  test::RandomGlide glide(w.scene.bounds(), 2026, 60, 0.05f);
  uint32_t violations = 0, decisions = 0, maps = 0;
  uint64_t cxx_after_warmup = 0;
  long peak_1k = 0, rss_1k = 0, peak_20k = 0, rss_20k = 0, peak_base = 0, rss_base = 0;
  long heap_max = 0;  // the heap in use after any frame, its GL work not waited for
  Settled base, end;
  // At least kFrames; and the memory is judged over two windows of kWindow samples after the
  // driver's last shader compile, so the run goes on until 2·kWindow samples have followed it
  // (llvmpipe met a new state as late as frame 19 915 in one of four runs), kMaxFrames at most.
  constexpr uint32_t kFrames = 20000, kMaxFrames = 40000, kWarmup = 1000;
  // The settled heap every 1 000 frames from the warm-up on (no allocation: a fixed array).
  constexpr uint32_t kEvery = 1000, kWindow = 5;
  long heap_at[kMaxFrames / kEvery + 2] = {};
  uint32_t samples = 0, first_sample = 0;
  uint64_t driver_seen = 0;
  uint32_t base_frame = 0;
  const auto t_start = std::chrono::steady_clock::now();
  uint32_t frames = 0;
  for (uint32_t f = 0; f < kFrames || (f < kMaxFrames && f < base_frame + 2 * kWindow * kEvery); ++f) {
    watchdog.tick(f);
    frames = f + 1;
    glide.step(f);
    if (f == kWarmup) {
      rss_kib(&peak_1k, &rss_1k);
      peak_base = peak_1k;
      base_frame = f;
      base = settled();
      test::AllocCounter::start();
    }
    const gpu::ResidencyFrame rf = w.frame(rc, w.view(glide.eye, glide.at));
    if (f >= kWarmup) heap_max = std::max(heap_max, heap_kib());
    if (f >= kWarmup && f % kEvery == 0) heap_at[samples++] = settled().heap;
    // llvmpipe compiles a shader variant (LLVM, C++) when the random camera first meets a
    // state: a one-time cost of the driver's; the flatness is measured from its last one.
    if (f >= kWarmup && test::AllocCounter::driver_new_count() != driver_seen) {
      driver_seen = test::AllocCounter::driver_new_count();
      rss_kib(&peak_base, &rss_base);
      base_frame = f;
      base = settled();
      first_sample = samples;  // the floor is judged from here on
    }
    EXPECT_FALSE(rf.over_pool) << "frame " << f;
    EXPECT_LE(w.engine.envmap_slots().used(), 1u) << "frame " << f;
    EXPECT_LE(rf.stream.uploaded_bytes, kUpload) << "frame " << f;
    EXPECT_LE(w.engine.gpu().peak(), w.engine.gpu().limit()) << "frame " << f;
    violations += rf.over_pool ? 1 : 0;
    violations += w.engine.envmap_slots().used() > 1 ? 1 : 0;
    violations += rf.stream.uploaded_bytes > kUpload ? 1 : 0;
    violations += w.engine.gpu().peak() > w.engine.gpu().limit() ? 1 : 0;
    decisions += rf.decided ? 1 : 0;
    maps += rf.env.maps_completed;
    if (f % 2000 == 0)
      std::fprintf(stderr, "[soak] frame %u/%u after %.0f s\n", f, kFrames,
                   std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count());
  }
  test::AllocCounter::stop();
  cxx_after_warmup = test::AllocCounter::new_count();
  const uint64_t driver_after_warmup = test::AllocCounter::driver_new_count();
  const uint64_t own_mallocs = test::AllocCounter::own_malloc_count();
  rss_kib(&peak_20k, &rss_20k);
  end = settled();
  heap_at[samples++] = end.heap;
  auto floor_of = [&](uint32_t from, uint32_t to) {
    long m = heap_at[std::min(from, samples - 1)];
    for (uint32_t i = from; i < to; ++i) m = std::min(m, heap_at[i]);
    return m;
  };
  const long floor_first = floor_of(first_sample, std::min(samples, first_sample + kWindow));
  const long floor_last = floor_of(samples > kWindow ? samples - kWindow : 0, samples);
  // After 20 000 frames every GL object is still in the GPU account at GL's own size (once the
  // upload thread has run what was issued).
  gpu::StreamStats settled;
  w.scene.streamer().finish_uploads(&settled);
  const uint64_t gl_bytes = test::expect_gpu_account_is_gl(w.engine.gpu(), "after the soak");
  std::printf("\nGPU bytes: %llu held (GL's count), peak %llu of %llu budgeted\n",
              static_cast<unsigned long long>(gl_bytes),
              static_cast<unsigned long long>(w.engine.gpu().peak()),
              static_cast<unsigned long long>(w.engine.gpu().limit()));
  std::printf(
      "\nsoak: %u frames, %u decisions, %u maps made; C++ allocations after frame %u: %llu (the GL driver's "
      "own: %llu); mallocs with no GL driver on the stack: %llu\n",
      frames, decisions, maps, kWarmup, static_cast<unsigned long long>(cxx_after_warmup),
      static_cast<unsigned long long>(driver_after_warmup), static_cast<unsigned long long>(own_mallocs));
  std::printf(
      "peak RSS at frame %u: %ld KiB (RSS %ld KiB); after the driver's last shader compile (frame %u): "
      "%ld KiB; at frame %u: %ld KiB (RSS %ld KiB)\n",
      kWarmup, peak_1k, rss_1k, base_frame, peak_base, frames, peak_20k, rss_20k);
  std::printf(
      "with the GL work finished, at frame %u and at frame %u: heap in use %ld and %ld KiB, RSS %ld and %ld "
      "KiB; "
      "its floor over the first and the last %u samples (every %u frames): %ld and %ld KiB; the heap in use "
      "after a frame, not waited for, at most %ld KiB\n",
      base_frame, frames, base.heap, end.heap, base.rss, end.rss, kWindow, kEvery, floor_first, floor_last,
      heap_max);
  EXPECT_EQ(violations, 0u);
  EXPECT_EQ(cxx_after_warmup, 0u);
  if (test::AllocCounter::counts_malloc()) {
    EXPECT_EQ(own_mallocs, 0u) << "the loop's threads malloc only inside the GL driver's calls";
  }
  EXPECT_GT(decisions, frames / 2) << "an ID map treated and decided nearly every frame";
  EXPECT_GT(peak_1k, 0);
  // Flat, from the driver's last shader compile on (frame 1000 if none; the compiles are the
  // driver's, counted above, apart): the settled heap's floor grows by less than 1 MiB between
  // the first and the last 5 000 frames (a leak of 128 bytes a frame would be 1.8 MiB). The
  // settled RSS is printed, not judged: pages a live chunk keeps are not given back, so it
  // drifts with fragmentation (+2 to +7 MiB over these frames, with a flat heap floor).
  // The peak may rise while the driver's largest transient so far is outdone (its bins for
  // the frames that bin the most); it stays within that transient over the settled heap.
  EXPECT_LT(floor_last - floor_first, 1024) << "KiB";
  EXPECT_LT(peak_20k - peak_base, std::max(4096L, heap_max - base.heap)) << "KiB";
  EXPECT_GE(frames - base_frame, 2 * kWindow * kEvery)
      << "the driver compiled at frame " << base_frame << " of " << frames << ": too short a window to judge";
}
