// The streaming's I/O workers (engine/gpu/stream_io.h) without a GL context: reads come back
// whole and in submission order from several workers, cancelled reads never reach the
// caller, a read taken for its uploads keeps its staging until retired, a pack cut short while
// in use and a failing disk come back as named errors, and the
// staging ring refuses a level it cannot hold. Also built with ThreadSanitizer (make test).
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cstring>
#include <thread>
#include <vector>

#include "support/test_images.h"
#include "triage/engine_core.h"
#include "triage/gpu/stream_io.h"
#include "triage/pack_reader.h"
#include "triage/platform/clock.h"

using namespace triage;

namespace {

// A pack in memory that a test can cut short (reads past `limit` end early, as pread does on
// a file truncated after it was opened) or make fail (EIO).
class CuttableSource final : public ByteSource {
 public:
  explicit CuttableSource(const std::vector<uint8_t>& bytes) : bytes_(bytes), limit_(bytes.size()) {}
  uint64_t size() const override { return bytes_.size(); }
  Error read(uint64_t offset, void* dst, size_t n) override {
    if (fail_.load()) return Error::FileReadFailed;
    if (offset > bytes_.size() || n > bytes_.size() - offset) return Error::FileReadFailed;
    if (offset + n > limit_.load()) return Error::FileTruncated;
    std::memcpy(dst, bytes_.data() + offset, n);
    return Error::Ok;
  }
  void cut(uint64_t at) { limit_ = at; }
  void fail(bool f) { fail_ = f; }

 private:
  const std::vector<uint8_t>& bytes_;
  std::atomic<uint64_t> limit_;
  std::atomic<bool> fail_{false};
};

struct Fixture {
  std::vector<uint8_t> bytes = test::make_pack({{256, 256}, {200, 120}, {64, 64}});
  CuttableSource source{bytes};
  EngineCore engine;
  PackReader pack;
  Fixture() {
    EngineDesc d;
    d.persistent_arena_bytes = 16 << 20;
    EXPECT_FALSE(bytes.empty());
    EXPECT_EQ(engine.init(d, platform::monotonic_clock()), Error::Ok);
    EXPECT_EQ(pack.open(source, engine.persistent_arena(), engine.desc()), Error::Ok);
  }
  std::vector<uint8_t> expected(const gpu::IoRequest& r) {
    std::vector<uint8_t> out(pack.level(r.texture, r.format, r.level).raw_bytes);
    EXPECT_EQ(
        pack.read_level(r.texture, r.format, r.level, out.data(), out.size(), engine.persistent_arena()),
        Error::Ok);
    return out;
  }
};

}  // namespace

TEST(Streaming, ReadsComeBackWholeAndInSubmissionOrderFromSeveralWorkers) {
  Fixture fx;
  gpu::StreamIo io;
  ASSERT_EQ(io.init(fx.pack, nullptr, 3, 0), Error::Ok);
  EXPECT_EQ(io.workers(), 3u);
  std::vector<gpu::IoRequest> all;
  for (uint32_t t = 0; t < fx.pack.texture_count(); ++t)
    for (uint32_t l = 0; l < fx.pack.texture(t).level_count; ++l) all.push_back(gpu::IoRequest{t, 0, l});
  // Submit as fast as the queue takes them, consume in order, 20 rounds: the ring wraps.
  size_t submitted = 0, consumed = 0;
  const size_t total = all.size() * 20;
  while (consumed < total) {
    while (submitted < total && io.submit(all[submitted % all.size()]) == Error::Ok) ++submitted;
    gpu::StreamIo::Head h;
    ASSERT_TRUE(io.head(&h, true));
    const gpu::IoRequest want = all[consumed % all.size()];
    ASSERT_TRUE(h.req == want) << "request " << consumed;
    ASSERT_EQ(h.error, Error::Ok);
    const std::vector<uint8_t> bytes = fx.expected(want);
    ASSERT_EQ(std::memcmp(h.data, bytes.data(), bytes.size()), 0) << "request " << consumed;
    io.retire_head();
    ++consumed;
  }
  EXPECT_EQ(io.count(), 0u);
  EXPECT_GT(io.busy_ns(), 0u);
}

TEST(Streaming, CancelledReadsNeverReachTheCaller) {
  Fixture fx;
  gpu::StreamIo io;
  ASSERT_EQ(io.init(fx.pack, nullptr, 2, 0), Error::Ok);
  for (int round = 0; round < 50; ++round) {
    for (uint32_t l = 0; l < 8; ++l) ASSERT_EQ(io.submit(gpu::IoRequest{0, 0, l}), Error::Ok);
    // The plan changed: only the first two are still wanted, then two others.
    io.cancel_from(2);
    EXPECT_GE(io.count(), 2u);
    ASSERT_EQ(io.submit(gpu::IoRequest{1, 0, 3}), Error::Ok);
    ASSERT_EQ(io.submit(gpu::IoRequest{2, 0, 1}), Error::Ok);
    const gpu::IoRequest want[4] = {{0, 0, 0}, {0, 0, 1}, {1, 0, 3}, {2, 0, 1}};
    for (const gpu::IoRequest& w : want) {
      gpu::StreamIo::Head h;
      ASSERT_TRUE(io.head(&h, true));
      ASSERT_TRUE(h.req == w) << "round " << round << ": got texture " << h.req.texture << " level "
                              << h.req.level;
      const std::vector<uint8_t> bytes = fx.expected(w);
      ASSERT_EQ(std::memcmp(h.data, bytes.data(), bytes.size()), 0);
      io.retire_head();
    }
    gpu::StreamIo::Head none;
    EXPECT_FALSE(io.head(&none, false));
  }
  // Single requests cancelled in the middle (the plan no longer wants them): the rest come
  // back in order, the cancelled ones never.
  for (int round = 0; round < 50; ++round) {
    for (uint32_t l = 0; l < 8; ++l) ASSERT_EQ(io.submit(gpu::IoRequest{0, 0, l}), Error::Ok);
    io.cancel(2);
    io.cancel(5);
    EXPECT_TRUE(io.cancelled(2));
    EXPECT_FALSE(io.cancelled(3));
    for (uint32_t l : {0u, 1u, 3u, 4u, 6u, 7u}) {
      gpu::StreamIo::Head h;
      ASSERT_TRUE(io.head(&h, true));
      ASSERT_EQ(h.req.level, l) << "round " << round;
      const std::vector<uint8_t> bytes = fx.expected(h.req);
      ASSERT_EQ(std::memcmp(h.data, bytes.data(), bytes.size()), 0);
      io.retire_head();
    }
    EXPECT_EQ(io.count(), 0u);
  }
  // Everything cancelled: nothing comes back, and the queue takes requests again.
  for (uint32_t l = 0; l < 8; ++l) ASSERT_EQ(io.submit(gpu::IoRequest{0, 0, l}), Error::Ok);
  io.cancel_from(0);
  gpu::StreamIo::Head h;
  EXPECT_FALSE(io.head(&h, true));
  EXPECT_EQ(io.count(), 0u);
  for (uint32_t k = 0; k < gpu::StreamIo::kMaxRequests; ++k)
    ASSERT_EQ(io.submit(gpu::IoRequest{2, 0, 0}), Error::Ok);
  EXPECT_EQ(io.submit(gpu::IoRequest{2, 0, 0}), Error::ContainerFull) << "the queue is bounded";
  EXPECT_EQ(io.submit(gpu::IoRequest{9, 0, 0}), Error::InvalidArgument);
}

// A read whose uploads are still running is taken, not retired [issue 19]: head() moves on to
// the next ones (cancelled ones passed over), the taken one's bytes stay intact, and its staging
// is freed only when it is retired, oldest first.
TEST(Streaming, TakenReadsKeepTheirStagingUntilRetiredWhileLaterOnesComeBack) {
  Fixture fx;
  gpu::StreamIo io;
  ASSERT_EQ(io.init(fx.pack, nullptr, 2, 0), Error::Ok);
  for (uint32_t l = 0; l < 8; ++l) ASSERT_EQ(io.submit(gpu::IoRequest{0, 0, l}), Error::Ok);
  const uint8_t* kept[3] = {};
  for (uint32_t l = 0; l < 3; ++l) {
    gpu::StreamIo::Head h;
    ASSERT_TRUE(io.head(&h, true));
    ASSERT_EQ(h.req.level, l);
    kept[l] = h.data;
    io.take_head();
  }
  EXPECT_EQ(io.taken(), 3u);
  io.cancel(4);  // (index 4 of the FIFO: level 4)
  for (uint32_t l : {3u, 5u, 6u, 7u}) {
    gpu::StreamIo::Head h;
    ASSERT_TRUE(io.head(&h, true));
    ASSERT_EQ(h.req.level, l);
    const std::vector<uint8_t> bytes = fx.expected(h.req);
    ASSERT_EQ(std::memcmp(h.data, bytes.data(), bytes.size()), 0) << "level " << l;
    io.take_head();
  }
  for (uint32_t l = 0; l < 3; ++l) {  // the first three, read before all of those, are intact
    const std::vector<uint8_t> bytes = fx.expected(gpu::IoRequest{0, 0, l});
    EXPECT_EQ(std::memcmp(kept[l], bytes.data(), bytes.size()), 0) << "level " << l;
  }
  for (uint32_t k = 0; k < 7; ++k) io.retire_head();  // (the cancelled one goes with its place)
  EXPECT_EQ(io.count(), 0u);
  EXPECT_EQ(io.taken(), 0u);

  // A ring that holds one largest level: while level 0 is taken, level 1 cannot be read into it.
  gpu::StreamIo tight;
  const uint64_t largest = fx.pack.level(0, 0, 0).raw_bytes;
  ASSERT_EQ(tight.init(fx.pack, nullptr, 1, largest), Error::Ok);
  ASSERT_EQ(tight.submit(gpu::IoRequest{0, 0, 0}), Error::Ok);
  ASSERT_EQ(tight.submit(gpu::IoRequest{0, 0, 0}), Error::Ok);
  gpu::StreamIo::Head h;
  ASSERT_TRUE(tight.head(&h, true));
  tight.take_head();
  for (int i = 0; i < 20; ++i) {
    EXPECT_FALSE(tight.head(&h, false)) << "the second read has no room while the first is taken";
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  tight.retire_head();
  ASSERT_TRUE(tight.head(&h, true));
  const std::vector<uint8_t> bytes = fx.expected(gpu::IoRequest{0, 0, 0});
  EXPECT_EQ(std::memcmp(h.data, bytes.data(), bytes.size()), 0);
  tight.retire_head();
}

TEST(Streaming, APackCutShortOrAFailingDiskComesBackAsANamedError) {
  Fixture fx;
  gpu::StreamIo io;
  ASSERT_EQ(io.init(fx.pack, nullptr, 2, 0), Error::Ok);
  ASSERT_EQ(io.submit(gpu::IoRequest{0, 0, 1}), Error::Ok);
  gpu::StreamIo::Head h;
  ASSERT_TRUE(io.head(&h, true));
  EXPECT_EQ(h.error, Error::Ok);
  io.retire_head();
  // The file loses its end while open: the level frames past the cut cannot be read.
  fx.source.cut(fx.bytes.size() / 4);
  ASSERT_EQ(io.submit(gpu::IoRequest{0, 0, 0}), Error::Ok);
  ASSERT_TRUE(io.head(&h, true));
  EXPECT_EQ(h.error, Error::PackTruncated);
  io.retire_head();
  fx.source.cut(fx.bytes.size());
  fx.source.fail(true);
  ASSERT_EQ(io.submit(gpu::IoRequest{1, 0, 0}), Error::Ok);
  ASSERT_TRUE(io.head(&h, true));
  EXPECT_EQ(h.error, Error::FileReadFailed);
  io.retire_head();
  fx.source.fail(false);
  ASSERT_EQ(io.submit(gpu::IoRequest{1, 0, 0}), Error::Ok);
  ASSERT_TRUE(io.head(&h, true));
  EXPECT_EQ(h.error, Error::Ok) << "the workers go on after an error";
  io.retire_head();
}

TEST(Streaming, TheStagingRingMustHoldTheLargestLevel) {
  Fixture fx;
  gpu::StreamIo io;
  const uint64_t largest = fx.pack.level(0, 0, 0).raw_bytes;  // 256² RGBA8
  EXPECT_EQ(io.init(fx.pack, nullptr, 1, largest - 1), Error::StagingTooSmall);
  EXPECT_EQ(io.init(fx.pack, nullptr, 0, 0), Error::InvalidArgument);
  // The default: twice the largest level, and a frame's uploads more than it, so that the
  // reads ahead of the uploads never leave a frame's upload budget unspent [issue 20: a ring
  // of two levels fed half of a 4 MiB budget].
  ASSERT_EQ(io.init(fx.pack, nullptr, 1, 0), Error::Ok);
  EXPECT_EQ(io.staging_bytes(), 2 * largest);
  ASSERT_EQ(io.init(fx.pack, nullptr, 1, 0, 8 * largest), Error::Ok);
  EXPECT_EQ(io.staging_bytes(), 9 * largest);
  for (uint32_t k = 0; k < 8; ++k) ASSERT_EQ(io.submit(gpu::IoRequest{0, 0, 0}), Error::Ok);
  for (uint32_t k = 0; k < 8; ++k) {  // a frame's worth read ahead, none retired yet
    gpu::StreamIo::Head h;
    ASSERT_TRUE(io.head(&h, true)) << k;
    io.take_head();
  }
  for (uint32_t k = 0; k < 8; ++k) io.retire_head();
  ASSERT_EQ(io.init(fx.pack, nullptr, 1, 3 * largest, 8 * largest), Error::Ok);
  EXPECT_EQ(io.staging_bytes(), 3 * largest) << "a size given is kept";
  // Exactly the largest level: every read waits for the one before to be retired, and all arrive.
  ASSERT_EQ(io.init(fx.pack, nullptr, 2, largest), Error::Ok);
  for (uint32_t k = 0; k < 6; ++k) ASSERT_EQ(io.submit(gpu::IoRequest{k % 3, 0, 0}), Error::Ok);
  for (uint32_t k = 0; k < 6; ++k) {
    gpu::StreamIo::Head h;
    ASSERT_TRUE(io.head(&h, true));
    EXPECT_EQ(h.req.texture, k % 3);
    EXPECT_EQ(h.error, Error::Ok);
    io.retire_head();
  }
}
