// The runtime's command-line vocabulary: the options every program that runs the engine takes
// (triage-run, triage-view, the game loop), parsed in one place into a RendererDesc, with one
// spelling, one range and one default each (docs/api.md#command-line-options). A program asks
// this parser first for each argument and handles its own options after it.
#pragma once

#include <cstdint>
#include <string>

#include "triage/renderer.h"

namespace triage {

// The shared options, as bits of RuntimeOptions::given (a program refuses the ones its chosen
// mode would ignore).
enum RuntimeOption : uint32_t {
  kOptPack = 1u << 0,            // --pack P
  kOptPath = 1u << 1,            // --path NAME
  kOptWidth = 1u << 2,           // --width W
  kOptHeight = 1u << 3,          // --height H
  kOptTexturePool = 1u << 4,     // --texture-pool-mib M
  kOptUpload = 1u << 5,          // --upload-mib-per-frame U
  kOptEnvmapSlots = 1u << 6,     // --envmap-slots K
  kOptIoWorkers = 1u << 7,       // --io-workers N
  kOptPolicy = 1u << 8,          // --policy P
  kOptMode = 1u << 9,            // --mode M
  kOptFormats = 1u << 10,        // --texture-formats LIST
  kOptDeterministic = 1u << 11,  // --deterministic
  kOptNoEnvmaps = 1u << 12,      // --no-envmaps
  kOptTargetMs = 1u << 13,       // --target-ms T
  // The frame loop's measuring and prediction options, and the mesh's.
  kOptIdMapScale = 1u << 14,           // --id-map-scale K
  kOptIdMapEvery = 1u << 15,           // --id-map-every N
  kOptPredictFrames = 1u << 16,        // --predict-frames F
  kOptGuardBand = 1u << 17,            // --guard-band S
  kOptCoverageHistory = 1u << 18,      // --coverage-history K
  kOptNoRecency = 1u << 19,            // --no-recency
  kOptEnvmapPolicy = 1u << 20,         // --envmap-policy P
  kOptUploadOnFrameThread = 1u << 21,  // --upload-on-frame-thread
  kOptFinishFrames = 1u << 22,         // --finish-frames
  kOptElements = 1u << 23,             // --elements N
  kOptCriterion = 1u << 24,            // --criterion C
  kOptMaxElements = 1u << 25,          // --max-elements N
  kOptNoCulling = 1u << 26,            // --no-culling
  kOptView = 1u << 27,                 // --view V
  kOptLast = kOptView,
  // The options that shape the textures' residency and the environment maps (not the mesh).
  kOptTextureOptions = kOptTexturePool | kOptUpload | kOptEnvmapSlots | kOptIoWorkers | kOptMode |
                       kOptFormats | kOptDeterministic | kOptNoEnvmaps | kOptTargetMs | kOptIdMapScale |
                       kOptIdMapEvery | kOptPredictFrames | kOptGuardBand | kOptCoverageHistory |
                       kOptNoRecency | kOptEnvmapPolicy | kOptUploadOnFrameThread | kOptFinishFrames,
};
// The flag of one RuntimeOption bit ("--pack", …; "" for anything else).
const char* runtime_option_flag(uint32_t bit);
// A view's name as --view spells it ("shaded", "accuracy", "ids", "envmaps", "mip").
const char* view_name(RendererView view);

struct RuntimeOptions {
  RuntimeOptions() {  // the programs' frame (RendererDesc's own default is 640 x 480)
    desc.width = 1024;
    desc.height = 768;
  }
  RendererDesc desc{};  // desc.pack_path is set by renderer_desc()
  std::string pack;     // --pack
  std::string path;     // --path: the camera path (empty: the program's choice)
  uint32_t given = 0;   // RuntimeOption bits seen
  // `desc` with pack_path pointing at `pack` (valid while this object lives).
  const RendererDesc& renderer_desc() {
    desc.pack_path = pack.c_str();
    return desc;
  }
};

enum class OptionParse : uint8_t {
  Taken,      // argv[*i] (and its value) parsed into the options; *i is on its last word
  NotShared,  // not one of the shared options: the program's own, or unknown
  Error,      // a shared option with a bad or missing value: `error` says which and why
};

// Parses argv[*i] if it is a shared option. A repeated option takes its last value. The
// deprecated spelling --pool-mib (the game loop's, one release) is taken as
// --texture-pool-mib, with `deprecation` (optional) set to the line to print.
OptionParse parse_runtime_option(int argc, char* const* argv, int* i, RuntimeOptions* out, std::string* error,
                                 std::string* deprecation = nullptr);

// The shared options' lines for a program's --help (each ends with a newline).
extern const char* const kRuntimeOptionsHelp;

}  // namespace triage
