#include "triage/pack_reader.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#define XXH_STATIC_LINKING_ONLY  // stack-allocated XXH3 state: no heap in the reader
#include <xxhash.h>
#define ZSTD_STATIC_LINKING_ONLY  // ZSTD_initStaticDCtx: the workspace lives in our arena
#include <zstd.h>

#include "triage/assert.h"
#include "triage/bytes.h"

namespace triage {

using bytes::load_f32;
using bytes::load_u32;
using bytes::load_u64;

uint64_t pack_checksum(const void* data, size_t n) { return XXH3_64bits(data, n); }

namespace {

constexpr size_t kChunkBytes = 64 * 1024;

// Debug builds name the exact check that refused a pack (sokol-style validation) when
// TRIAGE_PACK_TRACE is set; release builds only return the error code.
Error refuse(Error e, int line) {
#ifndef NDEBUG
  if (std::getenv("TRIAGE_PACK_TRACE"))
    std::fprintf(stderr, "pack refused at pack_reader.cpp:%d (%s)\n", line, error_name(e));
#else
  (void)line;
#endif
  return e;
}
#define TRIAGE_REFUSE(e) return refuse(Error::e, __LINE__)

struct Region {
  uint64_t begin;
  uint64_t end;
};

// Checksum of [offset, offset + n) read through `chunk`.
Error checksum_range(ByteSource& src, uint64_t offset, uint64_t n, uint8_t* chunk, uint64_t* out) {
  XXH3_state_t state;
  XXH3_64bits_reset(&state);
  while (n > 0) {
    const size_t take = n < kChunkBytes ? size_t(n) : kChunkBytes;
    if (Error e = src.read(offset, chunk, take); e != Error::Ok) TRIAGE_REFUSE(PackTruncated);
    XXH3_64bits_update(&state, chunk, take);
    offset += take;
    n -= take;
  }
  *out = XXH3_64bits_digest(&state);
  return Error::Ok;
}

// Padding between regions must be zero, so that no byte of the file is unchecked.
Error check_zero_range(ByteSource& src, uint64_t offset, uint64_t n, uint8_t* chunk) {
  while (n > 0) {
    const size_t take = n < kChunkBytes ? size_t(n) : kChunkBytes;
    if (Error e = src.read(offset, chunk, take); e != Error::Ok) TRIAGE_REFUSE(PackTruncated);
    for (size_t i = 0; i < take; ++i)
      if (chunk[i] != 0) TRIAGE_REFUSE(PackCorrupt);
    offset += take;
    n -= take;
  }
  return Error::Ok;
}

pack::SectionEntry parse_entry(const uint8_t* p) {
  pack::SectionEntry e;
  e.kind = load_u32(p + 0);
  e.flags = load_u32(p + 4);
  e.offset = load_u64(p + 8);
  e.bytes = load_u64(p + 16);
  e.checksum = load_u64(p + 24);
  e.item_count = load_u32(p + 32);
  e.item_bytes = load_u32(p + 36);
  e.reserved = load_u64(p + 40);
  return e;
}

void parse_texture(const uint8_t* p, pack::TextureRecord* t) {
  std::memcpy(t->name, p, pack::kNameBytes);
  const uint8_t* q = p + pack::kNameBytes;
  t->width = load_u32(q + 0);
  t->height = load_u32(q + 4);
  t->level_count = load_u32(q + 8);
  t->format_count = load_u32(q + 12);
  t->first_level = load_u32(q + 16);
  t->flags = load_u32(q + 20);
}

void parse_level(const uint8_t* p, pack::LevelRecord* l) {
  l->width = load_u32(p + 0);
  l->height = load_u32(p + 4);
  l->data_offset = load_u64(p + 8);
  l->stored_bytes = load_u32(p + 16);
  l->raw_bytes = load_u32(p + 20);
  for (int c = 0; c < 4; ++c) l->mean_linear[c] = load_f32(p + 24 + 4 * c);
  l->checksum = load_u64(p + 40);
}

bool name_ok(const char* name) {
  if (name[0] == 0) return false;
  for (uint32_t i = 0; i < pack::kNameBytes; ++i) {
    if (name[i] == 0) {
      for (uint32_t k = i; k < pack::kNameBytes; ++k)
        if (name[k] != 0) return false;  // NUL-padded: nothing after the terminator
      return true;
    }
  }
  return false;
}

}  // namespace

Error PackReader::open(ByteSource& source, LinearArena& arena, const EngineDesc& desc) {
  close();
  const size_t mark = arena.mark();
  source_ = &source;
  const Error e = validate_and_load(arena, desc);
  if (e != Error::Ok) {
    arena.rewind(mark);
    *this = PackReader();
  }
  return e;
}

void PackReader::close() { *this = PackReader(); }

Error PackReader::validate_and_load(LinearArena& arena, const EngineDesc& desc) {
  ByteSource& src = *source_;
  const uint64_t size = src.size();
  if (size < pack::kHeaderBytes) TRIAGE_REFUSE(PackTruncated);

  uint8_t hdr[pack::kHeaderBytes];
  if (src.read(0, hdr, sizeof hdr) != Error::Ok) TRIAGE_REFUSE(PackTruncated);
  if (std::memcmp(hdr, pack::kMagic, sizeof pack::kMagic) != 0) TRIAGE_REFUSE(PackBadMagic);
  version_ = load_u32(hdr + pack::header::kVersionAt);
  if (version_ != pack::kVersion) TRIAGE_REFUSE(PackVersionUnsupported);
  if (pack_checksum(hdr, pack::header::kHeaderChecksumAt) != load_u64(hdr + pack::header::kHeaderChecksumAt))
    TRIAGE_REFUSE(PackChecksumMismatch);
  if (load_u32(hdr + pack::header::kHeaderBytesAt) != pack::kHeaderBytes ||
      load_u32(hdr + pack::header::kFlagsAt) != 0 || load_u64(hdr + pack::header::kReservedAt) != 0)
    TRIAGE_REFUSE(PackCorrupt);

  file_bytes_ = load_u64(hdr + pack::header::kFileBytesAt);
  if (file_bytes_ > size) TRIAGE_REFUSE(PackTruncated);
  if (file_bytes_ < size) TRIAGE_REFUSE(PackCorrupt);  // trailing bytes nobody vouches for

  const uint32_t section_count = load_u32(hdr + pack::header::kSectionCountAt);
  const uint64_t table_offset = load_u64(hdr + pack::header::kTableOffsetAt);
  if (section_count == 0 || section_count > pack::kMaxSections) TRIAGE_REFUSE(PackCorrupt);
  if (table_offset != pack::kHeaderBytes) TRIAGE_REFUSE(PackCorrupt);
  const uint64_t table_bytes = uint64_t(section_count) * pack::kSectionEntryBytes;
  if (table_offset + table_bytes > file_bytes_) TRIAGE_REFUSE(PackCorrupt);

  uint8_t table[pack::kMaxSections * pack::kSectionEntryBytes];
  if (src.read(table_offset, table, size_t(table_bytes)) != Error::Ok) TRIAGE_REFUSE(PackTruncated);
  if (pack_checksum(table, size_t(table_bytes)) != load_u64(hdr + pack::header::kTableChecksumAt))
    TRIAGE_REFUSE(PackChecksumMismatch);

  // Section layout: aligned, inside the file, ascending and non-overlapping.
  pack::SectionEntry entries[pack::kMaxSections];
  const pack::SectionEntry* tex_sec = nullptr;
  const pack::SectionEntry* lvl_sec = nullptr;
  const pack::SectionEntry* mip_sec = nullptr;
  const pack::SectionEntry* lper_sec = nullptr;
  const pack::SectionEntry* spat_sec = nullptr;
  const pack::SectionEntry* fmt_sec = nullptr;
  const pack::SectionEntry* pool_sec = nullptr;  // optional
  // Optional radiosity group, in the order RADH, RPOL, RELE, RORD, ROBJ.
  const pack::SectionEntry* rad_sec[6] = {};
  const pack::SectionEntry* path_sec = nullptr;
  const pack::SectionEntry* key_sec = nullptr;
  const pack::SectionEntry* shd_sec = nullptr;  // optional, with the radiosity group
  struct Known {
    uint32_t kind;
    uint32_t item_bytes;
    const pack::SectionEntry** slot;
  };
  const Known known[] = {
      {pack::kSectionTextures, pack::kTextureRecordBytes, &tex_sec},
      {pack::kSectionLevels, pack::kLevelRecordBytes, &lvl_sec},
      {pack::kSectionMipData, 1, &mip_sec},
      {pack::kSectionLevelPerception, pack::kLevelPerceptionBytes, &lper_sec},
      {pack::kSectionSpatial, 4, &spat_sec},
      {pack::kSectionTextureFormats, pack::kFormatRecordBytes, &fmt_sec},
      {pack::kSectionSpatialPooling, pack::kSpatialPoolingBytes, &pool_sec},
      {pack::kSectionRadiosityHeader, pack::kRadiosityHeaderBytes, &rad_sec[0]},
      {pack::kSectionRadiosityPolygons, pack::kRadiosityPolygonBytes, &rad_sec[1]},
      {pack::kSectionRadiosityElements, pack::kRadiosityElementBytes, &rad_sec[2]},
      {pack::kSectionRadiosityOrder, pack::kRadiosityOrderBytes, &rad_sec[3]},
      {pack::kSectionRadiosityObjects, pack::kRadiosityObjectBytes, &rad_sec[4]},
      {pack::kSectionRadiosityVertices, pack::kRadiosityVertexBytes, &rad_sec[5]},
      {pack::kSectionRadiosityShading, pack::kRadiosityShadingBytes, &shd_sec},
      {pack::kSectionPaths, pack::kPathRecordBytes, &path_sec},
      {pack::kSectionPathKeys, pack::kPathKeyBytes, &key_sec},
  };
  uint64_t cursor = table_offset + table_bytes;
  for (uint32_t i = 0; i < section_count; ++i) {
    pack::SectionEntry& s = entries[i];
    s = parse_entry(table + i * pack::kSectionEntryBytes);
    if (s.offset % pack::kSectionAlign != 0 || s.offset < cursor || s.bytes > file_bytes_ ||
        s.offset > file_bytes_ - s.bytes || s.flags != 0 || s.reserved != 0)
      TRIAGE_REFUSE(PackCorrupt);
    cursor = s.offset + s.bytes;
    const pack::SectionEntry** slot = nullptr;
    uint32_t want_item = 0;
    for (const Known& k : known) {  // unknown kinds are checksummed and skipped
      if (k.kind == s.kind) {
        slot = k.slot;
        want_item = k.item_bytes;
      }
    }
    if (slot) {
      if (*slot) TRIAGE_REFUSE(PackCorrupt);  // a known section twice
      if (s.item_bytes != want_item || uint64_t(s.item_count) * s.item_bytes != s.bytes)
        TRIAGE_REFUSE(PackCorrupt);
      *slot = &s;
    }
  }
  if (!tex_sec || !lvl_sec || !mip_sec || !lper_sec || !spat_sec || !fmt_sec) TRIAGE_REFUSE(PackCorrupt);

  // Every byte of the file is now checked once: padding zero, sections by checksum.
  const size_t scope = arena.mark();
  auto* chunk = static_cast<uint8_t*>(arena.allocate(kChunkBytes, 64));
  if (!chunk) TRIAGE_REFUSE(PackTooLarge);
  uint64_t pos = table_offset + table_bytes;
  for (uint32_t i = 0; i < section_count; ++i) {
    const pack::SectionEntry& s = entries[i];
    if (Error e = check_zero_range(src, pos, s.offset - pos, chunk); e != Error::Ok) return e;
    uint64_t sum = 0;
    if (Error e = checksum_range(src, s.offset, s.bytes, chunk, &sum); e != Error::Ok) return e;
    if (sum != s.checksum) TRIAGE_REFUSE(PackChecksumMismatch);
    pos = s.offset + s.bytes;
  }
  if (Error e = check_zero_range(src, pos, file_bytes_ - pos, chunk); e != Error::Ok) return e;
  arena.rewind(scope);

  // Directory into the arena, bounded by the engine description.
  texture_count_ = tex_sec->item_count;
  level_count_ = lvl_sec->item_count;
  if (texture_count_ == 0 && !rad_sec[0]) TRIAGE_REFUSE(PackCorrupt);  // an empty pack
  if (texture_count_ > desc.max_textures) TRIAGE_REFUSE(PackTooLarge);
  if (level_count_ > uint64_t(texture_count_) * pack::kMaxLevels * pack::kMaxFormats)
    TRIAGE_REFUSE(PackCorrupt);
  textures_ = arena.allocate_array<pack::TextureRecord>(texture_count_);
  levels_ = arena.allocate_array<pack::LevelRecord>(level_count_);
  spatial_offset_ = arena.allocate_array<uint64_t>(size_t(texture_count_) * pack::kMaxFormats);
  spatial_ = arena.allocate_array<float>(spat_sec->item_count);
  const size_t dctx_bytes = ZSTD_estimateDCtxSize();
  void* dctx_mem = arena.allocate(dctx_bytes, 64);
  if (!textures_ || !levels_ || !spatial_offset_ || (!spatial_ && spat_sec->item_count) || !dctx_mem)
    TRIAGE_REFUSE(PackTooLarge);
  if (lper_sec->item_count != level_count_) TRIAGE_REFUSE(PackCorrupt);
  dctx_ = ZSTD_initStaticDCtx(dctx_mem, dctx_bytes);
  if (!dctx_) TRIAGE_REFUSE(PackTooLarge);

  uint8_t rec[pack::kTextureRecordBytes];
  uint32_t next_level = 0, next_format = 0;
  for (uint32_t i = 0; i < texture_count_; ++i) {
    if (src.read(tex_sec->offset + uint64_t(i) * pack::kTextureRecordBytes, rec, pack::kTextureRecordBytes) !=
        Error::Ok)
      TRIAGE_REFUSE(PackTruncated);
    pack::TextureRecord& t = textures_[i];
    parse_texture(rec, &t);
    if (!name_ok(t.name) || t.width == 0 || t.height == 0 || t.width > pack::kMaxTextureDim ||
        t.height > pack::kMaxTextureDim || t.format_count == 0 || t.format_count > pack::kMaxFormats ||
        (t.flags & ~1u) != 0 || t.level_count != pack::mip_level_count(t.width, t.height) ||
        t.first_level != next_level || uint64_t(t.level_count) * t.format_count > level_count_ - next_level)
      TRIAGE_REFUSE(PackCorrupt);
    // Its formats: known codes, ascending (best first), one record each in texture order.
    if (uint64_t(next_format) + t.format_count > fmt_sec->item_count) TRIAGE_REFUSE(PackCorrupt);
    for (uint32_t f = 0; f < t.format_count; ++f) {
      uint8_t fr[pack::kFormatRecordBytes];
      if (src.read(fmt_sec->offset + uint64_t(next_format + f) * pack::kFormatRecordBytes, fr, sizeof fr) !=
          Error::Ok)
        TRIAGE_REFUSE(PackTruncated);
      const uint32_t code = load_u32(fr + 4);
      if (load_u32(fr) != i) TRIAGE_REFUSE(PackCorrupt);
      if (!pack::format_info(code)) TRIAGE_REFUSE(PackUnknownFormat);
      if (f > 0 && code <= t.formats[f - 1]) TRIAGE_REFUSE(PackCorrupt);
      t.formats[f] = code;
    }
    next_format += t.format_count;
    next_level += t.level_count * t.format_count;
  }
  if (next_level != level_count_ || next_format != fmt_sec->item_count) TRIAGE_REFUSE(PackCorrupt);

  // Spatial tables: per texture and format one triangle of L (L + 1) / 2 values S_f(m, j),
  // m <= j, finite and >= 0; RGBA8's diagonal is 0 (a level shown as stored has no error).
  uint64_t spatial_total = 0;
  for (uint32_t i = 0; i < texture_count_; ++i)
    for (uint32_t f = 0; f < textures_[i].format_count; ++f) {
      spatial_offset_[size_t(i) * pack::kMaxFormats + f] = spatial_total;
      const uint64_t l = textures_[i].level_count;
      spatial_total += l * (l + 1) / 2;
    }
  if (spatial_total != spat_sec->item_count) TRIAGE_REFUSE(PackCorrupt);
  for (uint64_t done = 0; done < spatial_total;) {
    uint8_t buf[256];
    const size_t take = size_t(std::min<uint64_t>(64, spatial_total - done));
    if (src.read(spat_sec->offset + done * 4, buf, take * 4) != Error::Ok) TRIAGE_REFUSE(PackTruncated);
    for (size_t k = 0; k < take; ++k) {
      const float v = load_f32(buf + 4 * k);
      if (!std::isfinite(v) || v < 0.0f) TRIAGE_REFUSE(PackCorrupt);
      spatial_[done + k] = v;
    }
    done += take;
  }
  for (uint32_t i = 0; i < texture_count_; ++i)
    for (uint32_t f = 0; f < textures_[i].format_count; ++f)
      if (textures_[i].formats[f] == pack::kFormatRgba8Srgb)
        for (uint32_t m = 0; m < textures_[i].level_count; ++m)
          if (spatial(i, f, m, m) != 0.0f) TRIAGE_REFUSE(PackCorrupt);
  // How the tables pool texels: one record, p in [1, 16] and zero after it (absent: p = 1,
  // the mean, as packs cooked before issue 34 pooled).
  spatial_pooling_ = 1.0f;
  if (pool_sec) {
    uint8_t pr[pack::kSpatialPoolingBytes];
    if (pool_sec->item_count != 1) TRIAGE_REFUSE(PackCorrupt);
    if (src.read(pool_sec->offset, pr, sizeof pr) != Error::Ok) TRIAGE_REFUSE(PackTruncated);
    const float p = load_f32(pr);
    if (!(p >= 1.0f && p <= 16.0f)) TRIAGE_REFUSE(PackCorrupt);
    for (size_t k = 4; k < sizeof pr; ++k)
      if (pr[k] != 0) TRIAGE_REFUSE(PackCorrupt);
    spatial_pooling_ = p;
  }

  mip_data_offset_ = mip_sec->offset;
  mip_data_bytes_ = mip_sec->bytes;
  uint64_t data_cursor = 0;
  for (uint32_t i = 0; i < texture_count_; ++i) {
    const pack::TextureRecord& t = textures_[i];
    for (uint32_t li = t.first_level; li < t.first_level + t.level_count * t.format_count; ++li) {
      const uint32_t l = (li - t.first_level) % t.level_count;
      const pack::FormatInfo& fmt = *pack::format_info(t.formats[(li - t.first_level) / t.level_count]);
      if (src.read(lvl_sec->offset + uint64_t(li) * pack::kLevelRecordBytes, rec, pack::kLevelRecordBytes) !=
          Error::Ok)
        TRIAGE_REFUSE(PackTruncated);
      pack::LevelRecord& lv = levels_[li];
      parse_level(rec, &lv);
      bool ok = lv.width == pack::mip_dim(t.width, l) && lv.height == pack::mip_dim(t.height, l) &&
                lv.stored_bytes > 0 && lv.stored_bytes <= ZSTD_compressBound(lv.raw_bytes) &&
                lv.data_offset % pack::kLevelDataAlign == 0 && lv.data_offset >= data_cursor &&
                lv.data_offset <= mip_data_bytes_ && lv.stored_bytes <= mip_data_bytes_ - lv.data_offset;
      for (float m : lv.mean_linear) ok = ok && std::isfinite(m) && m >= 0.0f && m <= 1.0f;
      uint8_t per[pack::kLevelPerceptionBytes];
      if (src.read(lper_sec->offset + uint64_t(li) * pack::kLevelPerceptionBytes, per, sizeof per) !=
          Error::Ok)
        TRIAGE_REFUSE(PackTruncated);
      lv.elevation_mean = load_f32(per);
      lv.luminance_mean = load_f32(per + 4);
      ok = ok && std::isfinite(lv.elevation_mean) && lv.elevation_mean >= 1.0f &&
           lv.elevation_mean <= pack::kMaxElevation && std::isfinite(lv.luminance_mean) &&
           lv.luminance_mean >= 0.0f && lv.luminance_mean <= 1.0f;
      // Quarter means over the whole mean, darkest first: ascending and at most 4 (a quarter
      // holds at least a quarter of the texels).
      for (uint32_t q = 0; q < 4; ++q) {
        lv.luminance_quartiles[q] = pack::decode_quartile(bytes::load_u16(per + 8 + 2 * q));
        ok = ok && lv.luminance_quartiles[q] <= 4.0f + 1.0f / pack::kQuartileScale &&
             (q == 0 || lv.luminance_quartiles[q] >= lv.luminance_quartiles[q - 1]);
      }
      if (!ok) TRIAGE_REFUSE(PackCorrupt);
      // The level's bytes must be whole blocks of its format, and its zstd frame must say so.
      if (uint64_t(lv.raw_bytes) != pack::format_level_bytes(fmt, lv.width, lv.height))
        TRIAGE_REFUSE(PackLevelSizeMismatch);
      uint8_t frame[ZSTD_FRAMEHEADERSIZE_MAX];
      const size_t head = std::min<size_t>(sizeof frame, lv.stored_bytes);
      if (src.read(mip_data_offset_ + lv.data_offset, frame, head) != Error::Ok) TRIAGE_REFUSE(PackTruncated);
      if (ZSTD_getFrameContentSize(frame, head) != lv.raw_bytes) TRIAGE_REFUSE(PackLevelSizeMismatch);
      data_cursor = lv.data_offset + lv.stored_bytes;
    }
  }
  const int rad_present =
      int(std::count_if(std::begin(rad_sec), std::end(rad_sec), [](auto* x) { return x != nullptr; }));
  if (rad_present != 0 && rad_present != 6) TRIAGE_REFUSE(PackCorrupt);  // all or none
  if ((path_sec == nullptr) != (key_sec == nullptr)) TRIAGE_REFUSE(PackCorrupt);
  if (path_sec) {
    if (Error e = load_paths(arena, path_sec, key_sec); e != Error::Ok) return e;
  }
  if (shd_sec && rad_present != 6) TRIAGE_REFUSE(PackCorrupt);  // shading of no polygons
  if (rad_present == 6) {
    if (Error e = load_radiosity(arena, rad_sec); e != Error::Ok) return e;
    if (shd_sec) return load_shading(arena, shd_sec);
  }
  return Error::Ok;
}

Error PackReader::load_shading(LinearArena& arena, const pack::SectionEntry* s) {
  ByteSource& src = *source_;
  const uint32_t n = radiosity_.polygon_count;
  if (s->item_count != n) TRIAGE_REFUSE(PackCorrupt);
  rad_shading_ = arena.allocate_array<SurfaceShading>(n);
  if (!rad_shading_) TRIAGE_REFUSE(PackTooLarge);
  for (uint32_t i = 0; i < n; ++i) {
    uint8_t r[pack::kRadiosityShadingBytes];
    if (src.read(s->offset + uint64_t(i) * sizeof r, r, sizeof r) != Error::Ok) TRIAGE_REFUSE(PackTruncated);
    SurfaceShading& sh = rad_shading_[i];
    sh.rd = load_f32(r);
    sh.rs = load_f32(r + 4);
    sh.phong = load_f32(r + 8);
    bool ok = std::isfinite(sh.rd) && std::isfinite(sh.rs) && std::isfinite(sh.phong) && sh.rd >= 0 &&
              sh.rs >= 0 && sh.rd + sh.rs <= 1.0f + 1e-5f && sh.phong > 0 && load_u32(r + 12) == 0;
    for (int k = 0; k < 4; ++k) {
      for (int c = 0; c < 3; ++c) sh.normal[k][c] = load_f32(r + 16 + 12 * k + 4 * c);
      const float len = glm::length(sh.normal[k]);
      ok = ok && std::isfinite(len) && std::fabs(len - 1.0f) < 1e-3f;
    }
    if (!ok) TRIAGE_REFUSE(PackCorrupt);
  }
  return Error::Ok;
}

Error PackReader::load_paths(LinearArena& arena, const pack::SectionEntry* ps, const pack::SectionEntry* ks) {
  ByteSource& src = *source_;
  path_count_ = ps->item_count;
  const uint32_t nkeys = ks->item_count;
  if (path_count_ == 0 || nkeys < path_count_) TRIAGE_REFUSE(PackCorrupt);
  path_names_ = arena.allocate_array<char>(size_t(path_count_) * pack::kNameBytes);
  path_first_ = arena.allocate_array<uint32_t>(path_count_);
  path_count_keys_ = arena.allocate_array<uint32_t>(path_count_);
  path_keys_ = arena.allocate_array<CameraKey>(nkeys);
  if (!path_names_ || !path_first_ || !path_count_keys_ || !path_keys_) TRIAGE_REFUSE(PackTooLarge);
  uint32_t next = 0;
  for (uint32_t i = 0; i < path_count_; ++i) {
    uint8_t r[pack::kPathRecordBytes];
    if (src.read(ps->offset + uint64_t(i) * sizeof r, r, sizeof r) != Error::Ok) TRIAGE_REFUSE(PackTruncated);
    std::memcpy(path_names_ + size_t(i) * pack::kNameBytes, r, pack::kNameBytes);
    path_first_[i] = load_u32(r + 40);
    path_count_keys_[i] = load_u32(r + 44);
    bool ok = name_ok(path_names_ + size_t(i) * pack::kNameBytes) && path_first_[i] == next &&
              path_count_keys_[i] >= 1 && path_count_keys_[i] <= nkeys - next;
    for (uint32_t b = 48; b < pack::kPathRecordBytes; ++b) ok = ok && r[b] == 0;
    if (!ok) TRIAGE_REFUSE(PackCorrupt);
    next += path_count_keys_[i];
  }
  if (next != nkeys) TRIAGE_REFUSE(PackCorrupt);
  for (uint32_t i = 0; i < path_count_; ++i) {
    for (uint32_t k = 0; k < path_count_keys_[i]; ++k) {
      uint8_t r[pack::kPathKeyBytes];
      const uint32_t at = path_first_[i] + k;
      if (src.read(ks->offset + uint64_t(at) * sizeof r, r, sizeof r) != Error::Ok)
        TRIAGE_REFUSE(PackTruncated);
      CameraKey& key = path_keys_[at];
      key.t = load_f32(r);
      for (int c = 0; c < 3; ++c) {
        key.position[c] = load_f32(r + 4 + 4 * c);
        key.look_at[c] = load_f32(r + 16 + 4 * c);
      }
      bool ok = std::isfinite(key.t) && key.t >= 0 && load_u32(r + 28) == 0 &&
                (k == 0 || key.t > path_keys_[at - 1].t);
      for (int c = 0; c < 3; ++c) ok = ok && std::isfinite(key.position[c]) && std::isfinite(key.look_at[c]);
      if (!ok) TRIAGE_REFUSE(PackCorrupt);
    }
  }
  return Error::Ok;
}

int32_t PackReader::find_path(const char* name) const {
  for (uint32_t i = 0; i < path_count_; ++i)
    if (std::strncmp(path_name(i), name, pack::kNameBytes) == 0) return int32_t(i);
  return -1;
}

Error PackReader::load_radiosity(LinearArena& arena, const pack::SectionEntry* const* sec) {
  ByteSource& src = *source_;
  uint8_t h[pack::kRadiosityHeaderBytes];
  if (sec[0]->item_count != 1) TRIAGE_REFUSE(PackCorrupt);
  if (src.read(sec[0]->offset, h, sizeof h) != Error::Ok) TRIAGE_REFUSE(PackTruncated);
  pack::RadiosityHeader r;
  r.polygon_count = load_u32(h);
  r.element_count = load_u32(h + 4);
  r.leaf_count = load_u32(h + 8);
  r.default_elements = load_u32(h + 12);
  r.criterion = load_u32(h + 16);
  r.threshold = load_f32(h + 20);
  r.exposure = load_f32(h + 24);
  r.internal_count = load_u32(h + 28);
  if (r.polygon_count == 0 || r.polygon_count != sec[1]->item_count ||
      r.element_count != sec[2]->item_count || r.element_count < r.polygon_count ||
      uint64_t(r.internal_count) * 2 != sec[3]->item_count ||
      uint64_t(r.leaf_count) + r.internal_count != r.element_count ||
      uint64_t(r.polygon_count) + 3ull * r.internal_count != r.leaf_count || r.criterion > 2 ||
      !std::isfinite(r.threshold) || !std::isfinite(r.exposure) || r.exposure <= 0 ||
      r.default_elements > r.leaf_count || r.default_elements == 0)
    TRIAGE_REFUSE(PackCorrupt);
  object_count_ = sec[4]->item_count;
  rad_polygons_ = arena.allocate_array<mesh::InputPolygon>(r.polygon_count);
  rad_elements_ = arena.allocate_array<mesh::Element>(r.element_count);
  rad_order_ = arena.allocate_array<uint32_t>(size_t(r.internal_count) * 2);
  rad_keys_ = arena.allocate_array<float>(size_t(r.internal_count) * 2);
  rad_objects_ = arena.allocate_array<char>(size_t(object_count_) * pack::kNameBytes);
  // The default mesh is kept too: allocated before the scratch scope, not inside it.
  rad_default_ = arena.allocate_array<uint32_t>(r.default_elements);
  rad_corners_ = arena.allocate_array<glm::vec3>(size_t(r.default_elements) * 4);
  if (!rad_default_ || !rad_corners_) TRIAGE_REFUSE(PackTooLarge);
  // Scratch: position of each node in the order being checked.
  const size_t scope = arena.mark();
  uint32_t* position = arena.allocate_array<uint32_t>(r.element_count);
  if (!rad_polygons_ || !rad_elements_ || !rad_order_ || !rad_keys_ || (!rad_objects_ && object_count_) ||
      !position)
    TRIAGE_REFUSE(PackTooLarge);

  auto finite = [](float v) { return std::isfinite(v); };
  uint8_t rec[pack::kRadiosityPolygonBytes];
  for (uint32_t i = 0; i < r.polygon_count; ++i) {
    if (src.read(sec[1]->offset + uint64_t(i) * sizeof rec, rec, sizeof rec) != Error::Ok)
      TRIAGE_REFUSE(PackTruncated);
    mesh::InputPolygon& p = rad_polygons_[i];
    p.vertex_count = load_u32(rec);
    p.object = load_u32(rec + 4);
    p.texture = load_u32(rec + 8);
    bool ok = (p.vertex_count == 3 || p.vertex_count == 4) && p.object < object_count_ &&
              (p.texture == pack::kNoIndex || p.texture < texture_count_) && load_u32(rec + 12) == 0;
    for (int k = 0; k < 4; ++k)
      for (int c = 0; c < 3; ++c) ok = ok && finite(p.p[k][c] = load_f32(rec + 16 + 12 * k + 4 * c));
    for (int k = 0; k < 4; ++k)
      for (int c = 0; c < 2; ++c) ok = ok && finite(p.uv[k][c] = load_f32(rec + 64 + 8 * k + 4 * c));
    for (int c = 0; c < 3; ++c) {
      p.reflectance[c] = load_f32(rec + 96 + 4 * c);
      p.emission[c] = load_f32(rec + 108 + 4 * c);
      ok = ok && finite(p.reflectance[c]) && p.reflectance[c] >= 0 && p.reflectance[c] < 1 &&
           finite(p.emission[c]) && p.emission[c] >= 0;
    }
    for (uint32_t b = 120; b < pack::kRadiosityPolygonBytes; ++b) ok = ok && rec[b] == 0;
    if (!ok) TRIAGE_REFUSE(PackCorrupt);
  }
  // Elements: roots first (one per polygon), every child after its parent, children in
  // consecutive fours that point back at their parent.
  uint32_t leaves = 0;
  for (uint32_t i = 0; i < r.element_count; ++i) {
    uint8_t e[pack::kRadiosityElementBytes];
    if (src.read(sec[2]->offset + uint64_t(i) * sizeof e, e, sizeof e) != Error::Ok)
      TRIAGE_REFUSE(PackTruncated);
    mesh::Element& el = rad_elements_[i];
    el.polygon = load_u32(e);
    el.parent = load_u32(e + 4);
    el.first_child = load_u32(e + 8);
    el.depth = load_u32(e + 12);
    bool ok = el.polygon < r.polygon_count && el.depth <= pack::kMaxElementDepth;
    for (int k = 0; k < 4; ++k)
      for (int c = 0; c < 2; ++c) ok = ok && finite(el.st[k][c] = load_f32(e + 16 + 8 * k + 4 * c));
    for (int c = 0; c < 3; ++c)
      ok = ok && finite(el.radiosity[c] = load_f32(e + 48 + 4 * c)) && el.radiosity[c] >= 0;
    el.area = load_f32(e + 60);
    ok = ok && finite(el.area) && el.area > 0;
    if (i < r.polygon_count) {
      ok = ok && el.parent == pack::kNoIndex && el.polygon == i && el.depth == 0;
    } else {
      ok = ok && el.parent < i && !rad_elements_[el.parent].leaf() &&
           i >= rad_elements_[el.parent].first_child && i < rad_elements_[el.parent].first_child + 4 &&
           el.polygon == rad_elements_[el.parent].polygon && el.depth == rad_elements_[el.parent].depth + 1;
    }
    if (el.first_child != pack::kNoIndex) {
      ok = ok && el.first_child > i && el.first_child <= r.element_count - 4;
    } else {
      ++leaves;
    }
    if (!ok) TRIAGE_REFUSE(PackCorrupt);
  }
  if (leaves != r.leaf_count) TRIAGE_REFUSE(PackCorrupt);
  for (uint32_t i = 0; i < r.element_count; ++i) {
    const mesh::Element& el = rad_elements_[i];
    if (el.leaf()) continue;
    for (uint32_t c = el.first_child; c < el.first_child + 4; ++c)
      if (rad_elements_[c].parent != i) TRIAGE_REFUSE(PackCorrupt);
    // Corners in the polygon's parametric space, centre recomputed (not stored).
  }
  for (uint32_t i = 0; i < r.element_count; ++i) {
    mesh::Element& el = rad_elements_[i];
    const mesh::InputPolygon& p = rad_polygons_[el.polygon];
    glm::vec2 c(0.0f);
    for (uint32_t k = 0; k < p.vertex_count; ++k) c += el.st[k];
    el.centre = mesh::polygon_point(p, c / float(p.vertex_count));
  }
  // Orders: every internal node exactly once, keys non-decreasing, children before parents.
  for (uint32_t o = 0; o < 2; ++o) {
    for (uint32_t i = 0; i < r.element_count; ++i) position[i] = pack::kNoIndex;
    float last = -1.0f;
    for (uint32_t k = 0; k < r.internal_count; ++k) {
      uint8_t e[pack::kRadiosityOrderBytes];
      const uint64_t at = uint64_t(o) * r.internal_count + k;
      if (src.read(sec[3]->offset + at * sizeof e, e, sizeof e) != Error::Ok) TRIAGE_REFUSE(PackTruncated);
      const uint32_t node = load_u32(e);
      const float key = load_f32(e + 4);
      if (node >= r.element_count || rad_elements_[node].leaf() || position[node] != pack::kNoIndex ||
          !(key >= last) || !finite(key))
        TRIAGE_REFUSE(PackCorrupt);
      last = key;
      position[node] = k;
      rad_order_[at] = node;
      rad_keys_[at] = key;
    }
    for (uint32_t k = 0; k < r.internal_count; ++k) {
      const mesh::Element& n = rad_elements_[rad_order_[uint64_t(o) * r.internal_count + k]];
      for (uint32_t c = n.first_child; c < n.first_child + 4; ++c)
        if (!rad_elements_[c].leaf() && position[c] >= k) TRIAGE_REFUSE(PackCorrupt);
    }
  }
  for (uint32_t i = 0; i < object_count_; ++i) {
    if (src.read(sec[4]->offset + uint64_t(i) * pack::kNameBytes, rad_objects_ + size_t(i) * pack::kNameBytes,
                 pack::kNameBytes) != Error::Ok)
      TRIAGE_REFUSE(PackTruncated);
    if (!name_ok(rad_objects_ + size_t(i) * pack::kNameBytes)) TRIAGE_REFUSE(PackCorrupt);
  }
  // The default mesh: exactly the elements that the default criterion's first k collapses
  // display (ascending), each with finite, non-negative corner radiosities. The scratch that
  // held the order positions (4 bytes per element) now holds three flags per element.
  if (sec[5]->item_count != r.default_elements) TRIAGE_REFUSE(PackCorrupt);
  const uint64_t removed = r.leaf_count - r.default_elements;
  if (removed % 3 != 0) TRIAGE_REFUSE(PackCorrupt);
  uint8_t* collapsed = reinterpret_cast<uint8_t*>(position);
  uint8_t* hidden = collapsed + r.element_count;
  uint8_t* shown = hidden + r.element_count;
  for (uint32_t i = 0; i < r.element_count; ++i) collapsed[i] = 0;
  const uint32_t crit = r.criterion == 1 ? 1 : 0;
  for (uint64_t c = 0; c < removed / 3; ++c) collapsed[rad_order_[uint64_t(crit) * r.internal_count + c]] = 1;
  for (uint32_t i = 0; i < r.element_count; ++i) {
    const mesh::Element& e = rad_elements_[i];
    hidden[i] = e.parent != pack::kNoIndex && (hidden[e.parent] || collapsed[e.parent]);
    shown[i] = !hidden[i] && (e.leaf() || collapsed[i]);
  }
  uint32_t prev = 0;
  for (uint32_t i = 0; i < r.default_elements; ++i) {
    uint8_t v[pack::kRadiosityVertexBytes];
    if (src.read(sec[5]->offset + uint64_t(i) * sizeof v, v, sizeof v) != Error::Ok)
      TRIAGE_REFUSE(PackTruncated);
    const uint32_t el = load_u32(v);
    bool ok = el < r.element_count && shown[el] && (i == 0 || el > prev);
    for (int k = 0; k < 4; ++k)
      for (int c = 0; c < 3; ++c) {
        const float f = load_f32(v + 4 + 12 * k + 4 * c);
        ok = ok && finite(f) && f >= 0;
        rad_corners_[size_t(i) * 4 + k][c] = f;
      }
    for (uint32_t b = 52; b < pack::kRadiosityVertexBytes; ++b) ok = ok && v[b] == 0;
    if (!ok) TRIAGE_REFUSE(PackCorrupt);
    rad_default_[i] = el;
    prev = el;
  }
  arena.rewind(scope);
  radiosity_ = r;
  return Error::Ok;
}

const pack::TextureRecord& PackReader::texture(uint32_t index) const {
  TRIAGE_ASSERT(index < texture_count_, "texture index out of range");
  return textures_[index];
}

const pack::LevelRecord& PackReader::level(uint32_t texture_index, uint32_t format, uint32_t lvl) const {
  const pack::TextureRecord& t = texture(texture_index);
  TRIAGE_ASSERT(lvl < t.level_count && format < t.format_count, "level or format out of range");
  return levels_[t.first_level + format * t.level_count + lvl];
}

int32_t PackReader::find_texture(const char* name) const {
  for (uint32_t i = 0; i < texture_count_; ++i)
    if (std::strncmp(textures_[i].name, name, pack::kNameBytes) == 0) return int32_t(i);
  return -1;
}

int32_t PackReader::find_format(uint32_t texture_index, uint32_t code) const {
  const pack::TextureRecord& t = texture(texture_index);
  for (uint32_t f = 0; f < t.format_count; ++f)
    if (t.formats[f] == code) return int32_t(f);
  return -1;
}

uint64_t PackReader::subpyramid_bytes(uint32_t texture_index, uint32_t format, uint32_t first_level) const {
  const pack::TextureRecord& t = texture(texture_index);
  uint64_t sum = 0;
  for (uint32_t l = first_level; l < t.level_count; ++l) sum += level(texture_index, format, l).raw_bytes;
  return sum;
}

float PackReader::spatial(uint32_t texture_index, uint32_t format, uint32_t m, uint32_t j) const {
  const pack::TextureRecord& t = texture(texture_index);
  TRIAGE_ASSERT(j < t.level_count && m < t.level_count && format < t.format_count, "level out of range");
  if (m > j) j = m;  // the pixels' own level is resident: only the format's error
  const uint64_t l = t.level_count;
  const uint64_t idx = uint64_t(m) * l - uint64_t(m) * (m ? m - 1 : 0) / 2 + (j - m);
  return spatial_[spatial_offset_[size_t(texture_index) * pack::kMaxFormats + format] + idx];
}

size_t PackReader::decoder_workspace_bytes() { return ZSTD_estimateDCtxSize() + 64; }

Error PackReader::make_decoder(LinearArena& arena, const uint8_t* used, LevelDecoder* out) const {
  if (!is_open() || !out) return Error::InvalidArgument;
  size_t largest = 1;
  for (uint32_t t = 0; t < texture_count_; ++t)
    if (!used || used[t])
      for (uint32_t f = 0; f < textures_[t].format_count; ++f)
        for (uint32_t l = 0; l < textures_[t].level_count; ++l)
          largest = std::max<size_t>(largest, level(t, f, l).stored_bytes);
  const size_t dctx_bytes = ZSTD_estimateDCtxSize();
  void* mem = arena.allocate(dctx_bytes, 64);
  auto* buf = static_cast<uint8_t*>(arena.allocate(largest, 16));
  if (!mem || !buf) return Error::ArenaFull;
  out->dctx = ZSTD_initStaticDCtx(mem, dctx_bytes);
  if (!out->dctx) return Error::ArenaFull;
  out->compressed = buf;
  out->compressed_bytes = largest;
  return Error::Ok;
}

namespace {
Error decode_level(ByteSource& src, ZSTD_DCtx* dctx, uint64_t offset, const pack::LevelRecord& lv, void* buf,
                   void* dst) {
  if (Error e = src.read(offset, buf, lv.stored_bytes); e != Error::Ok)
    return e == Error::FileTruncated ? Error::PackTruncated : Error::FileReadFailed;
  if (pack_checksum(buf, lv.stored_bytes) != lv.checksum) TRIAGE_REFUSE(PackChecksumMismatch);
  if (ZSTD_getFrameContentSize(buf, lv.stored_bytes) != lv.raw_bytes) TRIAGE_REFUSE(PackLevelSizeMismatch);
  const size_t got = ZSTD_decompressDCtx(dctx, dst, lv.raw_bytes, buf, lv.stored_bytes);
  if (ZSTD_isError(got)) return Error::DecompressFailed;
  if (got != lv.raw_bytes) TRIAGE_REFUSE(PackLevelSizeMismatch);
  return Error::Ok;
}
}  // namespace

Error PackReader::read_level_with(LevelDecoder& d, uint32_t texture_index, uint32_t format, uint32_t lvl,
                                  void* dst, size_t dst_bytes) const {
  if (!is_open()) return Error::PackNotOpen;
  if (texture_index >= texture_count_ || lvl >= textures_[texture_index].level_count ||
      format >= textures_[texture_index].format_count || !d.dctx)
    return Error::InvalidArgument;
  const pack::LevelRecord& lv = level(texture_index, format, lvl);
  if (dst == nullptr || dst_bytes < lv.raw_bytes || d.compressed_bytes < lv.stored_bytes)
    return Error::InvalidArgument;
  return decode_level(*source_, d.dctx, mip_data_offset_ + lv.data_offset, lv, d.compressed, dst);
}

Error PackReader::read_level(uint32_t texture_index, uint32_t format, uint32_t lvl, void* dst,
                             size_t dst_bytes, LinearArena& scratch) {
  if (!is_open()) return Error::PackNotOpen;
  if (texture_index >= texture_count_ || lvl >= textures_[texture_index].level_count ||
      format >= textures_[texture_index].format_count)
    return Error::InvalidArgument;
  const pack::LevelRecord& lv = level(texture_index, format, lvl);
  if (dst == nullptr || dst_bytes < lv.raw_bytes) return Error::InvalidArgument;
  ArenaScope scope(scratch);
  void* buf = scratch.allocate(lv.stored_bytes, 16);
  if (!buf) return Error::ArenaFull;
  return decode_level(*source_, dctx_, mip_data_offset_ + lv.data_offset, lv, buf, dst);
}

}  // namespace triage
