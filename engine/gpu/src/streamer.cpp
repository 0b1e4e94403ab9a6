#include "triage/gpu/streamer.h"

#include <GLES3/gl32.h>

#include <algorithm>

#include "triage/assert.h"
#include "triage/gpu/gl_formats.h"
#include "triage/platform/gl.h"
#include "triage/residency_machine.h"
#include "triage/texture_manager.h"

namespace triage::gpu {

namespace {
uint32_t last_level(const PackReader& pack, uint32_t t) { return pack.texture(t).level_count - 1; }
}  // namespace

void TextureStreamer::release() {
  if (!engine_) return;
  io_.shutdown();
  exec_.shutdown();  // (runs what was issued first)
  for (; event_count_ > 0; --event_count_, event_head_ = (event_head_ + 1) % kMaxEvents)
    if (events_[event_head_].kind == Event::Free) delete_texture(events_[event_head_].gl);
  events_unstaged_ = 0;
  for (uint32_t t = 0; t < count_; ++t) {
    if (cur_[t].gl) free_storage(cur_[t]);
    if (next_[t].gl) free_storage(next_[t]);
  }
  if (frame_fence_) glDeleteSync(frame_fence_);
  frame_fence_ = nullptr;
  resident_bytes_ = 0;
  engine_ = nullptr;
  count_ = 0;
}

bool TextureStreamer::gpu_idle() {
  if (!frame_fence_) return true;
  // A run that must repeat waits for the GPU instead (what is uploaded must not depend on when
  // the GPU finishes).
  const GLenum status = wait_gpu_
                            ? glClientWaitSync(frame_fence_, GL_SYNC_FLUSH_COMMANDS_BIT, 10'000'000'000ull)
                            : glClientWaitSync(frame_fence_, 0, 0);
  if (status != GL_ALREADY_SIGNALED && status != GL_CONDITION_SATISFIED) return false;
  glDeleteSync(frame_fence_);
  frame_fence_ = nullptr;
  return true;
}

void TextureStreamer::end_frame() {
  if (!engine_) return;
  if (frame_fence_) glDeleteSync(frame_fence_);
  frame_fence_ = glFenceSync(GL_SYNC_GPU_COMMANDS_COMPLETE, 0);
  glFlush();
  ++frame_;
}

Error TextureStreamer::init(EngineCore& engine, PackReader& pack, const uint8_t* used,
                            const uint32_t* initial, StreamStats* stats) {
  release();
  const uint32_t n = pack.texture_count();
  LinearArena& arena = engine.persistent_arena();
  state_ = arena.allocate_array<uint32_t>(std::max(n, 1u));
  cur_ = arena.allocate_array<Storage>(std::max(n, 1u));
  next_ = arena.allocate_array<Storage>(std::max(n, 1u));
  io_failed_ = arena.allocate_array<uint8_t>(std::max(n, 1u));
  spans_ = arena.allocate_array<Span>(std::max(n, 1u));
  changing_ = arena.allocate_array<uint32_t>(std::max(n, 1u));
  if (!state_ || !cur_ || !next_ || !io_failed_ || !spans_ || !changing_) return Error::ArenaFull;
  uint64_t widest_row = 0;  // the unpack buffers hold a chunk of rows, at least the widest row
  bool any = false;
  for (uint32_t t = 0; t < n; ++t)
    if (used[t]) {
      any = true;
      for (uint32_t f = 0; f < pack.texture(t).format_count; ++f) {
        const pack::FormatInfo* fi = pack::format_info(pack.texture(t).formats[f]);
        if (!fi) return Error::PackUnknownFormat;
        widest_row =
            std::max(widest_row, pack::format_level_bytes(*fi, pack.level(t, f, 0).width, fi->block_height));
      }
    }
  engine_ = &engine;
  pack_ = &pack;
  count_ = n;
  partial_ = Partial{};
  plan_n_ = 0;
  resident_bytes_ = 0;
  event_head_ = event_count_ = events_unstaged_ = 0;
  copy_image_ = platform::gl_has_copy_image();
  for (uint32_t t = 0; t < n; ++t) {
    state_[t] = kNone;
    cur_[t] = next_[t] = Storage{};
    io_failed_[t] = 0;
  }
  if (any) {
    if (Error e = io_.init(pack, used, engine.desc().io_workers, engine.desc().staging_bytes,
                           engine.desc().upload_bytes_per_frame);
        e != Error::Ok)
      return e;
    if (Error e = exec_.init(!engine.desc().upload_on_frame_thread, widest_row, engine.gpu(), &why_inline_);
        e != Error::Ok)
      return e;
  }
  StreamStats ignored;
  for (uint32_t t = 0; t < n; ++t) {
    if (!used[t]) continue;
    const uint32_t f = approx_format(initial[t]);
    if (f >= pack.texture(t).format_count) return Error::FormatUnsupported;
    const uint32_t base = std::min(approx_level(initial[t]), last_level(pack, t));
    if (Error e = make_storage(t, f, base, &cur_[t]); e != Error::Ok) return e;
    sync_state(t);
    if (Error e = fill_now(t, cur_[t], base, stats ? stats : &ignored); e != Error::Ok) return e;
    sync_state(t);
  }
  if (!platform::gl_check_error("TextureStreamer::init", __FILE__, __LINE__)) return Error::GlError;
  return Error::Ok;
}

uint64_t TextureStreamer::storage_bytes(uint32_t t, uint32_t format, uint32_t base) const {
  return pack_->subpyramid_bytes(t, format, base);
}

uint64_t TextureStreamer::row_bytes(uint32_t t, uint32_t format, uint32_t level) const {
  const pack::FormatInfo& fi = *pack::format_info(pack_->texture(t).formats[format]);
  return pack::format_level_bytes(fi, pack_->level(t, format, level).width, fi.block_height);
}

uint32_t TextureStreamer::block_rows(uint32_t t, uint32_t format, uint32_t level) const {
  const pack::FormatInfo& fi = *pack::format_info(pack_->texture(t).formats[format]);
  return (pack_->level(t, format, level).height + fi.block_height - 1) / fi.block_height;
}

void TextureStreamer::sync_state(uint32_t t) { state_[t] = approx(cur_[t].format, cur_[t].first); }

Error TextureStreamer::make_storage(uint32_t t, uint32_t format, uint32_t base, Storage* out) {
  const uint32_t last = last_level(*pack_, t);
  const uint64_t bytes = storage_bytes(t, format, base);
  if (!engine_->gpu().fits(GpuBudget::Textures, bytes)) return Error::TexturePoolFull;
  const pack::LevelRecord& lv = pack_->level(t, format, base);
  if (exec_.free_slots() == 0) return Error::ContainerFull;
  Storage s;
  s.format = format;
  s.base = base;
  s.made = frame_;
  s.first = s.issued = last + 1;  // nothing complete yet
  s.id = ++serial_;
  GL_CHECK(glGenTextures(1, &s.gl));
  if (Error e = engine_->gpu().charge(GpuKind::Texture, s.gl, GpuBudget::Textures, bytes); e != Error::Ok) {
    glDeleteTextures(1, &s.gl);
    return e;
  }
  GlTransfer c;
  c.op = GlTransfer::Op::Storage;
  c.tex = s.gl;
  c.levels = last - base + 1;
  c.internal_format = texture_internal_format(pack_->texture(t).formats[format]);
  c.width = lv.width;
  c.height = lv.height;
  c.level = last - base;  // the base level: nothing sampled until a level is complete
  resident_bytes_ += bytes;
  if (Error e = exec_.issue(c, &s.last_seq); e != Error::Ok) {
    free_storage(s);
    return e;
  }
  *out = s;
  return Error::Ok;
}

void TextureStreamer::delete_texture(GLuint gl) {
  resident_bytes_ -= engine_->gpu().bytes_of(GpuKind::Texture, gl);
  engine_->gpu().release(GpuKind::Texture, gl);
  glDeleteTextures(1, &gl);
}

void TextureStreamer::free_storage(Storage& s) {
  if (s.gl) delete_texture(s.gl);
  s = Storage{};
}

void TextureStreamer::sample_from_first(const Storage& s) {
  GL_CHECK(glBindTexture(GL_TEXTURE_2D, s.gl));
  GL_CHECK(glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_BASE_LEVEL, GLint(s.first - s.base)));
}

TextureResidency TextureStreamer::record(uint32_t t) const {
  auto rec = [](const Storage& s) {
    StorageRecord r;
    r.held = s.gl != 0;
    r.refill = s.refill;
    r.format = s.format;
    r.base = s.base;
    r.first = s.first;
    r.issued = s.issued;
    return r;
  };
  TextureResidency r;
  r.cur = rec(cur_[t]);
  r.next = rec(next_[t]);
  r.last = last_level(*pack_, t);
  r.copy_image = copy_image_;
  r.read_failed = io_failed_[t] != 0;
  return r;
}

void TextureStreamer::abandon_change(uint32_t t) {
  if (!filling(t)) return;
  forget_partial(t);
  retire_storage(next_[t]);
}

void TextureStreamer::record_io_error(uint32_t t, Error e, StreamStats* stats) {
  if (stats->io_errors++ == 0) {
    stats->first_io_error = e;
    stats->first_io_error_texture = t;
  }
  io_failed_[t] = 1;
  abandon_change(t);
  forget_partial(t);
}

void TextureStreamer::retire_storage(Storage& s) {
  if (!s.gl) return;
  if (s.last_seq > exec_.done()) {  // the uploader still reads or writes it: deleted when done
    Event ev;
    ev.kind = Event::Free;
    ev.gl = s.gl;
    if (!push_event(ev)) {  // (no room for the event: wait here)
      waited();
      exec_.wait(s.last_seq);
      free_storage(s);
    }
    s = Storage{};
    return;
  }
  free_storage(s);
}

bool TextureStreamer::push_event(const Event& e) {
  if (event_count_ == kMaxEvents) return false;
  Event& slot = events_[(event_head_ + event_count_) % kMaxEvents];
  slot = e;
  slot.seq = exec_.issued();  // after everything issued so far: the events stay in order
  ++event_count_;
  return true;
}

TextureStreamer::Storage* TextureStreamer::storage_by_id(uint32_t t, uint32_t id) {
  if (cur_[t].gl && cur_[t].id == id) return &cur_[t];
  if (next_[t].gl && next_[t].id == id) return &next_[t];
  return nullptr;
}

void TextureStreamer::level_complete(uint32_t t, Storage& s, uint32_t level, StreamStats* stats,
                                     bool early_swap) {
  TRIAGE_ASSERT(level + 1 == s.first, "levels complete coarsest first");
  s.first = level;
  ++stats->levels_completed;
  sample_from_first(s);
  if (&s == &next_[t]) {
    // Another format replaces the old as soon as it is as fine as what is sampled, and
    // refines from there like any storage (waiting for it to complete kept a texture coming
    // into view at its tail until its whole chain had arrived).
    // (Not while fill_now() fills the replacement: it swaps once every level is in.) A refill
    // in the same format does the same.
    if (residency_replacement_sampled(record(t), early_swap)) swap_in(t, stats);
  } else if (&s == &cur_[t]) {
    sync_state(t);
  }
}

void TextureStreamer::apply_done(StreamStats* stats) {
  // A read's staging is free once the uploads that read it have run (their calls copied it),
  // before they are done: the I/O workers read ahead into it meanwhile. (done is read first:
  // ran is then at least done, so every event applied below has had its staging retired.)
  const uint64_t done = exec_.done(), ran = exec_.ran();
  for (; events_unstaged_ < event_count_; ++events_unstaged_) {
    Event& ev = events_[(event_head_ + events_unstaged_) % kMaxEvents];
    if (ev.seq > ran) break;
    if (ev.head) io_.retire_head();
    ev.head = false;
  }
  while (event_count_ > 0 && events_[event_head_].seq <= done) {
    const Event ev = events_[event_head_];
    TRIAGE_ASSERT(events_unstaged_ > 0 && !ev.head, "an event done has run: its staging is retired");
    event_head_ = (event_head_ + 1) % kMaxEvents;
    --event_count_;
    --events_unstaged_;
    const uint32_t t = ev.texture;
    switch (ev.kind) {
      case Event::Retire: break;
      case Event::Level:
        if (Storage* s = storage_by_id(t, ev.storage)) level_complete(t, *s, ev.level, stats);
        break;
      case Event::Swap:  // the copies are done: the new storage is sampled, the old freed
        if (next_[t].gl && next_[t].id == ev.storage) {
          sample_from_first(next_[t]);
          swap_in(t, nullptr);
        }
        break;
      case Event::Free: delete_texture(ev.gl); break;
    }
  }
}

void TextureStreamer::drain(StreamStats* stats) {
  if (exec_.done() != exec_.issued()) waited();
  exec_.wait_all();
  apply_done(stats);
  TRIAGE_ASSERT(event_count_ == 0, "every event applies once its commands are done");
}

void TextureStreamer::settle(bool wait, StreamStats* stats) {
  if (wait)
    drain(stats);
  else
    apply_done(stats);
}

void TextureStreamer::finish_uploads(StreamStats* stats) {
  if (engine_) drain(stats);
}

Error TextureStreamer::issue_rows(uint32_t t, Storage& s, const uint8_t* data, uint32_t* rows_done,
                                  uint64_t limit, const SliceContext* slice, bool progress, bool* done,
                                  StreamStats* stats) {
  *done = false;
  const uint32_t level = s.issued - 1, code = pack_->texture(t).formats[s.format];
  const pack::FormatInfo& fi = *pack::format_info(code);
  const pack::LevelRecord& lv = pack_->level(t, s.format, level);
  const uint64_t row = row_bytes(t, s.format, level);
  const uint32_t total = block_rows(t, s.format, level);
  while (*rows_done < total && exec_.free_slots() > 0) {
    // Rows this chunk: what the budget and the uploader's command allow, and inline (the
    // uploads then cost the frame thread) the time left at the measured cost per byte; at
    // least one row when the caller must progress.
    uint64_t rows =
        std::min<uint64_t>({uint64_t(total - *rows_done), limit / row, exec_.max_upload_bytes() / row});
    if (slice && !exec_.threaded()) {
      const uint64_t now = slice->now_ns();
      // 80 % of what is left: the measured cost is a mean, a chunk may cost more.
      const double left = now < slice->deadline_ns() ? 0.8 * double(slice->deadline_ns() - now) : 0.0;
      rows = std::min<uint64_t>(rows, uint64_t(left / (exec_.ns_per_byte(code) * double(row))));
    }
    if (rows == 0 && progress && limit >= row) rows = 1;
    if (rows == 0) break;
    progress = false;
    GlTransfer c;
    c.op = GlTransfer::Op::Upload;
    c.code = uint8_t(code);
    c.tex = s.gl;
    c.internal_format = texture_internal_format(code);
    c.level = level - s.base;
    c.y = *rows_done * fi.block_height;
    c.width = lv.width;
    c.height = std::min<uint32_t>(lv.height, uint32_t(*rows_done + rows) * fi.block_height) - c.y;
    c.block_height = fi.block_height;
    c.row_bytes = row;
    c.bytes = rows * row;
    c.data = data + size_t(*rows_done) * row;
    if (Error e = exec_.issue(c, &s.last_seq); e != Error::Ok) return e;
    stats->uploaded_bytes += c.bytes;
    limit -= c.bytes;
    *rows_done += uint32_t(rows);
  }
  if (*rows_done < total) return Error::Ok;
  s.issued = level;
  *rows_done = 0;
  *done = true;
  return Error::Ok;
}

Error TextureStreamer::fill_now(uint32_t t, Storage& s, uint32_t down_to, StreamStats* stats) {
  if (s.first <= std::max(down_to, s.base)) return Error::Ok;
  // The reads this needs go first: whatever was planned is dropped (stream() plans it again).
  TRIAGE_ASSERT(!in_frame_, "a streaming frame never fills a storage at once");
  waited();
  drain(stats);
  io_.cancel_from(0);
  plan_n_ = 0;
  forget_partial(t);
  while (s.first > std::max(down_to, s.base)) {
    if (Error e = io_.submit(IoRequest{t, s.format, s.first - 1}); e != Error::Ok) return e;
    StreamIo::Head h;
    if (!io_.head(&h, true)) return Error::InvalidState;
    if (h.error != Error::Ok) {
      io_.retire_head();
      record_io_error(t, h.error, stats);
      return h.error;
    }
    stats->read_bytes += pack_->level(t, s.format, s.first - 1).stored_bytes;
    uint32_t rows = 0;
    bool done = false;
    Error e = Error::Ok;
    while (!done && e == Error::Ok) {
      e = issue_rows(t, s, h.data, &rows, ~0ull, nullptr, true, &done, stats);
      exec_.wait_all();
    }
    io_.retire_head();
    if (e != Error::Ok) return e;
    if (exec_.error() != Error::Ok) return exec_.error();
    level_complete(t, s, s.issued, stats, /*early_swap=*/false);
  }
  return Error::Ok;
}

Error TextureStreamer::restorage(uint32_t t, uint32_t base, bool sync, StreamStats* stats) {
  Storage& c = cur_[t];
  TRIAGE_ASSERT(!next_[t].gl, "one replacement at a time");
  const uint32_t last = last_level(*pack_, t), format = c.format;
  const uint32_t keep = std::max(c.issued, base);  // levels that carry over (issued ones are done first)
  const uint64_t new_bytes = storage_bytes(t, format, base);
  const bool room = engine_->gpu().fits(GpuBudget::Textures, new_bytes);
  // Without room for both (a shrink only: a growth waits for room) or without copy-image, the
  // old storage goes first and the kept levels are read again, now: never in a streaming
  // frame, which refills (begin_refill) or shrinks coarser (shrink) instead.
  const bool reload = !room || !copy_image_;
  TRIAGE_ASSERT(!reload || !in_frame_, "a streaming frame never reloads at once");
  if (!room && base <= c.base) return Error::TexturePoolFull;
  if (!reload && (exec_.free_slots() < last - keep + 2 || events_full())) return Error::ContainerFull;
  forget_partial(t);  // a level part-issued into the old storage does not carry over
  if (reload) {       // at once: wait for what the old storage is part of, free it, read the levels again
    drain(stats);
    const uint32_t have = std::max(c.first, base);
    if (!room) free_storage(c);
    Storage n;
    const Error e = make_storage(t, format, base, &n);
    TRIAGE_ASSERT(e == Error::Ok || room, "a smaller storage fits where the larger one was");
    if (e != Error::Ok) return e;
    free_storage(c);  // (no-op when freed above)
    c = n;
    const Error fe = fill_now(t, c, have, stats);
    sync_state(t);
    return fe;
  }
  Storage n;
  if (Error e = make_storage(t, format, base, &n); e != Error::Ok) return e;
  for (uint32_t l = keep; l <= last; ++l) {
    const pack::LevelRecord& lv = pack_->level(t, format, l);
    GlTransfer cp;
    cp.op = GlTransfer::Op::Copy;
    cp.src = c.gl;
    cp.src_level = l - c.base;
    cp.tex = n.gl;
    cp.level = l - base;
    cp.width = lv.width;
    cp.height = lv.height;
    if (Error e = exec_.issue(cp, &n.last_seq); e != Error::Ok) {
      retire_storage(n);
      return e;
    }
    stats->copied_bytes += lv.raw_bytes;
  }
  c.last_seq = n.last_seq;
  n.first = n.issued = keep;  // (sampled once the copies are done: the Swap event)
  next_[t] = n;
  Event ev;
  ev.kind = Event::Swap;
  ev.texture = t;
  ev.storage = n.id;
  (void)push_event(ev);  // (room checked above)
  if (sync) drain(stats);
  return Error::Ok;
}

Error TextureStreamer::begin_refill(uint32_t t, uint32_t base, StreamStats* stats) {
  TRIAGE_ASSERT(!next_[t].gl, "one replacement at a time");
  if (Error e = make_storage(t, cur_[t].format, base, &next_[t]); e != Error::Ok) return e;
  next_[t].refill = true;
  ++stats->refills;
  return Error::Ok;
}

bool TextureStreamer::shrink(uint32_t t, uint32_t first, StreamStats* stats, bool coarser) {
  if (!used(t)) return true;
  if (next_[t].gl) return false;  // a replacement under way: after it
  Storage& c = cur_[t];
  const uint32_t last = last_level(*pack_, t);
  first = std::min(first, last);
  if (first <= c.base) return true;  // nothing held finer than that
  auto fits = [&](uint32_t j) {
    return engine_->gpu().fits(GpuBudget::Textures, storage_bytes(t, c.format, j));
  };
  // Room that the uploader's finished copies give back is taken first.
  if (event_count_ > 0 && !fits(first)) apply_done(stats);
  uint32_t to = first;
  if (coarser)
    while (to < last && !fits(to)) ++to;
  if (!fits(to)) return false;  // waits for room
  if (!copy_image_) {  // the kept levels read again into the new storage, the old one sampled meanwhile
    if (begin_refill(t, to, stats) != Error::Ok) return false;
  } else {
    const uint32_t freed = to > c.first ? to - c.first : 0;         // (a refill counts them at its swap)
    if (restorage(t, to, false, stats) != Error::Ok) return false;  // waits (the uploader's queue)
    stats->levels_freed += freed;
  }
  if (to != first) ++stats->tail_shrinks;
  return true;
}

uint32_t TextureStreamer::no_larger_base(uint32_t t, uint32_t want) const {
  const Storage& c = cur_[t];
  if (!c.gl || want == TextureManager::kNotVisible || approx_format(want) == c.format ||
      approx_format(want) >= pack_->texture(t).format_count)
    return kNoStep;
  const uint32_t last = last_level(*pack_, t);
  const uint64_t wanted = storage_bytes(t, approx_format(want), std::min(approx_level(want), last));
  uint32_t k = c.base;
  while (k < last && storage_bytes(t, c.format, k) > wanted) ++k;
  return storage_bytes(t, c.format, k) <= wanted ? k : kNoStep;
}

bool TextureStreamer::evict_to(uint32_t t, uint32_t first, StreamStats* stats) {
  if (!used(t)) return true;
  drain(stats);
  abandon_change(t);  // another format (or a refill) is no longer wanted
  Storage& c = cur_[t];
  first = std::min(first, last_level(*pack_, t));
  if (first <= c.base) return true;
  const uint32_t freed = first > c.first ? first - c.first : 0;
  if (restorage(t, first, true, stats) != Error::Ok) return false;
  stats->levels_freed += freed;
  return true;
}

Error TextureStreamer::load_now(uint32_t t, uint32_t state, StreamStats* stats) {
  if (!used(t)) return Error::InvalidArgument;
  const uint32_t f = approx_format(state), j = std::min(approx_level(state), last_level(*pack_, t));
  if (f >= pack_->texture(t).format_count) return Error::FormatUnsupported;
  drain(stats);
  Storage& c = cur_[t];
  if (f == c.format) {
    abandon_change(t);
    if (j > c.base) return evict_to(t, j, stats) ? Error::Ok : Error::TexturePoolFull;
    if (j < c.base) {
      if (!engine_->gpu().fits(GpuBudget::Textures, storage_bytes(t, f, j))) return Error::TexturePoolFull;
      if (Error e = restorage(t, j, true, stats); e != Error::Ok) return e;
    }
    const Error e = fill_now(t, c, j, stats);
    sync_state(t);
    return e;
  }
  // Another format: t's replacement storage in it, filled now (it replaces the sampled one
  // once it is as fine; here every level is filled at once).
  Storage& n = next_[t];
  if (n.gl && (n.format != f || n.base != j)) abandon_change(t);
  if (!n.gl) {
    if (!engine_->gpu().fits(GpuBudget::Textures, storage_bytes(t, f, j))) return Error::TexturePoolFull;
    if (Error e = make_storage(t, f, j, &n); e != Error::Ok) return e;
  }
  return fill_now(t, n, j, stats);
}

void TextureStreamer::swap_in(uint32_t t, StreamStats* stats) {
  Storage& c = cur_[t];
  Storage& n = next_[t];
  if (stats) stats->levels_freed += n.first > c.first ? n.first - c.first : 0;
  retire_storage(c);
  c = n;
  n = Storage{};
  sync_state(t);
}

bool TextureStreamer::plan_span(uint32_t t, uint32_t want, Span* out) {
  if (!used(t) || want == state_[t]) return false;
  if (want != TextureManager::kNotVisible && approx_format(want) >= pack_->texture(t).format_count)
    return false;
  const ResidencyReads reads = residency_reads(record(t), want);
  if (reads.into == ResidencyReads::None || reads.from <= reads.to) return false;
  const uint32_t f = reads.format, from = reads.from, j = reads.to;
  uint64_t room = 0;  // new storage its reads will need, beside what the plan's others take
  if (reads.new_storage()) {
    room = storage_bytes(t, f, j);
    if (!fits_soon(plan_room_ + room)) return false;  // waits
  }
  plan_room_ += room;
  *out = Span{t, f, from, j};
  // Into a replacement (another format, or a refill): sampled once it is as fine as the held
  // storage (growth: its first finer level shows), or complete; before, its reads show nothing.
  const Storage& c = cur_[t];
  if ((reads.into == ResidencyReads::Replacement || reads.into == ResidencyReads::Replace) && c.gl &&
      level_value_) {
    out->replacement = true;
    out->shows = c.first > j ? c.first - 1 : j;
    out->held = level_value_->quality(t, c.format, c.first);
  }
  return true;
}

float TextureStreamer::span_value(const Span& sp) const {
  const uint32_t t = sp.texture, f = sp.format, l = sp.next - 1;
  if (!sp.replacement || l < sp.shows) {  // what it adds over the level below it
    const float gain = level_value_->quality(t, f, l) - level_value_->quality(t, f, l + 1);
    return std::max(gain, 0.0f) / float(std::max<uint64_t>(pack_->level(t, f, l).raw_bytes, 1));
  }
  // Levels l .. shows: what the replacement shows when sampled over the held storage, per
  // byte of the reads left to get there.
  uint64_t bytes = 0;
  for (uint32_t m = sp.shows; m <= l; ++m) bytes += pack_->level(t, f, m).raw_bytes;
  const float gain = level_value_->quality(t, f, sp.shows) - sp.held;
  return std::max(gain, 0.0f) / float(std::max<uint64_t>(bytes, 1));
}

void TextureStreamer::plan_reads(const uint32_t* target, const uint32_t* order, uint32_t n) {
  plan_n_ = 0;
  plan_room_ = 0;
  uint32_t spans = 0;
  if (partial_.texture != kNone && plan_span(partial_.texture, target[partial_.texture], &spans_[spans]))
    ++spans;
  for (uint32_t k = 0; k < n; ++k)
    if (order[k] != partial_.texture && plan_span(order[k], target[order[k]], &spans_[spans])) ++spans;
  // Reads ahead of the uploads, as far as the ring holds: the part-uploaded level first, then
  // the most valuable next level of any texture (level_value_), or one level of each texture
  // a round in `order`: coarse levels, which show the most for their bytes, before finest
  // ones [issue 20; they went texture by texture, and the last of a view's new textures stayed
  // at their tails for frames]. A level the ring cannot take ends its texture's reads this
  // frame; smaller ones of others go on.
  uint64_t planned = 0;
  auto take = [&](Span& sp) {
    const uint32_t l = sp.next - 1;
    const uint64_t b = pack_->level(sp.texture, sp.format, l).raw_bytes;
    if (planned + b > io_.staging_bytes() && plan_n_ > 0) {
      sp.next = sp.last;  // its finer levels wait too (they come after this one)
      return;
    }
    planned += b;
    plan_[plan_n_++] = IoRequest{sp.texture, sp.format, l};
    sp.next = l;
    // (the value of its next level, asked once per level planned)
    if (level_value_ && sp.next > sp.last) sp.value = span_value(sp);
  };
  if (level_value_)
    for (uint32_t s = 0; s < spans; ++s) spans_[s].value = span_value(spans_[s]);
  if (spans > 0 && spans_[0].texture == partial_.texture) take(spans_[0]);
  if (level_value_) {
    while (plan_n_ < StreamIo::kMaxRequests) {
      uint32_t best = spans;
      for (uint32_t s = 0; s < spans; ++s)
        if (spans_[s].next > spans_[s].last && (best == spans || spans_[s].value > spans_[best].value))
          best = s;
      if (best == spans) break;
      take(spans_[best]);
    }
    return;
  }
  for (bool more = true; more && plan_n_ < StreamIo::kMaxRequests;) {
    more = false;
    for (uint32_t s = 0; s < spans && plan_n_ < StreamIo::kMaxRequests; ++s) {
      if (spans_[s].next <= spans_[s].last) continue;
      take(spans_[s]);
      more = true;
    }
  }
}

Error TextureStreamer::take_head(const StreamIo::Head& h, const uint32_t* target, const SliceContext* slice,
                                 bool progress, Take* out, Event* ev, StreamStats* stats) {
  *out = Take::Stale;
  const uint32_t t = h.req.texture, f = h.req.format, l = h.req.level;
  const uint32_t want = target[t];
  if (!used(t)) return Error::Ok;
  Storage& c = cur_[t];
  Storage& n = next_[t];
  Storage* s = nullptr;
  const ResidencyTake take = residency_take(record(t), f, l, want);
  switch (take.kind) {
    case ResidencyTake::Stale: return Error::Ok;
    case ResidencyTake::Replacement: s = &n; break;
    case ResidencyTake::Grow:  // new storage from the wanted level, the kept levels copied
      if (n.gl || !engine_->gpu().fits(GpuBudget::Textures, storage_bytes(t, f, take.base))) {
        // A replacement under way, or room that storages being replaced or freed will give
        // back once the uploader is done: the read waits for it (not read again later).
        if (event_count_ > 0) {
          *out = Take::Partial;
          waiting_room_ = !n.gl;
        }
        return Error::Ok;
      }
      if (Error e = restorage(t, take.base, false, stats); e != Error::Ok) {
        if (e == Error::ContainerFull) *out = Take::Partial;  // the uploader's queue is full: next frame
        return e == Error::TexturePoolFull || e == Error::ContainerFull ? Error::Ok : e;
      }
      s = &working(t);
      break;
    case ResidencyTake::Working: s = &working(t); break;
    case ResidencyTake::Replace:  // another format, or a refill: made now its coarsest level has arrived
      if (!engine_->gpu().fits(GpuBudget::Textures, storage_bytes(t, f, take.base))) {
        if (event_count_ > 0) {  // (room to come, as above)
          *out = Take::Partial;
          waiting_room_ = true;
        }
        return Error::Ok;
      }
      // (a refill: no copy-image, the kept levels read again, the old storage sampled meanwhile)
      if (Error e = take.refill ? begin_refill(t, take.base, stats) : make_storage(t, f, take.base, &n);
          e != Error::Ok) {
        if (e == Error::ContainerFull) *out = Take::Partial;
        return e == Error::GlError ? e : Error::Ok;  // no room: waits
      }
      s = &n;
      break;
  }
  // An upload into the storage a submitted frame may still sample waits for the GPU (next frame:
  // on llvmpipe the call would wait for those draws inside GL). A replacement no frame has
  // sampled yet (it is swapped in once filled) and new storage do not.
  if (s == &c && s->made != frame_ && !gpu_idle()) {
    *out = Take::Partial;
    return Error::Ok;
  }
  if (partial_.texture != t || partial_.format != f || partial_.level != l) partial_ = Partial{t, f, l, 0};
  Budget& upload = engine_->upload();
  const uint64_t before = stats->uploaded_bytes;
  bool done = false;
  const Error e =
      issue_rows(t, *s, h.data, &partial_.rows, upload.remaining(), slice, progress, &done, stats);
  if (stats->uploaded_bytes > before) {
    if (Error te = upload.take(stats->uploaded_bytes - before); te != Error::Ok) return te;
  }
  if (e != Error::Ok) return e;
  if (!done) {
    *out = Take::Partial;
    return Error::Ok;
  }
  partial_ = Partial{};
  stats->read_bytes += pack_->level(t, f, l).stored_bytes;
  *out = Take::Complete;
  ev->kind = Event::Level;
  ev->texture = t;
  ev->storage = s->id;
  ev->level = l;
  return Error::Ok;
}

void TextureStreamer::count_pending_free() {
  pending_free_ = 0;
  for (uint32_t i = 0; i < event_count_; ++i) {
    const Event& ev = events_[(event_head_ + i) % kMaxEvents];
    if (ev.kind == Event::Free) pending_free_ += engine_->gpu().bytes_of(GpuKind::Texture, ev.gl);
    if (ev.kind == Event::Swap && cur_[ev.texture].gl)
      pending_free_ += engine_->gpu().bytes_of(GpuKind::Texture, cur_[ev.texture].gl);
  }
}

Error TextureStreamer::stream(const uint32_t* target, const uint32_t* order, uint32_t n, StreamStats* stats,
                              const SliceContext* slice, bool wait) {
  if (!engine_ || !io_.running()) return Error::Ok;
  if (Error e = exec_.error(); e != Error::Ok) return e;
  wait_gpu_ = wait;
  // Every wait of this frame counted (none is the design), and no reload at once (asserted).
  in_frame_ = !wait;
  frame_waits_ = 0;
  const Error e = stream_frame(target, order, n, stats, slice, wait);
  stats->frame_waits += frame_waits_;
  in_frame_ = false;
  return e;
}

Error TextureStreamer::stream_frame(const uint32_t* target, const uint32_t* order, uint32_t n,
                                    StreamStats* stats, const SliceContext* slice, bool wait) {
  settle(wait, stats);
  // The frame's one scan of every texture: a change of format or a refill no longer wanted gives
  // its room back (residency_abandons), and the textures whose storage may change before the
  // plan (a replacement under way: its swap; a shrink wanted) are listed for the shrink passes.
  // (No other texture's storage changes before the plan: a swap needs a replacement, a shrink a
  // wanted one.)
  changing_n_ = 0;
  for (uint32_t t = 0; t < count_; ++t) {
    if (!used(t)) continue;
    TextureResidency r = record(t);
    if (residency_abandons(r, target[t])) {
      abandon_change(t);
      r = record(t);
    }
    if (r.next.held || shrink_target(r, t, target[t]) != kNoStep) changing_[changing_n_++] = t;
  }
  // Coarser than its storage holds, in the same format: a shrink (a GPU copy, no reads when
  // there is room), for every texture, listed in `order` or not — storage made for a finer
  // level whose fill was abandoned (the target moved back to the sampled state) has nothing to
  // upload but holds bytes no decision counts. A shrink's smaller storage is made beside the
  // old one: in a full pool the first shrinks take the room the others need, which comes back
  // when their copies are done. So the pass runs again on what the uploader has finished, while
  // a pass both shrank something and left a shrink waiting [issue 20: on gallery-x10 at a
  // quarter, 19 of a new view's 52 shrinks to partial pyramids ran in the frame that asked for
  // them, and its growths waited for the room of the others].
  // Where no shrink fits beside its old storage and nothing under way gives room back (no
  // copy's or freed storage's bytes pending, no replacement filling), the pool would stay as it
  // is: one more pass then shrinks coarser than asked where that fits (`coarser`), the texture
  // showing its coarser levels until the growth back streams in. It was a synchronous reload
  // inside the frame (the old storage freed first, the kept levels read and uploaded at once).
  uint32_t waiting = 0;
  auto shrink_pass = [&](bool coarser) {
    uint32_t shrunk = 0;
    waiting = 0;
    for (uint32_t k = 0; k < changing_n_; ++k) {
      const uint32_t t = changing_[k];
      const uint32_t to = shrink_target(record(t), t, target[t]);
      // (its copies only read the storage a submitted frame may still sample, and write new
      // storage that no frame samples: nothing to wait for)
      if (to != kNoStep) {
        if (shrink(t, to, stats, coarser))  // may wait for room
          ++shrunk;
        else
          ++waiting;
      }
    }
    return shrunk;
  };
  for (uint32_t round = 0; round < kShrinkRounds; ++round) {
    if (!shrink_pass(false) || !waiting) break;
    exec_.kick();
    settle(wait, stats);
  }
  // What the shrinks just issued (and earlier replacements) give back once the uploader has
  // done their copies: growths that fit in it are planned now, their reads under way while
  // the copies run (they waited a frame for the room before).
  exec_.kick();
  settle(wait, stats);
  count_pending_free();
  if (waiting && pending_free_ == 0) {
    bool filling_any = false;
    for (uint32_t k = 0; k < changing_n_ && !filling_any; ++k) filling_any = next_[changing_[k]].gl != 0;
    if (!filling_any) {
      shrink_pass(true);
      exec_.kick();
      settle(wait, stats);
      count_pending_free();
    }
  }
  // The plan: the level part-uploaded first, then the missing levels of the textures in `order`.
  plan_reads(target, order, n);
  // The I/O queue follows the plan: what it no longer lists is cancelled, what it lists anew
  // is submitted (in its order). Reads still wanted stay where they are: a new order does not
  // throw away a read already done or under way. Reads taken (their uploads issued) stay.
  bool queued[StreamIo::kMaxRequests] = {};
  for (uint32_t i = io_.taken(); i < io_.count(); ++i) {
    if (io_.cancelled(i)) continue;
    bool wanted = false;
    for (uint32_t k = 0; k < plan_n_ && !wanted; ++k)
      if (!queued[k] && io_.at(i) == plan_[k]) queued[k] = wanted = true;
    if (!wanted) {
      io_.cancel(i);
      ++stats->requests_cancelled;
    }
  }
  for (uint32_t k = 0; k < plan_n_; ++k)
    if (!queued[k] && io_.submit(plan_[k]) != Error::Ok) break;
  // Uploads of what has arrived, in the plan's order.
  bool progress = true;
  for (;;) {
    if (!progress && slice && !slice->has_time()) break;
    if (engine_->upload().remaining() == 0 || events_full() || exec_.free_slots() == 0) break;
    StreamIo::Head h;
    if (!io_.head(&h, wait)) break;  // (waiting: every read taken before has retired, settle())
    Event ev;
    ev.head = true;
    if (h.error != Error::Ok) {
      record_io_error(h.req.texture, h.error, stats);
    } else {
      Take took = Take::Stale;
      if (Error e = take_head(h, target, slice, progress, &took, &ev, stats); e != Error::Ok) return e;
      if (took == Take::Partial && waiting_room_) {
        // Room the uploader's finished copies give back: taken now, and the head tried again.
        waiting_room_ = false;
        const uint32_t before = event_count_;
        exec_.kick();
        settle(wait, stats);
        if (event_count_ < before) continue;
      }
      if (took == Take::Partial) break;  // the budget, the slice or the uploader's queue is spent mid-level
      if (took == Take::Stale) ++stats->reads_discarded;
      if (took == Take::Complete) progress = false;
    }
    io_.take_head();  // (retired when its event applies: its staging is read until then)
    (void)push_event(ev);
    settle(wait, stats);  // what the uploader has finished frees its staging for the workers now
  }
  exec_.kick();
  settle(wait, stats);
  return exec_.error();
}

}  // namespace triage::gpu
