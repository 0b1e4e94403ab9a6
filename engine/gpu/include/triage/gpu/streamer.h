// Texture residency on the GPU (METHOD.md §2, docs/budgets.md): each used texture is one
// immutable GL texture (glTexStorage2D) sized to its resident sub-pyramid j..L in one of its
// pack formats (RGBA8 or an ASTC block size): the storage the driver holds is exactly what
// the texture pool is charged. Its state is the approximation (format, first level), see
// texture_manager.h's approx().
//
// Changing the state makes new storage and frees the old:
//   - finer or coarser in the same format: new storage for the new sub-pyramid, the kept
//     levels copied GPU-side (glCopyImageSubData, GLES 3.2), the old storage deleted once the
//     copies are done; new finer levels then stream in, coarsest first, each sampled once
//     complete (GL_TEXTURE_BASE_LEVEL). For that instant both storages are held and charged:
//     the transient the manager plans room for. Without copy-image (GLES 3.0, 3.1) the new
//     storage is a refill: filled from the pack like a change of format (below), the old one
//     sampled meanwhile. A shrink the pool cannot hold beside the old storage waits for room;
//     where nothing under way gives room back, it goes to the finest coarser storage that fits
//     and the growth back streams in later (StreamStats::tail_shrinks).
//   - another format: a replacement storage in the new format fills from the pack, coarsest
//     level first, while the old one is still sampled; once its finest complete level is as
//     fine as the old one's it replaces the old and refines like any storage. Both are charged
//     meanwhile. Each texture has at most one replacement under way.
// Uploads (docs/budgets.md "Streaming off the frame thread"): the I/O workers (stream_io.h)
// read, check and decompress levels into the staging ring in the order the streamer plans
// them (the manager's upload order); the frame thread takes finished levels and issues their
// uploads, in block-row chunks that fit the frame's upload budget, to the GL uploader
// (gl_uploader.h): the storage creations, copies and uploads run on the upload thread's
// shared context, and the frame thread applies each when it is done (a level becomes sampled,
// a new storage replaces the old, a freed one is deleted) in the order it was issued. Without
// an upload thread they run inline, bounded also by the time left in the caller's slice at the
// measured cost per byte of each format. A level arrives over as many frames as it needs; no
// frame waits for a read or an upload unless the caller asks (deterministic runs, load_now,
// evict_to), and every wait a streaming frame would make is counted (StreamStats::frame_waits).
// Read errors come back as named errors counted in StreamStats; the texture keeps what is
// resident. No heap use after init(). Which step a texture takes next (abandon, shrink, read,
// grow, replace) is decided by the core's residency state machine (residency_machine.h); this
// is its GL backend: storages, copies, uploads, fences, the room and the reads.
#pragma once

#include <GLES3/gl3.h>

#include <cstdint>
#include <string>

#include "triage/engine_core.h"
#include "triage/error.h"
#include "triage/gpu/gl_uploader.h"
#include "triage/gpu/stream_io.h"
#include "triage/pack_reader.h"
#include "triage/residency_machine.h"
#include "triage/scheduler.h"

namespace triage::gpu {

// What a texture shows at each approximation, to whoever decides residency: stream() plans
// the read worth most per byte of any texture first [issue 20]: a level's gain over the next
// coarser one, and a replacement's levels, which show nothing until it is sampled, the gain
// over the sampled storage per byte of the reads it takes to get there.
class LevelValue {
 public:
  // Quality (<= 0, higher is better) with levels level..L of the format resident; levels
  // beyond the chain: its coarsest.
  virtual float quality(uint32_t texture, uint32_t format, uint32_t level) const = 0;

 protected:
  ~LevelValue() = default;
};

struct StreamStats {
  uint64_t uploaded_bytes = 0;  // texel or block bytes sent to GL
  uint64_t read_bytes = 0;      // compressed bytes read from the pack
  uint64_t copied_bytes = 0;    // bytes copied GPU-side from old storage into new
  uint32_t levels_completed = 0;
  uint32_t levels_freed = 0;
  // Reads that failed (EIO, the pack cut short while in use, a bad checksum): the texture
  // keeps what is resident and is not asked for again. The first one is named here.
  uint32_t io_errors = 0;
  Error first_io_error = Error::Ok;
  uint32_t first_io_error_texture = 0;
  uint32_t requests_cancelled = 0;  // planned reads no longer wanted
  uint32_t reads_discarded = 0;     // levels read that were stale when they arrived
  // Times a streaming frame (stream() without `wait`) waited: for the uploader to finish its
  // queue or a command, or for a read. None is the design (issue 36): every path of a frame is
  // bounded; this counts the waits where they would happen, so a path that adds one is seen.
  uint32_t frame_waits = 0;
  // New storages in the texture's own format filled from the pack while the old one is still
  // sampled (a context without copy-image: the kept levels are read again, not copied).
  uint32_t refills = 0;
  // Shrinks that went coarser than asked because the pool could not hold the asked storage
  // beside the old one: the texture shows its coarser levels until the growth back streams in.
  uint32_t tail_shrinks = 0;
};

class TextureStreamer {
 public:
  static constexpr uint32_t kNone = 0xffffffffu;
  ~TextureStreamer() { release(); }

  // used[t]: the scene shows texture t. Each used texture starts resident as initial[t]
  // (an approx(): format index and first level, clamped to its chain), loaded now, charged
  // to the pool. `stats` (optional) receives what the initial loads read and uploaded.
  // FormatUnsupported when initial[t] names a format the texture does not have.
  [[nodiscard]] Error init(EngineCore& engine, PackReader& pack, const uint8_t* used, const uint32_t* initial,
                           StreamStats* stats = nullptr);
  void release();

  GLuint texture(uint32_t t) const { return cur_[t].gl; }
  // The finest level t's sampled storage has room for (its base): finer than the sampled
  // state while levels stream into it, or where a fill was abandoned (kNone: unused texture).
  uint32_t storage_base(uint32_t t) const { return state_[t] == kNone ? kNone : cur_[t].base; }
  // The sampled state: approx(format, finest complete level); kNone for an unused texture.
  uint32_t resident(uint32_t t) const { return state_[t]; }
  const uint32_t* resident_states() const { return state_; }
  // The finest level the sampler uses, and its format index (kNone: unused texture).
  uint32_t resident_first(uint32_t t) const { return state_[t] == kNone ? kNone : state_[t] & 0xffffu; }
  uint32_t resident_format(uint32_t t) const { return state_[t] == kNone ? kNone : state_[t] >> 16; }
  // Every byte of texture storage held: sampled storages, levels still streaming into them,
  // replacements being built, storages freed but not deleted yet (the uploader uses them).
  uint64_t resident_bytes() const { return resident_bytes_; }
  bool used(uint32_t t) const { return state_[t] != kNone; }
  // Streaming work is under way: reads planned or staged, a level partly uploaded, commands
  // the uploader has not finished, a replacement storage being built.
  bool in_flight() const {
    if (io_.count() > 0 || partial_.texture != kNone || event_count_ > 0) return true;
    for (uint32_t t = 0; t < count_; ++t)
      if (next_[t].gl) return true;
    return false;
  }
  // The storage being built to replace t's (its copies or, in another format, its levels
  // under way; 0: none).
  GLuint replacement(uint32_t t) const { return next_[t].gl; }
  // A read failed for t: it is not streamed again (StreamStats::io_errors).
  bool io_failed(uint32_t t) const { return io_failed_[t] != 0; }
  const StreamIo& io() const { return io_; }
  const GlUploader& uploader() const { return exec_; }
  // Why the GL work runs on the frame thread (empty: on the upload thread, or asked for).
  const std::string& why_inline() const { return why_inline_; }
  // Whether shrinks and changes copy the levels they keep on the GPU (platform::gl_has_copy_image).
  bool copy_image() const { return copy_image_; }
  // Every GL texture the streamer holds (sampled, replacements being built, freed but not
  // yet deleted), each once: what the pool is charged, at GL's own size once uploads are done.
  template <class F>
  void for_each_storage(F&& f) const {
    for (uint32_t t = 0; t < count_; ++t) {
      if (cur_[t].gl) f(cur_[t].gl);
      if (next_[t].gl) f(next_[t].gl);
    }
    for (uint32_t i = 0; i < event_count_; ++i)
      if (events_[(event_head_ + i) % kMaxEvents].kind == Event::Free)
        f(events_[(event_head_ + i) % kMaxEvents].gl);
  }
  // Waits for every upload issued and applies them (tests that read GL's state, a loading
  // screen). Read errors are counted in `stats`.
  void finish_uploads(StreamStats* stats);
  // What the uploader has finished applies now, in order, without waiting (levels complete,
  // replacements swapped in, storages freed): stream() does it, and the controller again just
  // before the draw, so that the draw samples it.
  void apply_done(StreamStats* stats);

  // Coarser in the current format, now (waits for the copy; no upload when the GPU copies): new storage for
  // levels first..L, the old freed. Where the pool cannot hold both for the instant of the
  // copy, or the context has no copy-image, the old is freed first and the kept levels are
  // read again, waiting for the reads (the classical and steady schemes; a streaming frame never
  // does this: stream() refills or shrinks coarser instead). False when it cannot be done.
  bool evict_to(uint32_t t, uint32_t first, StreamStats* stats);
  // Streams toward target[t] (approx() states wanted) for textures order[0..n) in that
  // order: plans the reads (the I/O workers' queue follows the plan; reads no longer wanted
  // are cancelled), then uploads what has arrived within the per-frame upload budget (every
  // chunk a checked take) and, with `slice`, while it has time (at least one row a call).
  // Shrinks (a target in the storage's format coarser than the storage holds) apply to every
  // texture, in `order` or not. New storage needs room in the pool; when there is none the
  // texture waits. `wait`: block
  // for each read the uploads need (a run that must repeat bit for bit). Returns Ok or a GL
  // error; read errors are counted in stats and do not stop the frame.
  [[nodiscard]] Error stream(const uint32_t* target, const uint32_t* order, uint32_t n, StreamStats* stats,
                             const SliceContext* slice = nullptr, bool wait = false);
  // The reads' order across textures: without a value (the default), one level of each
  // texture a round in `order`, every texture's coarse levels before any one's finest; with
  // one, the next level worth most per byte first (ties in `order`). Each texture's levels
  // are read coarsest first either way. `value` must outlive the streaming.
  void set_level_value(const LevelValue* value) { level_value_ = value; }
  // End of a frame whose draws sampled the textures: its fence is kept, and until it has
  // signalled, uploads go only into storage no submitted frame samples (new storage, a
  // replacement not yet swapped in), so no upload waits for the GPU to finish reading a texture
  // it would write (llvmpipe waits in the upload call; other drivers copy or stall). Copies
  // from the sampled storage into new storage do not wait: both only read it.
  void end_frame();
  // Brings t to `state` now, ignoring the upload budget (the classical scheme, the steady
  // mode's atomic change, priming): waits for its reads. TexturePoolFull when the new
  // storage does not fit; a read's error as it is.
  [[nodiscard]] Error load_now(uint32_t t, uint32_t state, StreamStats* stats);

 private:
  struct Storage {
    GLuint gl = 0;
    uint32_t format = 0;    // index into the texture's pack formats
    uint32_t base = 0;      // pack level held as storage level 0
    uint32_t first = 0;     // finest complete pack level (levels first..L hold data)
    uint32_t issued = 0;    // finest pack level whose uploads are issued (<= first)
    uint32_t id = 0;        // serial: which storage an issued command's completion is for
    uint64_t last_seq = 0;  // the uploader's last command that touches it
    uint64_t made = 0;      // the frame it was made in (frame_: no submitted draw samples it yet)
    // A replacement (next_) in the sampled storage's format filled from the pack rather than by
    // copies (no copy-image): like a change of format, it is sampled once it is as fine as the
    // old storage, or complete.
    bool refill = false;
  };
  // What the frame thread does when the uploader has run a command (FIFO, by seq).
  struct Event {
    enum Kind : uint8_t { Retire, Level, Swap, Free };
    Kind kind = Retire;
    bool head = false;  // the I/O head taken for it is retired
    uint32_t texture = 0, storage = 0, level = 0;
    GLuint gl = 0;  // Free: the texture to delete
    uint64_t seq = 0;
  };
  static constexpr uint32_t kMaxEvents = 1024;
  // Passes of a frame's shrinks, each on the room the previous one's finished copies gave back.
  static constexpr uint32_t kShrinkRounds = 8;
  // A level partly uploaded into t's storage (cur_ or next_): rows done so far.
  struct Partial {
    uint32_t texture = kNone, format = 0, level = 0, rows = 0;
  };
  enum class Take : uint8_t { Stale, Complete, Partial };
  uint64_t storage_bytes(uint32_t t, uint32_t format, uint32_t base) const;
  // New storage (format, levels base..L), charged; 0 storage on error.
  Error make_storage(uint32_t t, uint32_t format, uint32_t base, Storage* out);
  void free_storage(Storage& s);
  void delete_texture(GLuint gl);  // (charged storage: credited, then deleted)
  // The sampler uses s's levels first..L (GL_TEXTURE_BASE_LEVEL within the storage).
  void sample_from_first(const Storage& s);
  // Frees s once the uploader is done with it (now, or by a Free event).
  void retire_storage(Storage& s);
  // t's sampled storage to be replaced by one from `base` in the same format (next_[t]), the
  // kept levels copied; it is sampled from the Swap event on (at once with `sync`). Without room
  // for both or without copy-image the kept levels are read again at once: outside a streaming
  // frame only (load_now, evict_to).
  Error restorage(uint32_t t, uint32_t base, bool sync, StreamStats* stats);
  // A replacement for t in its own format from `base` (next_[t], refill), filled from the pack
  // by the streaming while the old storage is sampled: a context without copy-image.
  Error begin_refill(uint32_t t, uint32_t base, StreamStats* stats);
  // t's storages as the residency state machine sees them (residency_machine.h): the steps
  // it takes are decided there, carried out here.
  TextureResidency record(uint32_t t) const;
  // t's replacement is filled from the pack (another format, or a refill), not by copies.
  bool filling(uint32_t t) const { return record(t).filling(); }
  // Issues block rows *rows.. of level s.issued - 1 from `data`, as many as `limit` bytes, the
  // uploader's queue and (inline) the slice allow (at least one when `progress`); *done once
  // every row is issued (the level is complete when its Level event applies).
  Error issue_rows(uint32_t t, Storage& s, const uint8_t* data, uint32_t* rows, uint64_t limit,
                   const SliceContext* slice, bool progress, bool* done, StreamStats* stats);
  // Every event applied, waiting for the uploader (apply_done() applies those it has run).
  void drain(StreamStats* stats);
  // What the uploader has done applies. `wait` (deterministic): drain() first, so that how far
  // the upload thread got never decides what applies, and every read taken so far retires, so
  // the next read never waits on staging they hold (the frame would wait on a worker waiting
  // on the frame; found on gallery-x10 at a quarter, --fps 10 --deterministic).
  void settle(bool wait, StreamStats* stats);
  bool push_event(const Event& e);
  bool events_full() const { return event_count_ + 2 > kMaxEvents; }
  Storage* storage_by_id(uint32_t t, uint32_t id);
  // Level `level` of s is complete: sampled from now on.
  void level_complete(uint32_t t, Storage& s, uint32_t level, StreamStats* stats, bool early_swap = true);
  Storage& working(uint32_t t) { return next_[t].gl ? next_[t] : cur_[t]; }
  // Every missing level of s down to `down_to` now, outside the upload budget (waits for reads).
  Error fill_now(uint32_t t, Storage& s, uint32_t down_to, StreamStats* stats);
  uint64_t row_bytes(uint32_t t, uint32_t format, uint32_t level) const;
  uint32_t block_rows(uint32_t t, uint32_t format, uint32_t level) const;
  void sync_state(uint32_t t);
  // t's replacement in another format is no longer wanted: freed (none in t's format).
  void abandon_change(uint32_t t);
  // t's complete replacement becomes its sampled storage, the old one freed.
  void swap_in(uint32_t t, StreamStats* stats);
  void forget_partial(uint32_t t) {
    if (partial_.texture == t) partial_ = Partial{};
  }
  // Appends t's missing levels toward `want` to the plan (none when it must wait).
  // The levels [last, next) of one texture the plan reads, coarsest first; with a
  // LevelValue, what its next level is worth per byte.
  struct Span {
    uint32_t texture = 0, format = 0, next = 0, last = 0;
    // Into a replacement: the level at which it is first sampled (the first finer than the
    // sampled storage, or its last when it never is finer), and the held storage's quality.
    bool replacement = false;
    uint32_t shows = 0;
    float held = 0.0f;
    float value = 0.0f;
  };
  // What the span's next read is worth per byte (LevelValue's comment).
  float span_value(const Span& sp) const;
  // t's levels to read toward `want` (false: none, or it waits for room); its new storage
  // is counted in plan_room_.
  bool plan_span(uint32_t t, uint32_t want, Span* out);
  // plan_[0, plan_n_): the reads of this frame (stream()).
  void plan_reads(const uint32_t* target, const uint32_t* order, uint32_t n);
  Span* spans_ = nullptr;  // [textures]
  // This frame's textures whose storage may change before the reads are planned: a replacement
  // under way, or a shrink wanted (stream(): one scan of every texture, then the shrink passes
  // over these alone).
  uint32_t* changing_ = nullptr;  // [textures]
  uint32_t changing_n_ = 0;
  const LevelValue* level_value_ = nullptr;
  // The arrived head applied to t's storage.
  Error take_head(const StreamIo::Head& h, const uint32_t* target, const SliceContext* slice, bool progress,
                  Take* out, Event* ev, StreamStats* stats);
  // A streaming frame's shrink toward `first`, issued (a copy whose Swap applies later, or a
  // refill); false when it must wait for room. `coarser`: where the pool cannot hold the asked
  // storage beside the old one, the finest coarser one it holds (the texture shows those levels
  // until the growth back streams in; StreamStats::tail_shrinks).
  bool shrink(uint32_t t, uint32_t first, StreamStats* stats, bool coarser);
  // For `want` in another format than t's held storage: the finest base of the held format
  // whose storage is no larger than the wanted one (residency_shrinks_to's `no_larger`), or
  // kNoStep (the same format, a format the pack lacks, or none that small).
  uint32_t no_larger_base(uint32_t t, uint32_t want) const;
  // The base a streaming frame shrinks t (record r) to toward `want` (residency_shrinks_to).
  uint32_t shrink_target(const TextureResidency& r, uint32_t t, uint32_t want) const {
    return residency_shrinks_to(r, want, no_larger_base(t, want));
  }
  void record_io_error(uint32_t t, Error e, StreamStats* stats);

  EngineCore* engine_ = nullptr;
  PackReader* pack_ = nullptr;
  uint32_t count_ = 0;
  uint32_t* state_ = nullptr;     // [textures]
  Storage* cur_ = nullptr;        // [textures] sampled
  Storage* next_ = nullptr;       // [textures] replacement being built (gl = 0: none)
  uint8_t* io_failed_ = nullptr;  // [textures]
  Partial partial_{};
  uint64_t resident_bytes_ = 0;
  uint32_t serial_ = 0;
  Event events_[kMaxEvents];
  uint32_t event_head_ = 0, event_count_ = 0;
  // The first this many events (from the head) have had their read's staging retired: their
  // commands have run (GlUploader::ran), though they may not be done.
  uint32_t events_unstaged_ = 0;
  bool copy_image_ = false;
  uint64_t frame_ = 1;
  GLsync frame_fence_ = nullptr;  // the last submitted frame's, until it has signalled
  // The GPU has finished every submitted frame (the fence polled, never waited on, unless the
  // stream() call waits: wait_gpu_).
  bool gpu_idle();
  // Room in the pool now, or once the frees that pending events make are done.
  bool fits_soon(uint64_t bytes) const {
    const Budget& pool = engine_->gpu().pool(GpuBudget::Textures);
    return bytes <= pool.remaining() + pending_free_;
  }
  uint64_t pending_free_ = 0;  // bytes the queued Swap and Free events give back (stream())
  void count_pending_free();
  // stream()'s work, inside the frame's wait accounting.
  Error stream_frame(const uint32_t* target, const uint32_t* order, uint32_t n, StreamStats* stats,
                     const SliceContext* slice, bool wait);
  uint64_t plan_room_ = 0;     // new storage the growths planned so far will make
  bool waiting_room_ = false;  // take_head's Partial: waiting for room those events give back
  // Inside a streaming frame (stream() without `wait`): every wait there is counted
  // (StreamStats::frame_waits), and the reload at once is a fault (debug assert).
  bool in_frame_ = false;
  uint32_t frame_waits_ = 0;
  void waited() { frame_waits_ += in_frame_ ? 1 : 0; }
  bool wait_gpu_ = false;
  StreamIo io_;
  GlUploader exec_;
  std::string why_inline_;
  IoRequest plan_[StreamIo::kMaxRequests];
  uint32_t plan_n_ = 0;
};

}  // namespace triage::gpu
