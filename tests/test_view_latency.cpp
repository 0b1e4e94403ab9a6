// ViewLatency (triage/view_latency.h): latency and pop from the frame's own view, its
// read-backs arriving frames late. No GL.
#include <gtest/gtest.h>

#include <cstdint>
#include <vector>

#include "triage/view_latency.h"

using namespace triage;

namespace {
uint32_t bin(const ViewLatency& v, uint32_t k) { return v.histogram()[k]; }
}  // namespace

// Two textures come into view at frame 2; what frame 2 showed is read back at frame 4. One
// was ready before it came (0 frames), the other's level arrives at frame 5 (3 frames).
TEST(ViewLatency, ALateReadBackCountsFromTheFrameThatShowedTheTexture) {
  ViewLatency v;
  ASSERT_EQ(v.init(3), Error::Ok);
  const uint8_t none[3] = {0, 0, 0};
  const uint8_t ready0[3] = {1, 0, 0};   // texture 0 at its level, 1 not yet
  const uint8_t ready01[3] = {1, 1, 0};  // both
  const uint8_t shown01[3] = {1, 1, 0};
  ViewLatency::Counts c;
  for (uint64_t f = 0; f <= 4; ++f) v.record(f, ready0, &c);
  EXPECT_TRUE(v.observe(0, none, &c));
  EXPECT_TRUE(v.observe(2, shown01, &c));  // (frame 1's read-back never came: skipped)
  EXPECT_EQ(c.samples, 1u) << "texture 0 was ready when it came into view";
  EXPECT_EQ(c.max, 0u);
  EXPECT_EQ(c.visible, 2u);
  EXPECT_EQ(c.below, 1u) << "texture 1 shown below its level in frame 2";
  EXPECT_EQ(c.observed, 2u);
  EXPECT_EQ(v.waiting(), 1u);
  ViewLatency::Counts c5;
  v.record(5, ready01, &c5);
  EXPECT_EQ(c5.samples, 1u);
  EXPECT_EQ(c5.max, 3u) << "frames 2, 3, 4 drawn without it, frame 5 with it";
  EXPECT_EQ(bin(v, 0), 1u);
  EXPECT_EQ(bin(v, 3), 1u);
  EXPECT_EQ(v.waiting(), 0u);
  // Still on screen in frame 3: neither comes into view again.
  ViewLatency::Counts c3;
  EXPECT_TRUE(v.observe(3, shown01, &c3));
  EXPECT_EQ(c3.samples, 0u);
  EXPECT_EQ(c3.visible, 2u);
  EXPECT_EQ(c3.below, 1u) << "frame 3 was drawn before texture 1's level came";
}

// A texture that leaves the view before its level comes is no sample; coming back starts a
// new wait from the frame that shows it again.
TEST(ViewLatency, ATextureThatLeavesBeforeItsLevelIsNoSample) {
  ViewLatency v;
  ASSERT_EQ(v.init(1), Error::Ok);
  const uint8_t no[1] = {0}, yes[1] = {1};
  ViewLatency::Counts c;
  v.record(0, no, &c);
  ASSERT_TRUE(v.observe(0, yes, &c));
  v.record(1, no, &c);
  ASSERT_TRUE(v.observe(1, no, &c));  // gone
  v.record(2, yes, &c);
  EXPECT_EQ(c.samples, 0u) << "it had left the view when its level came";
  v.record(3, no, &c);  // its level given up again
  ASSERT_TRUE(v.observe(3, yes, &c));
  v.record(4, no, &c);
  v.record(5, yes, &c);
  EXPECT_EQ(c.samples, 1u);
  EXPECT_EQ(c.max, 2u) << "from frame 3, when it came back, to frame 5";
  EXPECT_EQ(c.visible, 2u);
  EXPECT_EQ(c.below, 2u);
}

// What comes back older than the residency kept, or out of order, is named and not counted.
TEST(ViewLatency, AReadBackOlderThanTheRingIsDroppedNotMiscounted) {
  ViewLatency v;
  ASSERT_EQ(v.init(2), Error::Ok);
  const uint8_t ok[2] = {1, 1}, on[2] = {1, 1};
  ViewLatency::Counts c;
  EXPECT_FALSE(v.observe(0, on, &c)) << "nothing recorded yet";
  for (uint64_t f = 0; f < ViewLatency::kRing + 2; ++f) v.record(f, ok, &c);
  EXPECT_FALSE(v.observe(1, on, &c)) << "frame 1's residency is no longer kept";
  EXPECT_TRUE(v.observe(ViewLatency::kRing + 1, on, &c));
  EXPECT_FALSE(v.observe(ViewLatency::kRing, on, &c)) << "out of order";
  EXPECT_EQ(v.dropped(), 3u);
  EXPECT_EQ(c.observed, 1u);
  EXPECT_EQ(c.samples, 2u);
  EXPECT_EQ(c.max, 0u);
  EXPECT_EQ(ViewLatency().init(0), Error::InvalidArgument);
}
