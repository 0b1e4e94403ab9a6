#include "triage/gpu/gl_formats.h"

#include <GLES3/gl32.h>

#include "triage/pack_format.h"
#include "triage/platform/gl.h"

namespace triage::gpu {

GLenum texture_internal_format(uint32_t code) {
  switch (code) {
    case pack::kFormatRgba8Srgb: return GL_SRGB8_ALPHA8;
    case pack::kFormatAstc4x4Srgb: return GL_COMPRESSED_SRGB8_ALPHA8_ASTC_4x4;
    case pack::kFormatAstc6x6Srgb: return GL_COMPRESSED_SRGB8_ALPHA8_ASTC_6x6;
    case pack::kFormatAstc8x8Srgb: return GL_COMPRESSED_SRGB8_ALPHA8_ASTC_8x8;
    default: return 0;
  }
}

uint32_t texture_format_mask() {
  uint32_t mask = 1u << pack::kFormatRgba8Srgb;
  if (platform::gl_has_astc_ldr())
    mask |= 1u << pack::kFormatAstc4x4Srgb | 1u << pack::kFormatAstc6x6Srgb | 1u << pack::kFormatAstc8x8Srgb;
  return mask;
}

}  // namespace triage::gpu
