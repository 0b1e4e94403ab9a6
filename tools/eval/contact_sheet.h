// The headless demo's first view: every texture of a pack, streamed from the pack into GL
// storage under the texture-pool budget, drawn as a contact sheet at several sizes so
// that the sampler picks different mip levels.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "triage/engine_core.h"
#include "triage/error.h"
#include "triage/pack_reader.h"

namespace triage::eval {

struct ContactSheetResult {
  uint32_t textures_drawn = 0;
  uint64_t resident_bytes = 0;  // GL texture storage allocated
  uint64_t streamed_bytes = 0;  // compressed bytes read from the pack
  double stream_ms = 0;         // read + decompress + upload, all textures
  double render_ms = 0;
  std::vector<uint8_t> rgba;  // width x height, top-down
};

// Needs a current GLES 3 context. TexturePoolFull when the pack does not fit the pool.
Error render_contact_sheet(EngineCore& engine, PackReader& pack, int width, int height,
                           ContactSheetResult& out, std::string* detail);

}  // namespace triage::eval
