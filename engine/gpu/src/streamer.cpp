#include "triage/gpu/streamer.h"

#include <GLES3/gl32.h>

#include <algorithm>

#include "triage/platform/gl.h"
#include "triage/texture_manager.h"

namespace triage::gpu {

namespace {
uint32_t last_level(const PackReader& pack, uint32_t t) { return pack.texture(t).level_count - 1; }
}  // namespace

void TextureStreamer::release() {
  if (!engine_) return;
  abandon_pending();
  for (uint32_t t = 0; t < count_; ++t)
    if (cur_[t].gl) free_storage(cur_[t]);
  resident_bytes_ = 0;
  engine_ = nullptr;
  count_ = 0;
}

Error TextureStreamer::init(EngineCore& engine, PackReader& pack, const uint8_t* used,
                            const uint32_t* initial, StreamStats* stats) {
  release();
  const uint32_t n = pack.texture_count();
  LinearArena& arena = engine.persistent_arena();
  state_ = arena.allocate_array<uint32_t>(std::max(n, 1u));
  cur_ = arena.allocate_array<Storage>(std::max(n, 1u));
  if (!state_ || !cur_) return Error::ArenaFull;
  uint64_t largest = 0;  // the staging buffer: the largest level of any format
  for (uint32_t t = 0; t < n; ++t)
    if (used[t])
      for (uint32_t f = 0; f < pack.texture(t).format_count; ++f)
        largest = std::max<uint64_t>(largest, pack.level(t, f, 0).raw_bytes);
  staging_ = largest ? static_cast<uint8_t*>(arena.allocate(largest, 16)) : nullptr;
  if (largest && !staging_) return Error::ArenaFull;
  staging_bytes_ = largest;
  engine_ = &engine;
  pack_ = &pack;
  count_ = n;
  pending_ = Storage{};
  flight_texture_ = kNone;
  flight_staged_ = false;
  resident_bytes_ = 0;
  GLint major = 0, minor = 0;
  glGetIntegerv(GL_MAJOR_VERSION, &major);
  glGetIntegerv(GL_MINOR_VERSION, &minor);
  copy_image_ = major > 3 || (major == 3 && minor >= 2);
  for (uint32_t t = 0; t < n; ++t) {
    state_[t] = kNone;
    cur_[t] = Storage{};
  }
  StreamStats ignored;
  for (uint32_t t = 0; t < n; ++t) {
    if (!used[t]) continue;
    const uint32_t f = approx_format(initial[t]);
    if (f >= pack.texture(t).format_count) return Error::FormatUnsupported;
    const uint32_t base = std::min(approx_level(initial[t]), last_level(pack, t));
    if (Error e = make_storage(t, f, base, &cur_[t]); e != Error::Ok) return e;
    sync_state(t);
    bool waiting = false;
    if (Error e = advance(t, approx(f, base), true, &waiting, stats ? stats : &ignored); e != Error::Ok)
      return e;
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
  free_storage(pending_);
  flight_texture_ = kNone;
  flight_staged_ = false;
}

Error TextureStreamer::stage_level(uint32_t t, const Storage& s, StreamStats* stats) {
  const uint32_t level = s.first - 1;
  ArenaScope scope(engine_->persistent_arena());  // compressed bytes, rewound here
  if (Error e = pack_->read_level(t, s.format, level, staging_, staging_bytes_, engine_->persistent_arena());
      e != Error::Ok)
    return e;
  stats->read_bytes += pack_->level(t, s.format, level).stored_bytes;
  return Error::Ok;
}

Error TextureStreamer::upload_rows(uint32_t t, Storage& s, uint32_t* rows_done, uint64_t limit, bool* done,
                                   StreamStats* stats) {
  *done = false;
  const uint32_t level = s.first - 1, code = pack_->texture(t).formats[s.format];
  const pack::FormatInfo& fi = *pack::format_info(code);
  const pack::LevelRecord& lv = pack_->level(t, s.format, level);
  const uint64_t row = row_bytes(t, s.format, level);
  const uint32_t total = block_rows(t, s.format, level);
  const uint32_t rows = uint32_t(std::min<uint64_t>(total - *rows_done, limit / row));
  if (rows > 0) {
    const uint32_t y0 = *rows_done * fi.block_height;
    const uint32_t h = std::min(lv.height, (*rows_done + rows) * fi.block_height) - y0;
    const uint8_t* src = staging_ + size_t(*rows_done) * row;
    GL_CHECK(glBindTexture(GL_TEXTURE_2D, s.gl));
    GL_CHECK(glPixelStorei(GL_UNPACK_ALIGNMENT, 1));
    if (pack::format_compressed(code)) {
      GL_CHECK(glCompressedTexSubImage2D(
          GL_TEXTURE_2D, GLint(level - s.base), 0, GLint(y0), GLsizei(lv.width), GLsizei(h),
          platform::gl_texture_internal_format(code), GLsizei(uint64_t(rows) * row), src));
    } else {
      GL_CHECK(glTexSubImage2D(GL_TEXTURE_2D, GLint(level - s.base), 0, GLint(y0), GLsizei(lv.width),
                               GLsizei(h), GL_RGBA, GL_UNSIGNED_BYTE, src));
    }
    stats->uploaded_bytes += uint64_t(rows) * row;
    *rows_done += rows;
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
  if (flight_texture_ != kNone) flight_staged_ = false;  // the staging buffer is reused here
  while (s.first > std::max(down_to, s.base)) {
    if (Error e = stage_level(t, s, stats); e != Error::Ok) return e;
    uint32_t rows = 0;
    bool done = false;
    if (Error e = upload_rows(t, s, &rows, ~0ull, &done, stats); e != Error::Ok) return e;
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
  // first and the kept levels come again from the pack: uploads, so within the frame's
  // upload budget when the caller streams; otherwise the shrink waits.
  const bool reload = !room || !copy_image_;
  if (!room && base <= c.base) return Error::TexturePoolFull;
  Budget& upload = engine_->upload();
  if (reload && budgeted && upload.remaining() < new_bytes) return Error::UploadBudgetExceeded;
  if (flight_texture_ == t && !pending_.gl) {  // a level in flight does not carry over
    flight_texture_ = kNone;
    flight_rows_ = 0;
  }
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
  if (Error fe = fill_now(t, c, keep, stats); fe != Error::Ok) return fe;  // the reload, if any
  if (budgeted && stats->uploaded_bytes > before) (void)upload.take(stats->uploaded_bytes - before);
  sync_state(t);
  return Error::Ok;
}

bool TextureStreamer::evict_to(uint32_t t, uint32_t first, StreamStats* stats, bool budgeted) {
  if (!used(t)) return true;
  Storage& c = cur_[t];
  first = std::min(first, last_level(*pack_, t));
  if (flight_texture_ == t && pending_.gl) abandon_pending();  // another format is no longer wanted
  if (first <= c.base) return true;                            // nothing held finer than that
  const uint32_t freed = first > c.first ? first - c.first : 0;
  if (restorage(t, first, budgeted, stats) != Error::Ok) return false;  // waits (or a pack error)
  stats->levels_freed += freed;
  return true;
}

Error TextureStreamer::advance(uint32_t t, uint32_t target, bool unlimited, bool* waiting,
                               StreamStats* stats) {
  *waiting = false;
  Storage& c = cur_[t];
  const uint32_t f = approx_format(target), j = std::min(approx_level(target), last_level(*pack_, t));
  if (f >= pack_->texture(t).format_count) return Error::FormatUnsupported;
  Budget& upload = engine_->upload();
  auto budget = [&]() { return unlimited ? ~0ull : upload.remaining(); };
  auto take = [&](uint64_t before, const StreamStats& s) -> Error {
    if (unlimited) return Error::Ok;
    const uint64_t used_bytes = s.uploaded_bytes - before;
    return used_bytes ? upload.take(used_bytes) : Error::Ok;
  };
  if (f == c.format) {
    if (pending_.gl && flight_texture_ == t) abandon_pending();
    if (j > c.base) {  // coarser than what the storage holds: shrink it now
      *waiting = !evict_to(t, j, stats, !unlimited);
      return Error::Ok;
    }
    if (j < c.base) {  // finer: new storage from j, the kept levels copied
      if (!engine_->gpu().fits(GpuBudget::Textures, storage_bytes(t, f, j))) {
        *waiting = true;
        return Error::Ok;
      }
      if (Error e = restorage(t, j, !unlimited, stats); e != Error::Ok) return e;
    }
    if (unlimited) {
      if (Error e = fill_now(t, c, j, stats); e != Error::Ok) return e;
      sync_state(t);
      return Error::Ok;
    }
    while (c.first > c.base) {  // stream the missing levels in, coarsest first
      if (flight_texture_ != t || !flight_staged_) {
        if (flight_texture_ != t) flight_rows_ = 0;
        if (Error e = stage_level(t, c, stats); e != Error::Ok) return e;
        flight_texture_ = t;
        flight_staged_ = true;
      }
      const uint64_t before = stats->uploaded_bytes;
      bool done = false;
      if (Error e = upload_rows(t, c, &flight_rows_, budget(), &done, stats); e != Error::Ok) return e;
      if (Error e = take(before, *stats); e != Error::Ok) return e;
      sync_state(t);
      if (!done) return Error::Ok;  // the budget is spent: the level continues next frame
      flight_texture_ = kNone;
      flight_staged_ = false;
    }
    return Error::Ok;
  }
  // Another format: pending storage fills while the current one is still sampled.
  if (pending_.gl && (flight_texture_ != t || pending_.format != f || pending_.base != j)) {
    if (flight_texture_ != t) {  // another texture's change is under way: it goes first
      *waiting = true;
      return Error::Ok;
    }
    abandon_pending();  // wanted elsewhere now
  }
  if (!pending_.gl) {
    if (flight_texture_ != kNone && flight_texture_ != t) {
      *waiting = true;
      return Error::Ok;
    }
    if (flight_texture_ == t) flight_texture_ = kNone;  // its own level in flight, given up
    if (!engine_->gpu().fits(GpuBudget::Textures, storage_bytes(t, f, j))) {
      *waiting = true;
      return Error::Ok;
    }
    if (Error e = make_storage(t, f, j, &pending_); e != Error::Ok) return e;
    flight_texture_ = t;
    flight_staged_ = false;
    flight_rows_ = 0;
  }
  while (pending_.first > pending_.base) {
    if (!flight_staged_) {
      if (Error e = stage_level(t, pending_, stats); e != Error::Ok) return e;
      flight_staged_ = true;
    }
    const uint64_t before = stats->uploaded_bytes;
    bool done = false;
    if (Error e = upload_rows(t, pending_, &flight_rows_, budget(), &done, stats); e != Error::Ok) return e;
    if (Error e = take(before, *stats); e != Error::Ok) return e;
    if (!done) return Error::Ok;
    flight_staged_ = false;
  }
  // Complete: the new format replaces the old.
  const uint32_t freed = pending_.first > c.first ? pending_.first - c.first : 0;
  free_storage(c);
  c = pending_;
  pending_ = Storage{};
  flight_texture_ = kNone;
  flight_staged_ = false;
  stats->levels_freed += freed;
  sync_state(t);
  return Error::Ok;
}

Error TextureStreamer::load_now(uint32_t t, uint32_t state, StreamStats* stats) {
  if (!used(t)) return Error::InvalidArgument;
  bool waiting = false;
  if (approx_format(state) != cur_[t].format && flight_texture_ != kNone && flight_texture_ != t) {
    // The one pending storage belongs to another texture: finish that change first.
    const uint32_t other = flight_texture_;
    const uint32_t other_target =
        pending_.gl ? approx(pending_.format, pending_.base) : approx(cur_[other].format, cur_[other].base);
    if (Error e = advance(other, other_target, true, &waiting, stats); e != Error::Ok) return e;
  }
  if (Error e = advance(t, state, true, &waiting, stats); e != Error::Ok) return e;
  return waiting ? Error::TexturePoolFull : Error::Ok;
}

Error TextureStreamer::stream(const uint32_t* target, const uint32_t* order, uint32_t n, StreamStats* stats) {
  Budget& upload = engine_->upload();
  // The change under way continues first; if it is no longer wanted it gives its room back.
  if (flight_texture_ != kNone) {
    const uint32_t t = flight_texture_;
    const uint32_t want = target[t];
    const bool pending_wanted = pending_.gl && want != TextureManager::kNotVisible &&
                                approx_format(want) == pending_.format && approx_level(want) == pending_.base;
    const bool fill_wanted = !pending_.gl && want != TextureManager::kNotVisible &&
                             approx_format(want) == cur_[t].format && approx_level(want) <= cur_[t].base;
    if (!pending_wanted && !fill_wanted) {
      if (pending_.gl) {
        abandon_pending();
      } else {
        flight_texture_ = kNone;  // the storage's unfilled levels go with its next change
      }
    } else {
      bool waiting = false;
      if (Error e = advance(t, pending_wanted ? want : approx(cur_[t].format, cur_[t].base), false, &waiting,
                            stats);
          e != Error::Ok)
        return e;
      if (flight_texture_ != kNone) return Error::Ok;  // the budget is spent mid-level
    }
  }
  for (uint32_t k = 0; k < n; ++k) {
    const uint32_t t = order[k];
    if (!used(t) || target[t] == TextureManager::kNotVisible || target[t] == state_[t]) continue;
    if (upload.remaining() <
        row_bytes(t, approx_format(target[t]), std::min(approx_level(target[t]), last_level(*pack_, t))))
      return Error::Ok;
    bool waiting = false;
    if (Error e = advance(t, target[t], false, &waiting, stats); e != Error::Ok) return e;
    if (flight_texture_ != kNone) return Error::Ok;  // the budget is spent mid-level
  }
  return Error::Ok;
}

}  // namespace triage::gpu
