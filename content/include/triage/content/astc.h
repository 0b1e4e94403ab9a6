// ASTC encoding and decoding for the cook (ARM's encoder, Debian libastcenc-dev): each level
// of a texture compressed at a block size, and decoded again so that the perception tables
// measure what the GPU will sample (METHOD.md §2). Content-time code: it may use the heap.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "triage/error.h"
#include "triage/pack_format.h"

namespace triage::content {

// The encoder's search effort (astcenc's presets): more is slower and a little better.
enum class AstcEffort : uint8_t { Fastest, Fast, Medium, Thorough };
const char* astc_effort_name(AstcEffort e);
bool parse_astc_effort(const std::string& s, AstcEffort* out);

// Encodes a w x h image of sRGB-encoded 8-bit RGBA texels (alpha linear) into the blocks of
// `format` (an ASTC code of pack::TextureFormat, LDR sRGB profile), row-major, partial
// blocks at the right and bottom edges padded: pack::format_level_bytes bytes.
// InvalidArgument for a non-ASTC format or an empty image; TextureEncodeFailed when the
// encoder refuses.
[[nodiscard]] Error astc_encode(const uint8_t* srgb, uint32_t width, uint32_t height, uint32_t format,
                                AstcEffort effort, std::vector<uint8_t>* blocks);
// Decodes such blocks back into sRGB8 RGBA texels (as a GPU's ASTC decoder does).
[[nodiscard]] Error astc_decode(const uint8_t* blocks, size_t bytes, uint32_t width, uint32_t height,
                                uint32_t format, std::vector<uint8_t>* srgb);

// "rgba8,astc4x4,astc6x6,astc8x8" -> format codes, ascending and distinct. False with the
// reason for an empty list, an unknown name or a repeated one.
bool parse_texture_formats(const std::string& list, std::vector<uint32_t>* codes, std::string* why);
// The names of codes, comma-separated.
std::string texture_formats_text(const std::vector<uint32_t>& codes);
// What the cook stores when not told: every format, so that the allocator can trade levels
// for block sizes (docs/budgets.md).
std::vector<uint32_t> default_texture_formats();

}  // namespace triage::content
