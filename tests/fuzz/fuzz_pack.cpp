// libFuzzer target: the pack loader. Any bytes are opened as a pack; a pack that opens has
// every level of every texture in every format read, checked and decompressed, and its radiosity mesh and
// paths walked. It must return an error or succeed — never crash, hang or read out of bounds.
#include <cstdint>
#include <vector>

#include "triage/arena.h"
#include "triage/byte_source.h"
#include "triage/engine_desc.h"
#include "triage/pack_reader.h"

using namespace triage;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static std::vector<uint8_t> memory(std::vector<uint8_t>::size_type(64) << 20);
  static std::vector<uint8_t> level(std::vector<uint8_t>::size_type(16) << 20);
  LinearArena arena;
  arena.reset_memory(memory.data(), memory.size());
  EngineDesc desc;
  desc.persistent_arena_bytes = 32u << 20;
  const Result<EngineDesc> resolved = resolve_desc(desc);
  MemorySource source(data, size);
  PackReader pack;
  if (pack.open(source, arena, resolved.value) != Error::Ok) return 0;
  for (uint32_t t = 0; t < pack.texture_count(); ++t)
    for (uint32_t f = 0; f < pack.texture(t).format_count; ++f)
      for (uint32_t l = 0; l < pack.texture(t).level_count; ++l) {
        const pack::LevelRecord& r = pack.level(t, f, l);
        if (r.raw_bytes <= level.size()) (void)pack.read_level(t, f, l, level.data(), level.size(), arena);
        (void)pack.spatial(t, f, 0, l);
        (void)pack.spatial(t, f, l, 0);
        (void)pack.subpyramid_bytes(t, f, l);
      }
  float sum = 0;
  if (pack.has_radiosity()) {
    const pack::RadiosityHeader& h = pack.radiosity_header();
    for (uint32_t i = 0; i < h.element_count; ++i) sum += pack.radiosity_elements()[i].radiosity.x;
    for (uint32_t c = 0; c < 2; ++c)
      for (uint32_t i = 0; i < h.internal_count; ++i) sum += float(pack.collapse_order(c)[i]);
  }
  for (uint32_t p = 0; p < pack.path_count(); ++p)
    for (uint32_t k = 0; k < pack.path_key_count(p); ++k) sum += pack.path_keys(p)[k].t;
  return sum == 12345.0f ? 1 : 0;  // keeps the reads
}
