// triage-run: the headless runner. Opens a GLES 3 context with no window, loads a pack
// into the engine's arenas and renders it: the radiosity mesh of a scene pack, or a contact
// sheet of a texture pack. Walkthroughs over scenes build on it.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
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
#include "triage/gpu/runtime.h"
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
      "usage: triage-run --pack P --out DIR [--contact-sheet] [--edges] [--image NAME.png]\n"
      "                  [--path NAME [--time T] [--frames] [--fps F] [--pace] [--gold]]\n"
      "                  [--drop-levels K] (and the shared options below)\n"
      "       triage-run --compare --pack P --path NAME --out DIR [--texture-pool-mib M] [--frames]\n"
      "                  [--bus-gb-per-s B] [--envmap-slots K] [--target-ms T] [--variants LIST]\n"
      "                  [--judge-every K] [--pace] (and --width/--height/--fps/--upload-mib-per-frame)\n"
      "       triage-run --mesh-compare N1,N2,... --pack P --out DIR [--path NAME] [--views K]\n"
      "                  [--pick-criterion] (and --width/--height)\n"
      "  renders the pack headless (EGL, no window); prints the GL renderer.\n"
      "  --path NAME          walk the camera path: F frames per second of path time (30), each\n"
      "                       timed; DIR/frames.csv and DIR/summary.json; --frames also writes\n"
      "                       DIR/frames/NNNNN.png; --time T renders the one frame at T instead\n"
      "  --pace               (walk, --compare) frame f waits until f/F s after the first, as a\n"
      "                       game at F frames a second waits for the display, the streaming going\n"
      "                       on in the wait (a comparison: each variant's, up to 1/F s after its\n"
      "                       frame began, no sleep after); without it frames follow at once\n"
      "  --gold               every level of every texture resident, no budget (the reference)\n"
      "  --policy P           who decides texture residency within --texture-pool-mib: gold\n"
      "                       (= --gold), perceptual (the paper; a walk's default), visible-lru\n"
      "                       (load what is visible, evict the least recently used), screen-size\n"
      "                       (projected-size level, then one uniform bias until it fits); a still\n"
      "                       image (--time, --contact-sheet) is the gold standard's unless --policy says\n"
      "  --mode M             frame-rate: the upload budget holds every frame (default);\n"
      "                       steady: hysteresis, and each decision is applied at once\n"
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
      "  --target-ms T        without it a whole map (14 steps) is refreshed every frame\n"
      "  --texture-formats L  --compare also runs perceptual limited to rgba8 beside them\n"
      "  a managed walk with glossy objects also writes DIR/estimates.jsonl (one line per glossy\n"
      "  object per frame: coverage, q_d, q_e, has_map)\n"
      "  --drop-levels K      keep only levels K..L of every texture resident (a uniform bias)\n"
      "  --mesh-compare LIST  the radiosity mesh at each count under each criterion against the\n"
      "                       full solution (ΔE, JND %%, SSIM), from K poses along the path (--views,\n"
      "                       default 4) or the framing view; DIR/report.html, summary.json, CSV\n"
      "  --pick-criterion     (--mesh-compare N, one count) the order with the lower mean ΔE:\n"
      "                       printed and written to DIR/criterion.json (triage-cook --criterion\n"
      "                       auto reads it)\n"
      "  --contact-sheet      every texture of the pack (the default for texture packs; a scene\n"
      "                       pack's image is its radiosity mesh at --elements, capped by the\n"
      "                       element budget --max-elements)\n"
      "  deprecated, one release: --view contact (--contact-sheet), --view mesh (the default),\n"
      "  --debug-view mip|ids (--view mip|ids)\n"
      "  a flag the chosen mode would ignore is an error (--mode with --compare, --policy with\n"
      "  --mesh-compare, ...)\n"
      "%s",
      kRuntimeOptionsHelp);
}

// Every option of a run: the shared ones (rt) and triage-run's own.
struct Args {
  RuntimeOptions rt;  // the options every program that runs the engine shares (triage/options.h)
  std::string out_dir, view, image;
  float path_time = -1.0f, fps = 30.0f;
  bool frames = false, gold = false, edges = false;
  bool pace = false;  // --pace: each frame of a walk presented no earlier than its path time
  uint64_t drop_levels = 0;
  bool policy_given = false;
  bool compare = false;
  std::vector<uint32_t> mesh_compare;  // --mesh-compare's element counts
  bool pick_criterion = false;         // --pick-criterion: the better order at the one count
  uint32_t mesh_views = 4;
  double pool_fraction = 0.25, compare_seconds = 0;
  std::string compare_variants;
  uint32_t judge_every = 0;  // --compare: Butteraugli's frame step (0: eval::kJudgeEvery)
  double bus_gbps = 1.0;
  // The shared options a run reads often, by their own names.
  const std::string& pack() const { return rt.pack; }
  uint64_t pool_arg() const { return rt.given & kOptTexturePool ? rt.desc.engine.texture_pool_bytes : 0; }
  TexturePolicy policy() const { return rt.desc.policy; }
};

// The options into `a`: -1 to go on, else the exit status (--help: 0; a usage error: 2).
int parse_args(int argc, char** argv, Args& a) {
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    auto value = [&]() -> const char* {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "%s: error: %s needs a value\n", kTool, arg.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    auto number = [&](double lo, double hi, double* out) { return cli::parse_number(value(), lo, hi, out); };
    auto integer = [&](uint64_t lo, uint64_t hi, uint64_t* out) {
      return cli::parse_u64(value(), out) && *out >= lo && *out <= hi;
    };
    // Deprecated (one release): --view contact|mesh, the image of a texture or a scene pack; now
    // --contact-sheet, and a scene pack's mesh by default (--view names what frames show).
    if (arg == "--view" && i + 1 < argc &&
        (std::strcmp(argv[i + 1], "contact") == 0 || std::strcmp(argv[i + 1], "mesh") == 0)) {
      a.view = argv[++i];
      std::fprintf(stderr, "%s: note: --view %s is deprecated: %s\n", kTool, a.view.c_str(),
                   a.view == "contact"
                       ? "use --contact-sheet"
                       : "a scene pack's mesh is the default image (--time T: a still of a path)");
      continue;
    }
    std::string why;
    if (const OptionParse op = parse_runtime_option(argc, argv, &i, &a.rt, &why); op == OptionParse::Taken) {
      continue;
    } else if (op == OptionParse::Error) {
      return cli::usage_error(kTool, why);
    }
    double x = 0;
    uint64_t n = 0;
    if (arg == "--help" || arg == "-h") {
      print_help();
      return 0;
    } else if (arg == "--out") {
      a.out_dir = value();
    } else if (arg == "--contact-sheet") {
      a.view = "contact";
    } else if (arg == "--time") {
      if (!number(0, 1e6, &x)) return cli::usage_error(kTool, "--time must be seconds >= 0");
      a.path_time = float(x);
    } else if (arg == "--drop-levels") {
      if (!integer(0, 16, &a.drop_levels))
        return cli::usage_error(kTool, "--drop-levels must be an integer in 0..16");
    } else if (arg == "--frames") {
      a.frames = true;
    } else if (arg == "--gold") {
      a.gold = true;
    } else if (arg == "--fps") {
      if (!number(1, 240, &x)) return cli::usage_error(kTool, "--fps must be in 1..240");
      a.fps = float(x);
    } else if (arg == "--pace") {
      a.pace = true;
    } else if (arg == "--debug-view") {  // (deprecated: --view mip|ids, one release)
      const std::string v = value();
      if (v != "mip" && v != "ids") return cli::usage_error(kTool, "--debug-view must be mip or ids");
      std::fprintf(stderr, "%s: note: --debug-view is deprecated: use --view %s\n", kTool, v.c_str());
      a.rt.desc.view = v == "mip" ? RendererView::Mip : RendererView::Ids;
      a.rt.given |= kOptView;
    } else if (arg == "--duration") {
      if (!number(0.01, 1e6, &a.compare_seconds))
        return cli::usage_error(kTool, "--duration must be a number of seconds in [0.01, 1e6]");
    } else if (arg == "--pool-fraction") {
      if (!number(1e-3, 1.0, &a.pool_fraction))
        return cli::usage_error(kTool, "--pool-fraction must be a number in [0.001, 1]");
    } else if (arg == "--compare") {
      a.compare = true;
    } else if (arg == "--pick-criterion") {
      a.pick_criterion = true;
    } else if (arg == "--mesh-compare") {
      const std::string list = value();
      a.mesh_compare.clear();
      for (size_t at = 0; at <= list.size();) {
        const size_t comma = std::min(list.find(',', at), list.size());
        if (!cli::parse_u64(list.substr(at, comma - at).c_str(), &n) || n == 0 || n > 0xffffffffull)
          return cli::usage_error(kTool,
                                  "--mesh-compare takes element counts separated by commas, e.g. 2000,5000");
        a.mesh_compare.push_back(uint32_t(n));
        at = comma + 1;
      }
    } else if (arg == "--views") {
      if (!integer(1, 64, &n)) return cli::usage_error(kTool, "--views must be a number of poses in 1..64");
      a.mesh_views = uint32_t(n);
    } else if (arg == "--judge-every") {
      if (!integer(1, 100000, &n))
        return cli::usage_error(kTool, "--judge-every must be a number of frames in 1..100000");
      a.judge_every = uint32_t(n);
    } else if (arg == "--variants") {
      a.compare_variants = value();
      if (a.compare_variants.empty())
        return cli::usage_error(kTool, "--variants needs a list of variant names");
    } else if (arg == "--bus-gb-per-s") {
      if (!number(0.001, 10000, &a.bus_gbps))
        return cli::usage_error(kTool, "--bus-gb-per-s must be in 0.001..10000");
    } else if (arg == "--edges") {
      a.edges = true;
    } else if (arg == "--image") {
      a.image = value();
      if (a.image.empty() || a.image.find('/') != std::string::npos)
        return cli::usage_error(kTool, "--image takes a file name");
    } else {
      return cli::usage_error(kTool, "unknown argument '" + arg + "'");
    }
  }
  a.policy_given = a.rt.given & kOptPolicy;
  return -1;
}

// A shared option the chosen mode would ignore is an error, named (0: none given).
int ignored(const Args& a, uint32_t bits, const char* mode_name) {
  for (uint32_t b = 1; b <= kOptLast; b <<= 1)
    if (a.rt.given & bits & b)
      return cli::usage_error(kTool,
                              std::string(runtime_option_flag(b)) + " has no effect with " + mode_name);
  return 0;
}

// The headless context every mode renders in, its renderer printed; 0 or the exit status.
int open_gl(platform::HeadlessGl& gl) {
  std::string detail;
  if (Error e = gl.create(&detail); e != Error::Ok) return cli::fail(kTool, "EGL", e, detail);
  eval::print_gl_info(gl.info());
  return 0;
}

int mesh_compare_mode(const Args& a) {
  if (int rc = ignored(a, kOptTextureOptions | kOptNoCulling | kOptView,
                       "--mesh-compare (the mesh, not the textures)"))
    return rc;
  if (a.pick_criterion && a.mesh_compare.size() != 1)
    return cli::usage_error(kTool, "--pick-criterion measures one count: --mesh-compare N");
  if (a.compare || a.policy_given || a.gold || a.drop_levels || a.path_time >= 0 ||
      (a.rt.given & (kOptElements | kOptCriterion | kOptMaxElements)))
    return cli::usage_error(
        kTool,
        "--mesh-compare renders each criterion at each count itself: no --compare, "
        "--policy, --gold, --drop-levels, --time, --elements, --criterion or --max-elements");
  platform::HeadlessGl gl;
  if (int rc = open_gl(gl)) return rc;
  eval::MeshCompareOptions mo;
  mo.pack_path = a.pack();
  mo.path_name = a.rt.path;
  mo.out_dir = a.out_dir;
  mo.width = a.rt.desc.width;
  mo.height = a.rt.desc.height;
  mo.counts = a.mesh_compare;
  mo.views = a.mesh_views;
  if (!a.pick_criterion) return eval::run_mesh_compare(mo, gl.info());
  std::vector<eval::MeshCompareRow> rows;
  if (int rc = eval::run_mesh_compare(mo, gl.info(), &rows); rc != 0) return rc;
  return eval::write_criterion_pick(rows, a.out_dir);
}

int compare_mode(const Args& a) {
  if (a.policy_given || a.gold || a.drop_levels || (a.rt.given & kOptView) || a.path_time >= 0 ||
      (a.rt.given & kOptEnvmapPolicy) || !a.rt.desc.envmaps)
    return cli::usage_error(kTool,
                            "--compare runs every policy itself: no --policy, --gold, --drop-levels, "
                            "--view, --time, --envmap-policy or --no-envmaps");
  // Each variant's mode and the engine's readers are the comparison's own.
  if (int rc = ignored(a, kOptMode | kOptIoWorkers, "--compare (it runs each variant's mode itself)"))
    return rc;
  if (a.rt.given & (kOptElements | kOptCriterion | kOptMaxElements | kOptNoCulling))
    return cli::usage_error(kTool,
                            "--compare walks the pack's default mesh, culled: no --elements, "
                            "--criterion, --max-elements or --no-culling");
  platform::HeadlessGl gl;
  if (int rc = open_gl(gl)) return rc;
  eval::CompareOptions co;
  co.pack_path = a.pack();
  co.path_name = a.rt.path;
  co.out_dir = a.out_dir;
  co.frame = a.rt.desc;
  co.frame.finish_frames = true;  // each variant's frame timed on its own, its GPU work in it
  co.fps = a.fps;
  co.pool_bytes = a.pool_arg();
  co.pool_fraction = a.pool_fraction;
  co.duration = float(a.compare_seconds);
  co.all_frames = a.frames;
  co.variants = a.compare_variants;
  co.judge_every = a.judge_every;
  co.pace = a.pace;
  co.bus_bytes_per_s = a.bus_gbps * 1e9;
  return eval::run_compare(co, gl.info());
}

// What a scene run (still image or walk) reports and writes beside its own figures.
struct Output {
  nlohmann::json summary;
  std::vector<uint8_t> rgba;
  std::string written;     // the last file written (printed)
  uint32_t io_errors = 0;  // texture reads that failed during a walk: named at the end, exit non-zero
  Error io_error = Error::Ok;
  std::string io_error_texture;
};

int write_image(const Args& a, const Output& out, const std::string& path) {
  std::string detail;
  if (Error e =
          platform::write_png(path, int(a.rt.desc.width), int(a.rt.desc.height), 4, out.rgba.data(), &detail);
      e != Error::Ok)
    return cli::fail(kTool, path, e, detail);
  return 0;
}

// What a frame draws: culled or not, edges, the debug view (--view).
gpu::ResidencyController::Draw draw_of(const Args& a) {
  return {a.rt.desc.culling, a.edges, gpu::debug_view(a.rt.desc.view)};
}

// One frame of a fixed residency (the gold standard's, or a uniform bias): the path's pose at
// --time (or its start), else the framing view.
int still_image(const Args& a, gpu::Runtime& rt, int32_t path, Output& out) {
  const gpu::EnvMapController& env = rt.residency().envmaps();
  if (a.rt.desc.envmaps) {
    out.summary["glossy_objects"] = env.glossy_count();
    out.summary["envmap_slots"] = rt.engine().envmap_slots().limit();
  }
  const CameraPose pose =
      path >= 0 ? rt.path_pose(uint32_t(path), std::max(0.0f, a.path_time)) : CameraPose{};
  if (Error e = rt.prime(path >= 0 ? &pose : nullptr); e != Error::Ok)  // the environment maps
    return cli::fail(kTool, "environment maps", e);
  const uint64_t t0 = platform::monotonic_ns();
  gpu::ResidencyFrame rf;
  gpu::SceneStats st;
  if (Error e = rt.frame(path >= 0 ? &pose : nullptr, draw_of(a), &rf, &st); e != Error::Ok)
    return cli::fail(kTool, "the frame", e);
  const double ms = double(platform::monotonic_ns() - t0) / 1e6;
  if (Error e = rt.target().read_rgba(out.rgba); e != Error::Ok) return cli::fail(kTool, "read-back", e);
  out.written = a.out_dir + "/" + (a.image.empty() ? std::string("mesh.png") : a.image);
  if (int rc = write_image(a, out, out.written)) return rc;
  out.summary["image"] = out.written.substr(a.out_dir.size() + 1);
  out.summary["triangles"] = st.triangles;
  out.summary["objects_culled"] = st.objects_culled;
  out.summary["render_ms"] = ms;
  std::printf("radiosity mesh: %u of %u elements (%u triangles), rendered in %.1f ms\n",
              rt.scene().elements_shown(), rt.scene().elements_full(), st.triangles, ms);
  return 0;
}

// The walkthrough: every frame timed, optionally written. With a policy and --time T, the walk
// runs up to T (the residency there depends on the way there) and writes that frame only.
int walk(const Args& a, gpu::Runtime& rt, int32_t path, bool managed, Output& out) {
  const PackReader& pack = rt.pack();
  gpu::SceneGpu& scene = rt.scene();
  gpu::ResidencyController& residency = rt.residency();
  EngineCore& engine = rt.engine();
  const float fps = a.fps;
  const float duration = path_duration(pack.path_keys(uint32_t(path)), pack.path_key_count(uint32_t(path)));
  const bool one_frame = a.path_time >= 0;
  const uint32_t nframes = one_frame ? uint32_t(std::floor(std::min(a.path_time, duration) * fps)) + 1
                                     : uint32_t(std::floor(duration * fps)) + 1;
  if (a.frames) {
    if (Error e = platform::make_directories(a.out_dir + "/frames"); e != Error::Ok)
      return cli::fail(kTool, a.out_dir + "/frames", e);
  }
  std::vector<uint32_t> shown;  // textures the scene shows: one level column each
  for (uint32_t t = 0; t < pack.texture_count(); ++t)
    if (scene.streamer().used(t)) shown.push_back(t);
  std::string csv =
      "frame,time_s,frame_ms,triangles,objects_drawn,objects_culled,manager_ms,treat_ms,estimate_ms,"
      "allocator_ms,stream_ms,id_pass_ms,decided,uploaded_bytes,read_bytes,resident_bytes,Q,gap_bound,"
      "env_steps,env_allowance,env_maps_completed,env_maps_shown,env_slots_used,env_ms,pump_ms,io_busy_"
      "ms,upload_busy_ms,io_errors,manager_cpu_ms,treat_cpu_ms,estimate_cpu_ms,allocator_cpu_ms,stream_cpu_"
      "ms,"
      "pump_cpu_ms,latency_samples,visible_textures,below_wanted,view_samples,view_visible,view_below,view_"
      "probe_ms,idle_ms,idle_cpu_ms,idle_late_ms,map_age";
  for (uint32_t t : shown) {
    std::string name = pack.texture(t).name;
    std::replace(name.begin(), name.end(), ',', '_');
    csv += ",level:" + name;
  }
  csv += "\n";
  eval::WalkStats ws;
  ws.reserve(nframes);
  std::string estimates;  // DIR/estimates.jsonl: one line per glossy object per frame
  std::string detail;
  const CameraPose first = rt.path_pose(uint32_t(path), 0.0f);
  if (Error e = rt.prime(&first); e != Error::Ok) return cli::fail(kTool, "texture manager", e);
  const uint64_t walk_start = platform::monotonic_ns();
  for (uint32_t f = 0; f < nframes; ++f) {
    const float t = float(f) / fps;
    const uint64_t t0 = platform::monotonic_ns();
    gpu::ResidencyFrame rf;
    gpu::SceneStats st;
    const CameraPose pose = rt.path_pose(uint32_t(path), t);
    if (Error e = rt.frame(&pose, draw_of(a), &rf, &st); e != Error::Ok)
      return cli::fail(kTool, "texture manager", e);
    const double ms = double(platform::monotonic_ns() - t0) / 1e6;
    if (a.pace && f + 1 < nframes) {  // the display's pace: frame f + 1 no earlier than (f + 1)/F s
      // after frame 0, the streaming going on in the wait
      const uint64_t due = walk_start + uint64_t(double(f + 1) / double(fps) * 1e9);
      if (Error e = rt.pace(due, &rf); e != Error::Ok) return cli::fail(kTool, "texture manager", e);
    }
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
    std::snprintf(line, sizeof line, ",%u,%u,%u,%u,%u,%.4f,%.4f,%.4f,%.4f,%u", rf.env.steps, rf.env.allowance,
                  rf.env.maps_completed, rf.env.maps_shown, rf.env.slots_used, rf.env.ms, rf.pump_ms,
                  rf.io_busy_ms, rf.upload_busy_ms, rf.stream.io_errors);
    csv += line;
    std::snprintf(line, sizeof line, ",%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%u,%u,%u", rf.manager_cpu_ms,
                  rf.treat_cpu_ms, rf.estimate_cpu_ms, rf.allocator_cpu_ms, rf.stream_cpu_ms, rf.pump_cpu_ms,
                  rf.latency_samples, rf.visible_textures, rf.below_wanted);
    csv += line;
    std::snprintf(line, sizeof line, ",%u,%u,%u,%.4f,%.4f,%.4f,%.4f,%d", rf.view_samples, rf.view_visible,
                  rf.view_below, rf.view_probe_ms, rf.idle_ms, rf.idle_cpu_ms, rf.idle_late_ms,
                  rf.treated ? int(rf.treated_map_age) : -1);
    csv += line;
    for (uint32_t tex : shown) {
      csv += ',';
      csv += std::to_string(scene.streamer().resident_first(tex));
    }
    csv += "\n";
    if (a.frames || (one_frame && f + 1 == nframes)) {
      if (Error e = rt.target().read_rgba(out.rgba); e != Error::Ok) return cli::fail(kTool, "read-back", e);
      char name[32];
      std::snprintf(name, sizeof name, "/frames/%05u.png", f);
      out.written = one_frame && !a.frames
                        ? a.out_dir + "/" + (a.image.empty() ? std::string("mesh.png") : a.image)
                        : a.out_dir + name;
      if (int rc = write_image(a, out, out.written)) return rc;
    }
    if (f % 30 == 0 || f + 1 == nframes)
      std::fprintf(stderr, "\r[walk %s, %s] frame %u/%u, %.1f ms, %.1f MiB resident   ",
                   pack.path_name(uint32_t(path)), policy_name(a.policy()), f + 1, nframes, ms,
                   double(rf.resident_bytes) / 1048576.0);
  }
  std::fprintf(stderr, "\n");
  const std::string csv_path = a.out_dir + "/frames.csv";
  if (Error e = platform::write_file_atomic(csv_path, csv.data(), csv.size(), &detail); e != Error::Ok)
    return cli::fail(kTool, csv_path, e, detail);
  if (managed && residency.envmaps().glossy_count()) {
    const std::string est_path = a.out_dir + "/estimates.jsonl";
    if (Error e = platform::write_file_atomic(est_path, estimates.data(), estimates.size(), &detail);
        e != Error::Ok)
      return cli::fail(kTool, est_path, e, detail);
  }
  nlohmann::json& s = out.summary;
  const gpu::EnvMapController& em = residency.envmaps();
  s["glossy_objects"] = em.glossy_count();
  s["envmap_policy"] = gpu::envmap_policy_name(em.options().policy);
  s["envmap_slots"] = engine.envmap_slots().limit();
  s["envmap_slots_peak"] = engine.envmap_slots().peak();
  s["target_ms"] = a.rt.desc.target_ms;
  s["deterministic"] = a.rt.desc.deterministic;
  const gpu::RuntimeDesc& ran = rt.desc();  // what the walk ran with, its defaults resolved
  s["finish_frames"] = ran.residency.finish_frames;
  s["paced"] = a.pace;  // frames waited for their path time (--pace)
  s["io_workers"] = engine.desc().io_workers;
  s["upload_thread"] = scene.streamer().uploader().threaded();
  s["copy_image"] = scene.streamer().copy_image();
  if (!scene.streamer().why_inline().empty()) s["upload_inline_because"] = scene.streamer().why_inline();
  s["env_maps_completed"] = ws.env_maps_completed;
  s["frames_over_target"] = a.rt.desc.target_ms > 0 ? eval::count_over(ws.frame_ms, a.rt.desc.target_ms) : 0;
  s["path"] = pack.path_name(uint32_t(path));
  s["fps_of_path_time"] = fps;
  s["frames"] = nframes;
  s["frame_ms_median"] = eval::percentile(ws.frame_ms, 0.5);
  s["frame_ms_p95"] = eval::percentile(ws.frame_ms, 0.95);
  s["culling"] = ran.residency.culling;
  s["mode"] = mode_name(a.rt.desc.mode);
  s["texture_pool_bytes"] = residency.init_pool_bytes();
  s["upload_bytes_per_frame"] = engine.upload().limit();
  s["resident_peak_bytes"] = ws.resident_peak;
  s["budget_violations"] = ws.violations;
  s["upload_bytes_total"] = ws.upload_total;
  s["read_bytes_total"] = ws.read_total;
  s["decisions"] = ws.decisions;
  s["allocator_ms_median"] = eval::percentile(ws.allocator_ms, 0.5);
  s["allocator_ms_max"] =
      ws.allocator_ms.empty() ? 0.0 : *std::max_element(ws.allocator_ms.begin(), ws.allocator_ms.end());
  s["treat_ms_median"] = eval::percentile(ws.treat_ms, 0.5);
  s["manager_ms_median"] = eval::percentile(ws.manager_ms, 0.5);
  s["manager_ms_p95"] = eval::percentile(ws.manager_ms, 0.95);
  s["gap_bound_max"] = ws.gap_max;
  eval::add_texture_timing(s, ws, double(engine.desc().allocator_slice_us) / 1000.0,
                           residency.latency_histogram(), residency.view_latency());
  s["id_map"] = {residency.id_map().width(), residency.id_map().height()};
  s["predict_frames"] = ran.prediction.frames_ahead;
  s["guard_band"] = ran.prediction.fov_scale;
  s["coverage_history"] = ran.residency.coverage_history;
  s["hidden_recency"] = ran.residency.hidden_recency;
  s["id_map_every"] = ran.residency.id_map_interval;
  if (!one_frame) out.written = csv_path;
  if (ws.io_errors) {
    out.io_errors = ws.io_errors;
    out.io_error = ws.first_io_error;
    out.io_error_texture = pack.texture(ws.first_io_error_texture).name;
  }
  std::printf("walk %s: %u frames, median %.2f ms, p95 %.2f ms per frame\n", pack.path_name(uint32_t(path)),
              nframes, eval::percentile(ws.frame_ms, 0.5), eval::percentile(ws.frame_ms, 0.95));
  return 0;
}

// A scene pack's still image or walk, or a texture pack's contact sheet.
int scene_mode(Args a) {
  // A walk without --policy, --gold or --drop-levels is managed by the shared default
  // (perceptual, as triage-view and the game loop have it): `--path walk --texture-pool-mib 4`
  // walks within 4 MiB. A still image (--time, --contact-sheet) stays the gold standard's.
  const std::string& path_name = a.rt.path;
  if (!a.policy_given && !a.gold && !a.drop_levels && !path_name.empty() && a.path_time < 0 && a.view.empty())
    a.policy_given = true;
  TexturePolicy policy = a.policy_given ? a.policy() : TexturePolicy::Gold;
  if (a.policy_given && policy == TexturePolicy::Gold) a.gold = true;
  if (a.gold) {
    if (a.policy_given && policy != TexturePolicy::Gold)
      return cli::usage_error(kTool, "--gold contradicts --policy " + std::string(policy_name(policy)));
    policy = TexturePolicy::Gold;
  }
  a.rt.desc.policy = policy;
  const bool managed = a.policy_given && policy != TexturePolicy::Gold;
  if (managed && path_name.empty())
    return cli::usage_error(kTool, "--policy needs a walkthrough (--path NAME)");
  if (a.drop_levels && managed)
    return cli::usage_error(kTool, "--drop-levels is a residency of its own: no --policy");
  // The pool the policies are held to. Gold and the fixed-residency views keep their
  // textures resident at once: the engine's pool is lifted for them and the nominal pool
  // is only measured against.
  const std::string& pack_path = a.pack();
  const uint64_t pool_arg = a.pool_arg();
  const uint64_t nominal_pool = pool_arg ? pool_arg : EngineLimits::kDefaultTexturePoolBytes;
  EngineDesc desc;
  desc.texture_pool_bytes = managed ? nominal_pool : pool_arg && !a.gold ? pool_arg : 1ull << 30;
  desc.upload_bytes_per_frame = a.rt.desc.engine.upload_bytes_per_frame;
  desc.io_workers = a.rt.desc.engine.io_workers;
  desc.upload_on_frame_thread = a.rt.desc.engine.upload_on_frame_thread;
  desc.max_elements = a.rt.desc.engine.max_elements;
  // Environment maps: the policies are held to --envmap-slots (default 8); the gold standard
  // and the fixed-residency views give every glossy object its map unless slots are given.
  const uint32_t slots = a.rt.desc.engine.envmap_slots;
  desc.envmap_slots = slots ? slots : managed ? 0u : EngineLimits::kMaxEnvmapSlots;
  {
    eval::PackProbe probe;  // what the pack is, before a context is made for it
    std::string what;
    if (Error e = probe.open(pack_path, &what); e != Error::Ok) return cli::fail(kTool, what, e);
    if (a.view.empty()) a.view = probe.pack.has_radiosity() ? "mesh" : "contact";
  }
  if (!path_name.empty() && a.view != "mesh")
    return cli::usage_error(kTool, "--path needs a pack with a radiosity mesh");
  if (Error e = platform::make_directories(a.out_dir); e != Error::Ok)
    return cli::fail(kTool, a.out_dir, e, "cannot create the output directory");
  platform::HeadlessGl gl;
  if (int rc = open_gl(gl)) return rc;
  std::string detail;
  const uint32_t format_mask = a.rt.desc.format_mask;
  Output out;
  nlohmann::json& summary = out.summary;
  summary = {{"scene", eval::pack_stem(pack_path)},
             {"pack", pack_path},
             {"renderer", gl.info().renderer},
             {"gl_vendor", gl.info().vendor},
             {"gl_version", gl.info().version},
             {"egl_platform", gl.info().egl_platform},
             {"width", a.rt.desc.width},
             {"height", a.rt.desc.height},
             {"view", view_name(a.rt.desc.view)},  // what the frames show (--view)
             {"contact_sheet", a.view == "contact"}};
  const GpuMemory* gpu = nullptr;
  const PackReader* pk = nullptr;
  EngineCore engine;  // the contact sheet's (a texture pack has no frame to run)
  platform::FileSource source;
  PackReader pack;
  gpu::Runtime rt;
  if (a.view == "contact") {
    if (Error e = engine.init(desc, platform::monotonic_clock()); e != Error::Ok)
      return cli::fail(kTool, "engine description", e);
    if (Error e = source.open(pack_path); e != Error::Ok) return cli::fail(kTool, pack_path, e);
    if (Error e = pack.open(source, engine.persistent_arena(), engine.desc()); e != Error::Ok)
      return cli::fail(kTool, pack_path, e);
    summary["textures"] = pack.texture_count();
    summary["texture_pool_bytes"] = engine.texture_pool().limit();
    eval::ContactSheetResult sheet;
    if (Error e = eval::render_contact_sheet(engine, pack, int(a.rt.desc.width), int(a.rt.desc.height), sheet,
                                             &detail);
        e != Error::Ok)
      return cli::fail(kTool, pack_path, e, detail);
    out.rgba = std::move(sheet.rgba);
    out.written = a.out_dir + "/" + (a.image.empty() ? std::string("contact.png") : a.image);
    if (int rc = write_image(a, out, out.written)) return rc;
    summary["image"] = out.written.substr(a.out_dir.size() + 1);
    summary["textures_drawn"] = sheet.textures_drawn;
    summary["streamed_bytes"] = sheet.streamed_bytes;
    summary["stream_ms"] = sheet.stream_ms;
    summary["render_ms"] = sheet.render_ms;
    std::printf("%u textures streamed (%.1f MiB resident, %.1f MiB read) in %.1f ms; rendered in %.1f ms\n",
                sheet.textures_drawn, double(sheet.resident_bytes) / 1048576.0,
                double(sheet.streamed_bytes) / 1048576.0, sheet.stream_ms, sheet.render_ms);
    gpu = &engine.gpu();
    pk = &pack;
  } else {
    gpu::RuntimeDesc rd = gpu::runtime_desc(a.rt.renderer_desc());  // (the policy resolved above)
    rd.engine = desc;  // the pool lifted for a fixed residency, the slots for every map
    rd.drop_levels = a.gold ? 0 : uint32_t(a.drop_levels);
    rd.residency.pool_bytes = nominal_pool;
    const bool walking = !path_name.empty() && !(a.path_time >= 0 && !managed);
    if (!walking) rd.residency.finish_frames = true;  // a still image is timed with its GPU work
    // A walk measures what the player had on screen: latency and pop from the frame's own view.
    if (walking) rd.residency.view_probe = true;
    if (Error e = rt.open(rd, &detail); e != Error::Ok) return cli::fail(kTool, pack_path, e, detail);
    gpu::SceneGpu& scene = rt.scene();
    summary["textures"] = rt.pack().texture_count();
    summary["texture_pool_bytes"] = rt.engine().texture_pool().limit();
    summary["elements_shown"] = scene.elements_shown();
    summary["elements_full"] = scene.elements_full();
    summary["element_budget"] = rt.engine().elements().limit();
    summary["objects"] = scene.object_count();
    // Every level of every texture is resident (the gold standard's residency) until the
    // texture manager chooses sub-pyramids; --gold says so explicitly and lifts the pool.
    summary["residency"] = managed ? "managed" : a.drop_levels && !a.gold ? "uniform-drop" : "gold";
    summary["policy"] = managed || a.gold || !a.drop_levels ? policy_name(policy) : "uniform-drop";
    summary["dropped_levels"] = a.gold ? 0 : a.drop_levels;
    summary["vertex_buffer_bytes"] = scene.vertex_buffer_bytes();
    int32_t path = -1;
    if (!path_name.empty() || rt.pack().path_count() > 0) {
      path = path_name.empty() ? 0 : rt.pack().find_path(path_name.c_str());
      if (path < 0)
        return cli::fail(kTool, pack_path, Error::InvalidArgument,
                         "no camera path named '" + path_name + "'");
    }
    if (int rc = walking ? walk(a, rt, path, managed, out) : still_image(a, rt, path, out)) return rc;
    gpu = &rt.engine().gpu();
    pk = &rt.pack();
    if (!summary.contains("resident_peak_bytes"))
      summary["resident_peak_bytes"] = rt.engine().texture_pool().peak();
  }
  if (!summary.contains("resident_peak_bytes")) summary["resident_peak_bytes"] = engine.texture_pool().peak();
  summary["gpu_bytes_peak"] = gpu->peak();
  summary["texture_formats"] = eval::texture_formats_json(*pk);
  summary["texture_formats_used"] = eval::texture_formats_json(*pk, format_mask & gpu::texture_format_mask());
  summary["gpu_bytes_limit"] = gpu->limit();
  summary["gpu_budgets"] = eval::gpu_budgets_json(*gpu);
  const std::string text = summary.dump(2) + "\n";
  const std::string json_path = a.out_dir + "/summary.json";
  if (Error e = platform::write_file_atomic(json_path, text.data(), text.size(), &detail); e != Error::Ok)
    return cli::fail(kTool, json_path, e, detail);
  std::printf("wrote %s and %s\n", out.written.c_str(), json_path.c_str());
  if (out.io_errors)  // every frame was rendered and written; the reads that failed are named
    return cli::fail(kTool, pack_path, out.io_error,
                     std::to_string(out.io_errors) +
                         " texture read(s) failed during the walk, the first for '" + out.io_error_texture +
                         "'; the frames used what was resident (summary.json: io_errors)");
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  triage::platform::remove_temporaries_on_signal();  // an interrupted run leaves no temporary
  Args a;
  if (int rc = parse_args(argc, argv, a); rc >= 0) return rc;
  if (a.pack().empty()) return cli::usage_error(kTool, "no pack given (--pack P)");
  if (a.out_dir.empty()) return cli::usage_error(kTool, "no output directory given (--out DIR)");
  if (std::string why; !cli::writable(a.out_dir, true, &why))  // before a minute of rendering
    return cli::fail(kTool, a.out_dir, Error::FileWriteFailed, "--out: " + why);
  if (!a.mesh_compare.empty()) return mesh_compare_mode(a);
  if (a.pick_criterion)
    return cli::usage_error(kTool, "--pick-criterion goes with --mesh-compare N (one count)");
  if (a.judge_every && !a.compare) return cli::usage_error(kTool, "--judge-every goes with --compare");
  if (a.compare) return compare_mode(a);
  return scene_mode(std::move(a));
}
