// The pack: round trip, truncation, corruption, versions, limits, determinism.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

#include "support/test_images.h"
#include "triage/bytes.h"
#include "triage/content/astc.h"
#include "triage/content/mip.h"
#include "triage/content/pack_writer.h"
#include "triage/content/procedural.h"
#include "triage/pack_reader.h"

using namespace triage;
using namespace triage::content;

namespace {
struct Loaded {
  std::vector<uint8_t> arena_mem = std::vector<uint8_t>(4 << 20);
  LinearArena arena{arena_mem.data(), arena_mem.size()};
  EngineDesc desc = resolve_desc(EngineDesc{}).value;
  PackReader reader;
};

Error open_bytes(const std::vector<uint8_t>& bytes, Loaded& l) {
  MemorySource src(bytes.data(), bytes.size());
  const Error e = l.reader.open(src, l.arena, l.desc);
  l.reader.close();
  return e;
}

// Offset of the section of this kind, from the table.
uint64_t section_offset(const std::vector<uint8_t>& b, uint32_t kind) {
  const uint32_t count = bytes::load_u32(b.data() + pack::header::kSectionCountAt);
  for (uint32_t i = 0; i < count; ++i) {
    const uint8_t* e = b.data() + pack::kHeaderBytes + i * pack::kSectionEntryBytes;
    if (bytes::load_u32(e) == kind) return bytes::load_u64(e + 8);
  }
  return 0;
}

void fix_header_checksum(std::vector<uint8_t>& b) {
  bytes::store_u64(b.data() + pack::header::kHeaderChecksumAt,
                   pack_checksum(b.data(), pack::header::kHeaderChecksumAt));
}
}  // namespace

TEST(Pack, RoundTripGivesBackEveryLevelExactly) {
  const ImageF a = test::random_image(16, 8, 1), b = test::random_image(5, 3, 2);
  content::PackBuilder builder;
  content::CookedTexture ta, tb;
  ASSERT_EQ(content::cook_texture("alpha", a, ta), Error::Ok);
  ASSERT_EQ(content::cook_texture("beta", b, tb), Error::Ok);
  ASSERT_EQ(builder.add_texture(std::move(ta)), Error::Ok);
  ASSERT_EQ(builder.add_texture(std::move(tb)), Error::Ok);
  const std::vector<uint8_t> bytes = builder.build();

  Loaded l;
  MemorySource src(bytes.data(), bytes.size());
  ASSERT_EQ(l.reader.open(src, l.arena, l.desc), Error::Ok);
  ASSERT_EQ(l.reader.texture_count(), 2u);
  EXPECT_EQ(l.reader.find_texture("beta"), 1);
  EXPECT_EQ(l.reader.find_texture("gamma"), -1);
  const ImageF* images[] = {&a, &b};
  for (uint32_t t = 0; t < 2; ++t) {
    const std::vector<ImageF> chain = build_mip_chain(*images[t]);
    ASSERT_EQ(l.reader.texture(t).level_count, chain.size());
    uint64_t sub = 0;
    for (uint32_t m = uint32_t(chain.size()); m-- > 0;) {
      const std::vector<uint8_t> want = encode_srgb8(chain[m]);
      const pack::LevelRecord& lv = l.reader.level(t, m);
      EXPECT_EQ(lv.width, chain[m].width);
      EXPECT_EQ(lv.height, chain[m].height);
      std::vector<uint8_t> got(lv.raw_bytes);
      ASSERT_EQ(l.reader.read_level(t, m, got.data(), got.size(), l.arena), Error::Ok);
      EXPECT_EQ(got, want) << "texture " << t << " level " << m;
      float mean[4];
      mean_rgba(decode_srgb8(want.data(), lv.width, lv.height), mean);
      for (int c = 0; c < 4; ++c) EXPECT_FLOAT_EQ(lv.mean_linear[c], mean[c]);
      sub += lv.raw_bytes;
      EXPECT_EQ(l.reader.subpyramid_bytes(t, m), sub) << "cost of levels m..L";
    }
  }
  std::vector<uint8_t> small(3);
  EXPECT_EQ(l.reader.read_level(0, 0, small.data(), small.size(), l.arena), Error::InvalidArgument);
  EXPECT_EQ(l.reader.read_level(5, 0, small.data(), small.size(), l.arena), Error::InvalidArgument);
}

TEST(Pack, EveryTruncationIsRejectedCleanly) {
  const std::vector<uint8_t> bytes = test::make_pack({{8, 8}, {3, 5}});
  ASSERT_FALSE(bytes.empty());
  Loaded l;
  ASSERT_EQ(open_bytes(bytes, l), Error::Ok);
  l.arena.reset();
  for (size_t n = 0; n < bytes.size(); ++n) {
    // A copy of exactly n bytes, so that ASan sees any read past the end.
    std::vector<uint8_t> cut(bytes.begin(), bytes.begin() + long(n));
    ASSERT_EQ(open_bytes(cut, l), Error::PackTruncated) << "length " << n;
    ASSERT_EQ(l.arena.used(), 0u) << "a failed open leaves nothing in the arena";
  }
}

TEST(Pack, EveryFlippedByteIsCaught) {
  const std::vector<uint8_t> bytes = test::make_pack({{8, 8}, {3, 5}});
  Loaded l;
  for (size_t i = 0; i < bytes.size(); ++i) {
    for (uint8_t mask : {uint8_t(0x01), uint8_t(0x80)}) {
      std::vector<uint8_t> bad = bytes;
      bad[i] ^= mask;
      const Error e = open_bytes(bad, l);
      ASSERT_NE(e, Error::Ok) << "flip at byte " << i;
      if (i >= pack::kHeaderBytes) {
        EXPECT_TRUE(e == Error::PackChecksumMismatch || e == Error::PackCorrupt)
            << "byte " << i << ": " << error_name(e);
      }
    }
  }
}

TEST(Pack, OtherVersionIsRefusedWithItsOwnError) {
  std::vector<uint8_t> bytes = test::make_pack({{4, 4}});
  Loaded l;
  for (uint32_t v : {0u, 1u, 3u, 99u}) {  // 1: the RGBA8-only format before ASTC
    std::vector<uint8_t> b = bytes;
    bytes::store_u32(b.data() + pack::header::kVersionAt, v);
    fix_header_checksum(b);
    EXPECT_EQ(open_bytes(b, l), Error::PackVersionUnsupported) << "version " << v;
  }
}

TEST(Pack, ForeignFileIsNotAPack) {
  Loaded l;
  std::vector<uint8_t> png = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  png.resize(200, 0);
  EXPECT_EQ(open_bytes(png, l), Error::PackBadMagic);
}

TEST(Pack, TrailingBytesAreCorruption) {
  std::vector<uint8_t> bytes = test::make_pack({{4, 4}});
  bytes.push_back(0);
  Loaded l;
  EXPECT_EQ(open_bytes(bytes, l), Error::PackCorrupt);
}

TEST(Pack, StructuralLiesAreCaughtEvenWithValidChecksums) {
  // Rewrite a texture record's width and recompute every checksum: the reader must still
  // refuse it because the level chain no longer matches.
  const std::vector<uint8_t> bytes = test::make_pack({{8, 8}});
  const uint8_t* table = bytes.data() + pack::kHeaderBytes;
  const uint64_t tex_off = bytes::load_u64(table + 8);
  std::vector<uint8_t> b = bytes;
  bytes::store_u32(b.data() + tex_off + pack::kNameBytes, 9);  // width 8 -> 9
  bytes::store_u64(b.data() + pack::kHeaderBytes + 24,
                   pack_checksum(b.data() + tex_off, pack::kTextureRecordBytes));
  const uint32_t count = bytes::load_u32(b.data() + pack::header::kSectionCountAt);
  bytes::store_u64(b.data() + pack::header::kTableChecksumAt,
                   pack_checksum(b.data() + pack::kHeaderBytes, count * pack::kSectionEntryBytes));
  fix_header_checksum(b);
  Loaded l;
  EXPECT_EQ(open_bytes(b, l), Error::PackCorrupt);
}

TEST(Pack, PackBeyondTheDescriptionIsTooLarge) {
  const std::vector<uint8_t> bytes = test::make_pack({{8, 8}, {8, 8}, {8, 8}});
  Loaded l;
  l.desc.max_textures = 2;
  EXPECT_EQ(open_bytes(bytes, l), Error::PackTooLarge);
  Loaded tiny;
  tiny.arena = LinearArena(tiny.arena_mem.data(), 70 * 1024);  // chunk fits, DCtx does not
  EXPECT_EQ(open_bytes(bytes, tiny), Error::PackTooLarge);
  EXPECT_EQ(tiny.arena.used(), 0u);
}

TEST(Pack, ChecksumIsVerifiedAgainWhenStreaming) {
  // Storage that changes under the reader after open (a bad sector, a swapped file).
  std::vector<uint8_t> bytes = test::make_pack({{16, 16}});
  Loaded l;
  MemorySource src(bytes.data(), bytes.size());
  ASSERT_EQ(l.reader.open(src, l.arena, l.desc), Error::Ok);
  const pack::LevelRecord& lv = l.reader.level(0, 0);
  const uint64_t mip_off = section_offset(bytes, pack::kSectionMipData);
  bytes[mip_off + lv.data_offset + 3] ^= 0xFF;
  std::vector<uint8_t> dst(lv.raw_bytes);
  EXPECT_EQ(l.reader.read_level(0, 0, dst.data(), dst.size(), l.arena), Error::PackChecksumMismatch);
}

TEST(Pack, SameInputsGiveByteIdenticalPacks) {
  const std::vector<uint8_t> a = test::make_pack({{33, 17}, {64, 64}}, 9);
  const std::vector<uint8_t> b = test::make_pack({{33, 17}, {64, 64}}, 9);
  EXPECT_EQ(a, b);
  const std::vector<uint8_t> c = test::make_pack({{33, 17}, {64, 64}}, 10);
  EXPECT_NE(a, c);
}

TEST(Pack, WriterRefusesBadNames) {
  content::CookedTexture t;
  EXPECT_EQ(content::cook_texture("", test::random_image(2, 2, 1), t), Error::InvalidArgument);
  EXPECT_EQ(content::cook_texture(std::string(40, 'x'), test::random_image(2, 2, 1), t),
            Error::InvalidArgument);
  ASSERT_EQ(content::cook_texture(std::string(39, 'x'), test::random_image(2, 2, 1), t), Error::Ok);
  content::PackBuilder b;
  content::CookedTexture t2 = t;
  EXPECT_EQ(b.add_texture(std::move(t)), Error::Ok);
  EXPECT_EQ(b.add_texture(std::move(t2)), Error::InvalidArgument) << "duplicate name";
}

TEST(Pack, PerceptionTablesRoundTrip) {
  const ImageF img = test::random_image(40, 24, 3);
  content::CookedTexture t;
  ASSERT_EQ(content::cook_texture("noise", img, t), Error::Ok);
  const SpatialTable table = t.table;
  content::PackBuilder b;
  ASSERT_EQ(b.add_texture(std::move(t)), Error::Ok);
  const std::vector<uint8_t> bytes = b.build();
  Loaded l;
  MemorySource src(bytes.data(), bytes.size());
  ASSERT_EQ(l.reader.open(src, l.arena, l.desc), Error::Ok);
  ASSERT_EQ(l.reader.texture(0).level_count, table.levels);
  for (uint32_t m = 0; m < table.levels; ++m) {
    EXPECT_FLOAT_EQ(l.reader.level(0, m).elevation_mean, table.elevation_mean[m]);
    EXPECT_FLOAT_EQ(l.reader.level(0, m).luminance_mean, table.luminance_mean[m]);
    float last = 0.0f;
    for (uint32_t q = 0; q < 4; ++q) {  // u16 steps of 1/8192
      const float r = l.reader.level(0, m).luminance_quartiles[q];
      EXPECT_NEAR(r, table.luminance_quartiles[m * 4 + q], 0.6f / pack::kQuartileScale) << m << " " << q;
      EXPECT_GE(r, last);
      last = r;
    }
    if (m + 1 < table.levels) {  // (the 1×1 level's quarters are its one texel)
      EXPECT_GT(l.reader.level(0, m).luminance_quartiles[3], 1.0f)
          << "noise: the brightest quarter is above the mean";
    }
    EXPECT_FLOAT_EQ(l.reader.spatial(0, m, m), 0.0f);
    for (uint32_t j = m + 1; j < table.levels; ++j) EXPECT_FLOAT_EQ(l.reader.spatial(0, m, j), table.s(m, j));
  }
  EXPECT_GT(l.reader.spatial(0, 0, table.levels - 1), 0.0f);
}

TEST(Pack, NegativeOrNanSpatialValueIsCorruption) {
  std::vector<uint8_t> bytes = test::make_pack({{8, 8}});
  const uint64_t spat = section_offset(bytes, pack::kSectionSpatial);
  ASSERT_NE(spat, 0u);
  for (float bad : {-1.0f, std::nanf("")}) {
    std::vector<uint8_t> b = bytes;
    bytes::store_f32(b.data() + spat, bad);
    // Re-seal every checksum so that only the value itself is wrong.
    const uint32_t count = bytes::load_u32(b.data() + pack::header::kSectionCountAt);
    for (uint32_t i = 0; i < count; ++i) {
      uint8_t* e = b.data() + pack::kHeaderBytes + i * pack::kSectionEntryBytes;
      bytes::store_u64(e + 24, pack_checksum(b.data() + bytes::load_u64(e + 8), bytes::load_u64(e + 16)));
    }
    bytes::store_u64(b.data() + pack::header::kTableChecksumAt,
                     pack_checksum(b.data() + pack::kHeaderBytes, count * pack::kSectionEntryBytes));
    fix_header_checksum(b);
    Loaded l;
    EXPECT_EQ(open_bytes(b, l), Error::PackCorrupt) << bad;
  }
}

namespace {
// Recomputes the checksum of the section of this kind, then the table's and the header's:
// a deliberate change that only the structural checks can catch.
void fix_section_checksum(std::vector<uint8_t>& b, uint32_t kind) {
  const uint32_t count = bytes::load_u32(b.data() + pack::header::kSectionCountAt);
  for (uint32_t i = 0; i < count; ++i) {
    uint8_t* e = b.data() + pack::kHeaderBytes + i * pack::kSectionEntryBytes;
    if (bytes::load_u32(e) != kind) continue;
    const uint64_t off = bytes::load_u64(e + 8), n = bytes::load_u64(e + 16);
    bytes::store_u64(e + 24, pack_checksum(b.data() + off, n));
  }
  bytes::store_u64(b.data() + pack::header::kTableChecksumAt,
                   pack_checksum(b.data() + pack::kHeaderBytes, size_t(count) * pack::kSectionEntryBytes));
  fix_header_checksum(b);
}

const std::vector<uint32_t> kAllFormats = {pack::kFormatRgba8Srgb, pack::kFormatAstc4x4Srgb,
                                           pack::kFormatAstc6x6Srgb, pack::kFormatAstc8x8Srgb};

std::vector<uint8_t> astc_pack(uint32_t size) {
  content::TextureCookOptions o;
  o.formats = kAllFormats;
  content::CookedTexture t;
  EXPECT_EQ(
      content::cook_texture("tiles", content::make_texture(content::TextureKind::WoodTiles, size, 1), t, o),
      Error::Ok);
  content::PackBuilder b;
  EXPECT_EQ(b.add_texture(std::move(t)), Error::Ok);
  return b.build();
}

double psnr(const std::vector<uint8_t>& a, const std::vector<uint8_t>& b) {
  double se = 0;
  for (size_t i = 0; i < a.size(); ++i) se += (double(a[i]) - b[i]) * (double(a[i]) - b[i]);
  return se == 0 ? 99.0 : 10.0 * std::log10(255.0 * 255.0 / (se / double(a.size())));
}
}  // namespace

// LPER's luminance quarters are checked like every other value: out of order or above 4
// (a quarter holds at least a quarter of the texels) is corruption, not a display weight.
TEST(Pack, LuminanceQuartersOutOfOrderOrAboveFourAreCorruption) {
  std::vector<uint8_t> bytes = test::make_pack({{8, 8}});
  const uint64_t lper = section_offset(bytes, pack::kSectionLevelPerception);
  ASSERT_NE(lper, 0u);
  {
    Loaded l;
    ASSERT_EQ(open_bytes(bytes, l), Error::Ok);
  }
  const uint16_t descending[4] = {9000, 8000, 9000, 9000};
  const uint16_t above_four[4] = {4000, 6000, 9000, 40000};
  for (const uint16_t* bad : {descending, above_four}) {
    std::vector<uint8_t> b = bytes;
    for (uint32_t q = 0; q < 4; ++q) bytes::store_u16(b.data() + lper + 8 + 2 * q, bad[q]);
    fix_section_checksum(b, pack::kSectionLevelPerception);
    Loaded l;
    EXPECT_EQ(open_bytes(b, l), Error::PackCorrupt) << bad[0] << " " << bad[3];
  }
}

TEST(Pack, EveryFormatRoundTripsAndItsBlocksDecodeCloseToTheTexels) {
  const std::vector<uint8_t> bytes = astc_pack(50);  // 50 x 50: partial blocks at every size
  Loaded l;
  MemorySource src(bytes.data(), bytes.size());
  ASSERT_EQ(l.reader.open(src, l.arena, l.desc), Error::Ok);
  const pack::TextureRecord& t = l.reader.texture(0);
  ASSERT_EQ(t.format_count, 4u);
  for (uint32_t f = 0; f < 4; ++f) EXPECT_EQ(t.formats[f], kAllFormats[f]);
  EXPECT_EQ(l.reader.find_format(0, pack::kFormatAstc6x6Srgb), 2);
  std::vector<uint8_t> rgba(size_t(50) * 50 * 4), blocks(size_t(50) * 50 * 4), decoded;
  ASSERT_EQ(l.reader.read_level(0, 0, 0, rgba.data(), rgba.size(), l.arena), Error::Ok);
  double last_psnr = 1e9;
  uint64_t last_bytes = ~0ull;
  float last_error = -1.0f;
  for (uint32_t f = 1; f < 4; ++f) {
    const pack::FormatInfo& fi = *pack::format_info(t.formats[f]);
    const pack::LevelRecord& lv = l.reader.level(0, f, 0);
    EXPECT_EQ(lv.raw_bytes, ((50 + fi.block_width - 1) / fi.block_width) *
                                ((50 + fi.block_height - 1) / fi.block_height) * 16u)
        << fi.name;
    ASSERT_EQ(l.reader.read_level(0, f, 0, blocks.data(), blocks.size(), l.arena), Error::Ok);
    ASSERT_EQ(content::astc_decode(blocks.data(), lv.raw_bytes, 50, 50, t.formats[f], &decoded), Error::Ok);
    const double p = psnr(rgba, decoded);
    EXPECT_GT(p, 24.0) << fi.name << ": the blocks decode to the texture, not to garbage";
    EXPECT_LT(p, last_psnr) << fi.name << ": bigger blocks lose more";
    last_psnr = p;
    // Bytes fall with the block size; the format's own error rises, and RGBA8 has none.
    const uint64_t bytes_f = l.reader.subpyramid_bytes(0, f, 0);
    EXPECT_LT(bytes_f, last_bytes);
    last_bytes = bytes_f;
    const float own = l.reader.spatial(0, f, 0, 0);
    EXPECT_GT(own, last_error) << fi.name;
    last_error = own;
    // Dropping a level costs at least what the format alone costs at that level.
    EXPECT_GE(l.reader.spatial(0, f, 0, 1), 0.5f * own) << fi.name;
  }
  EXPECT_EQ(l.reader.spatial(0, 0, 0, 0), 0.0f);
  EXPECT_LT(l.reader.subpyramid_bytes(0, 1, 0), l.reader.subpyramid_bytes(0, 0, 0) / 3);
}

TEST(Pack, UnknownFormatCodeIsItsOwnError) {
  std::vector<uint8_t> bytes = astc_pack(16);
  const uint64_t fmt = section_offset(bytes, pack::kSectionTextureFormats);
  ASSERT_NE(fmt, 0u);
  bytes::store_u32(bytes.data() + fmt + pack::kFormatRecordBytes * 3 + 4, 9);  // astc8x8 -> "9"
  fix_section_checksum(bytes, pack::kSectionTextureFormats);
  Loaded l;
  EXPECT_EQ(open_bytes(bytes, l), Error::PackUnknownFormat);
}

TEST(Pack, LevelWhoseBytesDoNotMatchItsBlockCountIsRefused) {
  const std::vector<uint8_t> good = astc_pack(16);
  const uint64_t lvl = section_offset(good, pack::kSectionLevels);
  ASSERT_NE(lvl, 0u);
  Loaded l;
  ASSERT_EQ(open_bytes(good, l), Error::Ok);
  // The astc6x6 chain's level 0 (16 x 16: 3 x 3 blocks = 144 B): say one block more, or fewer.
  const uint64_t rec = lvl + uint64_t(2 * pack::mip_level_count(16, 16)) * pack::kLevelRecordBytes;
  ASSERT_EQ(bytes::load_u32(good.data() + rec + 20), 144u);
  for (uint32_t raw : {160u, 128u, 576u}) {  // 576: RGBA8's size in an ASTC chain
    std::vector<uint8_t> b = good;
    bytes::store_u32(b.data() + rec + 20, raw);
    fix_section_checksum(b, pack::kSectionLevels);
    EXPECT_EQ(open_bytes(b, l), Error::PackLevelSizeMismatch) << raw;
  }
}

TEST(Pack, TruncatedCompressedLevelIsANamedErrorNeverTexels) {
  const std::vector<uint8_t> good = astc_pack(64);
  const uint64_t lvl = section_offset(good, pack::kSectionLevels);
  const uint64_t rec =
      lvl + uint64_t(1 * pack::mip_level_count(64, 64)) * pack::kLevelRecordBytes;  // astc4x4 l0
  const uint32_t stored = bytes::load_u32(good.data() + rec + 16);
  ASSERT_GT(stored, 40u);
  // The level's frame cut short, its record and checksum made to agree with the cut: the
  // frame still announces 16 x 16 blocks, but the data ends early.
  std::vector<uint8_t> b = good;
  const uint64_t mipd = section_offset(b, pack::kSectionMipData);
  const uint64_t data_at = mipd + bytes::load_u64(b.data() + rec + 8);
  bytes::store_u32(b.data() + rec + 16, stored - 32);
  bytes::store_u64(b.data() + rec + 40, pack_checksum(b.data() + data_at, stored - 32));
  fix_section_checksum(b, pack::kSectionLevels);
  Loaded l;
  MemorySource src(b.data(), b.size());
  const Error opened = l.reader.open(src, l.arena, l.desc);
  if (opened == Error::Ok) {
    std::vector<uint8_t> dst(64 * 64 * 4);
    const Error e = l.reader.read_level(0, 1, 0, dst.data(), dst.size(), l.arena);
    EXPECT_TRUE(e == Error::DecompressFailed || e == Error::PackLevelSizeMismatch) << error_name(e);
  } else {
    EXPECT_TRUE(opened == Error::PackCorrupt || opened == Error::PackLevelSizeMismatch) << error_name(opened);
  }
  // And the file cut inside the compressed data: refused at open.
  std::vector<uint8_t> cut(good.begin(), good.begin() + long(data_at + 8));
  EXPECT_EQ(open_bytes(cut, l), Error::PackTruncated);
}

TEST(Pack, TheTablesPoolingTravelsWithThePackAndALieIsCorruption) {
  // The pack records the p its tables pooled texels with, so that the runtime pools the frame
  // with the same p: the cook's default, another one asked for, and 1 for a pack without it.
  auto cooked = [](const char* name, float pooling) {
    content::TextureCookOptions o;
    o.params.table.pooling = pooling;
    content::CookedTexture t;
    EXPECT_EQ(content::cook_texture(name, test::random_image(16, 16, 7), t, o), Error::Ok);
    return t;
  };
  for (float p : {ElevationParams{}.table.pooling, 1.0f, 2.0f}) {
    content::PackBuilder b;
    ASSERT_EQ(b.add_texture(cooked("a", p)), Error::Ok);
    ASSERT_EQ(b.add_texture(cooked("b", p)), Error::Ok);
    const std::vector<uint8_t> bytes = b.build();
    Loaded l;
    MemorySource src(bytes.data(), bytes.size());
    ASSERT_EQ(l.reader.open(src, l.arena, l.desc), Error::Ok);
    EXPECT_EQ(l.reader.spatial_pooling(), p);
  }
  EXPECT_EQ(ElevationParams{}.table.pooling, 3.0f) << "docs/perception.md and docs/pack-format.md say 3";
  {
    content::PackBuilder b;
    ASSERT_EQ(b.add_texture(cooked("a", 3.0f)), Error::Ok);
    EXPECT_EQ(b.add_texture(cooked("b", 1.0f)), Error::InvalidArgument) << "two poolings in one pack";
    EXPECT_EQ(b.add_texture(cooked("c", 0.5f)), Error::InvalidArgument);
    EXPECT_EQ(b.texture_count(), 1u);
  }
  content::PackBuilder b;
  ASSERT_EQ(b.add_texture(cooked("a", 3.0f)), Error::Ok);
  const std::vector<uint8_t> bytes = b.build();
  const uint64_t at = section_offset(bytes, pack::kSectionSpatialPooling);
  ASSERT_NE(at, 0u);
  for (float bad : {0.5f, 17.0f, std::nanf("")}) {
    std::vector<uint8_t> x = bytes;
    bytes::store_f32(x.data() + at, bad);
    fix_section_checksum(x, pack::kSectionSpatialPooling);
    Loaded l;
    EXPECT_EQ(open_bytes(x, l), Error::PackCorrupt) << bad;
  }
  std::vector<uint8_t> x = bytes;
  x[at + 9] = 1;  // the reserved bytes
  fix_section_checksum(x, pack::kSectionSpatialPooling);
  Loaded l;
  EXPECT_EQ(open_bytes(x, l), Error::PackCorrupt);
  // The section renamed to a kind the reader does not know: skipped, and the tables read as
  // means (p = 1), as a pack cooked before the section existed.
  x = bytes;
  const uint32_t count = bytes::load_u32(x.data() + pack::header::kSectionCountAt);
  for (uint32_t i = 0; i < count; ++i) {
    uint8_t* e = x.data() + pack::kHeaderBytes + i * pack::kSectionEntryBytes;
    if (bytes::load_u32(e) == pack::kSectionSpatialPooling)
      bytes::store_u32(e, pack::fourcc('X', 'P', 'O', 'L'));
  }
  fix_section_checksum(x, pack::kSectionSpatialPooling);
  Loaded old;
  MemorySource src(x.data(), x.size());
  ASSERT_EQ(old.reader.open(src, old.arena, old.desc), Error::Ok);
  EXPECT_EQ(old.reader.spatial_pooling(), 1.0f);
}

TEST(Pack, FormatNamesParseToOneMaskForEveryProgram) {
  // The one parser of --texture-formats (triage-cook through content::parse_texture_formats,
  // the runtime's options through it directly).
  uint32_t mask = 0;
  std::string why;
  ASSERT_TRUE(pack::parse_format_names("astc6x6,rgba8", &mask, &why)) << why;
  EXPECT_EQ(mask, 1u << pack::kFormatRgba8Srgb | 1u << pack::kFormatAstc6x6Srgb);
  EXPECT_FALSE(pack::parse_format_names("astc5x5", &mask, &why));
  EXPECT_EQ(why, "unknown texture format 'astc5x5' (known: rgba8, astc4x4, astc6x6, astc8x8)");
  EXPECT_FALSE(pack::parse_format_names("rgba8,rgba8", &mask, &why));
  EXPECT_EQ(why, "texture format 'rgba8' is listed twice");
  EXPECT_FALSE(pack::parse_format_names("", &mask, &why));
  std::vector<uint32_t> codes;
  ASSERT_TRUE(content::parse_texture_formats("astc8x8,rgba8,astc4x4", &codes, &why));
  EXPECT_EQ(codes, (std::vector<uint32_t>{pack::kFormatRgba8Srgb, pack::kFormatAstc4x4Srgb,
                                          pack::kFormatAstc8x8Srgb}))
      << "ascending";
}
