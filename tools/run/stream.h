// Streaming a pack texture into GL storage the way a console does: for each level, read
// its zstd frame, check it, decompress, upload. Staging and compressed bytes come from
// `scratch` and are rewound after each level.
#pragma once

#include <GLES3/gl3.h>

#include <cstdint>

#include "triage/arena.h"
#include "triage/error.h"
#include "triage/pack_reader.h"

namespace triage::run {

// Levels first_level..last of texture `t` into a new texture object (*out), whose storage
// is exactly those levels. `streamed_bytes` (optional) accumulates the compressed bytes read.
Error stream_texture(PackReader& pack, uint32_t t, uint32_t first_level, LinearArena& scratch, GLuint* out,
                     uint64_t* streamed_bytes = nullptr);

}  // namespace triage::run
