#include "eval/report.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "triage/gpu_memory.h"
#include "triage/platform/file.h"

namespace triage::eval {

namespace {

std::string esc(const std::string& s) {
  std::string o;
  for (char c : s) {
    if (c == '<')
      o += "&lt;";
    else if (c == '>')
      o += "&gt;";
    else if (c == '&')
      o += "&amp;";
    else if (c == '"')
      o += "&quot;";
    else
      o += c;
  }
  return o;
}

std::string num(double v, int digits = 2) {
  char b[64];
  std::snprintf(b, sizeof b, "%.*f", digits, v);
  return b;
}

struct Line {
  std::string label, colour;
  const std::vector<double>* y;
  bool dashed = false;
};

// A nice step for about n ticks over a span.
double tick_step(double span, int n) {
  if (!(span > 0)) return 1;
  const double raw = span / n, p = std::pow(10.0, std::floor(std::log10(raw)));
  const double m = raw / p;
  return (m < 1.5 ? 1 : m < 3.5 ? 2 : m < 7.5 ? 5 : 10) * p;
}

// An inline SVG line plot over path time.
std::string line_plot(const std::string& title, const std::string& ylabel, const std::vector<double>& x,
                      const std::vector<Line>& lines, bool invert = false, bool integer_ticks = false,
                      const std::string& xlabel = "path time (s)") {
  constexpr double W = 860, H = 280, L = 64, R = 190, T = 28, B = 40;
  double lo = 1e300, hi = -1e300;
  for (const Line& l : lines)
    for (double v : *l.y)
      if (std::isfinite(v)) {
        lo = std::min(lo, v);
        hi = std::max(hi, v);
      }
  if (lo > hi) lo = 0, hi = 1;
  if (hi - lo < 1e-12) {
    hi += 0.5;
    lo -= 0.5;
  }
  const double pad = (hi - lo) * 0.05;
  lo -= pad;
  hi += pad;
  const double x0 = x.empty() ? 0 : x.front(), x1 = x.empty() || x.back() <= x0 ? x0 + 1 : x.back();
  auto px = [&](double v) { return L + (v - x0) / (x1 - x0) * (W - L - R); };
  auto py = [&](double v) {
    const double u = (v - lo) / (hi - lo);
    return invert ? T + u * (H - T - B) : H - B - u * (H - T - B);
  };
  std::ostringstream s;
  s << "<svg class=\"plot\" viewBox=\"0 0 " << W << ' ' << H << "\" role=\"img\" aria-label=\"" << esc(title)
    << "\">\n<text x=\"" << L << "\" y=\"18\" class=\"title\">" << esc(title) << "</text>\n";
  s << "<rect x=\"" << L << "\" y=\"" << T << "\" width=\"" << W - L - R << "\" height=\"" << H - T - B
    << "\" class=\"frame\"/>\n";
  double ys = tick_step(hi - lo, 5);
  if (integer_ticks) ys = std::max(1.0, std::round(ys));
  for (double v = std::ceil(lo / ys) * ys; v <= hi; v += ys) {
    if (std::abs(v) < ys * 1e-6) v = 0;  // no "-0.0"
    s << "<line x1=\"" << L << "\" x2=\"" << W - R << "\" y1=\"" << num(py(v)) << "\" y2=\"" << num(py(v))
      << "\" class=\"grid\"/><text x=\"" << L - 6 << "\" y=\"" << num(py(v) + 4) << "\" class=\"ytick\">"
      << num(v, integer_ticks ? 0
                              : (ys < 0.01 ? 4
                                 : ys < 1  ? 2
                                           : 1))
      << "</text>\n";
  }
  const double xs = tick_step(x1 - x0, 8);
  for (double v = std::ceil(x0 / xs) * xs; v <= x1 + 1e-9; v += xs)
    s << "<text x=\"" << num(px(v)) << "\" y=\"" << H - B + 16 << "\" class=\"xtick\">" << num(v, 0)
      << "</text>\n";
  s << "<text x=\"" << (L + W - R) / 2 << "\" y=\"" << H - 6 << "\" class=\"xlabel\">" << esc(xlabel)
    << "</text>\n";
  s << "<text x=\"14\" y=\"" << (T + H - B) / 2 << "\" class=\"ylabel\" transform=\"rotate(-90 14 "
    << (T + H - B) / 2 << ")\">" << esc(ylabel) << "</text>\n";
  int li = 0;
  for (const Line& l : lines) {
    const std::vector<double>& y = *l.y;
    const size_t n = std::min(x.size(), y.size());
    const size_t step = std::max<size_t>(1, n / 900);  // at most ~900 points a line
    s << "<polyline fill=\"none\" stroke=\"" << l.colour << "\" stroke-width=\"1.4\""
      << (l.dashed ? " stroke-dasharray=\"5 3\"" : "") << " points=\"";
    for (size_t i = 0; i < n; i += step) {
      // With decimation keep each window's maximum, so spikes stay visible.
      double v = y[i];
      for (size_t k = i; k < std::min(n, i + step); ++k) v = invert ? std::min(v, y[k]) : std::max(v, y[k]);
      s << num(px(x[i])) << ',' << num(py(v)) << ' ';
    }
    s << "\"/>\n<line x1=\"" << W - R + 10 << "\" x2=\"" << W - R + 30 << "\" y1=\"" << T + 8 + 16 * li
      << "\" y2=\"" << T + 8 + 16 * li << "\" stroke=\"" << l.colour << "\" stroke-width=\"3\""
      << (l.dashed ? " stroke-dasharray=\"5 3\"" : "") << "/><text x=\"" << W - R + 36 << "\" y=\""
      << T + 12 + 16 * li << "\" class=\"legend\">" << esc(l.label) << "</text>\n";
    ++li;
  }
  s << "</svg>\n";
  return s.str();
}

// Figure 15: per texture, the level the gold standard samples and each policy's resident one.
std::string bar_plot(const TextureBars& b) {
  const size_t n = b.names.size();
  const double W = std::max(420.0, 120.0 + 34.0 * double(n)), H = 300, L = 50, T = 30, B = 110;
  int top = 1;
  for (int w : b.wanted) top = std::max(top, w);
  for (const auto& r : b.resident)
    for (int v : r) top = std::max(top, v);
  top += 1;
  const char* colours[] = {"#1f77b4", "#ff7f0e"};
  auto py = [&](double v) { return T + v / double(top) * (H - T - B); };  // level 0 at the top: finest
  std::ostringstream s;
  s << "<svg class=\"plot\" style=\"max-width:" << W << "px\" viewBox=\"0 0 " << W << ' ' << H
    << "\" role=\"img\"><text x=\"" << L << "\" y=\"18\" class=\"title\">frame " << b.frame << " ("
    << num(b.time, 1) << " s)</text>\n";
  for (int v = 0; v <= top; ++v)
    s << "<line x1=\"" << L << "\" x2=\"" << W - 10 << "\" y1=\"" << num(py(v)) << "\" y2=\"" << num(py(v))
      << "\" class=\"grid\"/><text x=\"" << L - 6 << "\" y=\"" << num(py(v) + 4) << "\" class=\"ytick\">" << v
      << "</text>\n";
  const double slot = (W - L - 10) / double(std::max<size_t>(n, 1)), bw = slot * 0.36;
  for (size_t i = 0; i < n; ++i) {
    const double xc = L + slot * (double(i) + 0.5);
    for (size_t k = 0; k < b.resident.size() && k < 2; ++k) {
      const double x = xc - bw + double(k) * bw, y0 = py(top), y1 = py(b.resident[k][i]);
      s << "<rect x=\"" << num(x) << "\" y=\"" << num(y1) << "\" width=\"" << num(bw * 0.95) << "\" height=\""
        << num(y0 - y1) << "\" fill=\"" << colours[k] << "\"><title>" << esc(b.variants[k]) << ": level "
        << b.resident[k][i] << "</title></rect>\n";
    }
    s << "<line x1=\"" << num(xc - bw) << "\" x2=\"" << num(xc + bw) << "\" y1=\"" << num(py(b.wanted[i]))
      << "\" y2=\"" << num(py(b.wanted[i]))
      << "\" stroke=\"#000\" stroke-width=\"2.5\"><title>gold samples level " << b.wanted[i] << ", "
      << num(100 * b.coverage[i], 1) << " % of the view</title></line>\n";
    s << "<text transform=\"translate(" << num(xc + 3) << ',' << H - B + 8
      << ") rotate(60)\" class=\"legend\">" << esc(b.names[i]) << "</text>\n";
  }
  for (size_t k = 0; k < b.variants.size() && k < 2; ++k)
    s << "<rect x=\"" << W - 230 + 110 * double(k) << "\" y=\"" << H - 16
      << "\" width=\"12\" height=\"10\" fill=\"" << colours[k] << "\"/><text x=\""
      << W - 214 + 110 * double(k) << "\" y=\"" << H - 7 << "\" class=\"legend\">" << esc(b.variants[k])
      << "</text>\n";
  s << "</svg>\n";
  return s.str();
}

// Figure 16: glossy objects ranked by −q_E (what showing the fallback instead of their own map
// would cost), a filled bar where the object has its map, an outline where it shows the
// fallback; the fifteen highest.
std::string env_rank_plot(const EnvBars& b) {
  std::vector<size_t> order(b.names.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(), [&](size_t x, size_t y) { return b.loss[x] > b.loss[y]; });
  order.resize(std::min<size_t>(order.size(), 15));
  const double W = 560, row = 17, T = 30, L = 170, R = 70,
               H = T + row * double(std::max<size_t>(order.size(), 1)) + 30;
  double top = 0;
  for (size_t i : order) top = std::max(top, b.loss[i]);
  if (!(top > 0)) top = 1;
  std::ostringstream s;
  s << "<svg class=\"plot\" style=\"max-width:" << W << "px\" viewBox=\"0 0 " << W << ' ' << H
    << "\" role=\"img\"><text x=\"4\" y=\"18\" class=\"title\">frame " << b.frame << " (" << num(b.time, 1)
    << " s): " << b.names.size() << " glossy objects in view</text>\n";
  for (size_t r = 0; r < order.size(); ++r) {
    const size_t i = order[r];
    const double y = T + row * double(r), w = (W - L - R) * b.loss[i] / top;
    s << "<text x=\"" << L - 6 << "\" y=\"" << num(y + 12) << "\" class=\"ytick\">" << esc(b.names[i])
      << "</text><rect x=\"" << L << "\" y=\"" << num(y + 2) << "\" width=\"" << num(std::max(w, 1.0))
      << "\" height=\"" << row - 4 << "\" fill=\"" << (b.has_map[i] ? "#1f77b4" : "none")
      << "\" stroke=\"#1f77b4\"><title>−q_E " << num(b.loss[i], 5) << ", " << num(100 * b.coverage[i], 2)
      << " % of the view, " << (b.has_map[i] ? "own map" : "fallback map") << "</title></rect>\n";
  }
  s << "<rect x=\"" << L << "\" y=\"" << H - 16
    << "\" width=\"12\" height=\"10\" fill=\"#1f77b4\"/><text x=\"" << L + 16 << "\" y=\"" << H - 7
    << "\" class=\"legend\">own map</text><rect x=\"" << L + 90 << "\" y=\"" << H - 16
    << "\" width=\"12\" height=\"10\" fill=\"none\" stroke=\"#1f77b4\"/><text x=\"" << L + 106 << "\" y=\""
    << H - 7 << "\" class=\"legend\">fallback (longer bar: more missed)</text></svg>\n";
  return s.str();
}

const VariantReport* find(const ReportData& d, const std::string& name) {
  for (const VariantReport& v : d.variants)
    if (v.name == name) return &v;
  return nullptr;
}

// The page's head: its title and the style every report shares.
std::string page_head(const std::string& title) {
  std::ostringstream h;
  h << "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>" << esc(title)
    << "</title>\n<style>\n"
    << "body{font:14px/1.45 system-ui,sans-serif;margin:24px auto;max-width:1180px;color:#222;padding:0 "
       "12px}\n"
    << "table{border-collapse:collapse;margin:8px 0 18px}td,th{border:1px solid #ccc;padding:3px "
       "8px;text-align:right}"
    << "th{background:#f3f3f3}td:first-child,th:first-child{text-align:left}\n"
    << ".plot{width:100%;max-width:1100px;display:block;margin:6px 0 "
       "18px}.title{font-size:13px;font-weight:600}"
    << ".frame{fill:none;stroke:#999}.grid{stroke:#e4e4e4}.ytick{font-size:11px;text-anchor:end}"
    << ".xtick{font-size:11px;text-anchor:middle}.xlabel,.ylabel{font-size:12px;text-anchor:middle}"
    << ".legend{font-size:11px}\n.shots{display:flex;gap:8px;flex-wrap:wrap}.shots figure{margin:0}"
    << ".shots img{width:360px;image-rendering:auto;border:1px solid #ccc}figcaption{font-size:12px}\n"
    << "</style></head>\n<body>\n";
  return h.str();
}

// The page checks itself: every image decoded, no script error (tests read data-check).
const char* page_tail() {
  return "<script>\nvar "
         "errors=[];window.addEventListener('error',function(e){errors.push(String(e.message||e));},true);\n"
         "window.addEventListener('load',function(){var bad=[];for(var i=0;i<document.images.length;i++){var "
         "im="
         "document.images[i];if(!im.complete||im.naturalWidth===0)bad.push(im.getAttribute('src'));}\n"
         "document.body.setAttribute('data-check',bad.length||errors.length?'fail: "
         "'+bad.concat(errors).join(' "
         "'):'ok');});\n"
         "</script>\n</body></html>\n";
}

}  // namespace

Error write_report(const ReportData& d, const std::string& dir, std::string* detail) {
  std::ostringstream h;
  h << page_head("Triage comparison: " + d.scene + " / " + d.path);
  h << "<h1>Triage: " << esc(d.scene) << ", path <code>" << esc(d.path) << "</code></h1>\n";
  h << "<p>Each policy walks the same path at the same resolution, in lock step with the gold standard; "
       "every "
       "frame is timed on its own (the texture manager, the streaming work — read, decompress, upload — the "
       "draw and "
       "the ID pass included) and compared with the gold frame by Butteraugli (every k-th frame) and in "
       "CIELAB (every frame). <b>gold</b>: every level resident, "
       "no "
       "budget. <b>fits-all</b>: the perceptual manager with a pool that holds everything (the frame-time "
       "reference). <b>perceptual</b>: this paper's allocator, over every (format, level) the pack offers; "
       "<b>perceptual, RGBA8 only</b>: the same without the compressed formats. <b>screen-size</b>: the "
       "projected-size level, then one uniform bias and one format for every texture until the pool fits. "
       "<b>visible-lru</b>: load what is visible at the sampled level "
       "now, "
       "evict the least recently used. <b>perceptual, steady</b>: with hysteresis, each decision applied at "
       "once "
       "(Figure 17).</p>\n";
  h << "<table><tr><th>setup</th><th></th></tr>"
    << "<tr><td>scene (pack)</td><td>" << esc(d.scene) << " (" << esc(d.pack) << ")</td></tr>"
    << "<tr><td>frames</td><td>" << d.frames << " at " << d.width << "×" << d.height << ", " << num(d.fps, 0)
    << " frames per second of path time</td></tr>"
    << "<tr><td>texture pool</td><td>" << num(double(d.pool) / 1048576.0, 1) << " MiB of "
    << num(double(d.full_texture_bytes) / 1048576.0, 1) << " MiB of textures ("
    << num(100.0 * double(d.pool) / double(std::max<uint64_t>(1, d.full_texture_bytes)), 0) << " %)</td></tr>"
    << "<tr><td>texture formats</td><td>" << esc(d.pack_formats)
    << " (the pool's share is of the RGBA8 bytes)</td></tr>"
    << "<tr><td>upload budget</td><td>" << num(double(d.upload_per_frame) / 1048576.0, 1)
    << " MiB per frame (frame-rate mode)</td></tr>"
    << "<tr><td>Butteraugli</td><td>every " << d.judge_every << (d.judge_every == 1 ? "st" : "th")
    << " frame (k = " << d.judge_every << "): " << d.judged.size() << " frames judged per policy, "
    << num(d.judge_seconds, 0) << " s of the comparison's " << num(d.compare_seconds, 0) << " s</td></tr>"
    << "<tr><td>modelled bus</td><td>" << num(d.bus_bytes_per_s / 1e9, 2)
    << " GB/s: transfer ms = uploaded bytes / bus bandwidth</td></tr>"
    << "<tr><td>renderer</td><td>" << esc(d.renderer) << ", " << esc(d.gl_version) << "</td></tr>"
    << "<tr><td>machine</td><td>" << esc(d.machine) << "</td></tr></table>\n";

  h << "<h2>Summary</h2>\n<table><tr><th>policy</th><th>formats</th><th>frame ms median</th><th>frame ms "
       "p95</th>"
       "<th>modelled transfer ms median / total</th><th>Butteraugli 3-norm mean</th><th>Butteraugli "
       "3-norm p95 / max</th><th>Butteraugli max, mean</th><th>ΔE mean</th><th>ΔE p95</th><th>JND "
       "%</th><th>SSIM</th>"
       "<th>uploaded MiB</th><th>resident peak MiB</th><th>GPU peak / limit MiB</th><th>budget "
       "violations</th>"
       "<th>allocator ms</th><th>gap bound max</th></tr>\n";
  for (const VariantReport& v : d.variants) {
    const bool gold = v.name == "gold";
    h << "<tr><td><span style=\"color:" << v.colour << "\">■</span> " << esc(v.label) << "</td><td>"
      << esc(v.formats) << "</td><td>" << num(v.frame_ms_median) << "</td><td>" << num(v.frame_ms_p95)
      << "</td><td>" << num(v.transfer_ms_median) << " / " << num(v.transfer_ms_total, 0) << "</td><td>"
      << (gold ? "—" : "<b>" + num(v.ba_mean, 3) + "</b>") << "</td><td>"
      << (gold ? "—" : num(v.ba_p95, 3) + " / " + num(v.ba_max, 3)) << "</td><td>"
      << (gold ? "—" : num(v.ba_max_mean, 2)) << "</td><td>" << (gold ? "—" : num(v.de_mean, 3))
      << "</td><td>" << (gold ? "—" : num(v.de_p95, 2)) << "</td><td>" << (gold ? "—" : num(v.jnd_pct, 2))
      << "</td><td>" << (gold ? "—" : num(v.ssim_mean, 4)) << "</td><td>"
      << num(double(v.upload_total) / 1048576.0, 1) << "</td><td>"
      << num(double(v.resident_peak) / 1048576.0, 1) << "</td><td>" << num(double(v.gpu_peak) / 1048576.0, 1)
      << " / " << num(double(v.gpu_limit) / 1048576.0, 1) << "</td><td>" << v.violations
      << (gold ? " (no budget)" : "") << "</td><td>" << num(v.allocator_ms_median, 4) << "</td><td>"
      << num(v.gap_bound_max, 6) << "</td></tr>\n";
  }
  h << "</table>\n";
  // Every GL object the engine made, by the budget it was charged to (docs/budgets.md).
  h << "<h2>GPU memory</h2>\n<p>Peak bytes held per budget (MiB, of its limit); every texture, "
       "renderbuffer and buffer the engine creates is charged to one.</p>\n<table><tr><th>policy</th>";
  for (uint32_t b = 0; b < GpuMemory::kBudgets; ++b) h << "<th>" << gpu_budget_name(GpuBudget(b)) << "</th>";
  h << "<th>all, peak</th></tr>\n";
  for (const VariantReport& v : d.variants) {
    h << "<tr><td>" << esc(v.label) << "</td>";
    for (size_t b = 0; b < v.gpu_budget_peak.size(); ++b)
      h << "<td>" << num(double(v.gpu_budget_peak[b]) / 1048576.0, 2) << " / "
        << num(double(v.gpu_budget_limit[b]) / 1048576.0, 1) << "</td>";
    h << "<td>" << num(double(v.gpu_peak) / 1048576.0, 2) << "</td></tr>\n";
  }
  h << "</table>\n";

  h << "<h2>Bounded frames</h2>\n<p>The frame thread's texture work (the manager's stages and the uploads "
       "it issues, not the draw) against the allocator slice, by the thread's own CPU time and by wall time "
       "(which also counts other threads, a driver's rasterizer among them, taking the core); for every "
       "texture that comes into view, the frames until its wanted level is resident (every one counted); "
       "the share of on-screen texture-frames shown below their wanted level (pop); both counted from the ID "
       "map that first showed a texture and from the player's view (the first frame that had it on screen: "
       "the view probe); the I/O workers' reading and decompressing, off the frame thread.</p>\n<table><tr>"
       "<th>policy</th><th>texture work ms p99 / max, CPU</th><th>wall</th><th>frames over the slice, CPU / "
       "wall</th><th>latency frames p50 / p95 / p99 / max (textures), from the ID map</th><th>from the "
       "player's view</th><th>pop %, ID map / player's view</th><th>I/O busy ms</th><th>read "
       "errors</th></tr>\n";
  for (const VariantReport& v : d.variants) {
    if (v.name == "gold") continue;
    h << "<tr><td><span style=\"color:" << v.colour << "\">■</span> " << esc(v.label) << "</td><td>"
      << num(v.texture_main_cpu_p99, 2) << " / " << num(v.texture_main_cpu_max, 2) << "</td><td>"
      << num(v.texture_main_p99, 2) << " / " << num(v.texture_main_max, 2) << "</td><td>"
      << v.frames_over_slice_cpu << " / " << v.frames_over_slice << "</td><td>" << num(v.latency_p50, 0)
      << " / " << num(v.latency_p95, 0) << " / " << num(v.latency_p99, 0) << " / " << num(v.latency_max, 0)
      << " (" << v.latency_samples << ")</td><td>" << num(v.view_latency_p50, 0) << " / "
      << num(v.view_latency_p95, 0) << " / " << num(v.view_latency_p99, 0) << " / "
      << num(v.view_latency_max, 0) << " (" << v.view_latency_samples << ")</td><td>"
      << num(100.0 * v.pop_share_total, 2) << " / " << num(100.0 * v.view_pop_share_total, 2) << "</td><td>"
      << num(v.io_busy_total, 1) << "</td><td>" << v.io_errors << "</td></tr>\n";
  }
  h << "</table>\n";

  auto lines_for = [&](std::initializer_list<const char*> names,
                       const std::vector<double> VariantReport::*field) {
    std::vector<Line> ls;
    for (const char* n : names)
      if (const VariantReport* v = find(d, n)) ls.push_back(Line{v->label, v->colour, &(v->*field)});
    return ls;
  };
  h << "<h2>Quality over the walk</h2>\n";
  h << line_plot(
      "Figure 13-A: utility Q of the resident state (0 = gold standard)", "Q", d.time,
      lines_for({"perceptual", "screen-size", "visible-lru", "perceptual-steady"}, &VariantReport::q));
  h << line_plot(
      "Perceived error: Butteraugli 3-norm against the gold frame (every " + std::to_string(d.judge_every) +
          (d.judge_every == 1 ? "st" : "th") + " frame; 1 ≈ just visible)",
      "Butteraugli", d.judged_time,
      lines_for(
          {"fits-all", "perceptual", "perceptual-rgba8", "screen-size", "visible-lru", "perceptual-steady"},
          &VariantReport::frame_ba));
  h << line_plot("Image error: mean ΔE*ab against the gold frame", "ΔE mean", d.time,
                 lines_for({"fits-all", "perceptual", "screen-size", "visible-lru", "perceptual-steady"},
                           &VariantReport::frame_de_mean));
  h << line_plot("Share of pixels above one JND (ΔE > 2.3)", "JND %", d.time,
                 lines_for({"perceptual", "screen-size", "visible-lru"}, &VariantReport::frame_jnd_pct));
  {
    static const char* palette[] = {"#1f77b4", "#ff7f0e", "#2ca02c", "#d62728",
                                    "#9467bd", "#8c564b", "#e377c2", "#17becf"};
    std::vector<Line> ls;
    for (size_t i = 0; i < d.level_names.size(); ++i)
      ls.push_back(Line{d.level_names[i], palette[i % 8], &d.level_series[i]});
    h << line_plot(
        "Figure 13-B: finest resident level per texture, perceptual (the eight most shown; up = finer)",
        "level", d.time, ls, true, true);
  }
  {
    std::vector<Line> ls = lines_for({"gold", "fits-all", "perceptual", "screen-size", "visible-lru"},
                                     &VariantReport::gpu_bytes);
    std::vector<std::vector<double>> mib(ls.size());  // the plot in MiB
    for (size_t k = 0; k < ls.size(); ++k) {
      for (double b : *ls[k].y) mib[k].push_back(b / 1048576.0);
      ls[k].y = &mib[k];
    }
    h << line_plot(
        "GPU memory held, every GL object the engine made (MiB; the table above splits it by budget)", "MiB",
        d.time, ls);
  }
  h << "<h2>Frame time</h2>\n";
  // The managed variants, whose texture work and reads the plots below draw.
  const std::initializer_list<const char*> managed = {"perceptual", "perceptual-rgba8", "screen-size",
                                                      "visible-lru", "perceptual-steady"};
  h << line_plot(
      "Figure 13-C: wall time per frame (manager, streaming, draw, ID pass)", "ms", d.time,
      lines_for({"gold", "fits-all", "perceptual", "screen-size", "visible-lru"}, &VariantReport::frame_ms));
  h << line_plot(
      "The frame thread's texture work per frame (manager and the streaming it issues, not the "
      "draw; the allocator slice is 2 ms by default)",
      "ms", d.time, lines_for(managed, &VariantReport::texture_main_ms));
  h << line_plot(
      "The same work by the frame thread's own CPU time (CLOCK_THREAD_CPUTIME_ID: without what other "
      "threads took the core for)",
      "ms", d.time, lines_for(managed, &VariantReport::texture_main_cpu_ms));
  // The variants that stream (gold holds everything): their pop, from the ID map and the player's view.
  const std::initializer_list<const char*> streaming = {"fits-all",    "perceptual",  "perceptual-rgba8",
                                                        "screen-size", "visible-lru", "perceptual-steady"};
  h << line_plot(
      "Pop: the share of the textures on screen shown below their wanted level, per frame (streaming "
      "behind the decision)",
      "share", d.time, lines_for(streaming, &VariantReport::pop_share));
  h << line_plot(
      "Pop from the player's view: the share of the textures on the frame's own screen (the view probe) "
      "drawn below their wanted level, per frame",
      "share", d.time, lines_for(streaming, &VariantReport::view_pop_share));
  h << line_plot(
      "The I/O workers' busy time per frame (reading, checking and decompressing levels, off the "
      "frame thread)",
      "ms", d.time, lines_for(managed, &VariantReport::io_busy_ms));
  h << line_plot("Modelled transfer time per frame (uploaded bytes / bus)", "ms", d.time,
                 lines_for({"perceptual", "screen-size", "visible-lru"}, &VariantReport::transfer_ms));
  h << line_plot("Figure 17: frame-rate mode against steady mode (perceptual)", "ms", d.time,
                 lines_for({"perceptual", "perceptual-steady"}, &VariantReport::frame_ms));

  h << "<h2>Figure 15: per-texture approximations</h2>\n<p>Per texture visible at four frames of the walk: "
       "the resident level of each budgeted policy (bars, longer = finer) and the level the gold standard "
       "samples "
       "(black tick). A bar short of its tick is a level cut by the budget.</p>\n";
  for (const TextureBars& b : d.bars) h << bar_plot(b);

  if (d.glossy) {
    h << "<h2>Figure 16: environment maps</h2>\n<p>" << d.glossy << " glossy objects compete for "
      << d.envmap_slots
      << " environment-map slots (gold and fits-all: one map each). The ranking of the perceptual "
         "variant at four frames: each object's −q<sub>E</sub> = α·ε<sub>E</sub>, what showing the shared "
         "static fallback map instead of its own would cost. <b>env largest-first</b> (perceptual textures) "
         "gives "
         "the "
         "slots to the objects largest on screen instead (screen-size and visible-lru do the same). "
      << (d.target_ms > 0
              ? "The maps' refresh steps per frame adapt to a target of " + num(d.target_ms, 1) + " ms."
              : std::string("No frame-time target: every variant refreshes one map per frame."))
      << "</p>\n<div class=\"shots\">";
    for (const EnvBars& b : d.env_bars) h << "<div style=\"flex:1 1 540px\">" << env_rank_plot(b) << "</div>";
    h << "</div>\n";
    h << line_plot("Glossy objects drawn with their own map", "maps", d.time,
                   lines_for({"perceptual", "perceptual-split", "env-largest", "perceptual-steady"},
                             &VariantReport::env_shown),
                   false, true);
    h << line_plot("Σ face size of the maps shown (texels; their sharpness beside their number)", "texels",
                   d.time,
                   lines_for({"perceptual", "perceptual-split", "env-largest"}, &VariantReport::env_texels),
                   false, true);
    h << line_plot("Map refresh steps per frame (14 make one map)", "steps", d.time,
                   lines_for({"fits-all", "perceptual", "env-largest"}, &VariantReport::env_steps), false,
                   true);
    h << "<table><tr><th>variant</th><th>slots go to</th><th>maps shown, mean</th><th>Σ face size, mean</th>"
         "<th>maps made</th>"
      << (d.target_ms > 0 ? "<th>frames over target</th>" : "") << "</tr>\n";
    for (const VariantReport& v : d.variants) {
      double shown = 0, texels = 0;
      for (double x : v.env_shown) shown += x;
      for (double x : v.env_texels) texels += x;
      h << "<tr><td>" << esc(v.label) << "</td><td>" << esc(v.envmap_policy) << "</td><td>"
        << num(v.env_shown.empty() ? 0 : shown / double(v.env_shown.size()), 1) << "</td><td>"
        << num(v.env_texels.empty() ? 0 : texels / double(v.env_texels.size()), 0) << "</td><td>"
        << v.env_maps_completed << "</td>"
        << (d.target_ms > 0 ? "<td>" + std::to_string(v.frames_over_target) + "</td>" : std::string())
        << "</tr>\n";
    }
    h << "</table>\n";
  }

  h << "<h2>Frames of largest difference</h2>\n<p>The two judged frames of largest Butteraugli 3-norm of "
       "each policy, at least 2 s apart: gold, the policy's frame, its Butteraugli distance map and its ΔE "
       "map (both black: none; yellow: just under the threshold, 1 Butteraugli unit or one JND; red to "
       "white: "
       "2 to 4 thresholds and more).</p>\n";
  for (const VariantReport& v : d.variants)
    for (const VariantReport::Shot& s : v.worst)
      h << "<h3>" << esc(v.label) << ": frame " << s.frame << " (" << num(s.time, 1) << " s), Butteraugli "
        << num(s.ba, 3) << ", mean ΔE " << num(s.de_mean, 3)
        << "</h3>\n<div class=\"shots\"><figure><img src=\"" << esc(s.gold_png)
        << "\" alt=\"gold\"><figcaption>gold</figcaption></figure><figure><img src=\"" << esc(s.png)
        << "\" alt=\"" << esc(v.name) << "\"><figcaption>" << esc(v.label)
        << "</figcaption></figure><figure><img src=\"" << esc(s.ba_png)
        << "\" alt=\"Butteraugli\"><figcaption>Butteraugli</figcaption></figure><figure><img src=\""
        << esc(s.heat_png) << "\" alt=\"ΔE\"><figcaption>ΔE</figcaption></figure></div>\n";

  h << page_tail();
  const std::string text = h.str();
  return platform::write_file_atomic(dir + "/report.html", text.data(), text.size(), detail);
}

Error write_mesh_report(const MeshReportData& d, const std::string& dir, std::string* detail) {
  std::ostringstream h;
  h << page_head("Triage mesh comparison: " + d.scene);
  h << "<h1>Triage: the radiosity mesh of " << esc(d.scene) << " by criterion</h1>\n";
  h << "<p>The mesh at each element count under each collapse order, rendered from the same "
    << (d.path.empty() ? std::string("framing view")
                       : std::to_string(d.views) + " poses of the path <code>" + esc(d.path) + "</code>")
    << " at " << d.width << "×" << d.height
    << " and compared with the full solution by Butteraugli and in CIELAB (" << d.full_elements
    << " elements); the numbers are means over the views. Renderer: " << esc(d.renderer) << ".</p>\n";
  std::vector<std::string> crits;
  for (const MeshReportData::Row& r : d.rows)
    if (std::find(crits.begin(), crits.end(), r.criterion) == crits.end()) crits.push_back(r.criterion);
  h << "<table><tr><th>criterion</th><th>elements</th><th>Butteraugli 3-norm</th><th>Butteraugli max</th>"
       "<th>ΔE mean</th><th>ΔE p95</th><th>JND %</th><th>SSIM</th></tr>\n";
  for (const MeshReportData::Row& r : d.rows)
    h << "<tr><td>" << esc(r.criterion) << "</td><td>" << r.elements << "</td><td><b>" << num(r.ba, 3)
      << "</b></td><td>" << num(r.ba_max, 2) << "</td><td>" << num(r.de_mean, 3) << "</td><td>"
      << num(r.de_p95, 2) << "</td><td>" << num(r.jnd_pct, 2) << "</td><td>" << num(r.ssim, 4)
      << "</td></tr>\n";
  h << "</table>\n";
  // One line per criterion over the counts.
  const char* colours[] = {"#ff7f0e", "#1f77b4", "#2ca02c", "#d62728"};
  std::vector<double> x;
  std::vector<std::vector<double>> de(crits.size()), jnd(crits.size()), ba(crits.size());
  for (const MeshReportData::Row& r : d.rows) {
    const size_t c = size_t(std::find(crits.begin(), crits.end(), r.criterion) - crits.begin());
    if (c == 0) x.push_back(double(r.requested));
    de[c].push_back(r.de_mean);
    jnd[c].push_back(r.jnd_pct);
    ba[c].push_back(r.ba);
  }
  std::vector<Line> de_lines, jnd_lines, ba_lines;
  for (size_t c = 0; c < crits.size(); ++c) {
    ba_lines.push_back({crits[c], colours[c % 4], &ba[c]});
    de_lines.push_back({crits[c], colours[c % 4], &de[c]});
    jnd_lines.push_back({crits[c], colours[c % 4], &jnd[c]});
  }
  h << line_plot("Butteraugli 3-norm against the full solution", "Butteraugli", x, ba_lines, false, false,
                 "elements");
  h << line_plot("ΔE mean against the full solution", "ΔE*ab", x, de_lines, false, false, "elements");
  h << line_plot("pixels above one JND", "JND %", x, jnd_lines, false, false, "elements");
  const std::string v0 = d.views > 1 ? "-v0" : "";
  h << "<h2>Images" << (d.views > 1 ? " (first view)" : "")
    << "</h2>\n<div class=\"shots\"><figure><img src=\"full" << v0
    << ".png\" alt=\"full\"><figcaption>full solution, " << d.full_elements
    << " elements</figcaption></figure></div>\n";
  for (const MeshReportData::Row& r : d.rows) {
    const std::string stem = r.criterion + "-" + std::to_string(r.requested) + v0;
    h << "<h3>" << esc(r.criterion) << ", " << r.elements << " elements: Butteraugli " << num(r.ba, 3)
      << ", ΔE mean " << num(r.de_mean, 3) << ", JND " << num(r.jnd_pct, 2)
      << " %</h3>\n<div class=\"shots\"><figure><img src=\"" << esc(stem) << ".png\" alt=\"" << esc(stem)
      << "\"><figcaption>mesh</figcaption></figure><figure><img src=\"" << esc(stem)
      << "-butteraugli.png\" alt=\"Butteraugli\"><figcaption>Butteraugli (black 0, yellow 1, white "
      << "4)</figcaption></figure><figure><img src=\"" << esc(stem)
      << "-de.png\" alt=\"ΔE\"><figcaption>ΔE (black 0, yellow one JND, white 4)</figcaption>"
      << "</figure></div>\n";
  }
  h << page_tail();
  const std::string text = h.str();
  return platform::write_file_atomic(dir + "/report.html", text.data(), text.size(), detail);
}

}  // namespace triage::eval
