#include "eval/mesh_compare.h"

#include <algorithm>
#include <cstdio>
#include <sstream>

#include <nlohmann/json.hpp>

#include "../cli.h"
#include "eval/report.h"
#include "eval/run_util.h"
#include "triage/camera_path.h"
#include "triage/content/butteraugli.h"
#include "triage/content/image_metrics.h"
#include "triage/gpu/runtime.h"
#include "triage/platform/file.h"
#include "triage/platform/gl.h"
#include "triage/platform/png.h"

namespace triage::eval {

namespace metrics = content::metrics;

namespace {

constexpr const char* kTool = "triage-run";
constexpr const char* kCriterion[2] = {"photometric", "perceptual"};

int fail(const std::string& what, Error e, const std::string& detail = "") {
  return cli::fail(kTool, what, e, detail);
}

}  // namespace

int run_mesh_compare(const MeshCompareOptions& o, const platform::GlInfo& gl,
                     std::vector<MeshCompareRow>* out_rows) {
  std::string detail;
  if (o.counts.empty()) return fail("--mesh-compare", Error::InvalidArgument, "no element count given");
  // The element budget must hold the full solution: probe the pack for its leaf count first.
  uint32_t leaves = 0;
  {
    PackProbe probe;
    std::string what;
    if (Error e = probe.open(o.pack_path, &what); e != Error::Ok) return fail(what, e);
    if (!probe.pack.has_radiosity())
      return fail(o.pack_path, Error::InvalidArgument, "the pack has no radiosity mesh");
    leaves = probe.pack.radiosity_header().leaf_count;
  }
  for (uint32_t n : o.counts)
    if (n == 0 || n >= leaves)
      return fail("--mesh-compare", Error::InvalidArgument,
                  "element count " + std::to_string(n) + " must be in 1.." + std::to_string(leaves - 1) +
                      " (the pack's full solution has " + std::to_string(leaves) + " elements)");
  if (Error e = platform::make_directories(o.out_dir); e != Error::Ok)
    return fail(o.out_dir, e, "cannot create the output directory");

  // The full solution first: every level of every texture resident (the gold standard's), the
  // scene only (no residency controller), reloaded at each count below.
  gpu::RuntimeDesc desc;
  desc.engine.texture_pool_bytes = 1ull << 30;
  desc.engine.max_elements = std::max(leaves, EngineLimits::kDefaultMaxElements);
  desc.engine.envmap_slots = 1;
  desc.pack_path = o.pack_path;
  desc.width = o.width;
  desc.height = o.height;
  desc.elements = leaves;
  desc.criterion = 0;
  desc.controller = false;
  gpu::Runtime rt;
  if (Error e = rt.open(desc, &detail); e != Error::Ok) return fail(o.pack_path, e, detail);
  const PackReader& pack = rt.pack();
  const gpu::SceneGpu& scene = rt.scene();

  // The views: poses along the camera path, or the framing view.
  int32_t path = -1;
  if (!o.path_name.empty()) {
    path = pack.find_path(o.path_name.c_str());
    if (path < 0)
      return fail(o.pack_path, Error::InvalidArgument, "no camera path named '" + o.path_name + "'");
  } else if (pack.path_count() > 0) {
    path = 0;
  }
  const CameraKey* keys = path >= 0 ? pack.path_keys(uint32_t(path)) : nullptr;
  const uint32_t nkeys = path >= 0 ? pack.path_key_count(uint32_t(path)) : 0;
  const uint32_t views = keys ? std::max<uint32_t>(1, o.views) : 1;
  std::vector<float> times(views, 0.0f);
  if (keys)
    for (uint32_t v = 0; v < views; ++v)
      times[v] = path_duration(keys, nkeys) * (float(v) + 0.5f) / float(views);

  std::vector<uint8_t> rgba, heat;
  std::vector<float> de;
  auto render = [&](uint32_t v) -> Error {
    const CameraPose pose = keys ? rt.path_pose(uint32_t(path), times[v]) : CameraPose{};
    if (Error e = rt.frame(keys ? &pose : nullptr, gpu::ResidencyController::Draw{false, false}, nullptr);
        e != Error::Ok)
      return e;
    return rt.target().read_rgba(rgba);
  };
  auto write = [&](const std::string& name, const std::vector<uint8_t>& px) -> Error {
    return platform::write_png(o.out_dir + "/" + name, int(o.width), int(o.height), 4, px.data(), &detail);
  };
  auto view_name = [&](uint32_t v) { return views > 1 ? "-v" + std::to_string(v) : std::string(); };

  // The full solution from every view (the reference).
  const uint32_t full = scene.elements_shown();
  std::vector<metrics::LabFrame> gold(views);
  std::vector<std::vector<uint8_t>> gold_rgba(views);
  for (uint32_t v = 0; v < views; ++v) {
    if (Error e = render(v); e != Error::Ok) return fail("read-back", e);
    metrics::to_lab(rgba.data(), o.width, o.height, gold[v]);
    gold_rgba[v] = rgba;
    if (Error e = write("full" + view_name(v) + ".png", rgba); e != Error::Ok)
      return fail("full" + view_name(v) + ".png", e, detail);
  }
  std::printf("mesh compare: %s, full solution %u elements, %u view%s at %ux%u\n",
              pack_stem(o.pack_path).c_str(), full, views, views > 1 ? "s" : "", o.width, o.height);

  std::ostringstream csv;
  csv << "criterion,requested,elements,view,time,de_mean,de_p95,jnd_pct,ssim,butteraugli_3norm,butteraugli_"
         "max\n";
  const metrics::Butteraugli butteraugli(0, perception::DisplayModel{});
  std::vector<float> distance;
  if (!butteraugli.ok()) return fail("Butteraugli", Error::MetricFailed);
  MeshReportData report;
  report.scene = pack_stem(o.pack_path);
  report.pack = o.pack_path;
  report.renderer = gl.renderer;
  report.width = o.width;
  report.height = o.height;
  report.full_elements = full;
  report.views = views;
  report.path = keys ? std::string(pack.path_name(uint32_t(path))) : std::string();
  report.times.assign(times.begin(), times.end());
  std::vector<MeshCompareRow> rows;
  metrics::LabFrame lab;
  const size_t total = size_t(2) * o.counts.size();
  for (uint32_t c = 0; c < 2; ++c) {
    for (uint32_t n : o.counts) {
      if (Error e = rt.reload_mesh(n, int(c), &detail); e != Error::Ok) return fail(o.pack_path, e, detail);
      MeshCompareRow row;
      row.criterion = kCriterion[c];
      row.requested = n;
      row.elements = scene.elements_shown();
      for (uint32_t v = 0; v < views; ++v) {
        if (Error e = render(v); e != Error::Ok) return fail("read-back", e);
        metrics::to_lab(rgba.data(), o.width, o.height, lab);
        const metrics::FrameDiff d = metrics::compare(gold[v], lab, &de);
        metrics::heat_map(de, heat);
        metrics::ButteraugliScore b;
        if (Error e = butteraugli.score(gold_rgba[v].data(), rgba.data(), o.width, o.height, &b, &distance,
                                        &detail);
            e != Error::Ok)
          return fail("Butteraugli", e, detail);
        const std::string stem = std::string(kCriterion[c]) + "-" + std::to_string(n) + view_name(v);
        if (Error e = write(stem + ".png", rgba); e != Error::Ok) return fail(stem + ".png", e, detail);
        if (Error e = write(stem + "-de.png", heat); e != Error::Ok) return fail(stem + "-de.png", e, detail);
        metrics::butteraugli_heat_map(distance, heat);
        if (Error e = write(stem + "-butteraugli.png", heat); e != Error::Ok)
          return fail(stem + "-butteraugli.png", e, detail);
        csv << kCriterion[c] << ',' << n << ',' << row.elements << ',' << v << ',' << times[v] << ','
            << d.delta_e_mean << ',' << d.delta_e_p95 << ',' << 100.0 * d.jnd_share << ',' << d.ssim << ','
            << b.norm3 << ',' << b.max << '\n';
        row.ba += b.norm3 / views;
        row.ba_max += b.max / views;
        row.de_mean += d.delta_e_mean / views;
        row.de_p95 += d.delta_e_p95 / views;
        row.jnd_pct += 100.0 * d.jnd_share / views;
        row.ssim += (d.ssim - 1.0) / views;
      }
      rows.push_back(row);
      std::printf(
          "[%zu/%zu] %-11s %6u elements: Butteraugli 3-norm %.3f  max %.2f  dE mean %.3f  p95 %.2f  JND "
          "%5.2f %%  "
          "SSIM %.4f\n",
          rows.size(), total, row.criterion.c_str(), row.elements, row.ba, row.ba_max, row.de_mean,
          row.de_p95, row.jnd_pct, row.ssim);
      std::fflush(stdout);
    }
  }

  nlohmann::json summary = {{"scene", report.scene},   {"pack", o.pack_path},
                            {"renderer", gl.renderer}, {"width", o.width},
                            {"height", o.height},      {"full_elements", full},
                            {"views", views},          {"path", report.path},
                            {"times", times},          {"rows", nlohmann::json::array()}};
  for (const MeshCompareRow& r : rows) {
    summary["rows"].push_back({{"criterion", r.criterion},
                               {"requested", r.requested},
                               {"elements", r.elements},
                               {"de_mean", r.de_mean},
                               {"de_p95", r.de_p95},
                               {"jnd_pct", r.jnd_pct},
                               {"ssim", r.ssim},
                               {"butteraugli_3norm", r.ba},
                               {"butteraugli_max", r.ba_max}});
    report.rows.push_back(
        {r.criterion, r.requested, r.elements, r.de_mean, r.de_p95, r.jnd_pct, r.ssim, r.ba, r.ba_max});
  }
  const std::string text = summary.dump(2) + "\n", table = csv.str();
  if (Error e =
          platform::write_file_atomic(o.out_dir + "/mesh-compare.csv", table.data(), table.size(), &detail);
      e != Error::Ok)
    return fail(o.out_dir + "/mesh-compare.csv", e, detail);
  if (Error e = platform::write_file_atomic(o.out_dir + "/summary.json", text.data(), text.size(), &detail);
      e != Error::Ok)
    return fail(o.out_dir + "/summary.json", e, detail);
  if (Error e = write_mesh_report(report, o.out_dir, &detail); e != Error::Ok)
    return fail(o.out_dir + "/report.html", e, detail);
  std::printf("wrote %s/report.html, summary.json, mesh-compare.csv\n", o.out_dir.c_str());
  if (out_rows) *out_rows = std::move(rows);
  return 0;
}

int write_criterion_pick(const std::vector<MeshCompareRow>& rows, const std::string& out_dir) {
  const MeshCompareRow* photo = nullptr;
  const MeshCompareRow* perc = nullptr;
  for (const MeshCompareRow& r : rows) (r.criterion == "photometric" ? photo : perc) = &r;
  if (rows.size() != 2 || !photo || !perc) {
    return cli::usage_error(kTool, "--pick-criterion needs both orders at one count");
  }
  const bool photometric = photo->de_mean < perc->de_mean;
  const char* pick = photometric ? "photometric" : "perceptual";
  const nlohmann::json j = {{"criterion", pick},
                            {"elements", photo->elements},
                            {"photometric_de_mean", photo->de_mean},
                            {"perceptual_de_mean", perc->de_mean},
                            {"photometric_butteraugli", photo->ba},
                            {"perceptual_butteraugli", perc->ba}};
  const std::string text = j.dump(2) + "\n";
  std::string detail;
  if (Error e = platform::write_file_atomic(out_dir + "/criterion.json", text.data(), text.size(), &detail);
      e != Error::Ok)
    return fail(out_dir + "/criterion.json", e, detail);
  std::printf("criterion: %s at %u elements (dE mean photometric %.3f, perceptual %.3f): %s/criterion.json\n",
              pick, photo->elements, photo->de_mean, perc->de_mean, out_dir.c_str());
  return 0;
}

}  // namespace triage::eval
