// triage-cook: the content tool. Cooks images (or built-in procedural content) into a
// checked pack; prints a pack's directory.
#include <algorithm>
#include <atomic>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include <spawn.h>
#include <sys/wait.h>

#include <nlohmann/json.hpp>

#include "../cli.h"
#include "triage/content/astc.h"
#include "triage/content/builtin_scenes.h"
#include "triage/content/cook_cache.h"
#include "triage/content/image_import.h"
#include "triage/content/judge.h"
#include "triage/content/pack_writer.h"
#include "triage/content/procedural.h"
#include "triage/content/scene_cook.h"
#include "triage/content/scene_json.h"
#include "triage/content/simplify.h"
#include "triage/engine_desc.h"
#include "triage/pack_reader.h"
#include "triage/platform/clock.h"
#include "triage/platform/file.h"
#include "triage/platform/png.h"
#include "triage/platform/threads.h"

using namespace triage;
using namespace triage::content;

namespace {

constexpr const char* kTool = "triage-cook";

void print_help() {
  std::printf(
      "usage:\n"
      "  triage-cook --texture IN [--texture IN ...] -o OUT.pack\n"
      "      cook images (PNG, JPEG, TGA, BMP; 8/16-bit; grey..RGBA; any size) into a pack\n"
      "  triage-cook builtin:textures [--size N] -o OUT.pack\n"
      "      cook every built-in procedural texture at N x N (default 512)\n"
      "  triage-cook SCENE -o OUT.pack [--elements N] [--criterion perceptual|photometric|auto|threshold:T]\n"
      "              [--radiosity-eps E] [--linking rays|all-pairs] [--link-rays N] [--content-dir DIR]\n"
      "              [--perceptual-terms LIST] [--depfile FILE] [--cache DIR | --no-cache] [--jobs N]\n"
      "      SCENE is builtin:cornell, builtin:gallery[-x10], builtin:chess, a scene .json "
      "(docs/scene-format.md) or\n"
      "      an .obj file (--write-scene FILE writes builtin:gallery's JSON):\n"
      "      light it with hierarchical radiosity,\n"
      "      store the element quadtrees and both collapse orders; the pack loads N elements\n"
      "      by default (any N can be chosen at load time)\n"
      "  --depfile FILE  (scenes) also write a Makefile-style depfile: the pack and every file the\n"
      "      scene was read from (scene, OBJ, MTL, images), for a build (docs/cooking.md)\n"
      "  --cache DIR  (scenes) keep each texture's cooking and the radiosity solve in DIR, keyed by\n"
      "      a hash of their inputs, options and this tool; unchanged steps are read back (the pack\n"
      "      is byte-identical); corrupt entries are found, removed and rebuilt. Default: the\n"
      "      TRIAGE_COOK_CACHE environment variable; --no-cache ignores it\n"
      "  --jobs N  threads for the textures and the radiosity (default: every core, or TRIAGE_THREADS)\n"
      "  --perceptual-terms LIST  the perceptual criterion's terms (docs/radiosity.md), comma-separated:\n"
      "      band-masking | level0-masking | no-masking, area | no-area, leaves | children,\n"
      "      pooled | linear; default no-masking,area,leaves,pooled;\n"
      "      paper = level0-masking,no-area,children,linear\n"
      "  triage-cook --mesh-stats PACK [--elements N] [--criterion perceptual|photometric]\n"
      "      element count per object and in total (default: the pack's count and order)\n"
      "  triage-cook --info PACK\n"
      "      validate a pack and print its directory\n"
      "  triage-cook --judge-tables IMAGE|DIR|builtin:textures|builtin:spectra ... [--judge-out DIR]\n"
      "      judge the perception tables (docs/perception.md): every format x first level of each\n"
      "      texture, shown at levels 0-2 against the original, scored by Butteraugli, luma MAD and\n"
      "      CIELAB dE; prints how the table's S_f ranks them as Butteraugli does; --judge-out DIR\n"
      "      writes DIR/judge.csv (every approximation) and DIR/judge.json (the summary);\n"
      "      --judge-sweep NAME=V1,V2,... (repeatable) computes the tables again for every\n"
      "      combination of those terms and prints each one's agreement (the calibration)\n"
      "options for cooking textures (with or without -o; scenes too):\n"
      "  --texture-formats LIST  the formats each texture is stored in, comma-separated from\n"
      "                          rgba8, astc4x4, astc6x6, astc8x8 (default: all four); the\n"
      "                          run time chooses per texture between formats and levels\n"
      "  --astc-effort E         the ASTC encoder's effort: fastest, fast (default), medium, thorough\n"
      "  --tables OUT.csv        write each texture's perception tables as CSV:\n"
      "                          texture,format,level_m,level_j,spatial,elevation_mean,luminance_mean\n"
      "                          (per-level rows have level_j and spatial empty; compressed\n"
      "                          formats have m = j rows, their own error)\n"
      "  --elevation-maps DIR    write DIR/<texture>_level<m>.png, bright = high elevation\n"
      "  --table-term NAME=V     one of the spatial tables' terms (docs/perception.md): chain-minimum\n"
      "                          0|1, masking-slope, max-masking, csf-exponent, chroma-weight, pooling\n");
}

std::string stem(const std::string& path) {
  const size_t slash = path.find_last_of('/');
  std::string name = slash == std::string::npos ? path : path.substr(slash + 1);
  const size_t dot = name.find_last_of('.');
  if (dot != std::string::npos && dot > 0) name = name.substr(0, dot);
  return name;
}

// Where the shared third-party content lives: TRIAGE_CONTENT_DIR, else ../shared/content
// beside the source tree (as laid out for this project), else the current directory's.
std::string default_content_dir() {
  if (const char* env = std::getenv("TRIAGE_CONTENT_DIR")) return env;
  return TRIAGE_DEFAULT_CONTENT_DIR;
}

struct ProgressState {
  uint64_t t0;
};

// An OBJ cooked directly (no scene file to say) links by rays above this many polygons.
constexpr size_t kRayLinkingAbove = 3000;

bool ends_with(const std::string& s, const char* suffix) {
  const size_t n = std::strlen(suffix);
  return s.size() > n && s.compare(s.size() - n, n, suffix) == 0;
}

// What the command line set explicitly wins over the scene file's "radiosity" block.
struct Overrides {
  bool epsilon = false, elements = false, criterion = false, linking = false;
  bool auto_criterion = false;  // --criterion auto: measured after the cook (needs EGL)
};

// A Makefile-style depfile line's path: spaces, '#' and '$' escaped as make and Ninja read them.
std::string depfile_path(const std::string& p) {
  std::string o;
  for (char c : p) {
    if (c == ' ' || c == '#') o += '\\';
    if (c == '$') o += '$';
    o += c;
  }
  return o;
}

// OUT: every file the scene was read from, for a build system (triage_add_pack, docs/cooking.md).
// --criterion auto's measurement, by triage-run in a process of its own (the cook links no GL):
// the triage-run beside this executable, or $TRIAGE_RUN, runs `--mesh-compare N
// --pick-criterion --pack PACK --out DIR`, and its DIR/criterion.json names the order.
struct CriterionPick {
  std::string criterion;
  double photometric_de = 0, perceptual_de = 0;
};

int pick_criterion(const std::string& pack, uint32_t count, const std::string& dir, CriterionPick* out) {
  std::string run;
  if (const char* env = std::getenv("TRIAGE_RUN"); env && *env) {
    run = env;
  } else {
    std::error_code ec;
    const std::filesystem::path self = std::filesystem::read_symlink("/proc/self/exe", ec);
    run = (self.parent_path() / "triage-run").string();
  }
  const std::string n = std::to_string(count);
  const char* argv[] = {run.c_str(), "--mesh-compare", n.c_str(), "--pick-criterion", "--pack", pack.c_str(),
                        "--out",     dir.c_str(),      nullptr};
  std::fprintf(stderr, "criterion auto: %s --mesh-compare %s --pick-criterion --pack %s --out %s\n",
               run.c_str(), n.c_str(), pack.c_str(), dir.c_str());
  std::fflush(stdout);
  std::fflush(stderr);
  pid_t pid = 0;
  if (const int err =
          posix_spawn(&pid, run.c_str(), nullptr, nullptr, const_cast<char* const*>(argv), environ);
      err != 0)
    return cli::fail(kTool, "--criterion auto", Error::FileNotFound,
                     "cannot start " + run + " (" + std::strerror(err) +
                         "): it renders the mesh; set TRIAGE_RUN or use --criterion perceptual|photometric");
  int status = 0;
  while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0)
    return cli::fail(kTool, "--criterion auto", Error::InvalidState,
                     run + " --mesh-compare --pick-criterion failed (exit " +
                         std::to_string(WIFEXITED(status) ? WEXITSTATUS(status) : -1) + ")");
  std::vector<uint8_t> bytes;
  const std::string file = dir + "/criterion.json";
  if (Error e = platform::read_file(file, bytes); e != Error::Ok) return cli::fail(kTool, file, e);
  const nlohmann::json j = nlohmann::json::parse(bytes.begin(), bytes.end(), nullptr, false);
  if (j.is_discarded() || !j.contains("criterion") || !j["criterion"].is_string() ||
      (j["criterion"] != "photometric" && j["criterion"] != "perceptual"))
    return cli::fail(kTool, file, Error::InvalidArgument, "no criterion named photometric or perceptual");
  out->criterion = j["criterion"].get<std::string>();
  out->photometric_de = j.value("photometric_de_mean", 0.0);
  out->perceptual_de = j.value("perceptual_de_mean", 0.0);
  return 0;
}

int write_depfile(const std::string& depfile, const std::string& out, const content::SceneSource& src) {
  std::vector<std::string> files = src.inputs;
  for (const content::SceneSource::Texture& t : src.textures)
    if (!t.file.empty() && std::find(files.begin(), files.end(), t.file) == files.end())
      files.push_back(t.file);
  std::string text = depfile_path(out) + ":";
  for (const std::string& f : files) text += " \\\n  " + depfile_path(f);
  text += "\n";
  std::string detail;
  if (Error e = platform::write_file_atomic(depfile, text.data(), text.size(), &detail); e != Error::Ok)
    return cli::fail(kTool, depfile, e, detail);
  std::fprintf(stderr, "wrote %s (%zu inputs)\n", depfile.c_str(), files.size());
  return 0;
}

// The cook's cache (--cache DIR or TRIAGE_COOK_CACHE) and the tool's identity in its keys.
struct CacheUse {
  content::CookCache cache;
  content::CacheKey tool;
};

int cook_scene(const std::string& scene_path, const std::string& content_dir, content::RadiosityCook rad,
               const std::string& out, Overrides given, const content::TextureCookOptions& tex_options,
               const std::string& depfile, CacheUse& cache) {
  content::SceneSource src;
  std::vector<content::CameraPathDesc> paths;
  std::string detail;
  const std::string what = scene_path.empty() ? "builtin:cornell" : scene_path;
  Error e = Error::Ok;
  if (scene_path.empty()) {
    e = content::build_cornell(content_dir, src, &detail);
    if (e == Error::Ok && !given.epsilon) rad.solver.bf_epsilon = src.bf_epsilon;
  } else if (ends_with(scene_path, ".json") || scene_path == "builtin:gallery" ||
             scene_path == "builtin:gallery-x10" || scene_path == "builtin:chess") {
    content::SceneDoc doc;
    std::vector<std::string> warnings;
    if (scene_path == "builtin:gallery" || scene_path == "builtin:gallery-x10") {
      e = content::parse_scene(content::gallery_scene_json(scene_path == "builtin:gallery" ? 1 : 10),
                               scene_path, doc, &detail, &warnings);
    } else if (scene_path == "builtin:chess") {
      e = content::parse_scene(content::chess_scene_json(), scene_path, doc, &detail, &warnings);
    } else {
      e = content::load_scene(scene_path, doc, &detail, &warnings, content_dir);
    }
    for (const std::string& w : warnings) std::fprintf(stderr, "%s: warning: %s\n", kTool, w.c_str());
    if (e == Error::Ok) {
      src = std::move(doc.source);
      paths = std::move(doc.paths);
      if (!given.epsilon) rad.solver.bf_epsilon = doc.radiosity.solver.bf_epsilon;
      rad.solver.min_area = doc.radiosity.solver.min_area;
      rad.exposure_percentile = doc.radiosity.exposure_percentile;
      if (!given.linking) {
        rad.solver.linking = doc.radiosity.solver.linking;
        rad.solver.link_rays = doc.radiosity.solver.link_rays;
      }
      if (!given.elements) rad.elements = doc.radiosity.elements;
      if (!given.criterion) rad.criterion = doc.radiosity.criterion;
    }
  } else {
    e = content::build_obj(scene_path, src, &detail);
    // An OBJ of thousands of polygons: all-pairs linking would take hours (docs/radiosity.md).
    if (e == Error::Ok && !given.linking && src.scene.polygons.size() > kRayLinkingAbove)
      rad.solver.linking = content::radiosity::Linking::Rays;
  }
  if (e != Error::Ok) return cli::fail(kTool, what, e, detail);
  std::fprintf(stderr, "%s: %zu polygons in %zu objects, %zu textures\n", what.c_str(),
               src.scene.polygons.size(), src.objects.size(), src.textures.size());
  content::PackBuilder builder;
  std::vector<std::vector<GreyImage>> elevation;  // per texture, every level
  // Textures cook in parallel (pyramid, zstd, perception tables); they enter the pack in
  // scene order, so the pack stays byte-identical run after run.
  // With a cache, a texture whose key (its name, texels and options, the tool) is there is
  // read back instead of cooked, and one cooked is stored.
  struct TexJob {
    content::CookedTexture cooked;
    std::vector<GreyImage> maps;
    Error error = Error::Ok;
    bool cached = false;
    std::string note, detail;
  };
  std::vector<TexJob> jobs(src.textures.size());
  struct TexCtx {
    const content::SceneSource* src;
    std::vector<TexJob>* jobs;
    const content::TextureCookOptions* options;
    CacheUse* cache;
    std::atomic<size_t> done{0};
    uint64_t t0;
  } tctx{&src, &jobs, &tex_options, &cache, {}, platform::monotonic_ns()};
  const uint64_t t_tex = tctx.t0;
  std::fprintf(stderr, "textures: %zu to cook as %s (ASTC effort %s)\n", jobs.size(),
               content::texture_formats_text(tex_options.formats).c_str(),
               content::astc_effort_name(tex_options.effort));
  platform::parallel_for()(
      jobs.size(),
      [](void* c, size_t begin, size_t end) {
        auto* x = static_cast<TexCtx*>(c);
        for (size_t i = begin; i < end; ++i) {
          TexJob& j = (*x->jobs)[i];
          const content::SceneSource::Texture& st = x->src->textures[i];
          content::CookCache& cc = x->cache->cache;
          const content::CacheKey key =
              cc.enabled() ? content::texture_step_key(x->cache->tool, st.name, st.image, *x->options)
                           : content::CacheKey{};
          std::vector<uint8_t> entry;
          if (cc.get(content::kTextureStep, key, &entry, &j.note)) {
            j.cached = content::decode_texture_step(entry, &j.cooked, &j.maps) && j.cooked.name == st.name;
            if (!j.cached) cc.discard(content::kTextureStep, key, &j.note);
          }
          if (!j.cached) {
            j.error = content::cook_texture(st.name, st.image, j.cooked, *x->options, &j.maps);
            if (j.error == Error::Ok && cc.enabled()) {
              std::string why;
              if (cc.put(content::kTextureStep, key, content::encode_texture_step(j.cooked, j.maps), &why) !=
                  Error::Ok)
                j.detail = "could not store it in the cache: " + why;
            }
          }
          const size_t k = ++x->done;
          std::fprintf(stderr, "[textures %6.1f s] %zu/%zu %-28s %5ux%-5u%s\n",
                       double(platform::monotonic_ns() - x->t0) / 1e9, k, x->jobs->size(), st.name.c_str(),
                       st.image.width, st.image.height, j.cached ? " (cache)" : "");
        }
      },
      &tctx);
  size_t from_cache = 0;
  for (size_t i = 0; i < jobs.size(); ++i) {
    if (!jobs[i].note.empty()) std::fprintf(stderr, "%s: warning: %s\n", kTool, jobs[i].note.c_str());
    if (!jobs[i].detail.empty())
      std::fprintf(stderr, "%s: warning: texture '%s': %s\n", kTool, src.textures[i].name.c_str(),
                   jobs[i].detail.c_str());
    from_cache += jobs[i].cached ? 1 : 0;
    if (jobs[i].error != Error::Ok)
      return cli::fail(kTool, what, jobs[i].error, "texture '" + src.textures[i].name + "'");
    elevation.push_back(std::move(jobs[i].maps));
    if (Error te = builder.add_texture(std::move(jobs[i].cooked)); te != Error::Ok)
      return cli::fail(kTool, what, te, "duplicate texture name '" + src.textures[i].name + "'");
  }
  if (cache.cache.enabled())
    std::fprintf(stderr, "textures: %zu cooked, %zu from the cache, in %.1f s\n", jobs.size() - from_cache,
                 from_cache, double(platform::monotonic_ns() - t_tex) / 1e9);
  else
    std::fprintf(stderr, "textures: %zu cooked in %.1f s\n", jobs.size(),
                 double(platform::monotonic_ns() - t_tex) / 1e9);
  rad.solver.parallel = platform::parallel_for();
  ProgressState ps{platform::monotonic_ns()};
  rad.solver.progress = [](const content::radiosity::Progress& p, void* user) {
    const auto* s = static_cast<ProgressState*>(user);
    const double t = double(platform::monotonic_ns() - s->t0) / 1e9;
    if (std::strcmp(p.stage, "linking") == 0) {
      std::fprintf(stderr, "\r[radiosity %6.1f s] casting link rays: %3.0f %% of %zu polygons, %zu pairs   ",
                   t, 100.0 * double(p.fraction), p.elements, p.links);
    } else if (std::strcmp(p.stage, "refining") == 0) {
      std::fprintf(stderr,
                   "\r[radiosity %6.1f s] refining links: %8zu links, %7zu elements                  ", t,
                   p.links, p.elements);
    } else {
      std::fprintf(stderr,
                   "\r[radiosity %6.1f s] pass %u iteration %2u: %8zu links, %7zu elements, residual %.1e   ",
                   t, p.pass + 1, p.iteration + 1, p.links, p.elements, double(p.residual));
    }
  };
  rad.solver.progress_user = &ps;
  content::CookedRadiosity r;
  {
    // The solve is the step the cache keeps (its key: every polygon and the solver's
    // parameters); what follows it (exposure, orders, default mesh) runs every time. Without
    // a cache, get() misses and put() does nothing.
    content::CookCache& cc = cache.cache;
    const content::CacheKey key =
        cc.enabled() ? content::radiosity_step_key(cache.tool, src.scene, rad.solver) : content::CacheKey{};
    content::radiosity::Solution sol;
    std::vector<uint8_t> entry;
    std::string note;
    bool cached = cc.get(content::kRadiosityStep, key, &entry, &note);
    if (cached && !(cached = content::decode_radiosity_step(entry, &sol) &&
                             sol.root_count == src.scene.polygons.size()))
      cc.discard(content::kRadiosityStep, key, &note);
    if (!note.empty()) std::fprintf(stderr, "%s: warning: %s\n", kTool, note.c_str());
    const uint64_t t_solve = platform::monotonic_ns();
    if (cached) {
      std::fprintf(stderr, "[radiosity] from the cache (%s)",
                   cc.entry_path(content::kRadiosityStep, key).c_str());
    } else {
      sol = content::radiosity::solve(src.scene, rad.solver);
      if (!sol.error.empty()) return cli::fail(kTool, what, Error::RayTracerFailed, sol.error);
      std::string why;
      if (cc.put(content::kRadiosityStep, key, content::encode_radiosity_step(sol), &why) != Error::Ok)
        std::fprintf(stderr, "\n%s: warning: the radiosity could not be stored in the cache: %s", kTool,
                     why.c_str());
    }
    if (Error re = content::finish_radiosity(src, elevation, rad, std::move(sol),
                                             double(platform::monotonic_ns() - t_solve) / 1e9, r, &detail);
        re != Error::Ok)
      return cli::fail(kTool, what, re, detail);
  }
  std::fprintf(
      stderr,
      "\nradiosity: %zu elements (%zu leaves), %zu links (%zu Monte Carlo from %llu rays), %u passes, %u "
      "iterations, residual %.1e, %.1f s\n",
      r.elements.size(), r.leaf_count, r.stats.link_count, r.stats.sampled_links,
      static_cast<unsigned long long>(r.stats.link_rays_cast), r.stats.passes, r.stats.iterations,
      double(r.stats.residual), r.solve_seconds);
  static const char* kCriterionName[] = {"photometric", "perceptual", "threshold"};
  std::fprintf(stderr, "simplification: %s order, %u elements by default (of %zu), %.3f s\n",
               kCriterionName[uint32_t(r.criterion)], r.default_elements, r.leaf_count, r.simplify_seconds);
  builder.set_radiosity(&r);
  for (const content::CameraPathDesc& p : paths) {
    std::vector<CameraKey> keys;
    for (const content::PathKey& k : p.keys) keys.push_back(CameraKey{k.t, k.position, k.look_at});
    if (Error pe = builder.add_path(p.name, keys); pe != Error::Ok)
      return cli::fail(kTool, what, pe, "path '" + p.name + "'");
  }
  if (!paths.empty()) std::fprintf(stderr, "camera paths: %zu\n", paths.size());
  bool out_written = false;
  if (given.auto_criterion && r.default_elements < r.leaf_count) {
    // --criterion auto: both orders at the default count against the full solution, rendered
    // headless from the pack's views by triage-run (--mesh-compare N --pick-criterion, another
    // process: the cook links no GL); the one with the lower mean ΔE becomes the default (the
    // pack keeps both orders either way). The pack it measures is DIR/measured.pack: OUT is
    // written once, after the pick, and left as it was if the pick fails.
    const uint32_t target = rad.elements ? rad.elements : uint32_t(r.leaf_count);
    const std::string dir = (ends_with(out, ".pack") ? out.substr(0, out.size() - 5) : out) + "-criterion";
    const std::string measured = dir + "/measured.pack";
    if (Error de = platform::make_directories(dir); de != Error::Ok) return cli::fail(kTool, dir, de);
    if (Error we = builder.write(measured, &detail); we != Error::Ok)
      return cli::fail(kTool, measured, we, detail);
    CriterionPick pick;
    if (int rc = pick_criterion(measured, target, dir, &pick); rc != 0) return rc;
    std::fprintf(stderr,
                 "criterion auto: at %u elements photometric dE %.3f, perceptual dE %.3f: %s is the default "
                 "(%s/report.html)\n",
                 r.default_elements, pick.photometric_de, pick.perceptual_de, pick.criterion.c_str(),
                 dir.c_str());
    std::error_code ec;
    if (pick.criterion == "perceptual") {  // the measured pack is the one to keep: moved, not written again
      std::filesystem::rename(measured, out, ec);
      if (!ec) out_written = true;
    } else {
      content::set_default_criterion(r, content::SimplifyCriterion::Photometric, target);
    }
    std::filesystem::remove(measured, ec);
  }
  if (!out_written)
    if (Error we = builder.write(out, &detail); we != Error::Ok) return cli::fail(kTool, out, we, detail);
  std::fprintf(stderr, "wrote %s\n", out.c_str());
  if (cache.cache.enabled())
    std::fprintf(stderr, "cache: %u hits, %u misses, %u corrupt entries rebuilt (%s)\n", cache.cache.hits(),
                 cache.cache.misses(), cache.cache.corrupt(), cache.cache.dir().c_str());
  if (!depfile.empty()) return write_depfile(depfile, out, src);
  return 0;
}

// The tool's identity in every cache key: its version and the bytes of its own executable,
// so that a rebuilt cook (any change to how it cooks) never reads another build's entries.
Error tool_identity(content::CacheKey* key, std::string* detail) {
  std::vector<uint8_t> exe;
  if (Error e = platform::read_file("/proc/self/exe", exe); e != Error::Ok) {
    if (detail) *detail = "cannot read its own executable (/proc/self/exe) for the cache's keys";
    return e;
  }
  content::Blob b;
  b.str(std::string(kTool) + " " + TRIAGE_VERSION).digest(exe.data(), exe.size());
  *key = b.key();
  return Error::Ok;
}

// `elements` 0: the pack's default count; `criterion` -1: the pack's default order.
int mesh_stats(const std::string& path, uint32_t elements, int criterion) {
  platform::FileSource src;
  if (Error e = src.open(path); e != Error::Ok) return cli::fail(kTool, path, e);
  Result<EngineDesc> desc = resolve_desc(EngineDesc{});
  desc.value.persistent_arena_bytes = 1ull << 30;
  std::vector<uint8_t> arena_mem(desc.value.persistent_arena_bytes);
  LinearArena arena(arena_mem.data(), arena_mem.size());
  PackReader reader;
  if (Error e = reader.open(src, arena, desc.value); e != Error::Ok) return cli::fail(kTool, path, e);
  if (!reader.has_radiosity()) {
    std::printf("%s: no radiosity mesh\n", path.c_str());
    return 0;
  }
  const pack::RadiosityHeader& h = reader.radiosity_header();
  const std::vector<content::radiosity::Element> els(reader.radiosity_elements(),
                                                     reader.radiosity_elements() + h.element_count);
  const uint32_t crit = criterion >= 0 ? uint32_t(criterion) : h.criterion == 1 ? 1 : 0;
  const std::vector<uint32_t> order(reader.collapse_order(crit),
                                    reader.collapse_order(crit) + h.internal_count);
  const size_t k = std::min<size_t>(
      content::simplify::collapses_for(h.leaf_count, elements ? elements : h.default_elements),
      h.internal_count);
  const std::vector<uint32_t> shown = content::simplify::displayed_elements(els, order, k);
  std::vector<size_t> per_object(reader.object_count(), 0), full(reader.object_count(), 0);
  for (uint32_t i : shown) ++per_object[reader.radiosity_polygons()[els[i].polygon].object];
  for (const content::radiosity::Element& e : els)
    if (e.leaf()) ++full[reader.radiosity_polygons()[e.polygon].object];
  static const char* kCriterionName[] = {"photometric", "perceptual", "threshold"};
  std::printf("%s: %u polygons, %zu elements %s (%s), %u leaves in the full solution\n", path.c_str(),
              h.polygon_count, shown.size(), elements ? "shown" : "loaded by default",
              kCriterionName[criterion >= 0 ? crit : h.criterion], h.leaf_count);
  std::printf("  %-24s %10s %10s\n", "object", "elements", "full");
  for (uint32_t o = 0; o < reader.object_count(); ++o)
    std::printf("  %-24s %10zu %10zu\n", reader.object_name(o), per_object[o], full[o]);
  std::printf("  %-24s %10zu %10u\n", "total", shown.size(), h.leaf_count);
  // Collapses whose key is 0 change nothing the order's error sees (for the perceptual order:
  // nothing on the display, every leaf below at the same quantised or clipped value).
  const float* keys = reader.collapse_keys(crit);
  const size_t free_collapses = size_t(std::lower_bound(keys, keys + h.internal_count, 1e-30f) - keys);
  std::printf("  %zu collapses of key 0 first: down to %zu elements at no error the %s order sees\n",
              free_collapses, size_t(h.leaf_count) - 3 * free_collapses, kCriterionName[crit]);
  return 0;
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
    const pack::LevelRecord& l0 = reader.level(i, 0);
    std::printf("  %-32s %5ux%-5u %2u levels  mean %.3f %.3f %.3f\n", t.name, t.width, t.height,
                t.level_count, double(l0.mean_linear[0]), double(l0.mean_linear[1]),
                double(l0.mean_linear[2]));
    for (uint32_t f = 0; f < t.format_count; ++f) {
      uint64_t stored = 0;
      for (uint32_t l = 0; l < t.level_count; ++l) stored += reader.level(i, f, l).stored_bytes;
      const uint64_t raw = reader.subpyramid_bytes(i, f, 0);
      raw_total += raw;
      stored_total += stored;
      std::printf("    %-8s %10llu B resident  %10llu B stored  own error at level 0: %.4f\n",
                  pack::format_info(t.formats[f])->name, static_cast<unsigned long long>(raw),
                  static_cast<unsigned long long>(stored), double(reader.spatial(i, f, 0, 0)));
    }
  }
  std::printf("total: %llu B resident with every format's full chain, %llu B stored (%.2fx)\n",
              static_cast<unsigned long long>(raw_total), static_cast<unsigned long long>(stored_total),
              stored_total ? double(raw_total) / double(stored_total) : 0.0);
  for (uint32_t p = 0; p < reader.path_count(); ++p)
    std::printf("path %s: %u keys, %.2f s\n", reader.path_name(p), reader.path_key_count(p),
                double(path_duration(reader.path_keys(p), reader.path_key_count(p))));
  if (reader.has_radiosity())
    std::printf("radiosity mesh: %u polygons, %u elements (see --mesh-stats)\n",
                reader.radiosity_header().polygon_count, reader.radiosity_header().element_count);
  return 0;
}

// --judge-tables: every approximation of each texture scored by Butteraugli beside the naive
// measures and the table's estimate (content/judge.h, docs/perception.md). Inputs: image
// files, directories (their .png/.jpg images, sorted), builtin:textures (the procedural
// kinds at --size) and builtin:spectra (the textures of known spectra).
int judge_tables(const std::vector<std::string>& inputs, uint32_t size, const TextureCookOptions& cook,
                 const std::string& out_dir,
                 const std::vector<std::pair<std::string, std::vector<double>>>& sweeps) {
  struct Input {
    std::string name, path;  // path empty: `image` is generated
    ImageF image;
  };
  std::vector<Input> textures;
  for (const std::string& in : inputs) {
    if (in == "builtin:textures") {
      for (content::TextureKind k : content::kAllTextureKinds)
        textures.push_back({content::texture_kind_name(k), "", content::make_texture(k, size, 1)});
    } else if (in == "builtin:spectra") {
      // beta 1 .. 3 (rough to smooth), grey and coloured, a dark and a mid mean.
      const float betas[] = {1.0f, 1.5f, 2.0f, 2.5f, 3.0f};
      uint64_t seed = 1;
      for (float beta : betas)
        for (int variant = 0; variant < 2; ++variant) {
          char name[40];
          std::snprintf(name, sizeof name, "spectrum-b%.1f-%s", double(beta), variant ? "colour" : "grey");
          textures.push_back(
              {name, "",
               content::make_spectrum_texture(size, beta, variant ? 0.12f : 0.08f, variant ? 0.55f : 0.35f,
                                              variant ? 0.6f : 0.0f, seed++)});
        }
    } else if (std::filesystem::is_directory(in)) {
      std::vector<std::string> files;
      std::error_code ec;
      for (const auto& e : std::filesystem::recursive_directory_iterator(in, ec)) {
        std::string ext = e.path().extension().string();
        std::transform(ext.begin(), ext.end(), ext.begin(),
                       [](unsigned char c) { return char(std::tolower(c)); });
        if (e.is_regular_file() && (ext == ".png" || ext == ".jpg" || ext == ".jpeg"))
          files.push_back(e.path().string());
      }
      if (ec)
        return cli::fail(kTool, in, Error::FileReadFailed, "cannot list the directory: " + ec.message());
      std::sort(files.begin(), files.end());
      for (const std::string& f : files) textures.push_back({stem(f), f, {}});
    } else if (in.rfind("builtin:", 0) == 0) {
      return cli::usage_error(
          kTool, "--judge-tables: unknown input '" + in + "' (builtin:textures, builtin:spectra)");
    } else {
      textures.push_back({stem(in), in, {}});
    }
  }
  if (textures.empty()) return cli::usage_error(kTool, "--judge-tables: no images");
  if (!out_dir.empty())
    if (Error e = platform::make_directories(out_dir); e != Error::Ok)
      return cli::fail(kTool, out_dir, e, "cannot create the output directory");
  const metrics::Butteraugli butteraugli;
  if (!butteraugli.ok()) return cli::fail(kTool, "Butteraugli", Error::MetricFailed);
  judge::Options o;
  o.cook = cook;
  std::vector<judge::Prepared> prepared(textures.size());
  std::vector<judge::Row> rows;
  const uint64_t t0 = platform::monotonic_ns();
  for (size_t i = 0; i < textures.size(); ++i) {
    Input& in = textures[i];
    std::string detail;
    if (!in.path.empty())
      if (Error e = content::load_image(in.path, in.image, nullptr, &detail); e != Error::Ok)
        return cli::fail(kTool, in.path, e, detail);
    if (Error e = judge::prepare(in.name, in.image, o, butteraugli, &prepared[i], &detail); e != Error::Ok)
      return cli::fail(kTool, in.path.empty() ? in.name : in.path, e, detail);
    rows.insert(rows.end(), prepared[i].rows.begin(), prepared[i].rows.end());
    std::fprintf(stderr, "[%6.1f s] %zu/%zu %-24s %ux%u, %zu approximations judged\n",
                 double(platform::monotonic_ns() - t0) / 1e9, i + 1, textures.size(), in.name.c_str(),
                 in.image.width, in.image.height, prepared[i].rows.size());
    in.image = ImageF();
  }
  // The calibration: the tables' estimate again for every combination of the swept terms.
  if (!sweeps.empty()) {
    std::vector<size_t> at(sweeps.size(), 0);
    std::printf(
        "%-60s %s\n", "table terms",
        "mean rho(S_f, Butteraugli) at d = 0 1 2 | pairs ordered as it | rho over all approximations");
    for (;;) {
      ElevationParams p = cook.params;
      std::string label;
      for (size_t k = 0; k < sweeps.size(); ++k) {
        std::string why;
        if (!judge::set_table_param(p, sweeps[k].first, sweeps[k].second[at[k]], &why))
          return cli::usage_error(kTool, "--judge-sweep: " + why);
        char part[64];
        std::snprintf(part, sizeof part, "%s%s=%g", label.empty() ? "" : " ", sweeps[k].first.c_str(),
                      sweeps[k].second[at[k]]);
        label += part;
      }
      struct Ctx {
        std::vector<judge::Prepared>* t;
        const ElevationParams* p;
      } ctx{&prepared, &p};
      platform::parallel_for()(
          prepared.size(),
          [](void* c, size_t b, size_t e) {
            const Ctx& x = *static_cast<const Ctx*>(c);
            for (size_t i = b; i < e; ++i) judge::estimate((*x.t)[i], *x.p);
          },
          &ctx);
      std::vector<judge::Row> again;
      for (const judge::Prepared& t : prepared) again.insert(again.end(), t.rows.begin(), t.rows.end());
      const judge::Summary ss = judge::summarize(again);
      std::printf("%-60s", label.c_str());
      for (double r : ss.mean_rho_spatial) std::printf(" %6.3f", r);
      std::printf(" |");
      for (const judge::Summary::Within& w : ss.within) std::printf(" %6.3f", w.spatial);
      std::printf(" |");
      for (double r : ss.pooled_rho_spatial) std::printf(" %6.3f", r);
      std::printf("\n");
      std::fflush(stdout);
      size_t k = 0;
      while (k < sweeps.size() && ++at[k] == sweeps[k].second.size()) at[k++] = 0;
      if (k == sweeps.size()) break;
    }
  }
  const judge::Summary sum = judge::summarize(rows);
  std::string csv =
      "texture,format,display_level,first_level,width,height,spatial,butteraugli_3norm,"
      "butteraugli_max,luma_mad,deltaE_mean\n";
  for (const judge::Row& r : rows) {
    char line[256];
    std::snprintf(line, sizeof line, "%s,%s,%u,%u,%u,%u,%.6g,%.5f,%.5f,%.6g,%.5f\n", r.texture.c_str(),
                  pack::format_info(r.format)->name, r.display, r.first, r.width, r.height, r.spatial,
                  r.butteraugli, r.butteraugli_max, r.luma_mad, r.delta_e);
    csv += line;
  }
  nlohmann::json groups = nlohmann::json::array(), within = nlohmann::json::array();
  std::printf("rank correlation with Butteraugli (3-norm) across %zu textures, Spearman rho:\n",
              textures.size());
  std::printf("%-8s %-9s %5s %9s %9s %9s %9s\n", "display", "format", "j-d", "textures", "S_f", "luma MAD",
              "dE mean");
  for (const judge::Summary::Group& g : sum.groups) {
    const char* fname = pack::format_info(g.format)->name;
    std::printf("%-8u %-9s %5u %9zu %9.3f %9.3f %9.3f\n", g.display, fname, g.drop, g.textures, g.rho_spatial,
                g.rho_luma, g.rho_delta_e);
    groups.push_back({{"display_level", g.display},
                      {"format", fname},
                      {"drop", g.drop},
                      {"textures", g.textures},
                      {"rho_spatial", g.rho_spatial},
                      {"rho_luma_mad", g.rho_luma},
                      {"rho_deltaE", g.rho_delta_e}});
  }
  std::printf(
      "per displayed level: mean rho over its groups; within a texture, the share of pairs of\n"
      "approximations (both Butteraugli <= 3) ordered as Butteraugli orders them:\n");
  std::printf("%-8s %9s %9s %9s | %7s %9s %9s %9s | %9s %9s %9s\n", "display", "rho S_f", "rho MAD", "rho dE",
              "pairs", "S_f", "luma MAD", "dE mean", "all: S_f", "luma MAD", "dE mean");
  for (size_t d = 0; d < sum.within.size(); ++d) {
    const judge::Summary::Within& w = sum.within[d];
    std::printf("%-8u %9.3f %9.3f %9.3f | %7zu %9.3f %9.3f %9.3f | %9.3f %9.3f %9.3f\n", w.display,
                sum.mean_rho_spatial[d], sum.mean_rho_luma[d], sum.mean_rho_delta_e[d], w.pairs, w.spatial,
                w.luma, w.delta_e, sum.pooled_rho_spatial[d], sum.pooled_rho_luma[d],
                sum.pooled_rho_delta_e[d]);
    within.push_back({{"display_level", w.display},
                      {"mean_rho_spatial", sum.mean_rho_spatial[d]},
                      {"mean_rho_luma_mad", sum.mean_rho_luma[d]},
                      {"mean_rho_deltaE", sum.mean_rho_delta_e[d]},
                      {"pairs", w.pairs},
                      {"agree_spatial", w.spatial},
                      {"agree_luma_mad", w.luma},
                      {"agree_deltaE", w.delta_e},
                      {"pooled_rho_spatial", sum.pooled_rho_spatial[d]},
                      {"pooled_rho_luma_mad", sum.pooled_rho_luma[d]},
                      {"pooled_rho_deltaE", sum.pooled_rho_delta_e[d]}});
  }
  if (!out_dir.empty()) {
    const nlohmann::json j = {{"textures", textures.size()},
                              {"approximations", rows.size()},
                              {"judge", "butteraugli 3-norm"},
                              {"intensity_target", butteraugli.intensity_target()},
                              {"max_distance", 3.0},
                              {"texture_formats", content::texture_formats_text(cook.formats)},
                              {"groups", groups},
                              {"displayed_levels", within}};
    const std::string text = j.dump(2) + "\n";
    std::string detail;
    const std::pair<std::string, const std::string*> files[] = {{out_dir + "/judge.csv", &csv},
                                                                {out_dir + "/judge.json", &text}};
    for (const auto& [file, data] : files)
      if (Error e = platform::write_file_atomic(file, data->data(), data->size(), &detail); e != Error::Ok)
        return cli::fail(kTool, file, e, detail);
    std::fprintf(stderr, "wrote %s/judge.csv and %s/judge.json\n", out_dir.c_str(), out_dir.c_str());
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  triage::platform::remove_temporaries_on_signal();  // an interrupted run leaves no temporary
  std::vector<std::string> textures;
  std::string out, info_path, builtin, tables_path, elevation_dir, mesh_stats_path, obj_path, write_scene,
      depfile;
  std::string content_dir = default_content_dir();
  content::RadiosityCook rad;
  Overrides given;
  uint64_t size = 512;
  content::TextureCookOptions tex_options;
  tex_options.formats = content::default_texture_formats();
  const char* cache_env = std::getenv("TRIAGE_COOK_CACHE");
  std::string cache_dir = cache_env ? cache_env : "";
  bool no_cache = false;
  bool judging = false;
  std::vector<std::string> judge_inputs;
  std::string judge_out;
  std::vector<std::pair<std::string, std::vector<double>>> sweeps;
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
    } else if (a == "--texture-formats") {
      std::string why;
      if (!content::parse_texture_formats(value("--texture-formats"), &tex_options.formats, &why))
        return cli::usage_error(kTool, "--texture-formats: " + why);
    } else if (a == "--astc-effort") {
      if (!content::parse_astc_effort(value("--astc-effort"), &tex_options.effort))
        return cli::usage_error(kTool, "--astc-effort must be fastest, fast, medium or thorough");
    } else if (a == "--tables") {
      tables_path = value("--tables");
    } else if (a == "--judge-tables") {
      judging = true;
      while (i + 1 < argc && argv[i + 1][0] != '-') judge_inputs.push_back(argv[++i]);
    } else if (a == "--judge-out") {
      judge_out = value("--judge-out");
    } else if (a == "--table-term") {
      std::string why;
      if (!judge::parse_table_param(tex_options.params, value("--table-term"), &why))
        return cli::usage_error(kTool, "--table-term: " + why);
    } else if (a == "--judge-sweep") {
      const std::string v = value("--judge-sweep");
      const size_t eq = v.find('=');
      std::vector<double> values;
      for (size_t b = eq == std::string::npos ? v.size() : eq + 1; b < v.size();) {
        const size_t e = std::min(v.find(',', b), v.size());
        double x = 0;
        if (!cli::parse_number(v.substr(b, e - b).c_str(), 0, 100, &x))
          return cli::usage_error(kTool, "--judge-sweep takes NAME=V1,V2,... with numbers in [0, 100]");
        values.push_back(x);
        b = e + 1;
      }
      if (values.empty()) return cli::usage_error(kTool, "--judge-sweep takes NAME=V1,V2,...");
      std::string why;
      ElevationParams probe;
      if (!judge::set_table_param(probe, v.substr(0, eq), values[0], &why))
        return cli::usage_error(kTool, "--judge-sweep: " + why);
      sweeps.emplace_back(v.substr(0, eq), values);
    } else if (a == "--elevation-maps") {
      elevation_dir = value("--elevation-maps");
    } else if (a == "--write-scene") {
      write_scene = value("--write-scene");
    } else if (a == "--depfile") {
      depfile = value("--depfile");
    } else if (a == "--cache") {
      cache_dir = value("--cache");
      if (cache_dir.empty()) return cli::usage_error(kTool, "--cache needs a directory");
    } else if (a == "--no-cache") {
      cache_dir.clear();
      no_cache = true;
    } else if (a == "--jobs") {
      uint64_t n = 0;
      if (!cli::parse_u64(value("--jobs"), &n) || n < 1 || n > 256)
        return cli::usage_error(kTool, "--jobs must be an integer in 1..256");
      platform::set_worker_count(unsigned(n));
    } else if (a == "--mesh-stats") {
      mesh_stats_path = value("--mesh-stats");
    } else if (a == "--content-dir") {
      content_dir = value("--content-dir");
    } else if (a == "--elements") {
      uint64_t n = 0;
      if (!cli::parse_u64(value("--elements"), &n) || n < 1 || n > EngineLimits::kMaxElements)
        return cli::usage_error(
            kTool, "--elements must be an integer in 1.." + std::to_string(EngineLimits::kMaxElements));
      rad.elements = uint32_t(n);
      given.elements = true;
    } else if (a == "--radiosity-eps") {
      const char* v = value("--radiosity-eps");
      char* end = nullptr;
      const double e = std::strtod(v, &end);
      if (!end || *end || !(e > 0) || e > 1)
        return cli::usage_error(kTool, "--radiosity-eps must be a number in (0, 1]");
      rad.solver.bf_epsilon = float(e);
      given.epsilon = true;
    } else if (a == "--linking") {
      const std::string l = value("--linking");
      if (l != "rays" && l != "all-pairs")
        return cli::usage_error(kTool, "--linking must be rays or all-pairs");
      rad.solver.linking =
          l == "rays" ? content::radiosity::Linking::Rays : content::radiosity::Linking::AllPairs;
      given.linking = true;
    } else if (a == "--link-rays") {
      uint64_t n = 0;
      if (!cli::parse_u64(value("--link-rays"), &n) || n < 16 || n > 65536)
        return cli::usage_error(kTool, "--link-rays must be an integer in 16..65536");
      rad.solver.link_rays = uint32_t(n);
      rad.solver.linking = content::radiosity::Linking::Rays;
      given.linking = true;
    } else if (a == "--criterion") {
      given.criterion = true;
      const std::string c = value("--criterion");
      if (c == "perceptual" || c == "auto") {
        rad.criterion = content::SimplifyCriterion::Perceptual;
        given.auto_criterion = c == "auto";
      } else if (c == "photometric") {
        rad.criterion = content::SimplifyCriterion::Photometric;
      } else if (c.rfind("threshold:", 0) == 0) {
        char* end = nullptr;
        const double t = std::strtod(c.c_str() + 10, &end);
        if (!end || *end || !(t >= 0)) return cli::usage_error(kTool, "threshold:T needs a number T >= 0");
        rad.criterion = content::SimplifyCriterion::Threshold;
        rad.threshold = float(t);
      } else {
        return cli::usage_error(kTool, "--criterion must be perceptual, photometric, auto or threshold:T");
      }
    } else if (a == "--perceptual-terms") {
      std::string list = value("--perceptual-terms");
      if (list == "paper") list = "level0-masking,no-area,children,linear";
      size_t at = 0;
      while (at <= list.size()) {
        const size_t comma = std::min(list.find(',', at), list.size());
        const std::string t = list.substr(at, comma - at);
        if (t == "band-masking") {
          rad.masking = content::CriterionMasking::Band;
        } else if (t == "level0-masking") {
          rad.masking = content::CriterionMasking::Level0;
        } else if (t == "no-masking") {
          rad.masking = content::CriterionMasking::None;
        } else if (t == "area" || t == "no-area") {
          rad.area_weighted = t == "area";
        } else if (t == "leaves" || t == "children") {
          rad.leaf_error = t == "leaves";
        } else if (t == "pooled" || t == "linear") {
          rad.pooling_beta = t == "pooled" ? content::simplify::PerceptualInputs::kPoolingBeta : 1.0f;
        } else {
          return cli::usage_error(kTool,
                                  "--perceptual-terms: unknown term '" + t +
                                      "' (band-masking, level0-masking, no-masking, area, no-area, leaves, "
                                      "children, pooled, linear, or paper)");
        }
        at = comma + 1;
      }
    } else if (ends_with(a, ".obj") || ends_with(a, ".json")) {
      obj_path = a;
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
  if (no_cache) cache_dir.clear();
  // Every output checked writable before any work starts (a scene cooks for minutes).
  const struct {
    const std::string& path;
    bool directory;
    const char* flag;
  } outputs[] = {{out, false, "-o"},
                 {depfile, false, "--depfile"},
                 {tables_path, false, "--tables"},
                 {write_scene, false, "--write-scene"},
                 {elevation_dir, true, "--elevation-maps"},
                 {cache_dir, true, "--cache"},
                 {judge_out, true, "--judge-out"}};
  for (const auto& o : outputs) {
    std::string why;
    if (!o.path.empty() && !cli::writable(o.path, o.directory, &why))
      return cli::fail(kTool, o.path, Error::FileWriteFailed, std::string(o.flag) + ": " + why);
  }
  if ((!judge_out.empty() || !sweeps.empty()) && !judging)
    return cli::usage_error(kTool, "--judge-out and --judge-sweep go with --judge-tables");
  if (judging) {
    if (!out.empty() || !textures.empty() || !builtin.empty() || !obj_path.empty() || !tables_path.empty() ||
        !elevation_dir.empty() || !info_path.empty() || !mesh_stats_path.empty())
      return cli::usage_error(kTool, "--judge-tables takes its images itself and writes no pack");
    return judge_tables(judge_inputs, uint32_t(size), tex_options, judge_out, sweeps);
  }
  if (!info_path.empty()) return info(info_path);
  if (!mesh_stats_path.empty())
    return mesh_stats(mesh_stats_path, rad.elements,
                      !given.criterion                                          ? -1
                      : rad.criterion == content::SimplifyCriterion::Perceptual ? 1
                                                                                : 0);
  if (out.empty() && tables_path.empty() && elevation_dir.empty() && write_scene.empty())
    return cli::usage_error(kTool, "no output given (-o OUT.pack, --tables OUT.csv or --elevation-maps DIR)");
  if (!elevation_dir.empty()) {
    if (Error e = platform::make_directories(elevation_dir); e != Error::Ok)
      return cli::fail(kTool, elevation_dir, e, "cannot create the elevation-map directory");
  }
  if (textures.empty() && builtin.empty() && obj_path.empty())
    return cli::usage_error(kTool, "nothing to cook");
  if (!builtin.empty() && builtin != "textures" && builtin != "cornell" && builtin != "gallery" &&
      builtin != "gallery-x10" && builtin != "chess")
    return cli::usage_error(
        kTool, "unknown built-in '" + builtin + "' (known: textures, cornell, gallery, gallery-x10, chess)");
  if (!write_scene.empty()) {
    if (builtin != "gallery" && builtin != "chess")
      return cli::usage_error(kTool, "--write-scene needs builtin:gallery or builtin:chess");
    const std::string text =
        (builtin == "gallery" ? content::gallery_scene_json() : content::chess_scene_json()) + "\n";
    std::string why;
    if (Error e = platform::write_file_atomic(write_scene, text.data(), text.size(), &why); e != Error::Ok)
      return cli::fail(kTool, write_scene, e, why);
    std::fprintf(stderr, "wrote %s\n", write_scene.c_str());
    if (out.empty()) return 0;
  }
  if (builtin == "gallery" || builtin == "gallery-x10" || builtin == "chess") obj_path = "builtin:" + builtin;
  if (builtin == "cornell" || !obj_path.empty()) {
    if (builtin == "cornell") obj_path.clear();
    if (out.empty()) return cli::usage_error(kTool, "a scene needs an output pack (-o OUT.pack)");
    CacheUse cache;
    if (!cache_dir.empty()) {
      std::string why;
      if (Error e = cache.cache.open(cache_dir, &why); e != Error::Ok)
        return cli::fail(kTool, cache_dir, e, why);
      if (Error e = tool_identity(&cache.tool, &why); e != Error::Ok)
        return cli::fail(kTool, "--cache", e, why);
    }
    return cook_scene(builtin == "cornell" ? "" : obj_path, content_dir, rad, out, given, tex_options,
                      depfile, cache);
  }
  if (!depfile.empty())
    return cli::usage_error(kTool, "--depfile is for scene cooks (a scene .json, .obj or builtin scene)");

  content::PackBuilder builder;
  const size_t total = textures.size() + (builtin.empty() ? 0 : std::size(content::kAllTextureKinds));
  size_t done = 0;
  std::string csv = "texture,format,level_m,level_j,spatial,elevation_mean,luminance_mean\n";
  const uint64_t t_cook = platform::monotonic_ns();
  auto add = [&](const std::string& name, const ImageF& img, const std::string& what) -> int {
    content::CookedTexture t;
    std::vector<GreyImage> maps;
    if (Error e = content::cook_texture(name, img, t, tex_options, elevation_dir.empty() ? nullptr : &maps);
        e != Error::Ok)
      return cli::fail(kTool, what, e,
                       e == Error::InvalidArgument ? "texture name '" + name + "' must be 1..39 bytes" : "");
    std::fprintf(stderr, "[%6.1f s] %zu/%zu %-24s %ux%u, %u levels, %s\n",
                 double(platform::monotonic_ns() - t_cook) / 1e9, ++done, total, name.c_str(), img.width,
                 img.height, t.level_count(), content::texture_formats_text(tex_options.formats).c_str());
    const SpatialTable& tab = t.table;
    char line[256];
    for (const content::CookedFormat& cf : t.formats) {
      const char* fname = pack::format_info(cf.format)->name;
      const bool compressed = pack::format_compressed(cf.format);
      for (uint32_t m = 0; m < tab.levels; ++m) {
        std::snprintf(line, sizeof line, "%s,%s,%u,,,%.6g,%.6g\n", name.c_str(), fname, m,
                      double(tab.elevation_mean[m]), double(cf.luminance_mean[m]));
        csv += line;
        for (uint32_t j = compressed ? m : m + 1; j < tab.levels; ++j) {
          std::snprintf(line, sizeof line, "%s,%s,%u,%u,%.6g,,\n", name.c_str(), fname, m, j,
                        double(cf.spatial[ApproximationTable::index(tab.levels, m, j)]));
          csv += line;
        }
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
    if (Error e = content::load_image(path, img, nullptr, &detail); e != Error::Ok)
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
