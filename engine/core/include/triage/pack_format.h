// The Triage pack, version 2: everything the content tool precomputes, in one checked
// file. docs/pack-format.md is the normative description; this header is its code form.
//
//   [Header 64 B][Section table: section_count x 48 B][sections, each 64-B aligned]
//
// All integers little-endian, floats IEEE-754 binary32 little-endian. Every section has an
// XXH3-64 checksum; the header and the table have their own. Padding between regions is
// zero and checked. Mip levels are stored one zstd frame each so a single level can be
// streamed from storage into the texture pool (read, decompress, upload). Version 2 stores
// each texture in one or more formats (RGBA8, ASTC block sizes), each a whole chain of
// levels with its own spatial table: the approximations are (format, first level) pairs.
#pragma once

#include <cstdint>
#include <string>

namespace triage::pack {

inline constexpr char kMagic[8] = {'T', 'R', 'I', 'A', 'G', 'E', 'P', 'K'};
inline constexpr uint32_t kVersion = 2;
inline constexpr uint32_t kHeaderBytes = 64;
inline constexpr uint32_t kSectionEntryBytes = 48;
inline constexpr uint32_t kSectionAlign = 64;
inline constexpr uint32_t kLevelDataAlign = 16;
inline constexpr uint32_t kMaxSections = 64;

// Size limits a pack must respect; the cook refuses images beyond them (ImageTooLarge).
inline constexpr uint32_t kMaxTextureDim = 16384;
inline constexpr uint32_t kMaxLevels = 15;  // 16384 -> 1 is 15 levels
inline constexpr uint32_t kNameBytes = 40;  // NUL-padded UTF-8, at least one NUL

constexpr uint32_t fourcc(char a, char b, char c, char d) {
  return uint32_t(uint8_t(a)) | uint32_t(uint8_t(b)) << 8 | uint32_t(uint8_t(c)) << 16 |
         uint32_t(uint8_t(d)) << 24;
}

enum SectionKind : uint32_t {
  kSectionTextures = fourcc('T', 'E', 'X', 'T'),         // TextureRecord[]
  kSectionLevels = fourcc('L', 'E', 'V', 'L'),           // LevelRecord[]
  kSectionMipData = fourcc('M', 'I', 'P', 'D'),          // zstd frames, one per level
  kSectionLevelPerception = fourcc('L', 'P', 'E', 'R'),  // LevelPerception[], one per level
  kSectionSpatial = fourcc('S', 'P', 'A', 'T'),          // f32 S_f(m, j) tables, one triangle per format
  kSectionTextureFormats = fourcc('T', 'F', 'M', 'T'),   // FormatRecord[], one per (texture, format)
  // Optional: how SPAT's values pool texels (one SpatialPooling record; absent: the mean).
  kSectionSpatialPooling = fourcc('S', 'P', 'O', 'L'),
  // Optional, all or none: the radiosity mesh (paper §5.4).
  kSectionRadiosityHeader = fourcc('R', 'A', 'D', 'H'),    // one RadiosityHeader
  kSectionRadiosityPolygons = fourcc('R', 'P', 'O', 'L'),  // RadiosityPolygon records
  kSectionRadiosityElements = fourcc('R', 'E', 'L', 'E'),  // element records, quadtrees
  kSectionRadiosityOrder = fourcc('R', 'O', 'R', 'D'),     // collapse orders (node, key)
  kSectionRadiosityObjects = fourcc('R', 'O', 'B', 'J'),   // object names
  kSectionRadiosityVertices = fourcc('R', 'V', 'T', 'X'),  // default mesh: element + corner radiosity
  kSectionRadiosityShading = fourcc('R', 'S', 'H', 'D'),   // per polygon: rd, rs, Phong n, corner normals
  // Optional, both or none: named camera paths.
  kSectionPaths = fourcc('P', 'A', 'T', 'H'),     // PathRecord[]
  kSectionPathKeys = fourcc('P', 'K', 'E', 'Y'),  // keys of all paths, path by path
};

// Texture formats (codes as stored). A texture's formats are stored in ascending code order,
// which is also best quality first.
enum TextureFormat : uint32_t {
  kFormatRgba8Srgb = 1,    // 4 bytes per texel, colour sRGB-encoded, alpha linear
  kFormatAstc4x4Srgb = 2,  // ASTC LDR sRGB, 16-byte blocks of 4x4 texels: 8 bits per texel
  kFormatAstc6x6Srgb = 3,  // 6x6 texels per block: 3.56 bits per texel
  kFormatAstc8x8Srgb = 4,  // 8x8 texels per block: 2 bits per texel
};
inline constexpr uint32_t kMaxFormats = 4;  // formats per texture (one of each code at most)

struct FormatInfo {
  uint32_t code;
  const char* name;                                 // as the tools spell it: rgba8, astc4x4, astc6x6, astc8x8
  uint32_t block_width, block_height, block_bytes;  // RGBA8: a "block" is one texel
};
inline constexpr FormatInfo kFormats[kMaxFormats] = {
    {kFormatRgba8Srgb, "rgba8", 1, 1, 4},
    {kFormatAstc4x4Srgb, "astc4x4", 4, 4, 16},
    {kFormatAstc6x6Srgb, "astc6x6", 6, 6, 16},
    {kFormatAstc8x8Srgb, "astc8x8", 8, 8, 16},
};
// "rgba8,astc4x4,..." (names as FormatInfo::name, each once) -> a mask of codes (bit c = code
// c). False with the reason in `why` for an empty list, an unknown name or a repeated one.
bool parse_format_names(const std::string& list, uint32_t* mask, std::string* why);

// nullptr for a code this engine does not know.
constexpr const FormatInfo* format_info(uint32_t code) {
  return code >= 1 && code <= kMaxFormats ? &kFormats[code - 1] : nullptr;
}
constexpr bool format_compressed(uint32_t code) { return code != kFormatRgba8Srgb; }
// Bytes of one w x h level in this format: whole blocks, partial ones padded.
constexpr uint64_t format_level_bytes(const FormatInfo& f, uint32_t w, uint32_t h) {
  return uint64_t((w + f.block_width - 1) / f.block_width) * ((h + f.block_height - 1) / f.block_height) *
         f.block_bytes;
}

inline constexpr uint32_t kTextureRecordBytes = 64;
inline constexpr uint32_t kLevelRecordBytes = 48;
inline constexpr uint32_t kLevelPerceptionBytes = 16;
inline constexpr uint32_t kFormatRecordBytes = 8;     // u32 texture index, u32 format code
inline constexpr uint32_t kSpatialPoolingBytes = 16;  // f32 exponent p in [1, 16], 12 B zero
inline constexpr uint32_t kRadiosityHeaderBytes = 32;
inline constexpr uint32_t kRadiosityPolygonBytes = 128;
inline constexpr uint32_t kRadiosityElementBytes = 64;
inline constexpr uint32_t kRadiosityOrderBytes = 8;
inline constexpr uint32_t kRadiosityObjectBytes = kNameBytes;
inline constexpr uint32_t kRadiosityVertexBytes = 64;   // u32 element, f32 corner[4][3], pad
inline constexpr uint32_t kRadiosityShadingBytes = 64;  // f32 rd, rs, phong, 4 B zero, f32 normal[4][3]
inline constexpr uint32_t kNoIndex = 0xFFFFFFFFu;
inline constexpr uint32_t kPathRecordBytes = 64;  // name[40], u32 first_key, u32 key_count, 16 B zero
inline constexpr uint32_t kPathKeyBytes = 32;     // f32 t, f32 position[3], f32 look_at[3], 4 B zero
inline constexpr uint32_t kMaxElementDepth = 24;  // parametric corners stay exact dyadics

struct RadiosityHeader {
  uint32_t polygon_count = 0;
  uint32_t element_count = 0;
  uint32_t leaf_count = 0;
  uint32_t default_elements = 0;  // displayed elements at the cooked setting
  uint32_t criterion = 0;         // 0 photometric, 1 perceptual, 2 threshold (photometric keys)
  float threshold = 0.0f;
  float exposure = 1.0f;        // radiosity -> display value
  uint32_t internal_count = 0;  // nodes in each collapse order
};
// Elevation is clamped by the content tool; anything beyond this is corruption.
inline constexpr float kMaxElevation = 1000.0f;

// LPER's luminance quartiles: the mean Y of each quarter of a level's texels over the level's
// mean, as u16 in steps of 1/8192 (a quarter's mean is at most 4 times the whole mean).
// All four 0: not recorded (a black level, or a pack cooked before they were).
inline constexpr float kQuartileScale = 8192.0f;
inline uint16_t encode_quartile(float r) {
  const float v = r * kQuartileScale + 0.5f;
  return uint16_t(v <= 0.0f ? 0.0f : v >= 65535.0f ? 65535.0f : v);
}
inline float decode_quartile(uint16_t v) { return float(v) / kQuartileScale; }

// Header field offsets (bytes).
namespace header {
inline constexpr uint32_t kMagicAt = 0;
inline constexpr uint32_t kVersionAt = 8;
inline constexpr uint32_t kHeaderBytesAt = 12;
inline constexpr uint32_t kSectionCountAt = 16;
inline constexpr uint32_t kFlagsAt = 20;
inline constexpr uint32_t kFileBytesAt = 24;
inline constexpr uint32_t kTableOffsetAt = 32;
inline constexpr uint32_t kTableChecksumAt = 40;
inline constexpr uint32_t kReservedAt = 48;
inline constexpr uint32_t kHeaderChecksumAt = 56;  // XXH3-64 of bytes [0, 56)
}  // namespace header

struct SectionEntry {
  uint32_t kind = 0;
  uint32_t flags = 0;
  uint64_t offset = 0;
  uint64_t bytes = 0;
  uint64_t checksum = 0;
  uint32_t item_count = 0;
  uint32_t item_bytes = 0;
  uint64_t reserved = 0;
};

// Parsed forms of the records (the on-disk layout is in docs/pack-format.md).
struct TextureRecord {
  char name[kNameBytes] = {};
  uint32_t width = 0;
  uint32_t height = 0;
  uint32_t level_count = 0;            // levels of each format's chain
  uint32_t format_count = 0;           // formats stored (1..kMaxFormats), level_count records each
  uint32_t first_level = 0;            // index into the level records: format 0's level 0
  uint32_t flags = 0;                  // bit 0: has non-opaque alpha
  uint32_t formats[kMaxFormats] = {};  // from the TFMT section: codes, ascending
};

struct LevelRecord {
  uint32_t width = 0;
  uint32_t height = 0;
  uint64_t data_offset = 0;   // from the start of the MIPD section
  uint32_t stored_bytes = 0;  // zstd frame size
  uint32_t raw_bytes = 0;     // format_level_bytes(format, width, height)
  float mean_linear[4] = {};  // mean linear-light RGBA of the level (as decoded)
  uint64_t checksum = 0;      // XXH3-64 of the stored bytes
  // From the LPER section (METHOD.md §2, §5): mean elevation of the level's elevation map,
  // mean relative luminance Y of its stored texels, and the quarters' means over it (darkest
  // first; all 0 when not recorded).
  float elevation_mean = 1.0f;
  float luminance_mean = 0.0f;
  float luminance_quartiles[4] = {};
};

// Mip chain convention (GL): next = max(1, floor(size / 2)) per axis, until 1x1.
constexpr uint32_t mip_level_count(uint32_t w, uint32_t h) {
  uint32_t n = 1;
  while (w > 1 || h > 1) {
    w = w > 1 ? w / 2 : 1;
    h = h > 1 ? h / 2 : 1;
    ++n;
  }
  return n;
}
constexpr uint32_t mip_dim(uint32_t size, uint32_t level) {
  const uint32_t s = level >= 32 ? 0 : size >> level;
  return s ? s : 1;
}

}  // namespace triage::pack
