// The comparison run and its report, as a user opens it: `triage-run --compare` on a small
// scene, then report.html in headless Chromium, which must load every image with no script
// error (the page writes its own check into <body data-check>).
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "support/shared_run.h"
#include "support/temp_dir.h"
#include "triage/engine_desc.h"

namespace fs = std::filesystem;

namespace {
int run(const std::string& cmd, std::string* out) {
  FILE* p = popen((cmd + " 2>&1").c_str(), "r");
  if (!p) return -1;
  char buf[4096];
  size_t n;
  while ((n = fread(buf, 1, sizeof buf, p)) > 0) out->append(buf, n);
  const int st = pclose(p);
  return WIFEXITED(st) ? WEXITSTATUS(st) : 128;
}
std::string chromium() {
  for (const char* c : {"chromium", "chromium-browser", "google-chrome"}) {
    std::string out;
    if (run(std::string("command -v ") + c, &out) == 0) return c;
  }
  return "";
}
}  // namespace

class Report : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new triage::test::TempDir("triage-report");
    // The cook and the comparison, shared by the suite's processes (support/shared_run.h).
    const std::string scene = std::string(TRIAGE_SOURCE_DIR) + "/content/scenes/example-room.json";
    const std::string cook = "triage-cook " + scene + " --radiosity-eps 2e-3",
                      compare =
                          "triage-run --compare --path walk --fps 4 --width 192 --height 144 "
                          "--deterministic --judge-every 3";
    const triage::test::SharedRun r = triage::test::shared_run(
        "report", cook + "|" + compare + "|" + triage::test::file_stamp(scene), [&](const fs::path& d) {
          triage::test::RunResult c = triage::test::run(cook + " -o " + (d / "room.pack").string());
          if (c.status != 0) return c;
          triage::test::RunResult m = triage::test::run(compare + " --pack " + (d / "room.pack").string() +
                                                        " --out " + (d / "cmp").string());
          m.output = c.output + m.output;
          return m;
        });
    status_ = r.status;
    log_ = r.output;
    cmp_ = r.dir / "cmp";
  }
  static void TearDownTestSuite() { delete dir_; }
  void SetUp() override { ASSERT_EQ(status_, 0) << log_; }
  static fs::path out() { return cmp_; }
  static triage::test::TempDir* dir_;  // this process's own files
  static fs::path cmp_;
  static int status_;
  static std::string log_;
};
triage::test::TempDir* Report::dir_ = nullptr;
fs::path Report::cmp_;
int Report::status_ = -1;
std::string Report::log_;

TEST_F(Report, SummaryHasAnObjectPerPolicyWithTheContractedFields) {
  std::ifstream f(out() / "summary.json");
  const nlohmann::json j = nlohmann::json::parse(f);
  // The example room has glossy surfaces (varnished wood, chrome): the environment-map
  // baseline runs too.
  ASSERT_EQ(j["glossy_objects"].get<int>(), 2) << "the varnished table and the chrome vase";
  ASSERT_EQ(j["policies"].size(), 9u);
  // The pack's formats, and what each policy could use: RGBA8 only for perceptual-rgba8.
  EXPECT_EQ(j["texture_formats"], nlohmann::json({"rgba8", "astc4x4", "astc6x6", "astc8x8"}));
  // The frame loop's defaults, as they ran (FrameLoopDefaults).
  EXPECT_EQ(j["id_map_every"], triage::FrameLoopDefaults::kIdMapEvery);
  EXPECT_EQ(j["predict_frames"], triage::FrameLoopDefaults::kPredictFrames);
  EXPECT_EQ(j["guard_band"], triage::FrameLoopDefaults::kGuardBand);
  EXPECT_EQ(j["coverage_history"], triage::FrameLoopDefaults::kCoverageHistory);
  std::set<std::string> names;
  for (const auto& p : j["policies"]) {
    names.insert(p["policy"].get<std::string>());
    for (const char* k : {"policy",
                          "frame_ms_median",
                          "frame_ms_p95",
                          "deltaE_mean",
                          "deltaE_p95",
                          "jnd_pct",
                          "ssim_mean",
                          "upload_bytes_total",
                          "budget_violations",
                          "transfer_ms_median",
                          "envmap_policy",
                          "envmap_slots",
                          "env_maps_shown_mean",
                          "env_face_texels_mean",
                          "env_maps_completed",
                          "gpu_bytes_peak",
                          "gpu_bytes_limit",
                          "gpu_budgets",
                          "texture_formats",
                          "texture_main_ms_p99",
                          "texture_main_ms_max",
                          "frames_over_slice",
                          "latency_frames_p50",
                          "latency_frames_p95",
                          "latency_frames_p99",
                          "latency_frames_max",
                          "latency_samples",
                          "texture_main_cpu_ms_p99",
                          "texture_main_cpu_ms_max",
                          "texture_main_ms_total",
                          "texture_main_cpu_ms_total",
                          "frames_over_slice_cpu",
                          "visible_texture_frames",
                          "pop_texture_frames",
                          "pop_share",
                          "view_latency_frames_p50",
                          "view_latency_frames_p95",
                          "view_latency_frames_p99",
                          "view_latency_frames_max",
                          "view_latency_share_over_1",
                          "view_latency_samples",
                          "view_frames_observed",
                          "view_frames_dropped",
                          "view_pop_share",
                          "io_errors",
                          "io_busy_ms_total"})
      EXPECT_TRUE(p.contains(k)) << k;
    // The frame thread's texture work, the new textures' latency and the I/O workers' reads.
    EXPECT_EQ(p["io_errors"], 0) << p["policy"];
    EXPECT_LE(p["texture_main_ms_p99"].get<double>(), p["texture_main_ms_max"].get<double>()) << p["policy"];
    EXPECT_LE(p["latency_frames_p50"].get<double>(), p["latency_frames_p95"].get<double>()) << p["policy"];
    EXPECT_LE(p["frames_over_slice"].get<uint32_t>(), j["frames"].get<uint32_t>()) << p["policy"];
    EXPECT_LE(p["frames_over_slice_cpu"].get<uint32_t>(), j["frames"].get<uint32_t>()) << p["policy"];
    EXPECT_LE(p["latency_frames_p95"].get<double>(), p["latency_frames_p99"].get<double>()) << p["policy"];
    EXPECT_LE(p["latency_frames_p99"].get<double>(), p["latency_frames_max"].get<double>()) << p["policy"];
    // The thread's CPU time over the texture work is within its wall time (one thread): over
    // the walk, 0.05 ms a frame for the clocks read one after the other (frame by frame the
    // thread's CPU clock strays here by tens of microseconds now and then: test_residency).
    EXPECT_LE(p["texture_main_cpu_ms_total"].get<double>(),
              p["texture_main_ms_total"].get<double>() + 0.05 * j["frames"].get<double>())
        << p["policy"];
    EXPECT_LE(p["pop_texture_frames"].get<uint64_t>(), p["visible_texture_frames"].get<uint64_t>())
        << p["policy"];
    EXPECT_GE(p["pop_share"].get<double>(), 0.0);
    EXPECT_LE(p["pop_share"].get<double>(), 1.0);
    // The same from the player's view: every frame's read-back matched, the percentiles in order.
    EXPECT_EQ(p["view_frames_dropped"], 0) << p["policy"];
    // (the last frames' read-backs, at most one per probe pass, are still under way at the end)
    EXPECT_GE(p["view_frames_observed"].get<uint32_t>() + 4, j["frames"].get<uint32_t>()) << p["policy"];
    EXPECT_LE(p["view_latency_frames_p50"].get<double>(), p["view_latency_frames_p95"].get<double>());
    EXPECT_LE(p["view_latency_frames_p95"].get<double>(), p["view_latency_frames_p99"].get<double>());
    EXPECT_LE(p["view_latency_frames_p99"].get<double>(), p["view_latency_frames_max"].get<double>());
    EXPECT_GE(p["view_pop_share"].get<double>(), 0.0);
    EXPECT_LE(p["view_pop_share"].get<double>(), 1.0);
    // Some sample waited more than a frame exactly when the longest wait was more than one.
    EXPECT_LE(p["view_latency_share_over_1"].get<double>(), 1.0);
    EXPECT_EQ(p["view_latency_share_over_1"].get<double>() > 0.0,
              p["view_latency_frames_max"].get<double>() > 1.0)
        << p["policy"];
    // The managed policies see the room through their ID maps; gold has none (nothing to pop).
    if (p["policy"] != "gold") {
      EXPECT_GT(p["visible_texture_frames"].get<uint64_t>(), 0u) << p["policy"];
    }
    EXPECT_EQ(p["latency_samples"], 0) << p["policy"] << ": the room's textures are all in the first view";
    EXPECT_EQ(p["texture_formats"].size(), p["policy"] == "perceptual-rgba8" ? 1u : 4u) << p["policy"];
    // Every GL object is in one budget: the peak of all never exceeds their sum, and holds
    // more than the textures (targets, vertices, the ID map's buffers at least).
    uint64_t limits = 0;
    for (const char* b : {"textures", "envmaps", "render_targets", "buffers"}) {
      ASSERT_TRUE(p["gpu_budgets"].contains(b)) << b;
      EXPECT_LE(p["gpu_budgets"][b]["peak"].get<uint64_t>(), p["gpu_budgets"][b]["limit"].get<uint64_t>())
          << b;
      limits += p["gpu_budgets"][b]["limit"].get<uint64_t>();
    }
    EXPECT_EQ(p["gpu_bytes_limit"].get<uint64_t>(), limits) << p["policy"];
    EXPECT_LE(p["gpu_bytes_peak"].get<uint64_t>(), limits) << p["policy"];
    EXPECT_GT(p["gpu_bytes_peak"].get<uint64_t>(), p["resident_peak_bytes"].get<uint64_t>()) << p["policy"];
    EXPECT_LE(p["gpu_bytes_peak"].get<uint64_t>(), j["gpu_bytes_peak"].get<uint64_t>())
        << "the top level: the largest";
    if (p["policy"] != "gold") {
      EXPECT_EQ(p["budget_violations"], 0) << p["policy"];
    }
    EXPECT_GE(p["ssim_mean"].get<double>(), 0.0);
    EXPECT_LE(p["ssim_mean"].get<double>(), 1.0);
  }
  EXPECT_EQ(names,
            (std::set<std::string>{"gold", "fits-all", "perceptual", "perceptual-rgba8", "screen-size",
                                   "visible-lru", "perceptual-steady", "env-largest", "perceptual-split"}));
  // Equal total memory: the joint decision's pool holds what the split variant's two slots
  // hold beside its pool (a cube with its chain each, in its envmaps budget), and no slot cube
  // is in the joint variant's envmaps budget.
  std::map<std::string, nlohmann::json> by;
  for (const auto& p : j["policies"]) by[p["policy"].get<std::string>()] = p;
  const uint64_t extra = by["perceptual"]["texture_pool_bytes"].get<uint64_t>() -
                         by["perceptual-split"]["texture_pool_bytes"].get<uint64_t>();
  EXPECT_GT(extra, 0u);
  EXPECT_EQ(by["perceptual-split"]["gpu_budgets"]["envmaps"]["peak"].get<uint64_t>(),
            by["perceptual"]["gpu_budgets"]["envmaps"]["peak"].get<uint64_t>() + extra);
  EXPECT_NE(by["perceptual"]["envmap_policy"].get<std::string>().find("one pool"), std::string::npos);
  // Every glossy object has its map in the references.
  EXPECT_EQ(j["policies"][0]["envmap_policy"], "all");
  EXPECT_EQ(j["policies"][0]["env_maps_shown_mean"].get<double>(), 2.0);
  // estimates.jsonl: one line per glossy object per frame, with the contracted fields.
  std::ifstream est(out() / "estimates.jsonl");
  std::string line;
  size_t lines = 0;
  while (std::getline(est, line)) {
    const nlohmann::json e = nlohmann::json::parse(line);
    for (const char* k : {"frame", "object", "material", "coverage", "q_d", "q_e", "has_map"})
      EXPECT_TRUE(e.contains(k)) << k;
    EXPECT_LE(e["q_e"].get<double>(), 0.0);
    ++lines;
  }
  EXPECT_EQ(lines, 2u * j["frames"].get<size_t>());
  // The gold standard against itself, and fits-all (everything fits) nearly so.
  EXPECT_EQ(j["policies"][0]["deltaE_mean"], 0.0);
  EXPECT_LT(j["policies"][1]["deltaE_mean"].get<double>(), 0.05);
  // The console prints the table and where the report is.
  EXPECT_NE(log_.find("report: "), std::string::npos) << log_;
  EXPECT_NE(log_.find("median ms"), std::string::npos) << log_;
  EXPECT_NE(log_.find("BA 3-norm"), std::string::npos) << log_;
}

// Butteraugli, the headline: frames 0, 3, 6, ... of every variant scored against gold
// (--judge-every 3), in summary.json, frames.csv and the worst frames' distance maps.
TEST_F(Report, ButteraugliScoresEveryKthFrameOfEveryPolicy) {
  std::ifstream f(out() / "summary.json");
  const nlohmann::json j = nlohmann::json::parse(f);
  const uint32_t frames = j["frames"].get<uint32_t>();
  const uint32_t judged = (frames + 2) / 3;
  EXPECT_EQ(j["butteraugli_every"], 3);
  EXPECT_EQ(j["butteraugli_frames"].get<uint32_t>(), judged);
  EXPECT_EQ(j["butteraugli_intensity_target"].get<double>(), 100.0) << "the display model's white";
  EXPECT_GT(j["butteraugli_seconds"].get<double>(), 0.0);
  EXPECT_LT(j["butteraugli_seconds"].get<double>(), j["compare_seconds"].get<double>());
  bool some_error = false;
  for (const auto& p : j["policies"]) {
    const std::string name = p["policy"];
    for (const char* k : {"butteraugli_3norm_mean", "butteraugli_3norm_p95", "butteraugli_3norm_max",
                          "butteraugli_max_mean", "butteraugli_frames"})
      ASSERT_TRUE(p.contains(k)) << name << " " << k;
    if (name == "gold") {
      EXPECT_EQ(p["butteraugli_frames"], 0) << "gold is the reference";
      continue;
    }
    EXPECT_EQ(p["butteraugli_frames"].get<uint32_t>(), judged) << name;
    const double mean = p["butteraugli_3norm_mean"], p95 = p["butteraugli_3norm_p95"],
                 mx = p["butteraugli_3norm_max"];
    EXPECT_GE(mean, 0.0) << name;
    EXPECT_LE(p95, mx) << name;
    EXPECT_LE(mean, mx) << name;
    EXPECT_GE(p["butteraugli_max_mean"].get<double>(), mean) << name << ": a frame's max bounds its 3-norm";
    some_error = some_error || mx > 0;
  }
  EXPECT_TRUE(some_error) << "the budgeted policies differ from gold somewhere";
  // frames.csv: the two columns filled on the judged frames and empty on the others.
  std::ifstream csv(out() / "frames" / "perceptual.csv");
  std::string header, line;
  std::getline(csv, header);
  EXPECT_NE(header.find(",butteraugli_3norm,butteraugli_max"), std::string::npos) << header;
  uint32_t f_no = 0, filled = 0;
  while (std::getline(csv, line)) {
    const bool empty = line.size() >= 2 && line.compare(line.size() - 2, 2, ",,") == 0;
    EXPECT_EQ(!empty, f_no % 3 == 0) << "frame " << f_no << ": " << line;
    filled += !empty;
    ++f_no;
  }
  EXPECT_EQ(f_no, frames);
  EXPECT_EQ(filled, judged);
  // The worst frames have a Butteraugli map beside the ΔE one, and the page shows both.
  size_t maps = 0;
  for (const auto& e : fs::recursive_directory_iterator(out() / "frames"))
    maps += e.path().string().find("-butteraugli.png") != std::string::npos;
  EXPECT_GT(maps, 0u);
  std::ifstream page(out() / "report.html");
  std::stringstream html;
  html << page.rdbuf();
  EXPECT_NE(html.str().find("Butteraugli 3-norm mean"), std::string::npos);
  EXPECT_NE(html.str().find("-butteraugli.png"), std::string::npos);
  EXPECT_NE(html.str().find("(k = 3)"), std::string::npos) << "the report says which frames were judged";
}

TEST_F(Report, ReportOpensInHeadlessChromiumWithEveryImageAndNoScriptError) {
  const std::string html = out() / "report.html";
  ASSERT_TRUE(fs::exists(html));
  std::ifstream f(html);
  std::stringstream s;
  s << f.rdbuf();
  for (const char* fig : {"Figure 13-A", "Figure 13-B", "Figure 13-C", "Figure 15", "Figure 16", "Figure 17",
                          "<svg", "Bounded frames", "The I/O workers' busy time per frame"})
    EXPECT_NE(s.str().find(fig), std::string::npos) << fig;
  const std::string browser = chromium();
  if (browser.empty())
    GTEST_SKIP() << "no Chromium here (Debian package chromium; tools/setup-deps.sh installs it as root)";
  std::string dom;
  const int rc =
      run(browser + " --headless --no-sandbox --disable-gpu --virtual-time-budget=10000 --dump-dom file://" +
              html,
          &dom);
  ASSERT_EQ(rc, 0) << dom;
  EXPECT_NE(dom.find("data-check=\"ok\""), std::string::npos)
      << "the page reported: " << dom.substr(dom.find("data-check"), 300);
}

TEST_F(Report, APageWithAMissingImageFailsTheCheck) {
  // The check itself can fail: remove one image the report shows.
  const std::string browser = chromium();
  if (browser.empty()) GTEST_SKIP() << "no Chromium here";
  const fs::path broken = dir_->path / "broken";
  fs::copy(out(), broken, fs::copy_options::recursive);
  std::ifstream f(broken / "report.html");
  std::stringstream s;
  s << f.rdbuf();
  const size_t at = s.str().find("<img src=\"");
  ASSERT_NE(at, std::string::npos);
  const std::string src = s.str().substr(at + 10, s.str().find('"', at + 10) - at - 10);
  ASSERT_TRUE(fs::remove(broken / src)) << src;
  std::string dom;
  ASSERT_EQ(
      run(browser + " --headless --no-sandbox --disable-gpu --virtual-time-budget=10000 --dump-dom file://" +
              (broken / "report.html").string(),
          &dom),
      0);
  EXPECT_NE(dom.find("data-check=\"fail"), std::string::npos);
}
