// triage-run: the headless runner. Opens a GLES 3 context with no window, loads a pack
// into the engine's arenas and renders it: the radiosity mesh of a scene pack, or a contact
// sheet of a texture pack. Walkthroughs over scenes build on it.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "../cli.h"
#include "eval/compare.h"
#include "eval/contact_sheet.h"
#include "eval/mesh_compare.h"
#include "eval/run_util.h"
#include "triage/content/astc.h"
#include "triage/engine_core.h"
#include "triage/gpu/gl_formats.h"
#include "triage/gpu/residency.h"
#include "triage/gpu/scene_gpu.h"
#include "triage/options.h"
#include "triage/pack_reader.h"
#include "triage/platform/clock.h"
#include "triage/platform/egl_context.h"
#include "triage/platform/file.h"
#include "triage/platform/gl.h"
#include "triage/platform/png.h"

using namespace triage;

namespace {
constexpr const char* kTool = "triage-run";

void print_help() {
  std::printf(
      "usage: triage-run --pack P --out DIR [--width W] [--height H] [--texture-pool-mib M]\n"
      "                  [--view contact|mesh] [--elements N] [--criterion photometric|perceptual]\n"
      "                  [--max-elements N] [--edges] [--image NAME.png]\n"
      "                  [--path NAME [--time T] [--frames] [--fps F] [--gold] [--no-culling]]\n"
      "                  [--policy gold|perceptual|visible-lru|screen-size] [--mode frame-rate|steady]\n"
      "                  [--upload-mib-per-frame U] [--id-map-scale K] [--id-map-every N]\n"
      "                  [--predict-frames F] [--guard-band S] [--coverage-history K]\n"
      "                  [--no-recency] [--debug-view mip|ids]\n"
      "                  [--envmap-slots K] [--envmap-policy perceptual|largest-first|all]\n"
      "                  [--target-ms T] [--no-envmaps] [--texture-formats LIST]\n"
      "       triage-run --compare --pack P --path NAME --out DIR [--texture-pool-mib M] [--frames]\n"
      "                  [--bus-gb-per-s B] [--envmap-slots K] [--target-ms T] [--variants LIST]\n"
      "                  [--judge-every K] (and --width/--height/--fps/--upload-mib-per-frame)\n"
      "       triage-run --mesh-compare N1,N2,... --pack P --out DIR [--path NAME] [--views K]\n"
      "                  [--pick-criterion] (and --width/--height)\n"
      "  renders the pack headless (EGL, no window); prints the GL renderer.\n"
      "  --path NAME          walk the camera path: F frames per second of path time (30), each\n"
      "                       timed; DIR/frames.csv and DIR/summary.json; --frames also writes\n"
      "                       DIR/frames/NNNNN.png; --time T renders the one frame at T instead\n"
      "  --gold               every level of every texture resident, no budget (the reference)\n"
      "  --policy P           who decides texture residency within --texture-pool-mib: gold\n"
      "                       (= --gold), perceptual (the paper; a walk's default), visible-lru\n"
      "                       (load what is visible, evict the least recently used), screen-size\n"
      "                       (projected-size level, then one uniform bias until it fits); a still\n"
      "                       image (--time, --view) is the gold standard's unless --policy says\n"
      "  --mode M             frame-rate: the upload budget holds every frame (default);\n"
      "                       steady: hysteresis, and each decision is applied at once\n"
      "  --id-map-scale K     the ID map is 1/K of the frame each way (default 4)\n"
      "  --id-map-every N     the ID pass runs every N frames (default 2)\n"
      "  --predict-frames F   the ID map's camera is where the viewer will be F frames on, from\n"
      "                       its last two poses (default 2; 0: where it is)\n"
      "  --guard-band S       the ID map's field of view: tan(fov/2) S times the frame's, the map\n"
      "                       S times larger each way, its levels biased by -log2 S (1.25)\n"
      "  --coverage-history K the ID pass jittered by a quarter pixel, each texture's coverage the\n"
      "                       most of the last K maps (default 4; 1: the latest map, no jitter)\n"
      "  --no-recency         the perceptual decision releases the levels no map samples in no\n"
      "                       useful order (the paper), not least recently sampled first\n"
      "  --compare            gold, fits-all, perceptual, screen-size, visible-lru and perceptual in\n"
      "                       steady mode along the same path, every frame against gold (CIELAB\n"
      "                       ΔE, JND share, SSIM): DIR/summary.json, DIR/report.html, DIR/frames/;\n"
      "                       the pool defaults to a quarter of the scene's texture memory\n"
      "  --pool-fraction F    (--compare) the pool as this share of the scene's texture memory\n"
      "  --duration S         (--compare) walk only the path's first S seconds\n"
      "  --variants LIST      (--compare) only these variants beside gold, e.g.\n"
      "                       perceptual,visible-lru (names as in summary.json)\n"
      "  --judge-every K      (--compare) Butteraugli scores frames 0, K, 2K, ... of every variant\n"
      "                       against gold (default 25; 1: every frame); ΔE scores every frame\n"
      "  --bus-gb-per-s B     bus of the modelled transfer time (default 1 GB/s)\n"
      "  --envmap-slots K     environment-map slots of the budgeted policies; glossy objects\n"
      "                       without one show the shared static fallback map\n"
      "  --envmap-policy P    who gets the slots: perceptual (with --policy), largest-first (the\n"
      "                       objects largest on screen), all (the default without --policy)\n"
      "  --target-ms T        without it a whole map (14 steps) is refreshed every frame\n"
      "  --texture-formats L  --compare also runs perceptual limited to rgba8 beside them\n"
      "  --finish-frames      end every frame with glFinish, so frame times include the GPU's\n"
      "                       work (a measuring option; the engine's frame loop does not wait;\n"
      "                       --compare always does, to time each variant's frame on its own)\n"
      "  --upload-on-frame-thread  the streamer's GL work (storage, copies, uploads) inside the\n"
      "                       frame thread's slice, not on the upload thread (a measuring option)\n"
      "  a managed walk with glossy objects also writes DIR/estimates.jsonl (one line per glossy\n"
      "  object per frame: coverage, q_d, q_e, has_map)\n"
      "  --debug-view V       mip: green = resident as the gold standard samples, red = cut by\n"
      "                       the budget; ids: one colour per (object, texture) of the ID map\n"
      "  --drop-levels K      keep only levels K..L of every texture resident (a uniform bias)\n"
      "  --mesh-compare LIST  the radiosity mesh at each count under each criterion against the\n"
      "                       full solution (ΔE, JND %%, SSIM), from K poses along the path (--views,\n"
      "                       default 4) or the framing view; DIR/report.html, summary.json, CSV\n"
      "  --pick-criterion     (--mesh-compare N, one count) the order with the lower mean ΔE:\n"
      "                       printed and written to DIR/criterion.json (triage-cook --criterion\n"
      "                       auto reads it)\n"
      "  --view mesh          the radiosity mesh at N elements (default: the pack's), capped by\n"
      "                       the element budget --max-elements (the default for scene packs)\n"
      "  --view contact       every texture of the pack (the default for texture packs)\n"
      "  a flag the chosen mode would ignore is an error (--mode with --compare, --policy with\n"
      "  --mesh-compare, ...)\n"
      "%s",
      kRuntimeOptionsHelp);
}

}  // namespace

int main(int argc, char** argv) {
  triage::platform::remove_temporaries_on_signal();  // an interrupted run leaves no temporary
  RuntimeOptions rt;  // the options every program that runs the engine shares (triage/options.h)
  std::string pack_path, out_dir, view, image, path_name;
  float path_time = -1.0f, fps = 30.0f;
  bool frames = false, gold = false, culling = true;
  uint64_t width = 1024, height = 768, pool_bytes_arg = 0, elements = 0, max_elements = 0, drop_levels = 0;
  int criterion = -1;
  bool edges = false;
  TexturePolicy policy = TexturePolicy::Gold;
  bool policy_given = false;
  ResidencyMode mode = ResidencyMode::FrameRate;
  uint64_t upload_bytes = 0, id_scale = 4, id_every = gpu::ResidencyOptions{}.id_map_interval;
  gpu::PredictionCamera::Options prediction;
  uint64_t coverage_history = 4;
  bool hidden_recency = true;
  bool compare = false;
  std::vector<uint32_t> mesh_compare;  // --mesh-compare's element counts
  bool pick_criterion = false;         // --pick-criterion: the better order at the one count
  uint32_t mesh_views = 4;
  double pool_fraction = 0.25, compare_seconds = 0;
  std::string compare_variants;
  uint32_t judge_every = 0;  // --compare: Butteraugli's frame step (0: eval::kJudgeEvery)
  double bus_gbps = 1.0;
  gpu::DebugView debug_view = gpu::DebugView::None;
  uint64_t envmap_slots = 0;  // 0: the engine's default
  bool envmaps = true, envmap_policy_given = false;
  gpu::EnvMapPolicy envmap_policy = gpu::EnvMapPolicy::Perceptual;
  double target_ms = 0;
  bool deterministic = false;
  bool finish_frames = false;
  uint64_t io_workers = 0;  // 0: the engine's default
  bool upload_on_frame_thread = false;
  uint32_t format_mask = ~0u;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> const char* {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "%s: error: %s needs a value\n", kTool, a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    std::string why;
    if (const OptionParse op = parse_runtime_option(argc, argv, &i, &rt, &why); op == OptionParse::Taken) {
      continue;
    } else if (op == OptionParse::Error) {
      return cli::usage_error(kTool, why);
    }
    if (a == "--help" || a == "-h") {
      print_help();
      return 0;
    } else if (a == "--out") {
      out_dir = value();
    } else if (a == "--view") {
      view = value();
      if (view != "contact" && view != "mesh")
        return cli::usage_error(kTool, "--view must be contact or mesh");
    } else if (a == "--elements" || a == "--max-elements") {
      uint64_t* dst = a == "--elements" ? &elements : &max_elements;
      if (!cli::parse_u64(value(), dst) || *dst < 1 || *dst > EngineLimits::kMaxElements)
        return cli::usage_error(
            kTool, a + " must be an integer in 1.." + std::to_string(EngineLimits::kMaxElements));
    } else if (a == "--criterion") {
      const std::string c = value();
      if (c != "photometric" && c != "perceptual")
        return cli::usage_error(kTool, "--criterion must be photometric or perceptual");
      criterion = c == "perceptual" ? 1 : 0;
    } else if (a == "--time") {
      double number = 0;
      if (!cli::parse_number(value(), 0, 1e6, &number))
        return cli::usage_error(kTool, "--time must be seconds >= 0");
      path_time = float(number);
    } else if (a == "--drop-levels") {
      if (!cli::parse_u64(value(), &drop_levels) || drop_levels > 16)
        return cli::usage_error(kTool, "--drop-levels must be an integer in 0..16");
    } else if (a == "--frames") {
      frames = true;
    } else if (a == "--gold") {
      gold = true;
    } else if (a == "--no-culling") {
      culling = false;
    } else if (a == "--fps") {
      double number = 0;
      if (!cli::parse_number(value(), 1, 240, &number))
        return cli::usage_error(kTool, "--fps must be in 1..240");
      fps = float(number);
    } else if (a == "--id-map-scale") {
      if (!cli::parse_u64(value(), &id_scale) || id_scale < 1 || id_scale > 16)
        return cli::usage_error(kTool, "--id-map-scale must be an integer in 1..16");
    } else if (a == "--id-map-every") {
      if (!cli::parse_u64(value(), &id_every) || id_every < 1 || id_every > 60)
        return cli::usage_error(kTool, "--id-map-every must be an integer in 1..60");
    } else if (a == "--predict-frames") {
      double number = 0;
      if (!cli::parse_number(value(), 0, 30, &number))
        return cli::usage_error(kTool, "--predict-frames must be a number of frames in [0, 30]");
      prediction.frames_ahead = float(number);
    } else if (a == "--coverage-history") {
      if (!cli::parse_u64(value(), &coverage_history) || coverage_history < 1 ||
          coverage_history > kMaxCoverageHistory)
        return cli::usage_error(
            kTool, "--coverage-history must be an integer in 1.." + std::to_string(kMaxCoverageHistory));
    } else if (a == "--no-recency") {
      hidden_recency = false;
    } else if (a == "--guard-band") {
      double number = 0;
      if (!cli::parse_number(value(), 1, 2, &number))
        return cli::usage_error(kTool, "--guard-band must be a field-of-view scale in [1, 2]");
      prediction.fov_scale = float(number);
    } else if (a == "--debug-view") {
      const std::string v = value();
      if (v != "mip" && v != "ids") return cli::usage_error(kTool, "--debug-view must be mip or ids");
      debug_view = v == "mip" ? gpu::DebugView::Mip : gpu::DebugView::Ids;
    } else if (a == "--duration") {
      if (!cli::parse_number(value(), 0.01, 1e6, &compare_seconds))
        return cli::usage_error(kTool, "--duration must be a number of seconds in [0.01, 1e6]");
    } else if (a == "--pool-fraction") {
      if (!cli::parse_number(value(), 1e-3, 1.0, &pool_fraction))
        return cli::usage_error(kTool, "--pool-fraction must be a number in [0.001, 1]");
    } else if (a == "--compare") {
      compare = true;
    } else if (a == "--pick-criterion") {
      pick_criterion = true;
    } else if (a == "--mesh-compare") {
      const std::string list = value();
      mesh_compare.clear();
      size_t at = 0;
      while (at <= list.size()) {
        const size_t comma = std::min(list.find(',', at), list.size());
        uint64_t n = 0;
        if (!cli::parse_u64(list.substr(at, comma - at).c_str(), &n) || n == 0 || n > 0xffffffffull)
          return cli::usage_error(kTool,
                                  "--mesh-compare takes element counts separated by commas, e.g. 2000,5000");
        mesh_compare.push_back(uint32_t(n));
        at = comma + 1;
      }
    } else if (a == "--views") {
      uint64_t n = 0;
      if (!cli::parse_u64(value(), &n) || n == 0 || n > 64)
        return cli::usage_error(kTool, "--views must be a number of poses in 1..64");
      mesh_views = uint32_t(n);
    } else if (a == "--judge-every") {
      uint64_t n = 0;
      if (!cli::parse_u64(value(), &n) || n == 0 || n > 100000)
        return cli::usage_error(kTool, "--judge-every must be a number of frames in 1..100000");
      judge_every = uint32_t(n);
    } else if (a == "--variants") {
      compare_variants = value();
      if (compare_variants.empty())
        return cli::usage_error(kTool, "--variants needs a list of variant names");
    } else if (a == "--bus-gb-per-s") {
      double number = 0;
      if (!cli::parse_number(value(), 0.001, 10000, &number))
        return cli::usage_error(kTool, "--bus-gb-per-s must be in 0.001..10000");
      bus_gbps = number;
    } else if (a == "--envmap-policy") {
      const std::string v = value();
      if (v == "perceptual")
        envmap_policy = gpu::EnvMapPolicy::Perceptual;
      else if (v == "largest-first")
        envmap_policy = gpu::EnvMapPolicy::LargestFirst;
      else if (v == "all")
        envmap_policy = gpu::EnvMapPolicy::All;
      else
        return cli::usage_error(kTool, "--envmap-policy must be perceptual, largest-first or all");
      envmap_policy_given = true;
    } else if (a == "--finish-frames") {
      finish_frames = true;
    } else if (a == "--upload-on-frame-thread") {
      upload_on_frame_thread = true;
    } else if (a == "--edges") {
      edges = true;
    } else if (a == "--image") {
      image = value();
      if (image.empty() || image.find('/') != std::string::npos)
        return cli::usage_error(kTool, "--image takes a file name");
    } else {
      return cli::usage_error(kTool, "unknown argument '" + a + "'");
    }
  }
  // The shared options, into the run's own names.
  pack_path = rt.pack;
  path_name = rt.path;
  width = rt.desc.width;
  height = rt.desc.height;
  pool_bytes_arg = rt.given & kOptTexturePool ? rt.desc.engine.texture_pool_bytes : 0;
  upload_bytes = rt.desc.engine.upload_bytes_per_frame;
  envmap_slots = rt.desc.engine.envmap_slots;
  io_workers = rt.desc.engine.io_workers;
  policy = rt.desc.policy;
  policy_given = rt.given & kOptPolicy;
  mode = rt.desc.mode;
  format_mask = rt.desc.format_mask;
  deterministic = rt.desc.deterministic;
  envmaps = rt.desc.envmaps;
  target_ms = rt.desc.target_ms;
  if (pack_path.empty()) return cli::usage_error(kTool, "no pack given (--pack P)");
  if (out_dir.empty()) return cli::usage_error(kTool, "no output directory given (--out DIR)");
  if (std::string why; !cli::writable(out_dir, true, &why))  // before a minute of rendering
    return cli::fail(kTool, out_dir, Error::FileWriteFailed, "--out: " + why);

  // A shared option the chosen mode would ignore is an error, named.
  auto ignored = [&](uint32_t bits, const char* mode_name) -> int {
    for (uint32_t b = 1; b <= kOptTargetMs; b <<= 1)
      if (rt.given & bits & b)
        return cli::usage_error(kTool,
                                std::string(runtime_option_flag(b)) + " has no effect with " + mode_name);
    return 0;
  };
  if (!mesh_compare.empty()) {
    if (int rc = ignored(kOptTexturePool | kOptUpload | kOptEnvmapSlots | kOptIoWorkers | kOptMode |
                             kOptFormats | kOptDeterministic | kOptNoEnvmaps | kOptTargetMs,
                         "--mesh-compare (the mesh, not the textures)"))
      return rc;
    if (pick_criterion && mesh_compare.size() != 1)
      return cli::usage_error(kTool, "--pick-criterion measures one count: --mesh-compare N");
    if (compare || policy_given || gold || drop_levels || path_time >= 0 || elements || criterion >= 0)
      return cli::usage_error(kTool,
                              "--mesh-compare renders each criterion at each count itself: no --compare, "
                              "--policy, --gold, --drop-levels, --time, --elements or --criterion");
    platform::HeadlessGl mgl;
    std::string mdetail;
    if (Error e = mgl.create(&mdetail); e != Error::Ok) return cli::fail(kTool, "EGL", e, mdetail);
    eval::print_gl_info(mgl.info());
    eval::MeshCompareOptions mo;
    mo.pack_path = pack_path;
    mo.path_name = path_name;
    mo.out_dir = out_dir;
    mo.width = uint32_t(width);
    mo.height = uint32_t(height);
    mo.counts = mesh_compare;
    mo.views = mesh_views;
    if (!pick_criterion) return eval::run_mesh_compare(mo, mgl.info());
    std::vector<eval::MeshCompareRow> rows;
    if (int rc = eval::run_mesh_compare(mo, mgl.info(), &rows); rc != 0) return rc;
    return eval::write_criterion_pick(rows, out_dir);
  }
  if (pick_criterion)
    return cli::usage_error(kTool, "--pick-criterion goes with --mesh-compare N (one count)");
  if (judge_every && !compare) return cli::usage_error(kTool, "--judge-every goes with --compare");
  if (compare) {
    if (policy_given || gold || drop_levels || debug_view != gpu::DebugView::None || path_time >= 0 ||
        envmap_policy_given || !envmaps)
      return cli::usage_error(kTool,
                              "--compare runs every policy itself: no --policy, --gold, --drop-levels, "
                              "--debug-view, --time, --envmap-policy or --no-envmaps");
    // Each variant's mode and the engine's readers are the comparison's own.
    if (int rc = ignored(kOptMode | kOptIoWorkers, "--compare (it runs each variant's mode itself)"))
      return rc;
    if (elements || max_elements || !culling)
      return cli::usage_error(kTool,
                              "--compare walks the pack's default mesh, culled: no --elements, "
                              "--max-elements or --no-culling");
    platform::HeadlessGl cgl;
    std::string cdetail;
    if (Error e = cgl.create(&cdetail); e != Error::Ok) return cli::fail(kTool, "EGL", e, cdetail);
    eval::print_gl_info(cgl.info());
    eval::CompareOptions co;
    co.pack_path = pack_path;
    co.path_name = path_name;
    co.out_dir = out_dir;
    co.width = uint32_t(width);
    co.height = uint32_t(height);
    co.fps = fps;
    co.pool_bytes = pool_bytes_arg;
    co.pool_fraction = pool_fraction;
    co.duration = float(compare_seconds);
    co.upload_bytes = upload_bytes;
    co.all_frames = frames;
    co.prediction = prediction;
    co.coverage_history = uint32_t(coverage_history);
    co.hidden_recency = hidden_recency;
    co.variants = compare_variants;
    co.judge_every = judge_every;
    co.id_scale = uint32_t(id_scale);
    co.id_every = uint32_t(id_every);
    co.bus_bytes_per_s = bus_gbps * 1e9;
    co.envmap_slots = uint32_t(envmap_slots);
    co.target_ms = target_ms;
    co.deterministic = deterministic;
    co.finish_frames = true;  // each variant's frame timed on its own, its GPU work in it
    co.upload_on_frame_thread = upload_on_frame_thread;
    co.format_mask = format_mask;
    return eval::run_compare(co, cgl.info());
  }
  // A walk without --policy, --gold or --drop-levels is managed by the shared default
  // (perceptual, as triage-view and the game loop have it): `--path walk --texture-pool-mib 4`
  // walks within 4 MiB. A still image (--time, --view) stays the gold standard's.
  if (!policy_given && !gold && !drop_levels && !path_name.empty() && path_time < 0 && view.empty())
    policy_given = true;
  if (policy_given && policy == TexturePolicy::Gold) gold = true;
  if (gold) {
    if (policy_given && policy != TexturePolicy::Gold)
      return cli::usage_error(kTool, "--gold contradicts --policy " + std::string(policy_name(policy)));
    policy = TexturePolicy::Gold;
  }
  const bool managed = policy_given && policy != TexturePolicy::Gold;
  if (managed && path_name.empty())
    return cli::usage_error(kTool, "--policy needs a walkthrough (--path NAME)");
  if (drop_levels && managed)
    return cli::usage_error(kTool, "--drop-levels is a residency of its own: no --policy");
  // The pool the policies are held to. Gold and the fixed-residency views keep their
  // textures resident at once: the engine's pool is lifted for them and the nominal pool
  // is only measured against.
  const uint64_t nominal_pool = pool_bytes_arg ? pool_bytes_arg : EngineLimits::kDefaultTexturePoolBytes;
  EngineDesc desc;
  desc.texture_pool_bytes = managed ? nominal_pool : pool_bytes_arg && !gold ? pool_bytes_arg : 1ull << 30;
  desc.upload_bytes_per_frame = upload_bytes;
  desc.io_workers = uint32_t(io_workers);
  desc.upload_on_frame_thread = upload_on_frame_thread;
  desc.max_elements = uint32_t(max_elements);
  // Environment maps: the policies are held to --envmap-slots (default 8); the gold standard
  // and the fixed-residency views give every glossy object its map unless slots are given.
  desc.envmap_slots = envmap_slots ? uint32_t(envmap_slots) : managed ? 0u : EngineLimits::kMaxEnvmapSlots;
  const gpu::EnvMapPolicy env_policy = envmap_policy_given ? envmap_policy
                                       : managed           ? gpu::EnvMapPolicy::Perceptual
                                                           : gpu::EnvMapPolicy::All;
  gpu::EnvMapOptions env_options;
  env_options.policy = env_policy;
  env_options.target_ms = target_ms;
  EngineCore engine;
  if (Error e = engine.init(desc, platform::monotonic_clock()); e != Error::Ok)
    return cli::fail(kTool, "engine description", e);

  platform::FileSource source;
  if (Error e = source.open(pack_path); e != Error::Ok) return cli::fail(kTool, pack_path, e);
  PackReader pack;
  if (Error e = pack.open(source, engine.persistent_arena(), engine.desc()); e != Error::Ok)
    return cli::fail(kTool, pack_path, e);

  if (Error e = platform::make_directories(out_dir); e != Error::Ok)
    return cli::fail(kTool, out_dir, e, "cannot create the output directory");

  platform::HeadlessGl gl;
  std::string detail;
  if (Error e = gl.create(&detail); e != Error::Ok) return cli::fail(kTool, "EGL", e, detail);
  eval::print_gl_info(gl.info());
  const uint32_t used_format_mask = format_mask & gpu::texture_format_mask();

  if (view.empty()) view = pack.has_radiosity() ? "mesh" : "contact";
  if (!path_name.empty() && view != "mesh")
    return cli::usage_error(kTool, "--path needs a pack with a radiosity mesh");
  nlohmann::json summary = {
      {"scene", eval::pack_stem(pack_path)},
      {"pack", pack_path},
      {"renderer", gl.info().renderer},
      {"gl_vendor", gl.info().vendor},
      {"gl_version", gl.info().version},
      {"egl_platform", gl.info().egl_platform},
      {"width", width},
      {"height", height},
      {"view", view},
      {"textures", pack.texture_count()},
      {"texture_pool_bytes", engine.texture_pool().limit()},
  };
  const float aspect = float(width) / float(height);
  std::vector<uint8_t> rgba;
  std::string written;
  uint32_t io_errors = 0;  // texture reads that failed during a walk: named at the end, exit non-zero
  Error io_error = Error::Ok;
  std::string io_error_texture;
  auto write_image = [&](const std::string& path) -> int {
    if (Error e = platform::write_png(path, int(width), int(height), 4, rgba.data(), &detail); e != Error::Ok)
      return cli::fail(kTool, path, e, detail);
    return 0;
  };
  if (view == "contact") {
    eval::ContactSheetResult sheet;
    if (Error e = eval::render_contact_sheet(engine, pack, int(width), int(height), sheet, &detail);
        e != Error::Ok)
      return cli::fail(kTool, pack_path, e, detail);
    rgba = std::move(sheet.rgba);
    written = out_dir + "/" + (image.empty() ? std::string("contact.png") : image);
    if (int rc = write_image(written)) return rc;
    summary["image"] = written.substr(out_dir.size() + 1);
    summary["textures_drawn"] = sheet.textures_drawn;
    summary["streamed_bytes"] = sheet.streamed_bytes;
    summary["stream_ms"] = sheet.stream_ms;
    summary["render_ms"] = sheet.render_ms;
    std::printf("%u textures streamed (%.1f MiB resident, %.1f MiB read) in %.1f ms; rendered in %.1f ms\n",
                sheet.textures_drawn, double(sheet.resident_bytes) / 1048576.0,
                double(sheet.streamed_bytes) / 1048576.0, sheet.stream_ms, sheet.render_ms);
  } else {
    gpu::SceneGpu scene;
    // Managed policies start from the coarsest levels; the controller brings the tails in.
    if (Error e = scene.load(engine, pack, uint32_t(elements), criterion, &detail,
                             managed ? 64u
                             : gold  ? 0
                                     : uint32_t(drop_levels),
                             nullptr, format_mask);
        e != Error::Ok)
      return cli::fail(kTool, pack_path, e, detail);
    platform::RenderTarget target;
    if (Error e = target.create(int(width), int(height), true, &engine.gpu()); e != Error::Ok)
      return cli::fail(kTool, "render target", e);
    target.bind();
    summary["elements_shown"] = scene.elements_shown();
    summary["elements_full"] = scene.elements_full();
    summary["element_budget"] = engine.elements().limit();
    summary["objects"] = scene.object_count();
    // Every level of every texture is resident (the gold standard's residency) until the
    // texture manager chooses sub-pyramids; --gold says so explicitly and lifts the pool.
    summary["residency"] = managed ? "managed" : drop_levels && !gold ? "uniform-drop" : "gold";
    summary["policy"] = managed || gold || !drop_levels ? policy_name(policy) : "uniform-drop";
    summary["dropped_levels"] = gold ? 0 : drop_levels;
    summary["vertex_buffer_bytes"] = scene.vertex_buffer_bytes();
    int32_t path = -1;
    if (!path_name.empty() || pack.path_count() > 0) {
      path = path_name.empty() ? 0 : pack.find_path(path_name.c_str());
      if (path < 0)
        return cli::fail(kTool, pack_path, Error::InvalidArgument,
                         "no camera path named '" + path_name + "'");
    }
    const CameraKey* keys = path >= 0 ? pack.path_keys(uint32_t(path)) : nullptr;
    const uint32_t nkeys = path >= 0 ? pack.path_key_count(uint32_t(path)) : 0;
    auto vp_at = [&](float t) {
      return keys ? gpu::path_view_projection(evaluate_path(keys, nkeys, keys[0].t + t), scene.bounds(),
                                              aspect)
                  : gpu::framing_view_projection(scene.bounds(), aspect);
    };
    if (path_name.empty() || (path_time >= 0 && !managed)) {
      // One frame: the path's pose at --time (or its start), else the framing view.
      gpu::EnvMapController env;  // glossy objects: the fallback and every map that has a slot
      if (envmaps) {
        gpu::EnvMapOptions eo = env_options;
        if (!envmap_policy_given) eo.policy = gpu::EnvMapPolicy::All;
        if (Error e = env.init(engine, pack, scene, eo, &detail); e != Error::Ok)
          return cli::fail(kTool, "environment maps", e, detail);
        if (Error e = env.prime(nullptr); e != Error::Ok) return cli::fail(kTool, "environment maps", e);
        summary["glossy_objects"] = env.glossy_count();
        summary["envmap_slots"] = engine.envmap_slots().limit();
      }
      target.bind();
      const uint64_t t0 = platform::monotonic_ns();
      const gpu::SceneStats st = scene.draw(vp_at(std::max(0.0f, path_time)), culling, edges, debug_view);
      glFinish();
      const double ms = double(platform::monotonic_ns() - t0) / 1e6;
      if (Error e = target.read_rgba(rgba); e != Error::Ok) return cli::fail(kTool, "read-back", e);
      written = out_dir + "/" + (image.empty() ? std::string("mesh.png") : image);
      if (int rc = write_image(written)) return rc;
      summary["image"] = written.substr(out_dir.size() + 1);
      summary["triangles"] = st.triangles;
      summary["objects_culled"] = st.objects_culled;
      summary["render_ms"] = ms;
      std::printf("radiosity mesh: %u of %u elements (%u triangles), rendered in %.1f ms\n",
                  scene.elements_shown(), scene.elements_full(), st.triangles, ms);
    } else {
      // The walkthrough: every frame timed, optionally written. With a policy and --time T,
      // the walk runs up to T (the residency there depends on the way there) and writes
      // that frame only.
      const float duration = path_duration(keys, nkeys);
      const bool one_frame = path_time >= 0;
      const uint32_t nframes = one_frame ? uint32_t(std::floor(std::min(path_time, duration) * fps)) + 1
                                         : uint32_t(std::floor(duration * fps)) + 1;
      if (frames) {
        if (Error e = platform::make_directories(out_dir + "/frames"); e != Error::Ok)
          return cli::fail(kTool, out_dir + "/frames", e);
      }
      gpu::ResidencyOptions ro;
      ro.policy = policy;
      ro.mode = mode;
      ro.pool_bytes = nominal_pool;
      ro.format_mask = format_mask;
      ro.frame_width = uint32_t(width);
      ro.frame_height = uint32_t(height);
      ro.id_map_width = std::max<uint32_t>(1, uint32_t(width / id_scale));
      ro.id_map_height = std::max<uint32_t>(1, uint32_t(height / id_scale));
      ro.culling = culling;
      ro.id_map_interval = uint32_t(id_every);
      ro.id_map_fov_scale = prediction.fov_scale;
      ro.coverage_history = uint32_t(coverage_history);
      ro.hidden_recency = hidden_recency;
      ro.envmaps = envmaps;
      ro.deterministic = deterministic;
      ro.finish_frames = finish_frames;
      ro.envmap = env_options;
      gpu::ResidencyController residency;
      if (Error e = residency.init(engine, pack, scene, ro, &detail); e != Error::Ok)
        return cli::fail(kTool, pack_path, e, detail);
      std::vector<uint32_t> shown;  // textures the scene shows: one level column each
      for (uint32_t t = 0; t < pack.texture_count(); ++t)
        if (scene.streamer().used(t)) shown.push_back(t);
      std::string csv =
          "frame,time_s,frame_ms,triangles,objects_drawn,objects_culled,manager_ms,treat_ms,estimate_ms,"
          "allocator_ms,stream_ms,id_pass_ms,decided,uploaded_bytes,read_bytes,resident_bytes,Q,gap_bound,"
          "env_steps,env_allowance,env_maps_completed,env_maps_shown,env_slots_used,env_ms,pump_ms,io_busy_"
          "ms,upload_busy_ms,io_errors";
      for (uint32_t t : shown) {
        std::string name = pack.texture(t).name;
        std::replace(name.begin(), name.end(), ',', '_');
        csv += ",level:" + name;
      }
      csv += "\n";
      gpu::WalkStats ws;
      std::string estimates;  // DIR/estimates.jsonl: one line per glossy object per frame
      auto pose_at = [&](float t) { return evaluate_path(keys, nkeys, keys[0].t + t); };
      if (Error e = residency.prime(
              gpu::prediction_view_projection(pose_at(0), prediction.fov_scale, scene.bounds(), aspect));
          e != Error::Ok)
        return cli::fail(kTool, "texture manager", e);
      gpu::PredictionCamera predictor(prediction);
      for (uint32_t f = 0; f < nframes; ++f) {
        const float t = float(f) / fps;
        const uint64_t t0 = platform::monotonic_ns();
        gpu::ResidencyFrame rf;
        gpu::SceneStats st;
        const CameraPose pose = pose_at(t);
        if (Error e =
                residency.run_frame(target, gpu::path_view_projection(pose, scene.bounds(), aspect),
                                    predictor.view_projection(pose, scene.bounds(), aspect),
                                    gpu::ResidencyController::Draw{culling, edges, debug_view}, &rf, &st);
            e != Error::Ok)
          return cli::fail(kTool, "texture manager", e);
        const double ms = double(platform::monotonic_ns() - t0) / 1e6;
        ws.add(rf, ms);
        if (managed) gpu::append_estimates(estimates, f, pack, scene, residency.envmaps());
        char line[512];
        std::snprintf(line, sizeof line,
                      "%u,%.4f,%.3f,%u,%u,%u,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%d,%llu,%llu,%llu,%.6g,%.6g", f,
                      double(t), ms, st.triangles, st.objects_drawn, st.objects_culled, rf.manager_ms,
                      rf.treat_ms, rf.estimate_ms, rf.allocator_ms, rf.stream_ms, rf.id_pass_ms,
                      rf.decided ? 1 : 0, static_cast<unsigned long long>(rf.stream.uploaded_bytes),
                      static_cast<unsigned long long>(rf.stream.read_bytes),
                      static_cast<unsigned long long>(rf.resident_bytes), rf.quality, rf.gap_bound);
        csv += line;
        std::snprintf(line, sizeof line, ",%u,%u,%u,%u,%u,%.4f,%.4f,%.4f,%.4f,%u", rf.env.steps,
                      rf.env.allowance, rf.env.maps_completed, rf.env.maps_shown, rf.env.slots_used,
                      rf.env.ms, rf.pump_ms, rf.io_busy_ms, rf.upload_busy_ms, rf.stream.io_errors);
        csv += line;
        for (uint32_t tex : shown) csv += "," + std::to_string(scene.streamer().resident_first(tex));
        csv += "\n";
        const bool write_this = frames || (one_frame && f + 1 == nframes);
        if (write_this) {
          if (Error e = target.read_rgba(rgba); e != Error::Ok) return cli::fail(kTool, "read-back", e);
          char name[32];
          std::snprintf(name, sizeof name, "/frames/%05u.png", f);
          written = one_frame && !frames ? out_dir + "/" + (image.empty() ? std::string("mesh.png") : image)
                                         : out_dir + name;
          if (int rc = write_image(written)) return rc;
        }
        if (f % 30 == 0 || f + 1 == nframes)
          std::fprintf(stderr, "\r[walk %s, %s] frame %u/%u, %.1f ms, %.1f MiB resident   ",
                       pack.path_name(uint32_t(path)), policy_name(policy), f + 1, nframes, ms,
                       double(rf.resident_bytes) / 1048576.0);
      }
      std::fprintf(stderr, "\n");
      const std::string csv_path = out_dir + "/frames.csv";
      if (Error e = platform::write_file_atomic(csv_path, csv.data(), csv.size(), &detail); e != Error::Ok)
        return cli::fail(kTool, csv_path, e, detail);
      if (managed && residency.envmaps().glossy_count()) {
        const std::string est_path = out_dir + "/estimates.jsonl";
        if (Error e = platform::write_file_atomic(est_path, estimates.data(), estimates.size(), &detail);
            e != Error::Ok)
          return cli::fail(kTool, est_path, e, detail);
      }
      const gpu::EnvMapController& em = residency.envmaps();
      summary["glossy_objects"] = em.glossy_count();
      summary["envmap_policy"] = gpu::envmap_policy_name(em.options().policy);
      summary["envmap_slots"] = engine.envmap_slots().limit();
      summary["envmap_slots_peak"] = engine.envmap_slots().peak();
      summary["target_ms"] = target_ms;
      summary["deterministic"] = deterministic;
      summary["finish_frames"] = finish_frames;
      summary["io_workers"] = engine.desc().io_workers;
      summary["upload_thread"] = scene.streamer().uploader().threaded();
      if (!scene.streamer().why_inline().empty())
        summary["upload_inline_because"] = scene.streamer().why_inline();
      summary["env_maps_completed"] = ws.env_maps_completed;
      summary["frames_over_target"] = target_ms > 0 ? eval::count_over(ws.frame_ms, target_ms) : 0;
      summary["path"] = pack.path_name(uint32_t(path));
      summary["fps_of_path_time"] = fps;
      summary["frames"] = nframes;
      summary["frame_ms_median"] = eval::percentile(ws.frame_ms, 0.5);
      summary["frame_ms_p95"] = eval::percentile(ws.frame_ms, 0.95);
      summary["culling"] = culling;
      summary["policy"] = managed || gold || !drop_levels ? policy_name(policy) : "uniform-drop";
      summary["mode"] = mode_name(mode);
      summary["texture_pool_bytes"] = nominal_pool;
      summary["upload_bytes_per_frame"] = engine.upload().limit();
      summary["resident_peak_bytes"] = ws.resident_peak;
      summary["budget_violations"] = ws.violations;
      summary["upload_bytes_total"] = ws.upload_total;
      summary["read_bytes_total"] = ws.read_total;
      summary["decisions"] = ws.decisions;
      summary["allocator_ms_median"] = eval::percentile(ws.allocator_ms, 0.5);
      summary["allocator_ms_max"] =
          ws.allocator_ms.empty() ? 0.0 : *std::max_element(ws.allocator_ms.begin(), ws.allocator_ms.end());
      summary["treat_ms_median"] = eval::percentile(ws.treat_ms, 0.5);
      summary["manager_ms_median"] = eval::percentile(ws.manager_ms, 0.5);
      summary["manager_ms_p95"] = eval::percentile(ws.manager_ms, 0.95);
      summary["gap_bound_max"] = ws.gap_max;
      eval::add_texture_timing(summary, ws, double(engine.desc().allocator_slice_us) / 1000.0);
      summary["id_map"] = {residency.id_map().width(), residency.id_map().height()};
      summary["predict_frames"] = prediction.frames_ahead;
      summary["guard_band"] = prediction.fov_scale;
      summary["coverage_history"] = coverage_history;
      summary["hidden_recency"] = hidden_recency;
      summary["id_map_every"] = id_every;
      if (!one_frame) written = csv_path;
      if (ws.io_errors) {
        io_errors = ws.io_errors;
        io_error = ws.first_io_error;
        io_error_texture = pack.texture(ws.first_io_error_texture).name;
      }
      std::printf("walk %s: %u frames, median %.2f ms, p95 %.2f ms per frame\n",
                  pack.path_name(uint32_t(path)), nframes, eval::percentile(ws.frame_ms, 0.5),
                  eval::percentile(ws.frame_ms, 0.95));
    }
  }
  if (!summary.contains("resident_peak_bytes")) summary["resident_peak_bytes"] = engine.texture_pool().peak();
  summary["gpu_bytes_peak"] = engine.gpu().peak();
  summary["texture_formats"] = eval::texture_formats_json(pack);
  summary["texture_formats_used"] = eval::texture_formats_json(pack, used_format_mask);
  summary["gpu_bytes_limit"] = engine.gpu().limit();
  summary["gpu_budgets"] = eval::gpu_budgets_json(engine.gpu());
  const std::string text = summary.dump(2) + "\n";
  const std::string json_path = out_dir + "/summary.json";
  if (Error e = platform::write_file_atomic(json_path, text.data(), text.size(), &detail); e != Error::Ok)
    return cli::fail(kTool, json_path, e, detail);
  const std::string& png = written;
  std::printf("wrote %s and %s\n", png.c_str(), json_path.c_str());
  if (io_errors)  // every frame was rendered and written; the reads that failed are named
    return cli::fail(kTool, pack_path, io_error,
                     std::to_string(io_errors) + " texture read(s) failed during the walk, the first for '" +
                         io_error_texture + "'; the frames used what was resident (summary.json: io_errors)");
  return 0;
}
