#include "triage/content/astc.h"

#include <astcenc.h>

#include <algorithm>

namespace triage::content {

namespace {

float effort_quality(AstcEffort e) {
  switch (e) {
    case AstcEffort::Fastest: return ASTCENC_PRE_FASTEST;
    case AstcEffort::Fast: return ASTCENC_PRE_FAST;
    case AstcEffort::Medium: return ASTCENC_PRE_MEDIUM;
    case AstcEffort::Thorough: return ASTCENC_PRE_THOROUGH;
  }
  return ASTCENC_PRE_FAST;
}

// Contexts are costly to make (the encoder precomputes its tables): one per thread, block
// size and effort, kept for the thread's life. Slot kMaxFormats x 4 efforts; decoding uses
// the encoder's contexts of the Fastest effort.
struct ContextCache {
  astcenc_context* ctx[pack::kMaxFormats][4] = {};
  ~ContextCache() {
    for (auto& row : ctx)
      for (astcenc_context*& c : row)
        if (c) astcenc_context_free(c);
  }
  astcenc_context* get(const pack::FormatInfo& f, AstcEffort effort) {
    astcenc_context*& c = ctx[f.code - 1][uint32_t(effort)];
    if (c) return c;
    astcenc_config cfg{};
    if (astcenc_config_init(ASTCENC_PRF_LDR_SRGB, f.block_width, f.block_height, 1, effort_quality(effort), 0,
                            &cfg) != ASTCENC_SUCCESS)
      return nullptr;
    if (astcenc_context_alloc(&cfg, 1, &c) != ASTCENC_SUCCESS) c = nullptr;
    return c;
  }
};
thread_local ContextCache g_contexts;

const pack::FormatInfo* astc_format(uint32_t code) {
  const pack::FormatInfo* f = pack::format_info(code);
  return f && pack::format_compressed(code) ? f : nullptr;
}

constexpr astcenc_swizzle kRgba{ASTCENC_SWZ_R, ASTCENC_SWZ_G, ASTCENC_SWZ_B, ASTCENC_SWZ_A};

}  // namespace

const char* astc_effort_name(AstcEffort e) {
  switch (e) {
    case AstcEffort::Fastest: return "fastest";
    case AstcEffort::Fast: return "fast";
    case AstcEffort::Medium: return "medium";
    case AstcEffort::Thorough: return "thorough";
  }
  return "?";
}

bool parse_astc_effort(const std::string& s, AstcEffort* out) {
  for (AstcEffort e : {AstcEffort::Fastest, AstcEffort::Fast, AstcEffort::Medium, AstcEffort::Thorough})
    if (s == astc_effort_name(e)) {
      *out = e;
      return true;
    }
  return false;
}

Error astc_encode(const uint8_t* srgb, uint32_t width, uint32_t height, uint32_t format, AstcEffort effort,
                  std::vector<uint8_t>* blocks) {
  const pack::FormatInfo* f = astc_format(format);
  if (!f || !srgb || !blocks || width == 0 || height == 0) return Error::InvalidArgument;
  astcenc_context* ctx = g_contexts.get(*f, effort);
  if (!ctx) return Error::TextureEncodeFailed;
  blocks->assign(size_t(pack::format_level_bytes(*f, width, height)), 0);
  void* slice = const_cast<uint8_t*>(srgb);  // the encoder reads it only
  astcenc_image image{width, height, 1, ASTCENC_TYPE_U8, &slice};
  const astcenc_error e = astcenc_compress_image(ctx, &image, &kRgba, blocks->data(), blocks->size(), 0);
  astcenc_compress_reset(ctx);
  return e == ASTCENC_SUCCESS ? Error::Ok : Error::TextureEncodeFailed;
}

Error astc_decode(const uint8_t* blocks, size_t bytes, uint32_t width, uint32_t height, uint32_t format,
                  std::vector<uint8_t>* srgb) {
  const pack::FormatInfo* f = astc_format(format);
  if (!f || !blocks || !srgb || width == 0 || height == 0) return Error::InvalidArgument;
  if (bytes != pack::format_level_bytes(*f, width, height)) return Error::InvalidArgument;
  astcenc_context* ctx = g_contexts.get(*f, AstcEffort::Fastest);
  if (!ctx) return Error::TextureEncodeFailed;
  srgb->assign(size_t(width) * height * 4, 0);
  void* slice = srgb->data();
  astcenc_image image{width, height, 1, ASTCENC_TYPE_U8, &slice};
  const astcenc_error e = astcenc_decompress_image(ctx, blocks, bytes, &image, &kRgba, 0);
  astcenc_decompress_reset(ctx);
  return e == ASTCENC_SUCCESS ? Error::Ok : Error::TextureEncodeFailed;
}

bool parse_texture_formats(const std::string& list, std::vector<uint32_t>* codes, std::string* why) {
  codes->clear();
  uint32_t mask = 0;
  if (!pack::parse_format_names(list, &mask, why)) return false;
  for (uint32_t c = 0; c < 32; ++c)
    if (mask >> c & 1u) codes->push_back(c);  // ascending
  return true;
}

std::string texture_formats_text(const std::vector<uint32_t>& codes) {
  std::string s;
  for (uint32_t c : codes) {
    if (!s.empty()) s += ",";
    const pack::FormatInfo* f = pack::format_info(c);
    s += f ? f->name : "?";
  }
  return s;
}

std::vector<uint32_t> default_texture_formats() {
  return {pack::kFormatRgba8Srgb, pack::kFormatAstc4x4Srgb, pack::kFormatAstc6x6Srgb,
          pack::kFormatAstc8x8Srgb};
}

}  // namespace triage::content
