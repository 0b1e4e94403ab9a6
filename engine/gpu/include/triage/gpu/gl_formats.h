// The pack's texture formats on GL (the platform layer knows GL, not the pack): each format
// code's sized internal format, and which codes the current context can sample.
#pragma once

#include <GLES3/gl3.h>

#include <cstdint>

namespace triage::gpu {

// The sized internal format of a pack texture format (pack::TextureFormat code): sRGB8_ALPHA8
// or the KHR ASTC sRGB block formats; 0 for an unknown code.
GLenum texture_internal_format(uint32_t code);
// The pack formats the current context can sample, as a mask (bit c = code c): RGBA8 always,
// the ASTC block sizes where platform::gl_has_astc_ldr.
uint32_t texture_format_mask();

}  // namespace triage::gpu
