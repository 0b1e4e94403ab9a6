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
#include "contact_sheet.h"
#include "scene_gpu.h"
#include "triage/engine_core.h"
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
      "  renders the pack headless (EGL, no window); prints the GL renderer.\n"
      "  --path NAME          walk the camera path: F frames per second of path time (30), each\n"
      "                       timed; DIR/frames.csv and DIR/summary.json; --frames also writes\n"
      "                       DIR/frames/NNNNN.png; --time T renders the one frame at T instead\n"
      "  --gold               every level of every texture resident, no budget (the reference)\n"
      "  --drop-levels K      keep only levels K..L of every texture resident (a uniform bias)\n"
      "  --view mesh          the radiosity mesh at N elements (default: the pack's), capped by\n"
      "                       the element budget --max-elements (the default for scene packs)\n"
      "  --view contact       every texture of the pack (the default for texture packs)\n");
}

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, size_t(std::lround(q * double(v.size() - 1))))];
}
}  // namespace

int main(int argc, char** argv) {
  std::string pack_path, out_dir, view, image, path_name;
  float path_time = -1.0f, fps = 30.0f;
  bool frames = false, gold = false, culling = true;
  uint64_t width = 1024, height = 768, pool_mib = 0, elements = 0, max_elements = 0, drop_levels = 0;
  int criterion = -1;
  bool edges = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> const char* {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "%s: error: %s needs a value\n", kTool, a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--help" || a == "-h") {
      print_help();
      return 0;
    } else if (a == "--pack") {
      pack_path = value();
    } else if (a == "--out") {
      out_dir = value();
    } else if (a == "--width") {
      if (!cli::parse_u64(value(), &width) || width < 16 || width > 8192)
        return cli::usage_error(kTool, "--width must be an integer in 16..8192");
    } else if (a == "--height") {
      if (!cli::parse_u64(value(), &height) || height < 16 || height > 8192)
        return cli::usage_error(kTool, "--height must be an integer in 16..8192");
    } else if (a == "--texture-pool-mib") {
      if (!cli::parse_u64(value(), &pool_mib) || pool_mib < 1 ||
          pool_mib > (EngineLimits::kMaxTexturePoolBytes >> 20))
        return cli::usage_error(kTool, "--texture-pool-mib must be an integer in 1.." +
                                           std::to_string(EngineLimits::kMaxTexturePoolBytes >> 20));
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
    } else if (a == "--path") {
      path_name = value();
    } else if (a == "--time") {
      char* end = nullptr;
      const char* v = value();
      path_time = std::strtof(v, &end);
      if (!end || *end || !(path_time >= 0) || path_time > 1e6f)
        return cli::usage_error(kTool, "--time must be seconds >= 0");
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
      char* end = nullptr;
      const char* v = value();
      fps = std::strtof(v, &end);
      if (!end || *end || !(fps >= 1 && fps <= 240))
        return cli::usage_error(kTool, "--fps must be in 1..240");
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
  if (pack_path.empty()) return cli::usage_error(kTool, "no pack given (--pack P)");
  if (out_dir.empty()) return cli::usage_error(kTool, "no output directory given (--out DIR)");

  EngineDesc desc;
  // These views keep every texture fully resident at once: give the pool room by default.
  desc.texture_pool_bytes = pool_mib && !gold ? pool_mib << 20 : 1ull << 30;
  desc.max_elements = uint32_t(max_elements);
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
  std::printf("GL_VENDOR:   %s\nGL_RENDERER: %s\nGL_VERSION:  %s\nEGL platform: %s\n",
              gl.info().vendor.c_str(), gl.info().renderer.c_str(), gl.info().version.c_str(),
              gl.info().egl_platform.c_str());

  if (view.empty()) view = pack.has_radiosity() ? "mesh" : "contact";
  if (!path_name.empty() && view != "mesh")
    return cli::usage_error(kTool, "--path needs a pack with a radiosity mesh");
  std::string scene_name = pack_path.substr(pack_path.find_last_of('/') + 1);  // the pack's file stem
  if (scene_name.size() > 5 && scene_name.compare(scene_name.size() - 5, 5, ".pack") == 0)
    scene_name.resize(scene_name.size() - 5);
  nlohmann::json summary = {
      {"scene", scene_name},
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
  auto write_image = [&](const std::string& path) -> int {
    if (Error e = platform::write_png(path, int(width), int(height), 4, rgba.data(), &detail); e != Error::Ok)
      return cli::fail(kTool, path, e, detail);
    return 0;
  };
  if (view == "contact") {
    run::ContactSheetResult sheet;
    if (Error e = run::render_contact_sheet(engine, pack, int(width), int(height), sheet, &detail);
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
    run::SceneGpu scene;
    if (Error e = scene.load(engine, pack, uint32_t(elements), criterion, &detail,
                             gold ? 0 : uint32_t(drop_levels));
        e != Error::Ok)
      return cli::fail(kTool, pack_path, e, detail);
    platform::RenderTarget target;
    if (Error e = target.create(int(width), int(height)); e != Error::Ok)
      return cli::fail(kTool, "render target", e);
    target.bind();
    summary["elements_shown"] = scene.elements_shown();
    summary["elements_full"] = scene.elements_full();
    summary["element_budget"] = engine.elements().limit();
    summary["objects"] = scene.object_count();
    // Every level of every texture is resident (the gold standard's residency) until the
    // texture manager chooses sub-pyramids; --gold says so explicitly and lifts the pool.
    summary["residency"] = drop_levels && !gold ? "uniform-drop" : "gold";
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
      return keys ? run::path_view_projection(evaluate_path(keys, nkeys, keys[0].t + t), scene.bounds(),
                                              aspect)
                  : run::framing_view_projection(scene.bounds(), aspect);
    };
    if (path_name.empty() || path_time >= 0) {
      // One frame: the path's pose at --time (or its start), else the framing view.
      const uint64_t t0 = platform::monotonic_ns();
      const run::SceneStats st = scene.draw(vp_at(std::max(0.0f, path_time)), culling, edges);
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
      // The walkthrough: every frame timed, optionally written.
      const float duration = path_duration(keys, nkeys);
      const uint32_t nframes = uint32_t(std::floor(duration * fps)) + 1;
      if (frames) {
        if (Error e = platform::make_directories(out_dir + "/frames"); e != Error::Ok)
          return cli::fail(kTool, out_dir + "/frames", e);
      }
      std::string csv = "frame,time_s,frame_ms,triangles,objects_drawn,objects_culled\n";
      std::vector<double> times;
      times.reserve(nframes);
      for (uint32_t f = 0; f < nframes; ++f) {
        const float t = float(f) / fps;
        const uint64_t t0 = platform::monotonic_ns();
        engine.begin_frame();
        const run::SceneStats st = scene.draw(vp_at(t), culling, edges);
        engine.end_frame();
        glFinish();
        const double ms = double(platform::monotonic_ns() - t0) / 1e6;
        times.push_back(ms);
        char line[160];
        std::snprintf(line, sizeof line, "%u,%.4f,%.3f,%u,%u,%u\n", f, double(t), ms, st.triangles,
                      st.objects_drawn, st.objects_culled);
        csv += line;
        if (frames) {
          if (Error e = target.read_rgba(rgba); e != Error::Ok) return cli::fail(kTool, "read-back", e);
          char name[32];
          std::snprintf(name, sizeof name, "/frames/%05u.png", f);
          if (int rc = write_image(out_dir + name)) return rc;
        }
        if (f % 30 == 0 || f + 1 == nframes)
          std::fprintf(stderr, "\r[walk %s] frame %u/%u, %.1f ms   ", pack.path_name(uint32_t(path)), f + 1,
                       nframes, ms);
      }
      std::fprintf(stderr, "\n");
      const std::string csv_path = out_dir + "/frames.csv";
      if (Error e = platform::write_file_atomic(csv_path, csv.data(), csv.size(), &detail); e != Error::Ok)
        return cli::fail(kTool, csv_path, e, detail);
      summary["path"] = pack.path_name(uint32_t(path));
      summary["fps_of_path_time"] = fps;
      summary["frames"] = nframes;
      summary["frame_ms_median"] = percentile(times, 0.5);
      summary["frame_ms_p95"] = percentile(times, 0.95);
      summary["culling"] = culling;
      written = csv_path;
      std::printf("walk %s: %u frames, median %.2f ms, p95 %.2f ms per frame\n",
                  pack.path_name(uint32_t(path)), nframes, percentile(times, 0.5), percentile(times, 0.95));
    }
  }
  summary["resident_peak_bytes"] = engine.texture_pool().peak();
  const std::string text = summary.dump(2) + "\n";
  const std::string json_path = out_dir + "/summary.json";
  if (Error e = platform::write_file_atomic(json_path, text.data(), text.size(), &detail); e != Error::Ok)
    return cli::fail(kTool, json_path, e, detail);
  const std::string& png = written;
  std::printf("wrote %s and %s\n", png.c_str(), json_path.c_str());
  return 0;
}
