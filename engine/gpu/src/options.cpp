// The shared command-line options (triage/options.h): one spelling, range and default each.
#include "triage/options.h"

#include <cmath>

#include "triage/engine_desc.h"
#include "triage/pack_format.h"
#include "triage/text_parse.h"

namespace triage {

namespace {

using text::parse_number;

// An integer in [lo, hi].
bool parse_integer(const char* s, uint64_t lo, uint64_t hi, uint64_t* out) {
  return text::parse_u64(s, out) && *out >= lo && *out <= hi;
}

std::string mib_range(uint64_t max_bytes) { return "0.001.." + std::to_string(max_bytes >> 20); }

}  // namespace

const char* runtime_option_flag(uint32_t bit) {
  switch (bit) {
    case kOptPack: return "--pack";
    case kOptPath: return "--path";
    case kOptWidth: return "--width";
    case kOptHeight: return "--height";
    case kOptTexturePool: return "--texture-pool-mib";
    case kOptUpload: return "--upload-mib-per-frame";
    case kOptEnvmapSlots: return "--envmap-slots";
    case kOptIoWorkers: return "--io-workers";
    case kOptPolicy: return "--policy";
    case kOptMode: return "--mode";
    case kOptFormats: return "--texture-formats";
    case kOptDeterministic: return "--deterministic";
    case kOptNoEnvmaps: return "--no-envmaps";
    case kOptTargetMs: return "--target-ms";
    default: return "";
  }
}

OptionParse parse_runtime_option(int argc, char* const* argv, int* i, RuntimeOptions* o, std::string* error,
                                 std::string* deprecation) {
  using L = EngineLimits;
  std::string a = argv[*i];
  if (a == "--pool-mib") {  // the game loop's spelling until this release
    if (deprecation) *deprecation = "--pool-mib is deprecated: use --texture-pool-mib (the same MiB)";
    a = "--texture-pool-mib";
  }
  uint32_t bit = 0;
  for (uint32_t b = 1; b <= kOptTargetMs; b <<= 1)
    if (a == runtime_option_flag(b)) bit = b;
  if (!bit) return OptionParse::NotShared;
  const bool flag_only = bit == kOptDeterministic || bit == kOptNoEnvmaps;
  const char* v = nullptr;
  if (!flag_only) {
    if (*i + 1 >= argc) {
      *error = a + " needs a value";
      return OptionParse::Error;
    }
    v = argv[++*i];
  }
  o->given |= bit;
  RendererDesc& d = o->desc;
  double x = 0;
  uint64_t n = 0;
  auto bad = [&](const std::string& why) {
    *error = a + " must be " + why;
    return OptionParse::Error;
  };
  switch (bit) {
    case kOptPack:
      if (!*v) return bad("a pack file");
      o->pack = v;
      break;
    case kOptPath:
      if (!*v) return bad("a camera path's name");
      o->path = v;
      break;
    case kOptWidth:
    case kOptHeight:
      if (!parse_integer(v, 16, 8192, &n)) return bad("an integer in 16..8192");
      (bit == kOptWidth ? d.width : d.height) = uint32_t(n);
      break;
    case kOptTexturePool:
      // A real scene's share of its texture memory is rarely a whole MiB: fractions down to
      // 1 KiB, rounded to the byte.
      if (!parse_number(v, 1.0 / 1024.0, double(L::kMaxTexturePoolBytes >> 20), &x))
        return bad("a number of MiB in " + mib_range(L::kMaxTexturePoolBytes));
      d.engine.texture_pool_bytes = uint64_t(std::llround(x * 1048576.0));
      break;
    case kOptUpload:
      if (!parse_number(v, 1.0 / 1024.0, double(L::kMaxUploadBytesPerFrame >> 20), &x))
        return bad("a number of MiB in " + mib_range(L::kMaxUploadBytesPerFrame));
      d.engine.upload_bytes_per_frame = uint64_t(std::llround(x * 1048576.0));
      break;
    case kOptEnvmapSlots:
      if (!parse_integer(v, 1, L::kMaxEnvmapSlots, &n))
        return bad("an integer in 1.." + std::to_string(L::kMaxEnvmapSlots));
      d.engine.envmap_slots = uint32_t(n);
      break;
    case kOptIoWorkers:
      if (!parse_integer(v, 1, L::kMaxIoWorkers, &n))
        return bad("an integer in 1.." + std::to_string(L::kMaxIoWorkers));
      d.engine.io_workers = uint32_t(n);
      break;
    case kOptPolicy:
      if (!parse_policy(v, &d.policy)) return bad("gold, perceptual, visible-lru or screen-size");
      break;
    case kOptMode:
      if (!parse_mode(v, &d.mode)) return bad("frame-rate or steady");
      break;
    case kOptFormats:
      if (std::string why; !pack::parse_format_names(v, &d.format_mask, &why))
        return bad("pack formats rgba8, astc4x4, astc6x6, astc8x8, each once: " + why);
      break;
    case kOptDeterministic: d.deterministic = true; break;
    case kOptNoEnvmaps: d.envmaps = false; break;
    case kOptTargetMs:
      if (!parse_number(v, 1, 10000, &x)) return bad("a frame time in 1..10000 ms");
      d.target_ms = x;
      break;
    default: break;
  }
  return OptionParse::Taken;
}

const char* const kRuntimeOptionsHelp =
    "  shared with triage-run, triage-view and triage-game-loop (docs/api.md):\n"
    "  --pack P                 the cooked pack\n"
    "  --path NAME              the pack's camera path to walk\n"
    "  --width W, --height H    the frame, 16..8192 (default 1024 x 768)\n"
    "  --texture-pool-mib M     the texture pool, 0.001..65536 MiB (default 64)\n"
    "  --upload-mib-per-frame U texel bytes streamed per frame, 0.001..4096 MiB (default 4)\n"
    "  --envmap-slots K         environment maps shown, 1..256 (default 8)\n"
    "  --io-workers N           threads reading texture levels, 1..8 (default 1)\n"
    "  --policy P               gold|perceptual|visible-lru|screen-size (default perceptual)\n"
    "  --mode M                 frame-rate|steady (default frame-rate)\n"
    "  --texture-formats LIST   formats textures may be resident in, of rgba8, astc4x4,\n"
    "                           astc6x6, astc8x8 (default: all the pack and GL have)\n"
    "  --deterministic          fixed work per frame, not the clock: a run repeats exactly\n"
    "  --no-envmaps             glossy objects shade diffuse only\n"
    "  --target-ms T            the env maps' refresh adapts so frames take T ms, 1..10000\n";

}  // namespace triage
