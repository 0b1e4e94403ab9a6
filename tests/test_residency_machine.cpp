// The residency state machine (residency_machine.h), transition by transition, without GL: this
// program links the core alone. Each case is a texture's storages and a wanted approximation;
// the machine's answer is the step the GL backend (gpu::TextureStreamer) carries out, which the
// GL tests (test_residency: Streamer*, *Refill*, *WithoutRoom*) check on the driver's storage.
// Whether the pool has room for a step's new storage is the backend's question (it waits, or a
// shrink goes coarser): no room is tested there (*ShrinkWithoutRoom*).
#include <gtest/gtest.h>

#include "triage/residency_machine.h"
#include "triage/texture_manager.h"

namespace triage {
namespace {

constexpr uint32_t kLast = 7;  // a 128² chain: levels 0..7
constexpr uint32_t kRgba = 0, kAstc = 1;

StorageRecord storage(uint32_t format, uint32_t base, uint32_t first) {
  StorageRecord s;
  s.held = true;
  s.format = format;
  s.base = base;
  s.first = s.issued = first;
  return s;
}
// Sampled: `format` from `base`, complete from `first`; no replacement.
TextureResidency held(uint32_t format, uint32_t base, uint32_t first, bool copy_image = true) {
  TextureResidency r;
  r.cur = storage(format, base, first);
  r.last = kLast;
  r.copy_image = copy_image;
  return r;
}

TEST(ResidencyMachine, GrowInTheHeldFormatCopiesThenReadsTheFinerLevels) {
  const TextureResidency r = held(kRgba, 2, 2);
  EXPECT_EQ(residency_shrinks_to(r, approx(kRgba, 0)), kNoStep);
  const ResidencyReads reads = residency_reads(r, approx(kRgba, 0));
  EXPECT_EQ(reads.into, ResidencyReads::Grow) << "new storage from level 0, levels 2..7 copied";
  EXPECT_EQ(reads.from, 2u);
  EXPECT_EQ(reads.to, 0u);
  // The first finer level to arrive makes the storage; a level out of order is stale.
  const ResidencyTake take = residency_take(r, kRgba, 1, approx(kRgba, 0));
  EXPECT_EQ(take.kind, ResidencyTake::Grow);
  EXPECT_EQ(take.base, 0u);
  EXPECT_EQ(residency_take(r, kRgba, 0, approx(kRgba, 0)).kind, ResidencyTake::Stale);
}

TEST(ResidencyMachine, LevelsMissingInsideTheStorageAreReadIntoIt) {
  const TextureResidency r = held(kRgba, 0, 3);  // storage from 0, levels 3.. complete
  const ResidencyReads reads = residency_reads(r, approx(kRgba, 1));
  EXPECT_EQ(reads.into, ResidencyReads::Working);
  EXPECT_FALSE(reads.new_storage());
  EXPECT_EQ(reads.from, 3u);
  EXPECT_EQ(reads.to, 1u);
  EXPECT_EQ(residency_take(r, kRgba, 2, approx(kRgba, 1)).kind, ResidencyTake::Working);
  EXPECT_EQ(residency_take(r, kRgba, 0, approx(kRgba, 1)).kind, ResidencyTake::Stale) << "finer than wanted";
}

TEST(ResidencyMachine, ShrinkInTheHeldFormatNeedsNoReads) {
  const TextureResidency r = held(kRgba, 0, 0);
  EXPECT_EQ(residency_shrinks_to(r, approx(kRgba, 3)), 3u);
  EXPECT_EQ(residency_reads(r, approx(kRgba, 3)).into, ResidencyReads::None);
  EXPECT_EQ(residency_shrinks_to(r, approx(kRgba, 40)), kLast) << "clamped to the chain";
  EXPECT_EQ(residency_shrinks_to(r, approx(kRgba, 0)), kNoStep) << "already there";
  EXPECT_EQ(residency_shrinks_to(r, approx(kAstc, 3)), kNoStep)
      << "another format is a replace, not a shrink";
  EXPECT_EQ(residency_shrinks_to(r, TextureManager::kNotVisible), kNoStep);
  // A fill abandoned back to the sampled state still gives its finer storage back.
  EXPECT_EQ(residency_shrinks_to(held(kRgba, 0, 3), approx(kRgba, 3)), 3u);
}

TEST(ResidencyMachine, ChangeFormatReplacesFromTheCoarsestLevelAndIsSampledOnceAsFine) {
  TextureResidency r = held(kRgba, 2, 2);
  const ResidencyReads reads = residency_reads(r, approx(kAstc, 0));
  EXPECT_EQ(reads.into, ResidencyReads::Replace);
  EXPECT_EQ(reads.from, kLast + 1) << "every level, coarsest first";
  EXPECT_EQ(reads.to, 0u);
  EXPECT_EQ(residency_take(r, kAstc, 5, approx(kAstc, 0)).kind, ResidencyTake::Stale) << "not its coarsest";
  const ResidencyTake take = residency_take(r, kAstc, kLast, approx(kAstc, 0));
  ASSERT_EQ(take.kind, ResidencyTake::Replace);
  EXPECT_EQ(take.base, 0u);
  EXPECT_FALSE(take.refill);
  // Made: levels arrive into it, it is sampled once as fine as the old storage (level 2).
  r.next = storage(kAstc, 0, kLast + 1);
  r.next.issued = kLast;
  EXPECT_TRUE(r.filling());
  EXPECT_EQ(residency_take(r, kAstc, kLast - 1, approx(kAstc, 0)).kind, ResidencyTake::Replacement);
  EXPECT_EQ(residency_take(r, kAstc, kLast - 2, approx(kAstc, 0)).kind, ResidencyTake::Stale) << "in order";
  r.next.first = 3;
  EXPECT_FALSE(residency_replacement_sampled(r, true)) << "coarser than what is sampled";
  r.next.first = 2;
  EXPECT_TRUE(residency_replacement_sampled(r, true));
  EXPECT_FALSE(residency_replacement_sampled(r, false)) << "a load at once waits for every level";
  r.next.first = 0;
  EXPECT_TRUE(residency_replacement_sampled(r, false));
  EXPECT_EQ(residency_shrinks_to(r, approx(kRgba, 4)), kNoStep)
      << "no shrink while a replacement is under way";
}

// A change to a format whose storage is smaller first shrinks the held storage in its own
// format to the finest base no larger than the wanted storage (the backend's `no_larger`, from
// the pack's sizes): its room back at once, by a GPU copy. Not without copy-image (a refill
// would upload for nothing), not for a failed texture, not while a replacement is under way.
TEST(ResidencyMachine, AChangeToASmallerFormatShrinksTheHeldStorageFirst) {
  TextureResidency r = held(kRgba, 0, 0);
  EXPECT_EQ(residency_shrinks_to(r, approx(kAstc, 0), 1), 1u) << "RGBA8 from level 1, then ASTC";
  EXPECT_EQ(residency_shrinks_to(r, approx(kAstc, 0)), kNoStep) << "no storage of its format that small";
  EXPECT_EQ(residency_shrinks_to(held(kRgba, 1, 1), approx(kAstc, 0), 1), kNoStep)
      << "held that small already";
  EXPECT_EQ(residency_shrinks_to(r, approx(kRgba, 3), 1), 3u) << "the held format: its own target";
  EXPECT_EQ(residency_shrinks_to(held(kRgba, 0, 0, /*copy_image=*/false), approx(kAstc, 0), 1), kNoStep);
  r.read_failed = true;
  EXPECT_EQ(residency_shrinks_to(r, approx(kAstc, 0), 1), kNoStep) << "its replacement never comes";
  r.read_failed = false;
  r.next = storage(kAstc, 0, kLast + 1);
  EXPECT_EQ(residency_shrinks_to(r, approx(kAstc, 0), 1), kNoStep) << "a replacement under way";
  // Shrunk, the change is a replace as any: sampled once as fine as level 1, then refined.
  const TextureResidency shrunk = held(kRgba, 1, 1);
  EXPECT_EQ(residency_reads(shrunk, approx(kAstc, 0)).into, ResidencyReads::Replace);
}

TEST(ResidencyMachine, ACancelledChangeIsAbandoned) {
  TextureResidency r = held(kRgba, 2, 2);
  r.next = storage(kAstc, 0, 5);
  EXPECT_FALSE(residency_abandons(r, approx(kAstc, 0)));
  EXPECT_TRUE(residency_abandons(r, approx(kAstc, 1))) << "a change is kept at its exact base only";
  EXPECT_TRUE(residency_abandons(r, approx(kRgba, 2))) << "back to the held format";
  EXPECT_TRUE(residency_abandons(r, TextureManager::kNotVisible));
  EXPECT_EQ(residency_reads(r, approx(kRgba, 0)).into, ResidencyReads::None) << "(abandoned first)";
  // A copies' replacement (a grow or a shrink in flight) is never abandoned: it ends by its copies.
  TextureResidency copies = held(kRgba, 2, 2);
  copies.next = storage(kRgba, 0, 2);
  EXPECT_FALSE(copies.filling());
  EXPECT_FALSE(residency_abandons(copies, TextureManager::kNotVisible));
  EXPECT_EQ(residency_reads(copies, approx(kRgba, 0)).into, ResidencyReads::Replacement)
      << "the finer levels go into the storage being made";
}

TEST(ResidencyMachine, WithoutCopyImageChangesOfLevelAreRefills) {
  const TextureResidency grow = held(kRgba, 2, 2, /*copy_image=*/false);
  const ResidencyReads reads = residency_reads(grow, approx(kRgba, 0));
  EXPECT_EQ(reads.into, ResidencyReads::Replace) << "the kept levels read again, not copied";
  EXPECT_EQ(reads.from, kLast + 1);
  const ResidencyTake take = residency_take(grow, kRgba, kLast, approx(kRgba, 0));
  ASSERT_EQ(take.kind, ResidencyTake::Replace);
  EXPECT_TRUE(take.refill);
  EXPECT_EQ(take.base, 0u);
  // A shrink is a refill too (the streamer makes it in its shrink pass): sampled once complete.
  TextureResidency r = held(kRgba, 0, 0, false);
  EXPECT_EQ(residency_shrinks_to(r, approx(kRgba, 3)), 3u);
  r.next = storage(kRgba, 3, kLast + 1);
  r.next.issued = kLast + 1;
  r.next.refill = true;
  EXPECT_TRUE(r.filling());
  const ResidencyReads fill = residency_reads(r, approx(kRgba, 3));
  EXPECT_EQ(fill.into, ResidencyReads::Replacement);
  EXPECT_EQ(fill.to, 3u);
  r.next.first = 4;
  EXPECT_FALSE(residency_replacement_sampled(r, true)) << "coarser than its base: the old one stays sampled";
  r.next.first = 3;
  EXPECT_TRUE(residency_replacement_sampled(r, true));
  // A refill coarser than wanted (a shrink that went coarser for room) goes on; finer is abandoned.
  EXPECT_FALSE(residency_abandons(r, approx(kRgba, 1)));
  EXPECT_TRUE(residency_abandons(r, approx(kRgba, 5)));
}

TEST(ResidencyMachine, AReadErrorStopsTheStreamingButNotTheShrinks) {
  TextureResidency r = held(kRgba, 2, 2);
  r.next = storage(kAstc, 0, 5);
  r.read_failed = true;
  EXPECT_TRUE(residency_abandons(r, approx(kAstc, 0))) << "its change goes, the sampled storage stays";
  r.next = StorageRecord{};
  EXPECT_EQ(residency_reads(r, approx(kRgba, 0)).into, ResidencyReads::None);
  EXPECT_EQ(residency_take(r, kRgba, 1, approx(kRgba, 0)).kind, ResidencyTake::Stale);
  EXPECT_EQ(residency_shrinks_to(r, approx(kRgba, 4)), 4u) << "a copy reads nothing from the pack";
}

TEST(ResidencyMachine, AReadOfAnotherFormatOrAnUnwantedLevelIsStale) {
  const TextureResidency r = held(kRgba, 0, 0);
  EXPECT_EQ(residency_take(r, kAstc, kLast, approx(kRgba, 0)).kind, ResidencyTake::Stale);
  EXPECT_EQ(residency_take(r, kRgba, 0, TextureManager::kNotVisible).kind, ResidencyTake::Stale);
  EXPECT_EQ(residency_reads(held(kRgba, 2, 2), TextureManager::kNotVisible).into, ResidencyReads::None)
      << "not wanted: nothing read";
  EXPECT_EQ(residency_take(r, kRgba, 0, approx(kRgba, 0)).kind, ResidencyTake::Stale) << "already issued";
}

}  // namespace
}  // namespace triage
