// triage-cook: the content tool. Cooks images (or built-in procedural content) into a
// checked pack; prints a pack's directory.
#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "../cli.h"
#include "image_import.h"
#include "pack_writer.h"
#include "triage/content/procedural.h"
#include "triage/engine_desc.h"
#include "triage/pack_reader.h"
#include "triage/platform/file.h"
#include "triage/platform/png.h"

using namespace triage;

namespace {

constexpr const char* kTool = "triage-cook";

void print_help() {
  std::printf(
      "usage:\n"
      "  triage-cook --texture IN [--texture IN ...] -o OUT.pack\n"
      "      cook images (PNG, JPEG, TGA, BMP; 8/16-bit; grey..RGBA; any size) into a pack\n"
      "  triage-cook builtin:textures [--size N] -o OUT.pack\n"
      "      cook every built-in procedural texture at N x N (default 512)\n"
      "  triage-cook --info PACK\n"
      "      validate a pack and print its directory\n"
      "options for cooking textures (with or without -o):\n"
      "  --tables OUT.csv        write each texture's perception table as CSV:\n"
      "                          texture,level_m,level_j,spatial,elevation_mean,luminance_mean\n"
      "                          (per-level rows have level_j and spatial empty)\n"
      "  --elevation-maps DIR    write DIR/<texture>_level<m>.png, bright = high elevation\n");
}

std::string stem(const std::string& path) {
  const size_t slash = path.find_last_of('/');
  std::string name = slash == std::string::npos ? path : path.substr(slash + 1);
  const size_t dot = name.find_last_of('.');
  if (dot != std::string::npos && dot > 0) name = name.substr(0, dot);
  return name;
}

int info(const std::string& path) {
  platform::FileSource src;
  if (Error e = src.open(path); e != Error::Ok) return cli::fail(kTool, path, e);
  Result<EngineDesc> desc = resolve_desc(EngineDesc{});
  std::vector<uint8_t> arena_mem(desc.value.persistent_arena_bytes);
  LinearArena arena(arena_mem.data(), arena_mem.size());
  PackReader reader;
  if (Error e = reader.open(src, arena, desc.value); e != Error::Ok) return cli::fail(kTool, path, e);
  std::printf("pack %s: version %u, %llu bytes, %u textures\n", path.c_str(), reader.version(),
              static_cast<unsigned long long>(reader.file_bytes()), reader.texture_count());
  uint64_t raw_total = 0, stored_total = 0;
  for (uint32_t i = 0; i < reader.texture_count(); ++i) {
    const pack::TextureRecord& t = reader.texture(i);
    uint64_t stored = 0;
    for (uint32_t l = 0; l < t.level_count; ++l) stored += reader.level(i, l).stored_bytes;
    const uint64_t raw = reader.subpyramid_bytes(i, 0);
    raw_total += raw;
    stored_total += stored;
    const pack::LevelRecord& l0 = reader.level(i, 0);
    std::printf("  %-32s %5ux%-5u %2u levels  %9llu B resident  %9llu B stored  mean %.3f %.3f %.3f\n",
                t.name, t.width, t.height, t.level_count, static_cast<unsigned long long>(raw),
                static_cast<unsigned long long>(stored), double(l0.mean_linear[0]), double(l0.mean_linear[1]),
                double(l0.mean_linear[2]));
  }
  std::printf("total: %llu B resident with full chains, %llu B stored (%.2fx)\n",
              static_cast<unsigned long long>(raw_total), static_cast<unsigned long long>(stored_total),
              stored_total ? double(raw_total) / double(stored_total) : 0.0);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> textures;
  std::string out, info_path, builtin, tables_path, elevation_dir;
  uint64_t size = 512;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&](const char* flag) -> const char* {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "%s: error: %s needs a value\n", kTool, flag);
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--help" || a == "-h") {
      print_help();
      return 0;
    } else if (a == "--texture") {
      textures.push_back(value("--texture"));
    } else if (a == "-o" || a == "--out") {
      out = value("-o");
    } else if (a == "--tables") {
      tables_path = value("--tables");
    } else if (a == "--elevation-maps") {
      elevation_dir = value("--elevation-maps");
    } else if (a == "--info") {
      info_path = value("--info");
    } else if (a == "--size") {
      if (!cli::parse_u64(value("--size"), &size) || size < 1 || size > pack::kMaxTextureDim)
        return cli::usage_error(kTool,
                                "--size must be an integer in 1.." + std::to_string(pack::kMaxTextureDim));
    } else if (a.rfind("builtin:", 0) == 0) {
      builtin = a.substr(8);
    } else {
      return cli::usage_error(kTool, "unknown argument '" + a + "'");
    }
  }
  if (!info_path.empty()) return info(info_path);
  if (out.empty() && tables_path.empty() && elevation_dir.empty())
    return cli::usage_error(kTool, "no output given (-o OUT.pack, --tables OUT.csv or --elevation-maps DIR)");
  if (!elevation_dir.empty()) {
    if (Error e = platform::make_directories(elevation_dir); e != Error::Ok)
      return cli::fail(kTool, elevation_dir, e, "cannot create the elevation-map directory");
  }
  if (textures.empty() && builtin.empty()) return cli::usage_error(kTool, "nothing to cook");
  if (!builtin.empty() && builtin != "textures")
    return cli::usage_error(kTool, "unknown built-in '" + builtin + "' (known: textures)");

  cook::PackBuilder builder;
  const size_t total = textures.size() + (builtin.empty() ? 0 : std::size(content::kAllTextureKinds));
  size_t done = 0;
  std::string csv = "texture,level_m,level_j,spatial,elevation_mean,luminance_mean\n";
  auto add = [&](const std::string& name, const ImageF& img, const std::string& what) -> int {
    cook::CookedTexture t;
    std::vector<GreyImage> maps;
    if (Error e = cook::cook_texture(name, img, t, {}, elevation_dir.empty() ? nullptr : &maps);
        e != Error::Ok)
      return cli::fail(kTool, what, e,
                       e == Error::InvalidArgument ? "texture name '" + name + "' must be 1..39 bytes" : "");
    std::fprintf(stderr, "[%zu/%zu] %-24s %ux%u, %zu levels\n", ++done, total, name.c_str(), img.width,
                 img.height, t.levels.size());
    const SpatialTable& tab = t.table;
    char line[256];
    for (uint32_t m = 0; m < tab.levels; ++m) {
      std::snprintf(line, sizeof line, "%s,%u,,,%.6g,%.6g\n", name.c_str(), m, double(tab.elevation_mean[m]),
                    double(tab.luminance_mean[m]));
      csv += line;
      for (uint32_t j = m + 1; j < tab.levels; ++j) {
        std::snprintf(line, sizeof line, "%s,%u,%u,%.6g,,\n", name.c_str(), m, j, double(tab.s(m, j)));
        csv += line;
      }
    }
    for (size_t m = 0; m < maps.size(); ++m) {
      const GreyImage& e = maps[m];
      std::vector<uint8_t> px(e.v.size());
      for (size_t i = 0; i < px.size(); ++i)  // 1 -> black, the clamp (10) -> white
        px[i] = uint8_t(std::lround(std::clamp((e.v[i] - 1.0f) / 9.0f, 0.0f, 1.0f) * 255.0f));
      const std::string png = elevation_dir + "/" + name + "_level" + std::to_string(m) + ".png";
      std::string why;
      if (Error e2 = platform::write_png(png, int(e.width), int(e.height), 1, px.data(), &why);
          e2 != Error::Ok)
        return cli::fail(kTool, png, e2, why);
    }
    if (Error e = builder.add_texture(std::move(t)); e != Error::Ok)
      return cli::fail(kTool, what, e, "duplicate texture name '" + name + "'");
    return 0;
  };
  for (const std::string& path : textures) {
    ImageF img;
    std::string detail;
    if (Error e = cook::load_image(path, img, nullptr, &detail); e != Error::Ok)
      return cli::fail(kTool, path, e, detail);
    if (int rc = add(stem(path), img, path)) return rc;
  }
  if (!builtin.empty()) {
    for (content::TextureKind k : content::kAllTextureKinds) {
      const std::string name = std::string(content::texture_kind_name(k)) + "_" + std::to_string(size);
      if (int rc = add(name, content::make_texture(k, uint32_t(size), 1), "builtin:" + name)) return rc;
    }
  }
  std::string detail;
  if (!tables_path.empty()) {
    if (Error e = platform::write_file_atomic(tables_path, csv.data(), csv.size(), &detail); e != Error::Ok)
      return cli::fail(kTool, tables_path, e, detail);
    std::fprintf(stderr, "wrote %s\n", tables_path.c_str());
  }
  if (!elevation_dir.empty()) std::fprintf(stderr, "wrote elevation maps to %s\n", elevation_dir.c_str());
  if (!out.empty()) {
    if (Error e = builder.write(out, &detail); e != Error::Ok) return cli::fail(kTool, out, e, detail);
    std::fprintf(stderr, "wrote %s (%zu textures)\n", out.c_str(), builder.texture_count());
  }
  return 0;
}
