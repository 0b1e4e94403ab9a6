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
    case kOptIdMapScale: return "--id-map-scale";
    case kOptIdMapEvery: return "--id-map-every";
    case kOptPredictFrames: return "--predict-frames";
    case kOptGuardBand: return "--guard-band";
    case kOptCoverageHistory: return "--coverage-history";
    case kOptNoRecency: return "--no-recency";
    case kOptEnvmapPolicy: return "--envmap-policy";
    case kOptUploadOnFrameThread: return "--upload-on-frame-thread";
    case kOptFinishFrames: return "--finish-frames";
    case kOptElements: return "--elements";
    case kOptCriterion: return "--criterion";
    case kOptMaxElements: return "--max-elements";
    case kOptNoCulling: return "--no-culling";
    case kOptView: return "--view";
    default: return "";
  }
}

const char* view_name(RendererView v) {
  switch (v) {
    case RendererView::Accuracy: return "accuracy";
    case RendererView::Ids: return "ids";
    case RendererView::EnvMaps: return "envmaps";
    case RendererView::Mip: return "mip";
    case RendererView::Shaded: break;
  }
  return "shaded";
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
  for (uint32_t b = 1; b <= kOptLast; b <<= 1)
    if (a == runtime_option_flag(b)) bit = b;
  if (!bit) return OptionParse::NotShared;
  const bool flag_only = bit == kOptDeterministic || bit == kOptNoEnvmaps || bit == kOptNoRecency ||
                         bit == kOptUploadOnFrameThread || bit == kOptFinishFrames || bit == kOptNoCulling;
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
    case kOptIdMapScale:
      if (!parse_integer(v, 1, 16, &n)) return bad("an integer in 1..16");
      d.id_map_scale = uint32_t(n);
      break;
    case kOptIdMapEvery:
      if (!parse_integer(v, 1, 60, &n)) return bad("an integer in 1..60");
      d.id_map_every = uint32_t(n);
      break;
    case kOptPredictFrames:
      if (!parse_number(v, 0, 30, &x)) return bad("a number of frames in [0, 30]");
      d.predict_frames = float(x);
      break;
    case kOptGuardBand:
      if (!parse_number(v, 1, 2, &x)) return bad("a field-of-view scale in [1, 2]");
      d.guard_band = float(x);
      break;
    case kOptCoverageHistory:
      if (!parse_integer(v, 1, kMaxCoverageHistory, &n))
        return bad("an integer in 1.." + std::to_string(kMaxCoverageHistory));
      d.coverage_history = uint32_t(n);
      break;
    case kOptNoRecency: d.hidden_recency = false; break;
    case kOptEnvmapPolicy: {
      const std::string p = v;
      if (p == "perceptual")
        d.envmap_choice = EnvMapChoice::Perceptual;
      else if (p == "largest-first")
        d.envmap_choice = EnvMapChoice::LargestFirst;
      else if (p == "all")
        d.envmap_choice = EnvMapChoice::All;
      else
        return bad("perceptual, largest-first or all");
      break;
    }
    case kOptUploadOnFrameThread: d.engine.upload_on_frame_thread = true; break;
    case kOptFinishFrames: d.finish_frames = true; break;
    case kOptElements:
    case kOptMaxElements:
      if (!parse_integer(v, 1, L::kMaxElements, &n))
        return bad("an integer in 1.." + std::to_string(L::kMaxElements));
      if (bit == kOptElements)
        d.elements = uint32_t(n);
      else
        d.engine.max_elements = uint32_t(n);
      break;
    case kOptCriterion: {
      const std::string c = v;
      if (c != "photometric" && c != "perceptual") return bad("photometric or perceptual");
      d.criterion = c == "perceptual" ? 1 : 0;
      break;
    }
    case kOptNoCulling: d.culling = false; break;
    case kOptView: {
      const std::string w = v;
      if (w == "shaded")
        d.view = RendererView::Shaded;
      else if (w == "accuracy")
        d.view = RendererView::Accuracy;
      else if (w == "ids")
        d.view = RendererView::Ids;
      else if (w == "envmaps")
        d.view = RendererView::EnvMaps;
      else if (w == "mip")
        d.view = RendererView::Mip;
      else
        return bad("shaded, accuracy, ids, envmaps or mip");
      break;
    }
    default: break;
  }
  return OptionParse::Taken;
}

// The help's figures are these (a change to one is a change to the help).
static_assert(EngineLimits::kMaxElements == 67108864 && EngineLimits::kDefaultMaxElements == 262144);
static_assert(kMaxCoverageHistory == 8 && FrameLoopDefaults::kCoverageHistory == 4);
static_assert(FrameLoopDefaults::kIdMapScale == 4 && FrameLoopDefaults::kIdMapEvery == 1);
static_assert(FrameLoopDefaults::kPredictFrames == 2.0f && FrameLoopDefaults::kGuardBand == 1.25f);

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
    "  --target-ms T            the env maps' refresh adapts so frames take T ms, 1..10000\n"
    "  --envmap-policy P        who gets the env-map slots: perceptual, largest-first (the\n"
    "                           objects largest on screen) or all (default: all under gold,\n"
    "                           perceptual under the other policies)\n"
    "  --id-map-scale K         the ID map is 1/K of the frame each way, 1..16 (default 4)\n"
    "  --id-map-every N         the ID pass runs every N frames, 1..60 (default 1)\n"
    "  --predict-frames F       the ID map's camera is where the viewer will be F frames on,\n"
    "                           from its last two poses, 0..30 (default 2; 0: where it is)\n"
    "  --guard-band S           the ID map's field of view: tan(fov/2) S times the frame's,\n"
    "                           the map S times larger each way, levels biased by -log2 S,\n"
    "                           1..2 (default 1.25)\n"
    "  --coverage-history K     the ID pass jittered by a quarter pixel, each texture's\n"
    "                           coverage the most of the last K maps, 1..8 (default 4)\n"
    "  --no-recency             unsampled levels released in no useful order (the paper), not\n"
    "                           least recently sampled first\n"
    "  --upload-on-frame-thread the streamer's GL work inside the frame thread's slice, not on\n"
    "                           the upload thread (a measuring option)\n"
    "  --finish-frames          end every frame with glFinish, so frame times include the\n"
    "                           GPU's work (a measuring option; a game's loop does not wait)\n"
    "  --elements N             the radiosity mesh at N elements (default: the pack's)\n"
    "  --criterion C            its order: photometric or perceptual (default: the pack's)\n"
    "  --max-elements N         the element budget, 1..67108864 (default 262144)\n"
    "  --no-culling             objects outside the view frustum drawn too\n"
    "  --view V                 what frames show: shaded, accuracy (resident level against the\n"
    "                           gold standard's, five colours), ids (the ID map's pairs),\n"
    "                           envmaps (glossy objects by their map) or mip (green: resident\n"
    "                           as gold samples, red: cut by the budget); default shaded\n";

}  // namespace triage
