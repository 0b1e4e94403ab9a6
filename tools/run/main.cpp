// triage-run: the headless runner. Opens a GLES 3 context with no window, loads a pack
// into the engine's arenas and renders it: the radiosity mesh of a scene pack, or a contact
// sheet of a texture pack. Walkthroughs over scenes build on it.
#include <cstdio>
#include <string>

#include <nlohmann/json.hpp>

#include "../cli.h"
#include "contact_sheet.h"
#include "mesh_view.h"
#include "triage/engine_core.h"
#include "triage/pack_reader.h"
#include "triage/platform/clock.h"
#include "triage/platform/egl_context.h"
#include "triage/platform/file.h"
#include "triage/platform/png.h"

using namespace triage;

namespace {
constexpr const char* kTool = "triage-run";

void print_help() {
  std::printf(
      "usage: triage-run --pack P --out DIR [--width W] [--height H] [--texture-pool-mib M]\n"
      "                  [--view contact|mesh] [--elements N] [--criterion photometric|perceptual]\n"
      "                  [--max-elements N] [--edges] [--image NAME.png] [--path NAME] [--time T]\n"
      "  renders the pack headless (EGL, no window) and writes DIR/<image> and DIR/summary.json;\n"
      "  prints the GL renderer. --view mesh (the default for a pack with a radiosity mesh)\n"
      "  draws the radiosity mesh at N elements (default: the pack's), capped by the element\n"
      "  budget --max-elements, from the pose of camera path NAME at time T (default: the pack's\n"
      "  first path at 0 s; a pack without paths is framed from +z); --view contact (the default\n"
      "  otherwise) draws every texture.\n");
}
}  // namespace

int main(int argc, char** argv) {
  std::string pack_path, out_dir, view, image, path_name;
  float path_time = 0.0f;
  uint64_t width = 1024, height = 768, pool_mib = 0, elements = 0, max_elements = 0;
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
  desc.texture_pool_bytes = pool_mib ? pool_mib << 20 : 1ull << 30;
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
  if (image.empty()) image = view + ".png";
  run::ContactSheetResult sheet;
  run::MeshViewResult meshr;
  const std::vector<uint8_t>* rgba = nullptr;
  if (view == "mesh") {
    run::MeshViewOptions mo;
    mo.width = int(width);
    mo.height = int(height);
    mo.elements = uint32_t(elements);
    mo.criterion = criterion;
    mo.edges = edges;
    if (!path_name.empty() || pack.path_count() > 0) {
      const int32_t p = path_name.empty() ? 0 : pack.find_path(path_name.c_str());
      if (p < 0)
        return cli::fail(kTool, pack_path, Error::InvalidArgument,
                         "no camera path named '" + path_name + "'");
      mo.use_camera = true;
      mo.camera = evaluate_path(pack.path_keys(uint32_t(p)), pack.path_key_count(uint32_t(p)),
                                pack.path_keys(uint32_t(p))[0].t + path_time);
    }
    if (Error e = run::render_mesh_view(engine, pack, mo, meshr, &detail); e != Error::Ok)
      return cli::fail(kTool, pack_path, e, detail);
    rgba = &meshr.rgba;
  } else {
    if (Error e = run::render_contact_sheet(engine, pack, int(width), int(height), sheet, &detail);
        e != Error::Ok)
      return cli::fail(kTool, pack_path, e, detail);
    rgba = &sheet.rgba;
  }
  const std::string png = out_dir + "/" + image;
  if (Error e = platform::write_png(png, int(width), int(height), 4, rgba->data(), &detail); e != Error::Ok)
    return cli::fail(kTool, png, e, detail);

  nlohmann::json summary = {
      {"pack", pack_path},
      {"renderer", gl.info().renderer},
      {"gl_vendor", gl.info().vendor},
      {"gl_version", gl.info().version},
      {"egl_platform", gl.info().egl_platform},
      {"width", width},
      {"height", height},
      {"view", view},
      {"image", image},
      {"textures", pack.texture_count()},
      {"texture_pool_bytes", engine.texture_pool().limit()},
      {"resident_peak_bytes", engine.texture_pool().peak()},
  };
  if (view == "mesh") {
    summary["elements_shown"] = meshr.elements_shown;
    summary["elements_full"] = meshr.elements_full;
    summary["element_budget"] = engine.elements().limit();
    summary["triangles"] = meshr.triangles;
    summary["render_ms"] = meshr.render_ms;
  } else {
    summary["textures_drawn"] = sheet.textures_drawn;
    summary["streamed_bytes"] = sheet.streamed_bytes;
    summary["stream_ms"] = sheet.stream_ms;
    summary["render_ms"] = sheet.render_ms;
  }
  const std::string text = summary.dump(2) + "\n";
  const std::string json_path = out_dir + "/summary.json";
  if (Error e = platform::write_file_atomic(json_path, text.data(), text.size(), &detail); e != Error::Ok)
    return cli::fail(kTool, json_path, e, detail);
  if (view == "mesh") {
    std::printf("radiosity mesh: %u of %u elements (%u triangles), rendered in %.1f ms\n",
                meshr.elements_shown, meshr.elements_full, meshr.triangles, meshr.render_ms);
  } else {
    std::printf("%u textures streamed (%.1f MiB resident, %.1f MiB read) in %.1f ms; rendered in %.1f ms\n",
                sheet.textures_drawn, double(sheet.resident_bytes) / 1048576.0,
                double(sheet.streamed_bytes) / 1048576.0, sheet.stream_ms, sheet.render_ms);
  }
  std::printf("wrote %s and %s\n", png.c_str(), json_path.c_str());
  return 0;
}
