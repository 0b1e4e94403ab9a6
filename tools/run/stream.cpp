#include "stream.h"

#include "triage/platform/gl.h"

namespace triage::run {

Error stream_texture(PackReader& pack, uint32_t t, uint32_t first_level, LinearArena& scratch, GLuint* out,
                     uint64_t* streamed_bytes) {
  const pack::TextureRecord& tr = pack.texture(t);
  if (first_level >= tr.level_count) return Error::InvalidArgument;
  const pack::LevelRecord& top = pack.level(t, first_level);
  const GLuint tex = platform::create_texture_storage(top.width, top.height, tr.level_count - first_level);
  for (uint32_t l = first_level; l < tr.level_count; ++l) {
    const pack::LevelRecord& lv = pack.level(t, l);
    ArenaScope scope(scratch);
    void* staging = scratch.allocate(lv.raw_bytes, 16);
    Error e = staging ? pack.read_level(t, l, staging, lv.raw_bytes, scratch) : Error::ArenaFull;
    if (e != Error::Ok) {
      glDeleteTextures(1, &tex);
      return e;
    }
    platform::upload_texture_level(tex, l - first_level, lv.width, lv.height, staging);
    if (streamed_bytes) *streamed_bytes += lv.stored_bytes;
  }
  *out = tex;
  return Error::Ok;
}

}  // namespace triage::run
