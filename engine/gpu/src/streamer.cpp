#include "triage/gpu/streamer.h"

#include <algorithm>

#include "triage/platform/gl.h"

namespace triage::gpu {

void TextureStreamer::release() {
  if (!engine_) return;
  abandon_flight();
  for (uint32_t t = 0; t < count_; ++t)
    if (gl_[t]) {
      engine_->gpu().release(GpuKind::Texture, gl_[t]);  // its levels go back to the pool
      glDeleteTextures(1, &gl_[t]);
    }
  resident_bytes_ = 0;
  engine_ = nullptr;
  count_ = 0;
}

Error TextureStreamer::init(EngineCore& engine, PackReader& pack, const uint8_t* used,
                            const uint32_t* first_level, StreamStats* stats) {
  release();
  const uint32_t n = pack.texture_count();
  LinearArena& arena = engine.persistent_arena();
  gl_ = arena.allocate_array<GLuint>(std::max(n, 1u));
  first_ = arena.allocate_array<uint32_t>(std::max(n, 1u));
  if (!gl_ || !first_) return Error::ArenaFull;
  uint64_t largest = 0;
  for (uint32_t t = 0; t < n; ++t)
    if (used[t]) largest = std::max<uint64_t>(largest, pack.level(t, 0).raw_bytes);
  staging_ = largest ? static_cast<uint8_t*>(arena.allocate(largest, 16)) : nullptr;
  if (largest && !staging_) return Error::ArenaFull;
  staging_bytes_ = largest;
  engine_ = &engine;
  pack_ = &pack;
  count_ = n;
  for (uint32_t t = 0; t < n; ++t) {
    gl_[t] = 0;
    first_[t] = kNone;
  }
  for (uint32_t t = 0; t < n; ++t) {
    if (!used[t]) continue;
    const uint32_t levels = pack.texture(t).level_count;
    GL_CHECK(glGenTextures(1, &gl_[t]));
    GL_CHECK(glBindTexture(GL_TEXTURE_2D, gl_[t]));
    GL_CHECK(glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR_MIPMAP_LINEAR));
    GL_CHECK(glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR));
    GL_CHECK(glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_REPEAT));
    GL_CHECK(glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_REPEAT));
    GL_CHECK(glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAX_LEVEL, GLint(levels - 1)));
    first_[t] = levels;  // nothing yet
    StreamStats ignored;
    if (Error e = load_now(t, std::min(first_level[t], levels - 1), stats ? stats : &ignored); e != Error::Ok)
      return e;
  }
  if (!platform::gl_check_error("TextureStreamer::init", __FILE__, __LINE__)) return Error::GlError;
  return Error::Ok;
}

void TextureStreamer::define_level(uint32_t t, uint32_t level, bool allocate) {
  const pack::LevelRecord& lv = pack_->level(t, level);
  GL_CHECK(glBindTexture(GL_TEXTURE_2D, gl_[t]));
  GL_CHECK(glTexImage2D(GL_TEXTURE_2D, GLint(level), GL_SRGB8_ALPHA8, allocate ? GLsizei(lv.width) : 0,
                        allocate ? GLsizei(lv.height) : 0, 0, GL_RGBA, GL_UNSIGNED_BYTE, nullptr));
}

void TextureStreamer::set_base(uint32_t t) {
  GL_CHECK(glBindTexture(GL_TEXTURE_2D, gl_[t]));
  GL_CHECK(glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_BASE_LEVEL, GLint(first_[t])));
}

void TextureStreamer::abandon_flight() {
  if (flight_texture_ == kNone) return;
  define_level(flight_texture_, flight_level_, false);
  const uint64_t raw = pack_->level(flight_texture_, flight_level_).raw_bytes;
  engine_->gpu().credit(GpuKind::Texture, gl_[flight_texture_], raw);
  resident_bytes_ -= raw;
  flight_texture_ = kNone;
}

Error TextureStreamer::begin_level(uint32_t t, uint32_t level, StreamStats* stats) {
  const pack::LevelRecord& lv = pack_->level(t, level);
  if (Error e = engine_->gpu().charge(GpuKind::Texture, gl_[t], GpuBudget::Textures, lv.raw_bytes);
      e != Error::Ok)
    return e;
  resident_bytes_ += lv.raw_bytes;
  Error e = Error::Ok;
  {
    ArenaScope scope(engine_->persistent_arena());  // compressed bytes, rewound here
    e = pack_->read_level(t, level, staging_, staging_bytes_, engine_->persistent_arena());
  }
  if (e != Error::Ok) {
    engine_->gpu().credit(GpuKind::Texture, gl_[t], lv.raw_bytes);
    resident_bytes_ -= lv.raw_bytes;
    return e;
  }
  stats->read_bytes += lv.stored_bytes;
  define_level(t, level, true);
  flight_texture_ = t;
  flight_level_ = level;
  flight_rows_ = 0;
  return Error::Ok;
}

void TextureStreamer::finish_level(StreamStats* stats) {
  first_[flight_texture_] = flight_level_;
  set_base(flight_texture_);
  ++stats->levels_completed;
  flight_texture_ = kNone;
}

void TextureStreamer::evict_to(uint32_t t, uint32_t first, StreamStats* stats) {
  if (!used(t)) return;
  const uint32_t levels = pack_->texture(t).level_count;
  first = std::min(first, levels - 1);
  if (flight_texture_ == t && first >= first_[t]) abandon_flight();
  if (first <= first_[t]) return;
  for (uint32_t l = first_[t]; l < first; ++l) {
    define_level(t, l, false);
    const uint64_t raw = pack_->level(t, l).raw_bytes;
    engine_->gpu().credit(GpuKind::Texture, gl_[t], raw);
    resident_bytes_ -= raw;
    ++stats->levels_freed;
  }
  first_[t] = first;
  set_base(t);
}

Error TextureStreamer::load_now(uint32_t t, uint32_t first, StreamStats* stats) {
  if (!used(t)) return Error::InvalidArgument;
  if (flight_texture_ == t) abandon_flight();
  GL_CHECK(glPixelStorei(GL_UNPACK_ALIGNMENT, 1));
  while (first_[t] > first) {
    const uint32_t level = first_[t] - 1;
    if (Error e = begin_level(t, level, stats); e != Error::Ok) return e;
    const pack::LevelRecord& lv = pack_->level(t, level);
    GL_CHECK(glTexSubImage2D(GL_TEXTURE_2D, GLint(level), 0, 0, GLsizei(lv.width), GLsizei(lv.height),
                             GL_RGBA, GL_UNSIGNED_BYTE, staging_));
    stats->uploaded_bytes += lv.raw_bytes;
    finish_level(stats);
  }
  return Error::Ok;
}

Error TextureStreamer::stream(const uint32_t* target, const uint32_t* order, uint32_t n, StreamStats* stats) {
  Budget& upload = engine_->upload();
  GL_CHECK(glPixelStorei(GL_UNPACK_ALIGNMENT, 1));
  // A level in flight that is no longer wanted gives its room back.
  if (flight_texture_ != kNone && target[flight_texture_] > flight_level_) abandon_flight();
  auto upload_rows = [&]() -> bool {  // true when the level in flight completed
    const pack::LevelRecord& lv = pack_->level(flight_texture_, flight_level_);
    const uint64_t row = uint64_t(lv.width) * 4;
    const uint32_t rows = uint32_t(std::min<uint64_t>(lv.height - flight_rows_, upload.remaining() / row));
    if (rows == 0) return false;
    if (upload.take(uint64_t(rows) * row) != Error::Ok) return false;
    GL_CHECK(glBindTexture(GL_TEXTURE_2D, gl_[flight_texture_]));
    GL_CHECK(glTexSubImage2D(GL_TEXTURE_2D, GLint(flight_level_), 0, GLint(flight_rows_), GLsizei(lv.width),
                             GLsizei(rows), GL_RGBA, GL_UNSIGNED_BYTE,
                             staging_ + size_t(flight_rows_) * row));
    stats->uploaded_bytes += uint64_t(rows) * row;
    flight_rows_ += rows;
    if (flight_rows_ < lv.height) return false;
    finish_level(stats);
    return true;
  };
  if (flight_texture_ != kNone && !upload_rows()) return Error::Ok;  // budget spent
  for (uint32_t k = 0; k < n; ++k) {
    const uint32_t t = order[k];
    if (!used(t)) continue;
    while (first_[t] > target[t]) {
      const uint32_t level = first_[t] - 1;
      if (upload.remaining() < uint64_t(pack_->level(t, level).width) * 4) return Error::Ok;
      if (!engine_->gpu().fits(GpuBudget::Textures, pack_->level(t, level).raw_bytes))
        break;  // wait for room
      if (Error e = begin_level(t, level, stats); e != Error::Ok) return e;
      if (!upload_rows()) return Error::Ok;
    }
  }
  return Error::Ok;
}

}  // namespace triage::gpu
