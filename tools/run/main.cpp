// triage-run: the headless runner. Opens a GLES 3 context with no window, loads a pack
// into the engine's arenas and renders it. This first version draws the pack's textures
// as a contact sheet; walkthroughs over scenes build on it.
#include <cstdio>
#include <string>

#include <nlohmann/json.hpp>

#include "../cli.h"
#include "contact_sheet.h"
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
      "  renders the pack headless (EGL, no window) into DIR/contact.png and writes\n"
      "  DIR/summary.json; prints the GL renderer.\n");
}
}  // namespace

int main(int argc, char** argv) {
  std::string pack_path, out_dir;
  uint64_t width = 1024, height = 768, pool_mib = 0;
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
    } else {
      return cli::usage_error(kTool, "unknown argument '" + a + "'");
    }
  }
  if (pack_path.empty()) return cli::usage_error(kTool, "no pack given (--pack P)");
  if (out_dir.empty()) return cli::usage_error(kTool, "no output directory given (--out DIR)");

  EngineDesc desc;
  desc.texture_pool_bytes = pool_mib << 20;
  // Contact sheets keep every texture fully resident at once: give the pool room by default.
  if (!pool_mib) desc.texture_pool_bytes = 1ull << 30;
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

  run::ContactSheetResult sheet;
  if (Error e = run::render_contact_sheet(engine, pack, int(width), int(height), sheet, &detail);
      e != Error::Ok)
    return cli::fail(kTool, pack_path, e, detail);

  const std::string png = out_dir + "/contact.png";
  if (Error e = platform::write_png(png, int(width), int(height), 4, sheet.rgba.data(), &detail);
      e != Error::Ok)
    return cli::fail(kTool, png, e, detail);

  nlohmann::json summary = {
      {"pack", pack_path},
      {"renderer", gl.info().renderer},
      {"gl_vendor", gl.info().vendor},
      {"gl_version", gl.info().version},
      {"egl_platform", gl.info().egl_platform},
      {"width", width},
      {"height", height},
      {"textures", sheet.textures_drawn},
      {"texture_pool_bytes", engine.texture_pool().limit()},
      {"resident_peak_bytes", engine.texture_pool().peak()},
      {"streamed_bytes", sheet.streamed_bytes},
      {"stream_ms", sheet.stream_ms},
      {"render_ms", sheet.render_ms},
      {"image", "contact.png"},
  };
  const std::string text = summary.dump(2) + "\n";
  const std::string json_path = out_dir + "/summary.json";
  if (Error e = platform::write_file_atomic(json_path, text.data(), text.size(), &detail); e != Error::Ok)
    return cli::fail(kTool, json_path, e, detail);
  std::printf("%u textures streamed (%.1f MiB resident, %.1f MiB read) in %.1f ms; rendered in %.1f ms\n",
              sheet.textures_drawn, double(sheet.resident_bytes) / 1048576.0,
              double(sheet.streamed_bytes) / 1048576.0, sheet.stream_ms, sheet.render_ms);
  std::printf("wrote %s and %s\n", png.c_str(), json_path.c_str());
  return 0;
}
