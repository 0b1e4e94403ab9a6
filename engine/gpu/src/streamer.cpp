#include "triage/gpu/streamer.h"

#include <GLES3/gl32.h>

#include <algorithm>

#include "triage/platform/clock.h"
#include "triage/platform/gl.h"
#include "triage/texture_manager.h"

namespace triage::gpu {

namespace {
uint32_t last_level(const PackReader& pack, uint32_t t) { return pack.texture(t).level_count - 1; }
}  // namespace

void TextureStreamer::release() {
  if (!engine_) return;
  io_.shutdown();
  abandon_pending();
  for (uint32_t t = 0; t < count_; ++t)
    if (cur_[t].gl) free_storage(cur_[t]);
  for (GLuint& b : pbo_)
    if (b) {
      engine_->gpu().release(GpuKind::Buffer, b);
      glDeleteBuffers(1, &b);
      b = 0;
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
  io_failed_ = arena.allocate_array<uint8_t>(std::max(n, 1u));
  if (!state_ || !cur_ || !io_failed_) return Error::ArenaFull;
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
  pending_ = Storage{};
  pending_texture_ = kNone;
  partial_ = Partial{};
  plan_n_ = 0;
  resident_bytes_ = 0;
  for (double& c : ns_per_byte_) c = 50.0;  // a cautious first guess; measured from the first upload on
  GLint major = 0, minor = 0;
  glGetIntegerv(GL_MAJOR_VERSION, &major);
  glGetIntegerv(GL_MINOR_VERSION, &minor);
  copy_image_ = major > 3 || (major == 3 && minor >= 2);
  for (uint32_t t = 0; t < n; ++t) {
    state_[t] = kNone;
    cur_[t] = Storage{};
    io_failed_[t] = 0;
  }
  if (any) {
    if (Error e = io_.init(pack, used, engine.desc().io_workers, engine.desc().staging_bytes); e != Error::Ok)
      return e;
    pbo_bytes_ = std::max<uint64_t>(widest_row, 256 * 1024);
    if (!engine.gpu().fits(GpuBudget::Buffers, kUnpackBuffers * pbo_bytes_)) return Error::GpuMemoryFull;
    GL_CHECK(glGenBuffers(kUnpackBuffers, pbo_));
    for (GLuint b : pbo_) {
      GL_CHECK(glBindBuffer(GL_PIXEL_UNPACK_BUFFER, b));
      GL_CHECK(glBufferData(GL_PIXEL_UNPACK_BUFFER, GLsizeiptr(pbo_bytes_), nullptr, GL_STREAM_DRAW));
      if (Error e = engine.gpu().charge(GpuKind::Buffer, b, GpuBudget::Buffers, pbo_bytes_); e != Error::Ok)
        return e;
    }
    GL_CHECK(glBindBuffer(GL_PIXEL_UNPACK_BUFFER, 0));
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
  Storage s;
  s.format = format;
  s.base = base;
  s.made = frame_;
  s.first = last + 1;  // nothing complete yet
  GL_CHECK(glGenTextures(1, &s.gl));
  GL_CHECK(glBindTexture(GL_TEXTURE_2D, s.gl));
  GL_CHECK(glTexStorage2D(GL_TEXTURE_2D, GLsizei(last - base + 1),
                          platform::gl_texture_internal_format(pack_->texture(t).formats[format]),
                          GLsizei(lv.width), GLsizei(lv.height)));
  GL_CHECK(glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR_MIPMAP_LINEAR));
  GL_CHECK(glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR));
  GL_CHECK(glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_REPEAT));
  GL_CHECK(glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_REPEAT));
  GL_CHECK(glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_BASE_LEVEL, GLint(last - base)));
  if (Error e = engine_->gpu().charge(GpuKind::Texture, s.gl, GpuBudget::Textures, bytes); e != Error::Ok) {
    glDeleteTextures(1, &s.gl);
    return e;
  }
  resident_bytes_ += bytes;
  *out = s;
  return Error::Ok;
}

void TextureStreamer::free_storage(Storage& s) {
  if (!s.gl) return;
  resident_bytes_ -= engine_->gpu().bytes_of(GpuKind::Texture, s.gl);
  engine_->gpu().release(GpuKind::Texture, s.gl);
  glDeleteTextures(1, &s.gl);
  s = Storage{};
}

void TextureStreamer::abandon_pending() {
  if (!pending_.gl) return;
  forget_partial(pending_texture_);
  free_storage(pending_);
  pending_texture_ = kNone;
}

void TextureStreamer::record_io_error(uint32_t t, Error e, StreamStats* stats) {
  if (stats->io_errors++ == 0) {
    stats->first_io_error = e;
    stats->first_io_error_texture = t;
  }
  io_failed_[t] = 1;
  if (pending_texture_ == t) abandon_pending();
  forget_partial(t);
}

Error TextureStreamer::upload_rows(uint32_t t, Storage& s, const uint8_t* data, uint32_t* rows_done,
                                   uint64_t limit, const SliceContext* slice, bool progress, bool* done,
                                   StreamStats* stats) {
  *done = false;
  const uint32_t level = s.first - 1, code = pack_->texture(t).formats[s.format];
  const pack::FormatInfo& fi = *pack::format_info(code);
  const pack::LevelRecord& lv = pack_->level(t, s.format, level);
  const uint64_t row = row_bytes(t, s.format, level);
  const uint32_t total = block_rows(t, s.format, level);
  GL_CHECK(glBindTexture(GL_TEXTURE_2D, s.gl));
  GL_CHECK(glPixelStorei(GL_UNPACK_ALIGNMENT, 1));
  while (*rows_done < total) {
    // Rows this chunk: what the budget, the unpack buffer and (with a slice) the time left
    // at the measured cost per byte allow; at least one row when the caller must progress.
    uint64_t rows = std::min<uint64_t>({uint64_t(total - *rows_done), limit / row, pbo_bytes_ / row});
    if (slice) {
      const uint64_t now = slice->now_ns();
      // 80 % of what is left: the measured cost is a mean, a chunk may cost more.
      const double left = now < slice->deadline_ns() ? 0.8 * double(slice->deadline_ns() - now) : 0.0;
      rows = std::min<uint64_t>(rows, uint64_t(left / (ns_per_byte_[code] * double(row))));
    }
    if (rows == 0 && progress && limit >= row) rows = 1;
    if (rows == 0) break;
    progress = false;
    const uint64_t bytes = rows * row;
    const uint32_t y0 = *rows_done * fi.block_height;
    const uint32_t h = std::min<uint32_t>(lv.height, uint32_t(*rows_done + rows) * fi.block_height) - y0;
    const uint64_t t0 = platform::monotonic_ns();
    const GLuint pbo = pbo_[pbo_next_];
    pbo_next_ = (pbo_next_ + 1) % kUnpackBuffers;
    GL_CHECK(glBindBuffer(GL_PIXEL_UNPACK_BUFFER, pbo));
    GL_CHECK(
        glBufferData(GL_PIXEL_UNPACK_BUFFER, GLsizeiptr(pbo_bytes_), nullptr, GL_STREAM_DRAW));  // orphan
    GL_CHECK(glBufferSubData(GL_PIXEL_UNPACK_BUFFER, 0, GLsizeiptr(bytes), data + size_t(*rows_done) * row));
    if (pack::format_compressed(code)) {
      GL_CHECK(glCompressedTexSubImage2D(
          GL_TEXTURE_2D, GLint(level - s.base), 0, GLint(y0), GLsizei(lv.width), GLsizei(h),
          platform::gl_texture_internal_format(code), GLsizei(bytes), nullptr));
    } else {
      GL_CHECK(glTexSubImage2D(GL_TEXTURE_2D, GLint(level - s.base), 0, GLint(y0), GLsizei(lv.width),
                               GLsizei(h), GL_RGBA, GL_UNSIGNED_BYTE, nullptr));
    }
    GL_CHECK(glBindBuffer(GL_PIXEL_UNPACK_BUFFER, 0));
    const double ns = double(platform::monotonic_ns() - t0) / double(bytes);
    ns_per_byte_[code] = 0.5 * ns_per_byte_[code] + 0.5 * std::max(ns, 0.01);
    stats->uploaded_bytes += bytes;
    limit -= bytes;
    *rows_done += uint32_t(rows);
  }
  if (*rows_done < total) return Error::Ok;
  s.first = level;  // complete: sampled from now on (the sampled storage's base level)
  *rows_done = 0;
  ++stats->levels_completed;
  GL_CHECK(glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_BASE_LEVEL, GLint(s.first - s.base)));
  *done = true;
  return Error::Ok;
}

Error TextureStreamer::fill_now(uint32_t t, Storage& s, uint32_t down_to, StreamStats* stats) {
  if (s.first <= std::max(down_to, s.base)) return Error::Ok;
  // The reads this needs go first: whatever was planned is dropped (stream() plans it again).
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
    const Error e = upload_rows(t, s, h.data, &rows, ~0ull, nullptr, true, &done, stats);
    io_.retire_head();
    if (e != Error::Ok) return e;
  }
  return Error::Ok;
}

Error TextureStreamer::restorage(uint32_t t, uint32_t base, bool budgeted, StreamStats* stats) {
  Storage& c = cur_[t];
  const uint32_t last = last_level(*pack_, t), format = c.format;
  const uint32_t keep = std::max(c.first, base);  // complete levels that carry over
  const uint64_t new_bytes = storage_bytes(t, format, base);
  const bool room = engine_->gpu().fits(GpuBudget::Textures, new_bytes);
  // Without room for both (a shrink only: a growth waits for room), the old storage goes
  // first and the kept levels are read again: uploads, so within the frame's upload budget
  // when the caller streams; otherwise the shrink waits.
  const bool reload = !room || !copy_image_;
  if (!room && base <= c.base) return Error::TexturePoolFull;
  Budget& upload = engine_->upload();
  if (reload && budgeted && upload.remaining() < new_bytes) return Error::UploadBudgetExceeded;
  forget_partial(t);  // a level part-uploaded into the old storage does not carry over
  if (!room) free_storage(c);
  Storage n;
  const Error e = make_storage(t, format, base, &n);
  TRIAGE_ASSERT(e == Error::Ok || room, "a smaller storage fits where the larger one was");
  if (e != Error::Ok) return e;
  if (!reload) {
    for (uint32_t l = keep; l <= last; ++l) {
      const pack::LevelRecord& lv = pack_->level(t, format, l);
      GL_CHECK(glCopyImageSubData(c.gl, GL_TEXTURE_2D, GLint(l - c.base), 0, 0, 0, n.gl, GL_TEXTURE_2D,
                                  GLint(l - base), 0, 0, 0, GLsizei(lv.width), GLsizei(lv.height), 1));
      stats->copied_bytes += lv.raw_bytes;
    }
    n.first = keep;
    GL_CHECK(glBindTexture(GL_TEXTURE_2D, n.gl));
    GL_CHECK(glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_BASE_LEVEL, GLint(n.first - n.base)));
  }
  free_storage(c);  // (no-op when freed above)
  c = n;
  const uint64_t before = stats->uploaded_bytes;
  const Error fe = fill_now(t, c, keep, stats);  // the reload, if any
  if (budgeted && stats->uploaded_bytes > before) (void)upload.take(stats->uploaded_bytes - before);
  sync_state(t);
  return fe;
}

bool TextureStreamer::evict_to(uint32_t t, uint32_t first, StreamStats* stats, bool budgeted) {
  if (!used(t)) return true;
  Storage& c = cur_[t];
  first = std::min(first, last_level(*pack_, t));
  if (pending_texture_ == t) abandon_pending();  // another format is no longer wanted
  if (first <= c.base) return true;              // nothing held finer than that
  const uint32_t freed = first > c.first ? first - c.first : 0;
  if (restorage(t, first, budgeted, stats) != Error::Ok) return false;  // waits (or a read error)
  stats->levels_freed += freed;
  return true;
}

Error TextureStreamer::load_now(uint32_t t, uint32_t state, StreamStats* stats) {
  if (!used(t)) return Error::InvalidArgument;
  const uint32_t f = approx_format(state), j = std::min(approx_level(state), last_level(*pack_, t));
  if (f >= pack_->texture(t).format_count) return Error::FormatUnsupported;
  Storage& c = cur_[t];
  if (f == c.format) {
    if (pending_texture_ == t) abandon_pending();
    if (j > c.base) return evict_to(t, j, stats) ? Error::Ok : Error::TexturePoolFull;
    if (j < c.base) {
      if (!engine_->gpu().fits(GpuBudget::Textures, storage_bytes(t, f, j))) return Error::TexturePoolFull;
      if (Error e = restorage(t, j, false, stats); e != Error::Ok) return e;
    }
    const Error e = fill_now(t, c, j, stats);
    sync_state(t);
    return e;
  }
  // Another format: the one pending storage is t's, made now if another texture's change
  // is not using it (that change is finished first).
  if (pending_texture_ != kNone && (pending_texture_ != t || pending_.format != f || pending_.base != j)) {
    if (pending_texture_ == t) {
      abandon_pending();
    } else {
      if (Error e = fill_now(pending_texture_, pending_, pending_.base, stats); e != Error::Ok) return e;
      adopt_pending(stats);
    }
  }
  if (!pending_.gl) {
    if (!engine_->gpu().fits(GpuBudget::Textures, storage_bytes(t, f, j))) return Error::TexturePoolFull;
    if (Error e = make_storage(t, f, j, &pending_); e != Error::Ok) return e;
    pending_texture_ = t;
  }
  if (Error e = fill_now(t, pending_, j, stats); e != Error::Ok) return e;
  adopt_pending(stats);
  return Error::Ok;
}

void TextureStreamer::adopt_pending(StreamStats* stats) {
  const uint32_t t = pending_texture_;
  Storage& c = cur_[t];
  stats->levels_freed += pending_.first > c.first ? pending_.first - c.first : 0;
  free_storage(c);
  c = pending_;
  pending_ = Storage{};
  pending_texture_ = kNone;
  sync_state(t);
}

void TextureStreamer::plan_texture(uint32_t t, uint32_t want, uint64_t* planned_bytes) {
  if (!used(t) || io_failed_[t] || want == TextureManager::kNotVisible || want == state_[t]) return;
  const Storage& c = cur_[t];
  const uint32_t f = approx_format(want), j = std::min(approx_level(want), last_level(*pack_, t));
  if (f >= pack_->texture(t).format_count) return;
  uint32_t from = 0;  // the coarsest missing level
  if (pending_texture_ == t && pending_.format == f && pending_.base == j) {
    from = pending_.first;
  } else if (f == c.format && pending_texture_ != t) {
    if (j >= c.first) return;  // resident already (or a shrink: no reads)
    if (j < c.base && !engine_->gpu().fits(GpuBudget::Textures, storage_bytes(t, f, j))) return;  // waits
    from = c.first;
  } else if (f != c.format) {
    if (pending_texture_ == kNone && !engine_->gpu().fits(GpuBudget::Textures, storage_bytes(t, f, j)))
      return;
    from = last_level(*pack_, t) + 1;
  } else {
    return;  // t's pending change is abandoned in stream(): nothing to read for it now
  }
  // Reads ahead of the uploads, as far as the ring holds: the ones beyond wait.
  for (uint32_t l = from; l-- > j && plan_n_ < StreamIo::kMaxRequests;) {
    const uint64_t b = pack_->level(t, f, l).raw_bytes;
    if (*planned_bytes + b > io_.staging_bytes() && plan_n_ > 0) return;
    *planned_bytes += b;
    plan_[plan_n_++] = IoRequest{t, f, l};
  }
}

Error TextureStreamer::take_head(const StreamIo::Head& h, const uint32_t* target, const SliceContext* slice,
                                 bool progress, Take* out, StreamStats* stats) {
  *out = Take::Stale;
  const uint32_t t = h.req.texture, f = h.req.format, l = h.req.level;
  const uint32_t want = target[t];
  if (!used(t) || want == TextureManager::kNotVisible || io_failed_[t]) return Error::Ok;
  const uint32_t wf = approx_format(want), wj = std::min(approx_level(want), last_level(*pack_, t));
  if (f != wf || l < wj) return Error::Ok;
  Storage& c = cur_[t];
  Storage* s = nullptr;
  if (f == c.format && pending_texture_ != t) {
    if (l + 1 != c.first) return Error::Ok;  // resident already, or out of order
    if (l < c.base) {  // finer than the storage holds: new storage from wj, kept levels copied
      if (!engine_->gpu().fits(GpuBudget::Textures, storage_bytes(t, f, wj))) return Error::Ok;
      if (c.made != frame_ && !gpu_idle()) {  // the copy reads what a submitted frame samples
        *out = Take::Partial;
        return Error::Ok;
      }
      if (Error e = restorage(t, wj, true, stats); e != Error::Ok)
        return e == Error::TexturePoolFull || e == Error::UploadBudgetExceeded ? Error::Ok : e;
    }
    s = &c;
  } else if (f != c.format) {
    if (pending_texture_ == kNone) {
      if (l != last_level(*pack_, t) || !engine_->gpu().fits(GpuBudget::Textures, storage_bytes(t, f, wj)))
        return Error::Ok;
      if (Error e = make_storage(t, f, wj, &pending_); e != Error::Ok) return Error::Ok;  // no room: waits
      pending_texture_ = t;
    }
    if (pending_texture_ != t || pending_.format != f || pending_.base != wj || l + 1 != pending_.first)
      return Error::Ok;
    s = &pending_;
  } else {
    return Error::Ok;
  }
  if (s->made != frame_ && !gpu_idle()) {  // a submitted frame may still sample it: next frame
    *out = Take::Partial;
    return Error::Ok;
  }
  if (partial_.texture != t || partial_.format != f || partial_.level != l) partial_ = Partial{t, f, l, 0};
  Budget& upload = engine_->upload();
  const uint64_t before = stats->uploaded_bytes;
  bool done = false;
  const Error e =
      upload_rows(t, *s, h.data, &partial_.rows, upload.remaining(), slice, progress, &done, stats);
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
  if (s == &pending_ && pending_.first == pending_.base) {  // complete: the new format replaces the old
    adopt_pending(stats);
  } else {
    sync_state(t);
  }
  return Error::Ok;
}

Error TextureStreamer::stream(const uint32_t* target, const uint32_t* order, uint32_t n, StreamStats* stats,
                              const SliceContext* slice, bool wait) {
  if (!engine_ || !io_.running()) return Error::Ok;
  wait_gpu_ = wait;
  // A pending change to another format that is no longer wanted gives its room back.
  if (pending_texture_ != kNone) {
    const uint32_t want = target[pending_texture_];
    if (want == TextureManager::kNotVisible || approx_format(want) != pending_.format ||
        std::min(approx_level(want), last_level(*pack_, pending_texture_)) != pending_.base)
      abandon_pending();
  }
  // Coarser in the same format: shrink now (a GPU copy, no reads when there is room).
  for (uint32_t k = 0; k < n; ++k) {
    const uint32_t t = order[k], want = target[t];
    if (!used(t) || want == TextureManager::kNotVisible || approx_format(want) != cur_[t].format) continue;
    // (the copy reads what a submitted frame may still sample: it waits until the GPU is done)
    if (std::min(approx_level(want), last_level(*pack_, t)) > cur_[t].base &&
        (cur_[t].made == frame_ || gpu_idle()))
      (void)evict_to(t, approx_level(want), stats, true);  // may wait for room or budget
  }
  // The plan: the change under way first, then each texture's missing levels in `order`.
  plan_n_ = 0;
  uint64_t planned = 0;
  if (pending_texture_ != kNone) plan_texture(pending_texture_, target[pending_texture_], &planned);
  if (partial_.texture != kNone && partial_.texture != pending_texture_)
    plan_texture(partial_.texture, target[partial_.texture], &planned);
  for (uint32_t k = 0; k < n && plan_n_ < StreamIo::kMaxRequests; ++k)
    if (order[k] != pending_texture_ && order[k] != partial_.texture)
      plan_texture(order[k], target[order[k]], &planned);
  // The I/O queue follows the plan: what it no longer lists is cancelled, what it lists anew
  // is submitted (in its order). Reads still wanted stay where they are: a new order does not
  // throw away a read already done or under way.
  bool queued[StreamIo::kMaxRequests] = {};
  for (uint32_t i = 0; i < io_.count(); ++i) {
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
    if (engine_->upload().remaining() == 0) break;
    StreamIo::Head h;
    if (!io_.head(&h, wait)) break;
    if (h.error != Error::Ok) {
      record_io_error(h.req.texture, h.error, stats);
      io_.retire_head();
      continue;
    }
    Take took = Take::Stale;
    if (Error e = take_head(h, target, slice, progress, &took, stats); e != Error::Ok) return e;
    if (took == Take::Partial) break;  // the budget or the slice is spent mid-level
    if (took == Take::Stale) ++stats->reads_discarded;
    io_.retire_head();
    if (took == Take::Complete) progress = false;
  }
  return Error::Ok;
}

}  // namespace triage::gpu
