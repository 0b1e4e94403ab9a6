// One texture's residency as a state machine (issue 36; docs/budgets.md): the sampled storage
// and the replacement under way, each a sub-pyramid base..L of one pack format, and the step the
// streaming takes next toward a wanted approximation (texture_manager.h's approx()). No GL: the
// GL backend (gpu::TextureStreamer) holds the GL names, the room, the reads and the uploads,
// and asks these questions in the order of its frame — abandon, shrink, plan the reads, take
// an arrived read, sample a level — then carries out the answer.
//
// The steps, one name each:
//   abandon  the replacement under way is no longer wanted: freed, its room given back.
//   shrink   coarser in the held format: new storage from a coarser base, the kept levels
//            copied on the GPU (copy-image) or refilled from the pack; also before a change to
//            a format whose storage is smaller, by a GPU copy, so its room comes back at once.
//   read     levels into storage that holds them: the sampled one, or the replacement.
//   grow     finer in the held format by copies: new storage from a finer base, the kept
//            levels copied, the finer ones read.
//   replace  a replacement filled from the pack, every level coarsest first: another format,
//            or the held format on a context without copy-image (a refill); it is sampled
//            once it is as fine as the old storage (or complete), and the old one freed.
#pragma once

#include <cstdint>

namespace triage {

struct StorageRecord {
  bool held = false;
  bool refill = false;  // (a replacement) filled from the pack in the sampled storage's format
  uint32_t format = 0;  // index into the texture's pack formats
  uint32_t base = 0;    // pack level held as storage level 0
  uint32_t first = 0;   // finest complete level (first..L hold data)
  uint32_t issued = 0;  // finest level whose uploads are issued (<= first)
};

struct TextureResidency {
  StorageRecord cur;       // sampled
  StorageRecord next;      // the replacement under way (held = false: none)
  uint32_t last = 0;       // the texture's coarsest pack level
  bool copy_image = true;  // the context copies levels on the GPU (GLES 3.2)
  // A read of this texture failed (EIO, a pack cut short, a bad checksum): it keeps what is
  // sampled, streams nothing more, and a replacement under way is abandoned.
  bool read_failed = false;

  // The replacement is filled from the pack (another format, or a refill), not by copies.
  bool filling() const { return next.held && (next.format != cur.format || next.refill); }
  // Where levels in the held format are uploaded: the copies' replacement while under way.
  const StorageRecord& working() const { return next.held ? next : cur; }
};

// The replacement under way is no longer wanted for `want` (kNotVisible included): abandon.
// A change of format is kept only at exactly the wanted base; a refill also when coarser than
// wanted (the rest streams after its swap).
bool residency_abandons(const TextureResidency& r, uint32_t want);

// The base to shrink to for `want`, or kNoStep; no replacement under way. In the held format:
// a target coarser than the held storage. Another format: `no_larger`, the finest base of the
// held format whose storage is no larger than the wanted one (the caller's, from the pack's
// sizes; kNoStep for none), when finer than it is held — the held storage shrinks by a GPU copy
// before the replacement is made, its room back at once where the replacement gives it back
// only once sampled. Not without copy-image (the shrink would be a refill, uploads for
// nothing), nor for a texture whose reads failed (its replacement never comes).
constexpr uint32_t kNoStep = 0xffffffffu;
uint32_t residency_shrinks_to(const TextureResidency& r, uint32_t want, uint32_t no_larger = kNoStep);

// The reads toward `want` (none for a failed texture or kNotVisible):
// levels [to, from) coarsest first, into `into`. new_storage(): the first read needs new
// storage from `to` in `format` (grow, or replace), whose room the caller finds.
struct ResidencyReads {
  enum Into : uint8_t { None, Working, Replacement, Grow, Replace } into = None;
  uint32_t format = 0, from = 0, to = 0;
  bool new_storage() const { return into == Grow || into == Replace; }
};
ResidencyReads residency_reads(const TextureResidency& r, uint32_t want);

// Where an arrived read of (format, level) goes, toward `want`: Stale (not wanted, or out of
// order), into the replacement or the working storage, after a grow's copies (Grow: new
// storage from the wanted level first), or into a new replacement made for it (Replace: its
// coarsest level has arrived; `refill` when in the held format).
struct ResidencyTake {
  enum Kind : uint8_t { Stale, Replacement, Working, Grow, Replace } kind = Stale;
  uint32_t base = 0;    // Grow, Replace: the new storage's base
  bool refill = false;  // Replace
};
ResidencyTake residency_take(const TextureResidency& r, uint32_t format, uint32_t level, uint32_t want);

// A level of the replacement has completed: it is sampled now, the old storage freed (a change
// of format or a refill as fine as the sampled storage, or complete; `early`: as fine is enough).
bool residency_replacement_sampled(const TextureResidency& r, bool early);

}  // namespace triage
