#include "eval/compare.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <memory>
#include <sstream>
#include <thread>

#include <nlohmann/json.hpp>

#include "../cli.h"
#include "eval/report.h"
#include "eval/run_util.h"
#include "triage/content/butteraugli.h"
#include "triage/content/image_metrics.h"
#include "triage/engine_core.h"
#include "triage/gpu/envmap_control.h"
#include "triage/gpu/envmap_gpu.h"
#include "triage/gpu/runtime.h"
#include "triage/pack_reader.h"
#include "triage/platform/clock.h"
#include "triage/platform/file.h"
#include "triage/platform/gl.h"
#include "triage/platform/png.h"
#include "triage/platform/threads.h"

namespace triage::eval {

using namespace triage::gpu;  // the harness drives the engine's GPU side
using namespace triage::content;

namespace {

constexpr const char* kTool = "triage-run";

int fail(const std::string& what, Error e, const std::string& detail = "") {
  return cli::fail(kTool, what, e, detail);
}

std::string machine_description() {
  std::ifstream f("/proc/cpuinfo");
  std::string line, model;
  while (std::getline(f, line))
    if (line.rfind("model name", 0) == 0) {
      model = line.substr(line.find(':') + 2);
      break;
    }
  return (model.empty() ? std::string("unknown CPU") : model) + ", " +
         std::to_string(std::thread::hardware_concurrency()) + " hardware threads";
}

struct Variant {
  std::string name, label, colour;
  TexturePolicy policy = TexturePolicy::Gold;
  ResidencyMode mode = ResidencyMode::FrameRate;
  EnvMapPolicy envmaps = EnvMapPolicy::Perceptual;
  bool joint = true;           // Perceptual with Perceptual maps: one decision, the maps in the pool
  uint64_t pool = 0;           // what the policy is held to (gold: measured against)
  uint32_t format_mask = ~0u;  // the pack formats it may use
  Runtime rt;                  // engine, pack, scene, residency controller, target, prediction camera
  std::vector<uint8_t> rgba;
  metrics::LabFrame lab;
  VariantReport report;
  WalkStats stats;
  struct Kept {
    uint32_t frame = 0;
    double ba = -1, de = 0;  // Butteraugli 3-norm (what ranks them), ΔE mean
    std::vector<uint8_t> gold, test, heat, heat_ba;
  };
  Kept worst[2];
};

// The variants walked: gold first, then those the pack calls for, less those --variants
// leaves out. 0, or the exit status.
int make_variants(const CompareOptions& o, uint64_t pool, uint64_t fits_all, bool compressed, bool glossy,
                  std::vector<std::unique_ptr<Variant>>& vs) {
  auto add = [&](const char* name, const char* label, const char* colour, TexturePolicy p, ResidencyMode m,
                 uint64_t pool_bytes, EnvMapPolicy env = EnvMapPolicy::Perceptual) {
    auto v = std::make_unique<Variant>();
    v->format_mask = o.frame.format_mask;
    v->name = name;
    v->label = label;
    v->colour = colour;
    v->policy = p;
    v->mode = m;
    v->pool = pool_bytes;
    v->envmaps = env;
    vs.push_back(std::move(v));
  };
  add("gold", "gold standard", "#222222", TexturePolicy::Gold, ResidencyMode::FrameRate, pool,
      EnvMapPolicy::All);
  add("fits-all", "fits-all", "#7f7f7f", TexturePolicy::Perceptual, ResidencyMode::FrameRate, fits_all,
      EnvMapPolicy::All);
  add("perceptual", "perceptual", "#1f77b4", TexturePolicy::Perceptual, ResidencyMode::FrameRate, pool);
  if (compressed) {  // the same decisions without the compressed formats: what ASTC buys
    add("perceptual-rgba8", "perceptual, RGBA8 only", "#17becf", TexturePolicy::Perceptual,
        ResidencyMode::FrameRate, pool);
    vs.back()->format_mask = 1u << pack::kFormatRgba8Srgb;
  }
  // The naive texture baselines pair with the naive environment-map baseline.
  add("screen-size", "screen-size", "#ff7f0e", TexturePolicy::ScreenSize, ResidencyMode::FrameRate, pool,
      EnvMapPolicy::LargestFirst);
  add("visible-lru", "visible-lru", "#d62728", TexturePolicy::VisibleLru, ResidencyMode::FrameRate, pool,
      EnvMapPolicy::LargestFirst);
  add("perceptual-steady", "perceptual, steady", "#2ca02c", TexturePolicy::Perceptual, ResidencyMode::Steady,
      pool);
  if (glossy) {
    add("env-largest", "env largest-first", "#9467bd", TexturePolicy::Perceptual, ResidencyMode::FrameRate,
        pool, EnvMapPolicy::LargestFirst);
    // The environment maps in their own slots beside the pool (two budgets), against the joint
    // decision of the perceptual variants, which hold the same bytes in one pool (below).
    add("perceptual-split", "perceptual, maps in slots", "#8c564b", TexturePolicy::Perceptual,
        ResidencyMode::FrameRate, pool);
    vs.back()->joint = false;
  }

  if (!o.variants.empty()) {  // only those named (gold is the reference: always)
    std::vector<std::string> names;
    for (size_t b = 0; b <= o.variants.size();) {
      const size_t e = std::min(o.variants.find(',', b), o.variants.size());
      names.push_back(o.variants.substr(b, e - b));
      b = e + 1;
    }
    for (const std::string& n : names)
      if (std::none_of(vs.begin(), vs.end(), [&](const auto& v) { return n == v->name; })) {
        std::fprintf(stderr, "triage-run: --variants: no variant '%s' for this pack and path\n", n.c_str());
        return 1;
      }
    vs.erase(std::remove_if(vs.begin() + 1, vs.end(),
                            [&](const auto& v) {
                              return std::find(names.begin(), names.end(), v->name) == names.end();
                            }),
             vs.end());
  }
  return 0;
}

// Each variant's runtime opened; *path: the walked camera path. 0, or the exit status.
int open_variants(const CompareOptions& o, uint64_t fits_all, std::vector<std::unique_ptr<Variant>>& vs,
                  int32_t* path) {
  std::string detail;
  for (auto& v : vs) {
    // Equal total memory: a joint variant's pool also holds what the split ones' slots hold
    // (a map of the largest face with its chain per slot a glossy object can use).
    const bool joint =
        v->joint && v->policy == TexturePolicy::Perceptual && v->envmaps == EnvMapPolicy::Perceptual;
    if (joint && v.get() != vs[0].get()) {
      const uint64_t slots = std::min<uint64_t>(
          vs[0]->rt.residency().envmaps().glossy_count(),
          o.frame.engine.envmap_slots ? o.frame.engine.envmap_slots : EngineLimits::kDefaultEnvmapSlots);
      const uint32_t face = EnvMapOptions{}.face_size;
      v->pool += slots * cube_bytes(face, cube_level_count(face));
    }
    const bool gold = v->policy == TexturePolicy::Gold;
    const bool all_maps = v->envmaps == EnvMapPolicy::All;
    RuntimeDesc rd = runtime_desc(o.frame);  // the run's shared options, then the variant's own
    rd.pack_path = o.pack_path;
    rd.engine.texture_pool_bytes = gold ? fits_all : v->pool;
    if (all_maps) rd.engine.envmap_slots = EngineLimits::kMaxEnvmapSlots;
    ResidencyOptions& ro = rd.residency;
    ro.policy = v->policy;
    ro.mode = v->mode;
    ro.pool_bytes = v->pool;
    ro.format_mask = gold ? ~0u : v->format_mask;
    ro.envmap.policy = v->envmaps;
    ro.joint_envmaps = v->joint;
    ro.envmap.target_ms = all_maps ? 0.0 : o.frame.target_ms;  // the references refresh a map every frame
    ro.view_probe = true;  // latency and pop from what the player had on screen, as the walkthrough
    if (Error e = v->rt.open(rd, &detail); e != Error::Ok)
      return fail(o.pack_path + " (" + v->name + ")", e, detail);
    if (Error e = platform::make_directories(o.out_dir + "/frames/" + v->name); e != Error::Ok)
      return fail(o.out_dir + "/frames/" + v->name, e);
    *path = o.path_name.empty() ? (v->rt.pack().path_count() ? 0 : -1)
                                : v->rt.pack().find_path(o.path_name.c_str());
    if (*path < 0)
      return fail(
          o.pack_path, Error::InvalidArgument,
          o.path_name.empty() ? "the pack has no camera path" : "no camera path named '" + o.path_name + "'");
  }
  return 0;
}

// The perceptual variant's figures of frame f: its estimates, coverage and residency (Figures
// 13-B and 15), and at the bar frames its textures against screen-size's (and Figure 16).
struct PerceptualFigures {
  std::string estimates;  // DIR/estimates.jsonl
  std::vector<double> coverage_total;
  std::vector<std::vector<double>> level_all;
};
void record_perceptual(Variant& p, Variant* screen, uint32_t f, float t, const std::vector<uint32_t>& shown,
                       const uint32_t (&bar_frames)[4], ReportData& rep, PerceptualFigures& fig) {
  Variant* const perceptual = &p;
  const PackReader& pk = perceptual->rt.pack();
  std::string& estimates = fig.estimates;
  std::vector<double>& coverage_total = fig.coverage_total;
  std::vector<std::vector<double>>& level_all = fig.level_all;
  if (rep.glossy)
    append_estimates(estimates, f, perceptual->rt.pack(), perceptual->rt.scene(),
                     perceptual->rt.residency().envmaps());
  // Coverage and residency of the perceptual run, for Figures 13-B and 15.
  const TextureManager& pm = perceptual->rt.residency().manager();
  for (uint32_t tex : shown) {
    coverage_total[tex] += double(pm.view(tex).pixels);
    level_all[tex].push_back(double(perceptual->rt.scene().streamer().resident_first(tex)));
  }
  for (uint32_t bf : bar_frames) {
    if (bf != f || (!rep.bars.empty() && rep.bars.back().frame == f)) continue;
    TextureBars b;
    b.frame = f;
    b.time = double(t);
    b.variants = {"perceptual"};
    if (screen) b.variants.push_back("screen-size");
    b.resident.resize(b.variants.size());
    for (uint32_t tex : shown) {
      if (!pm.view(tex).pixels) continue;
      b.names.push_back(pk.texture(tex).name);
      b.wanted.push_back(int(pm.view(tex).finest));
      b.coverage.push_back(double(pm.view(tex).pixels) / double(std::max(1u, pm.frame_pixels())));
      b.resident[0].push_back(int(perceptual->rt.scene().streamer().resident_first(tex)));
      if (screen) b.resident[1].push_back(int(screen->rt.scene().streamer().resident_first(tex)));
    }
    rep.bars.push_back(std::move(b));
    if (rep.glossy) {  // Figure 16
      const EnvMapController& em = perceptual->rt.residency().envmaps();
      EnvBars eb;
      eb.frame = f;
      eb.time = double(t);
      for (uint32_t k = 0; k < em.glossy_count(); ++k) {
        const EnvMapEstimate& e = em.estimate(k);
        if (!(e.coverage > 0)) continue;
        eb.names.push_back(pk.object_name(e.object));
        eb.loss.push_back(-double(e.q_e));
        eb.coverage.push_back(double(e.coverage));
        eb.has_map.push_back(e.has_map ? 1 : 0);
      }
      rep.env_bars.push_back(std::move(eb));
    }
  }
}

// Each variant's two worst judged frames, with the gold frame and the heat maps. 0, or the
// exit status.
int write_worst(const CompareOptions& o, const ReportData& rep, std::vector<std::unique_ptr<Variant>>& vs) {
  std::string detail;
  for (size_t k = 1; k < vs.size(); ++k) {
    Variant& v = *vs[k];
    for (const Variant::Kept& kept : v.worst) {
      if (kept.ba < 0) continue;
      VariantReport::Shot s;
      s.frame = kept.frame;
      s.time = rep.time[kept.frame];
      s.de_mean = kept.de;
      s.ba = kept.ba;
      char base[64];
      std::snprintf(base, sizeof base, "frames/%s/worst-%05u", v.name.c_str(), kept.frame);
      s.gold_png = std::string(base) + "-gold.png";
      s.png = std::string(base) + ".png";
      s.heat_png = std::string(base) + "-deltaE.png";
      s.ba_png = std::string(base) + "-butteraugli.png";
      const std::pair<const std::string*, const std::vector<uint8_t>*> files[] = {{&s.gold_png, &kept.gold},
                                                                                  {&s.png, &kept.test},
                                                                                  {&s.heat_png, &kept.heat},
                                                                                  {&s.ba_png, &kept.heat_ba}};
      for (const auto& [file, px] : files)
        if (Error e = platform::write_png(o.out_dir + "/" + *file, int(o.frame.width), int(o.frame.height), 4,
                                          px->data(), &detail);
            e != Error::Ok)
          return fail(*file, e, detail);
      v.report.worst.push_back(s);
    }
    std::sort(v.report.worst.begin(), v.report.worst.end(),
              [](const VariantReport::Shot& a, const VariantReport::Shot& b) { return a.frame < b.frame; });
  }
  return 0;
}

// Each variant's summary.json entry, its report's figures, and its line of the printed table.
nlohmann::json summarise_variants(const CompareOptions& o, std::vector<std::unique_ptr<Variant>>& vs,
                                  std::string& table, uint64_t& gpu_peak_all) {
  nlohmann::json policies = nlohmann::json::array();
  for (auto& vptr : vs) {
    Variant& v = *vptr;
    VariantReport& r = v.report;
    r.name = v.name;
    r.label = v.label;
    r.colour = v.colour;
    r.pool = v.pool;
    r.formats.clear();
    for (const auto& f : texture_formats_json(v.rt.pack(), v.rt.scene().format_mask())) {
      if (!r.formats.empty()) r.formats += ',';
      r.formats += f.get<std::string>();
    }
    r.frame_ms = v.stats.frame_ms;
    r.upload_total = v.stats.upload_total;
    r.resident_peak = v.stats.resident_peak;
    r.gpu_peak = v.rt.engine().gpu().peak();
    r.gpu_limit = v.rt.engine().gpu().limit();
    for (uint32_t b = 0; b < GpuMemory::kBudgets; ++b) {
      r.gpu_budget_peak.push_back(v.rt.engine().gpu().pool(GpuBudget(b)).peak());
      r.gpu_budget_limit.push_back(v.rt.engine().gpu().pool(GpuBudget(b)).limit());
    }
    gpu_peak_all = std::max(gpu_peak_all, r.gpu_peak);
    r.violations = v.stats.violations;
    r.gap_bound_max = v.stats.gap_max;
    r.frame_ms_median = percentile(r.frame_ms, 0.5);
    r.frame_ms_p95 = percentile(r.frame_ms, 0.95);
    r.transfer_ms_median = percentile(r.transfer_ms, 0.5);
    for (double x : r.transfer_ms) r.transfer_ms_total += x;
    r.de_mean = mean(r.frame_de_mean);
    r.de_p95 = mean(r.frame_de_p95);
    r.jnd_pct = mean(r.frame_jnd_pct);
    r.ssim_mean = r.frame_ssim.empty() ? 1.0 : mean(r.frame_ssim);
    r.ba_mean = mean(r.frame_ba);
    r.ba_p95 = percentile(r.frame_ba, 0.95);
    r.ba_max = r.frame_ba.empty() ? 0.0 : *std::max_element(r.frame_ba.begin(), r.frame_ba.end());
    r.ba_max_mean = mean(r.frame_ba_max);
    r.allocator_ms_median = percentile(v.stats.allocator_ms, 0.5);
    r.treat_ms_median = percentile(v.stats.treat_ms, 0.5);
    r.manager_ms_median = percentile(v.stats.manager_ms, 0.5);
    r.envmap_policy = std::string(envmap_policy_name(v.envmaps)) +
                      (v.rt.residency().envmaps().joint() ? " (one pool with the textures)" : "");
    r.env_maps_completed = v.stats.env_maps_completed;
    r.frames_over_target = o.frame.target_ms > 0 ? uint32_t(count_over(r.frame_ms, o.frame.target_ms)) : 0;
    policies.push_back({
        {"policy", v.name},
        {"mode", mode_name(v.mode)},
        {"texture_pool_bytes", v.pool},
        {"texture_formats", texture_formats_json(v.rt.pack(), v.rt.scene().format_mask())},
        {"frame_ms_median", r.frame_ms_median},
        {"frame_ms_p95", r.frame_ms_p95},
        {"deltaE_mean", r.de_mean},
        {"deltaE_p95", r.de_p95},
        {"jnd_pct", r.jnd_pct},
        {"ssim_mean", r.ssim_mean},
        {"butteraugli_3norm_mean", r.ba_mean},
        {"butteraugli_3norm_p95", r.ba_p95},
        {"butteraugli_3norm_max", r.ba_max},
        {"butteraugli_max_mean", r.ba_max_mean},
        {"butteraugli_frames", r.frame_ba.size()},
        {"upload_bytes_total", r.upload_total},
        {"upload_bytes_per_frame_median", percentile(r.uploaded, 0.5)},
        {"transfer_ms_median", r.transfer_ms_median},
        {"transfer_ms_total", r.transfer_ms_total},
        {"resident_peak_bytes", r.resident_peak},
        {"gpu_bytes_peak", r.gpu_peak},
        {"gpu_bytes_limit", r.gpu_limit},
        {"gpu_budgets", gpu_budgets_json(v.rt.engine().gpu())},
        {"budget_violations", r.violations},
        {"allocator_ms_median", r.allocator_ms_median},
        {"treat_ms_median", r.treat_ms_median},
        {"manager_ms_median", r.manager_ms_median},
        {"gap_bound_max", r.gap_bound_max},
        {"envmap_policy", r.envmap_policy},
        {"envmap_slots", v.rt.engine().envmap_slots().limit()},
        {"env_maps_shown_mean", mean(r.env_shown)},
        {"env_face_texels_mean", mean(r.env_texels)},
        {"env_maps_completed", r.env_maps_completed},
        {"frames_over_target", r.frames_over_target},
    });
    add_texture_timing(policies.back(), v.stats, double(v.rt.engine().desc().allocator_slice_us) / 1000.0,
                       v.rt.residency().latency_histogram(), v.rt.residency().view_latency());
    r.texture_main_ms = v.stats.manager_ms;
    r.texture_main_cpu_ms = v.stats.manager_cpu_ms;
    r.io_busy_ms = v.stats.io_busy_ms;
    r.pop_share = v.stats.pop_share;
    r.view_pop_share = v.stats.view_pop_share;
    const nlohmann::json& pj = policies.back();
    r.texture_main_p99 = pj["texture_main_ms_p99"];
    r.texture_main_max = pj["texture_main_ms_max"];
    r.texture_main_cpu_p99 = pj["texture_main_cpu_ms_p99"];
    r.texture_main_cpu_max = pj["texture_main_cpu_ms_max"];
    r.frames_over_slice = pj["frames_over_slice"];
    r.frames_over_slice_cpu = pj["frames_over_slice_cpu"];
    r.latency_p50 = pj["latency_frames_p50"];
    r.latency_p95 = pj["latency_frames_p95"];
    r.latency_p99 = pj["latency_frames_p99"];
    r.latency_max = pj["latency_frames_max"];
    r.latency_samples = pj["latency_samples"];
    r.pop_share_total = pj["pop_share"];
    // (absent without the view probe: a scene without textures)
    r.view_latency_p50 = pj.value("view_latency_frames_p50", 0.0);
    r.view_latency_p95 = pj.value("view_latency_frames_p95", 0.0);
    r.view_latency_p99 = pj.value("view_latency_frames_p99", 0.0);
    r.view_latency_max = pj.value("view_latency_frames_max", 0.0);
    r.view_latency_samples = pj.value("view_latency_samples", uint64_t(0));
    r.view_pop_share_total = pj.value("view_pop_share", 0.0);
    r.io_busy_total = pj["io_busy_ms_total"];
    r.io_errors = pj["io_errors"];
    char line[256];
    std::snprintf(line, sizeof line, "%-18s %10.2f %10.2f %9.3f %9.3f %9.3f %8.2f %8.4f %10.1f %6u\n",
                  v.name.c_str(), r.frame_ms_median, r.frame_ms_p95, r.ba_mean, r.ba_max_mean, r.de_mean,
                  r.jnd_pct, r.ssim_mean, double(r.upload_total) / 1048576.0, r.violations);
    table += line;
  }
  return policies;
}

// The per-frame data behind the plots, one CSV per variant. 0, or the exit status.
int write_frame_csvs(const CompareOptions& o, const ReportData& rep, uint32_t nframes) {
  std::string detail;
  for (const VariantReport& r : rep.variants) {
    std::string csv =
        "frame,time_s,frame_ms,texture_ms,texture_cpu_ms,pop_share,view_pop_share,uploaded_bytes,transfer_ms_"
        "model,"
        "resident_bytes,gpu_bytes,Q,deltaE_mean,"
        "deltaE_p95,jnd_pct,ssim,butteraugli_3norm,butteraugli_max\n";
    size_t judged = 0;  // Butteraugli's columns: empty on the frames it does not score
    for (uint32_t f = 0; f < nframes; ++f) {
      char line[320];
      const bool g = r.frame_de_mean.empty();
      const bool scored = judged < rep.judged.size() && rep.judged[judged] == f;
      char ba[64] = ",";
      if (scored) {
        if (g)
          std::snprintf(ba, sizeof ba, "0,0");
        else
          std::snprintf(ba, sizeof ba, "%.5f,%.5f", r.frame_ba[judged], r.frame_ba_max[judged]);
        ++judged;
      }
      std::snprintf(line, sizeof line,
                    "%u,%.4f,%.3f,%.4f,%.4f,%.5f,%.5f,%.0f,%.4f,%.0f,%.0f,%.6g,%.4f,%.3f,%.3f,%.5f,%s\n", f,
                    rep.time[f], r.frame_ms[f], r.texture_main_ms[f], r.texture_main_cpu_ms[f],
                    r.pop_share[f], r.view_pop_share[f], r.uploaded[f], r.transfer_ms[f], r.resident[f],
                    r.gpu_bytes[f], r.q[f], g ? 0.0 : r.frame_de_mean[f], g ? 0.0 : r.frame_de_p95[f],
                    g ? 0.0 : r.frame_jnd_pct[f], g ? 1.0 : r.frame_ssim[f], ba);
      csv += line;
    }
    const std::string file = o.out_dir + "/frames/" + r.name + ".csv";
    if (Error e = platform::write_file_atomic(file, csv.data(), csv.size(), &detail); e != Error::Ok)
      return fail(file, e, detail);
  }
  return 0;
}

}  // namespace

int run_compare(const CompareOptions& o, const platform::GlInfo& gl) {
  std::string detail;
  if (Error e = platform::make_directories(o.out_dir + "/frames"); e != Error::Ok)
    return fail(o.out_dir + "/frames", e, "cannot create the output directory");
  // The scene's full texture memory sets the default pool and fits-all.
  uint64_t full = 0;
  bool glossy = false;      // some surface reflects its environment: the env-map baseline runs too
  bool compressed = false;  // the pack has compressed formats the run allows: RGBA8-only runs too
  {
    PackProbe probe;
    std::string what;
    if (Error e = probe.open(o.pack_path, &what); e != Error::Ok) return fail(what, e);
    const PackReader& pack = probe.pack;
    if (!pack.has_radiosity())
      return fail(o.pack_path, Error::InvalidArgument, "the pack has no scene to walk");
    for (uint32_t t = 0; t < pack.texture_count(); ++t) {
      full += pack.subpyramid_bytes(t,
                                    pack.find_format(t, pack::kFormatRgba8Srgb) >= 0
                                        ? uint32_t(pack.find_format(t, pack::kFormatRgba8Srgb))
                                        : 0u,
                                    0);
      for (uint32_t f = 0; f < pack.texture(t).format_count; ++f)
        compressed = compressed || (pack::format_compressed(pack.texture(t).formats[f]) &&
                                    ((o.frame.format_mask >> pack.texture(t).formats[f]) & 1u));
    }
    if (const SurfaceShading* sh = pack.polygon_shading())
      for (uint32_t p = 0; p < pack.radiosity_header().polygon_count && !glossy; ++p) glossy = sh[p].rs > 0;
  }
  const uint64_t pool =
      o.pool_bytes ? o.pool_bytes : std::max<uint64_t>(uint64_t(double(full) * o.pool_fraction), 1ull << 20);
  const uint64_t fits_all = std::max<uint64_t>(full + (1ull << 20), pool);

  std::vector<std::unique_ptr<Variant>> vs;
  if (int rc = make_variants(o, pool, fits_all, compressed, glossy, vs)) return rc;
  int32_t path = -1;
  if (int rc = open_variants(o, fits_all, vs, &path)) return rc;
  Variant& gold = *vs[0];
  const PackReader& pk = gold.rt.pack();
  const float length = path_duration(pk.path_keys(uint32_t(path)), pk.path_key_count(uint32_t(path)));
  const float walked = o.duration > 0 ? std::min(o.duration, length) : length;
  const uint32_t nframes = uint32_t(std::floor(walked * o.fps)) + 1;
  const ParallelFor pf = platform::parallel_for();

  ReportData rep;
  rep.scene = pack_stem(o.pack_path);
  rep.pack = o.pack_path;
  rep.path = pk.path_name(uint32_t(path));
  rep.renderer = gl.renderer;
  rep.gl_version = gl.version;
  rep.machine = machine_description();
  rep.width = o.frame.width;
  rep.height = o.frame.height;
  rep.frames = nframes;
  rep.fps = o.fps;
  rep.bus_bytes_per_s = o.bus_bytes_per_s;
  rep.pool = pool;
  rep.full_texture_bytes = full;
  for (const auto& f : texture_formats_json(vs[0]->rt.pack()))
    rep.pack_formats += (rep.pack_formats.empty() ? "" : ",") + f.get<std::string>();
  rep.upload_per_frame = gold.rt.engine().upload().limit();
  rep.glossy = gold.rt.residency().envmaps().glossy_count();
  // (--variants may leave either out: the perceptual figures are then left out, the texture
  // bars drawn for perceptual alone)
  auto named = [&](const char* name) -> Variant* {
    for (auto& v : vs)
      if (v->name == name) return v.get();
    return nullptr;
  };
  Variant* const perceptual = named("perceptual");
  Variant* const screen = named("screen-size");
  rep.envmap_slots =
      uint32_t((perceptual ? perceptual : vs.back().get())->rt.engine().envmap_slots().limit());
  rep.target_ms = o.frame.target_ms;

  // Shown textures, and the frames whose per-texture approximations the report draws.
  std::vector<uint32_t> shown;
  for (uint32_t t = 0; t < pk.texture_count(); ++t)
    if (gold.rt.scene().streamer().used(t)) shown.push_back(t);
  const uint32_t bar_frames[4] = {nframes / 5, nframes * 9 / 20, nframes * 7 / 10, nframes - 1};
  PerceptualFigures figures;
  figures.coverage_total.assign(pk.texture_count(), 0.0);
  figures.level_all.resize(pk.texture_count());
  const std::vector<double>& coverage_total = figures.coverage_total;
  const std::vector<std::vector<double>>& level_all = figures.level_all;
  const std::string& estimates = figures.estimates;

  // Load time: every manager primed from the first pose (outside the timed frames).
  for (auto& v : vs) v->stats.reserve(nframes);  // (the walk grows none of its series)
  const CameraPose first = gold.rt.path_pose(uint32_t(path), 0.0f);
  for (auto& v : vs)
    if (Error e = v->rt.prime(&first); e != Error::Ok) return fail(v->name + ": texture manager", e);
  std::vector<float> de, distance;
  const uint32_t judge_every = o.judge_every ? o.judge_every : kJudgeEvery;
  rep.judge_every = judge_every;
  const metrics::Butteraugli butteraugli(0, perception::DisplayModel{});
  if (!butteraugli.ok()) return fail("Butteraugli", Error::MetricFailed);
  uint64_t judge_ns = 0;
  const uint64_t start = platform::monotonic_ns();
  for (uint32_t f = 0; f < nframes; ++f) {
    const float t = float(f) / o.fps;
    rep.time.push_back(double(t));
    const CameraPose pose = gold.rt.path_pose(uint32_t(path), t);
    for (auto& vptr : vs) {
      Variant& v = *vptr;
      // The frame as the engine runs it: manager, streaming, draw, ID pass, all timed.
      const uint64_t t0 = platform::monotonic_ns();
      ResidencyFrame rf;
      if (Error e = v.rt.frame(&pose, ResidencyController::Draw{}, &rf); e != Error::Ok)
        return fail(v.name + ": texture manager", e);
      const double ms = double(platform::monotonic_ns() - t0) / 1e6;
      if (o.pace && f + 1 < nframes) {  // the display's wait, the streaming going on in it
        if (Error e = v.rt.idle(t0 + uint64_t(1e9 / double(o.fps)), &rf); e != Error::Ok)
          return fail(v.name + ": texture manager", e);
      }
      v.stats.add(rf, ms);
      VariantReport& r = v.report;
      r.uploaded.push_back(double(rf.stream.uploaded_bytes));
      r.transfer_ms.push_back(double(rf.stream.uploaded_bytes) / o.bus_bytes_per_s * 1e3);
      r.resident.push_back(double(rf.resident_bytes));
      r.gpu_bytes.push_back(double(v.rt.engine().gpu().used()));
      r.q.push_back(rf.quality);
      r.env_shown.push_back(double(rf.env.maps_shown));
      r.env_steps.push_back(double(rf.env.steps));
      r.env_texels.push_back(double(rf.env.face_texels));
      if (Error e = v.rt.target().read_rgba(v.rgba); e != Error::Ok) return fail("read-back", e);
    }
    if (perceptual)
      record_perceptual(*perceptual, screen, f, t, shown, bar_frames, rep,
                        figures);  // (its figures; the metrics below are every variant's)
    // Every image against the gold one.
    metrics::to_lab(gold.rgba.data(), o.frame.width, o.frame.height, gold.lab, pf);
    char name[48];
    const bool bar_frame = std::find(std::begin(bar_frames), std::end(bar_frames), f) != std::end(bar_frames);
    const bool judged = f % judge_every == 0;
    if (judged) {
      rep.judged.push_back(f);
      rep.judged_time.push_back(double(t));
    }
    for (size_t k = 1; k < vs.size(); ++k) {
      Variant& v = *vs[k];
      metrics::to_lab(v.rgba.data(), o.frame.width, o.frame.height, v.lab, pf);
      const metrics::FrameDiff d = metrics::compare(gold.lab, v.lab, &de, pf);
      v.report.frame_de_mean.push_back(d.delta_e_mean);
      v.report.frame_de_p95.push_back(d.delta_e_p95);
      v.report.frame_jnd_pct.push_back(100.0 * d.jnd_share);
      v.report.frame_ssim.push_back(d.ssim);
      if (!judged) continue;
      // Butteraugli, the judge (every judge_every-th frame).
      const uint64_t j0 = platform::monotonic_ns();
      metrics::ButteraugliScore b;
      if (Error e = butteraugli.score(gold.rgba.data(), v.rgba.data(), o.frame.width, o.frame.height, &b,
                                      &distance, &detail);
          e != Error::Ok)
        return fail(v.name + ": Butteraugli", e, detail);
      judge_ns += platform::monotonic_ns() - j0;
      v.report.frame_ba.push_back(b.norm3);
      v.report.frame_ba_max.push_back(b.max);
      // Keep the two judged frames of largest Butteraugli distance, at least 2 s apart: a frame
      // near a kept one can only replace it; otherwise it competes with the smaller of the two.
      auto near = [&](const Variant::Kept& kept) {
        return kept.ba >= 0 && std::abs(double(kept.frame) - double(f)) < 2.0 * o.fps;
      };
      Variant::Kept* slot = near(v.worst[0])                 ? &v.worst[0]
                            : near(v.worst[1])               ? &v.worst[1]
                            : v.worst[0].ba <= v.worst[1].ba ? &v.worst[0]
                                                             : &v.worst[1];
      if (b.norm3 > slot->ba && b.norm3 > 0) {
        slot->frame = f;
        slot->ba = b.norm3;
        slot->de = d.delta_e_mean;
        slot->gold = gold.rgba;
        slot->test = v.rgba;
        metrics::heat_map(de, slot->heat);
        metrics::butteraugli_heat_map(distance, slot->heat_ba);
      }
    }
    if (o.all_frames || bar_frame) {
      for (auto& vptr : vs) {
        std::snprintf(name, sizeof name, "/frames/%s/%05u.png", vptr->name.c_str(), f);
        if (Error e = platform::write_png(o.out_dir + name, int(o.frame.width), int(o.frame.height), 4,
                                          vptr->rgba.data(), &detail);
            e != Error::Ok)
          return fail(o.out_dir + name, e, detail);
      }
    }
    if (f % 10 == 0 || f + 1 == nframes) {
      const double el = double(platform::monotonic_ns() - start) / 1e9;
      std::fprintf(stderr, "\r[compare %s] frame %u/%u, %.0f s elapsed, about %.0f s left   ",
                   rep.path.c_str(), f + 1, nframes, el, el / double(f + 1) * double(nframes - f - 1));
    }
  }
  std::fprintf(stderr, "\n");
  rep.compare_seconds = double(platform::monotonic_ns() - start) / 1e9;
  rep.judge_seconds = double(judge_ns) / 1e9;

  if (int rc = write_worst(o, rep, vs)) return rc;

  // Figure 13-B: the eight textures shown most over the walk.
  std::vector<uint32_t> by_cov = shown;
  std::sort(by_cov.begin(), by_cov.end(),
            [&](uint32_t a, uint32_t b) { return coverage_total[a] > coverage_total[b]; });
  for (size_t i = 0; i < std::min<size_t>(8, by_cov.size()); ++i) {
    rep.level_names.push_back(pk.texture(by_cov[i]).name);
    rep.level_series.push_back(level_all[by_cov[i]]);
  }

  std::string table;
  uint64_t gpu_peak_all = 0;  // the largest GPU account of any variant
  const nlohmann::json policies = summarise_variants(o, vs, table, gpu_peak_all);
  for (auto& v : vs) rep.variants.push_back(v->report);
  if (int rc = write_frame_csvs(o, rep, nframes)) return rc;
  const nlohmann::json summary = {
      {"scene", rep.scene},
      {"pack", rep.pack},
      {"path", rep.path},
      {"renderer", rep.renderer},
      {"gl_version", rep.gl_version},
      {"machine", rep.machine},
      {"width", o.frame.width},
      {"height", o.frame.height},
      {"frames", nframes},
      {"fps_of_path_time", o.fps},
      {"texture_pool_bytes", pool},
      {"full_texture_bytes", full},
      {"texture_formats", texture_formats_json(vs[0]->rt.pack())},
      {"upload_bytes_per_frame", rep.upload_per_frame},
      {"bus_bytes_per_s", o.bus_bytes_per_s},
      {"glossy_objects", rep.glossy},
      {"envmap_slots", rep.envmap_slots},
      {"target_ms", o.frame.target_ms},
      {"gpu_bytes_peak", gpu_peak_all},
      {"deterministic", o.frame.deterministic},
      // The frame loop's options as the runtime resolved them (the walk's summary too).
      {"predict_frames", gold.rt.desc().prediction.frames_ahead},
      {"guard_band", gold.rt.desc().prediction.fov_scale},
      {"coverage_history", gold.rt.desc().residency.coverage_history},
      {"hidden_recency", gold.rt.desc().residency.hidden_recency},
      {"id_map_every", gold.rt.desc().residency.id_map_interval},
      {"finish_frames", o.frame.finish_frames},
      {"paced", o.pace},
      {"upload_thread", vs[0]->rt.scene().streamer().uploader().threaded()},
      {"copy_image", vs[0]->rt.scene().streamer().copy_image()},
      {"butteraugli_every", judge_every},
      {"butteraugli_frames", rep.judged.size()},
      {"butteraugli_intensity_target", butteraugli.intensity_target()},
      {"butteraugli_seconds", rep.judge_seconds},
      {"compare_seconds", rep.compare_seconds},
      {"policies", policies},
  };
  const std::string text = summary.dump(2) + "\n";
  if (Error e = platform::write_file_atomic(o.out_dir + "/summary.json", text.data(), text.size(), &detail);
      e != Error::Ok)
    return fail(o.out_dir + "/summary.json", e, detail);
  if (rep.glossy) {
    const std::string file = o.out_dir + "/estimates.jsonl";
    if (Error e = platform::write_file_atomic(file, estimates.data(), estimates.size(), &detail);
        e != Error::Ok)
      return fail(file, e, detail);
  }
  if (Error e = write_report(rep, o.out_dir, &detail); e != Error::Ok)
    return fail(o.out_dir + "/report.html", e, detail);
  std::printf("compare %s: %u frames at %ux%u, pool %.1f MiB of %.1f MiB (%s)\n", rep.path.c_str(), nframes,
              o.frame.width, o.frame.height, double(pool) / 1048576.0, double(full) / 1048576.0,
              gl.renderer.c_str());
  std::printf("%-18s %10s %10s %9s %9s %9s %8s %8s %10s %6s\n", "policy", "median ms", "p95 ms", "BA 3-norm",
              "BA max", "dE mean", "JND %", "SSIM", "upload MiB", "viol.");
  std::printf("%s", table.c_str());
  std::printf(
      "Butteraugli (BA: 3-norm and max distance, means) on every %u%s frame: %zu frames, %.0f s of the "
      "comparison's %.0f s\n",
      judge_every,
      judge_every == 1   ? "st"
      : judge_every == 2 ? "nd"
      : judge_every == 3 ? "rd"
                         : "th",
      rep.judged.size(), rep.judge_seconds, rep.compare_seconds);
  std::printf("report: %s/report.html\n", o.out_dir.c_str());
  return 0;
}

}  // namespace triage::eval
