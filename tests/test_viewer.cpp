// triage-view in a real window under Xvfb (Debian's xvfb), as a user runs it (docs/viewer.md):
// a scripted run's screenshot of a pose against the headless render of that pose, the HUD's
// bars against the run's own budget figures, the accuracy view's colours where the manager cut
// levels, scripted input, and the errors. Skips, saying so, where xvfb-run is absent.
#include <gtest/gtest.h>
#include <stb_image.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "support/tool_run.h"

namespace fs = std::filesystem;
using triage::test::run;
using triage::test::RunResult;
using triage::test::slurp;
using triage::test::TempDir;

namespace {

bool have_xvfb() { return std::system("command -v xvfb-run > /dev/null 2>&1") == 0; }

struct Image {
  int w = 0, h = 0;
  std::vector<uint8_t> rgb;
  const uint8_t* at(int x, int y) const { return &rgb[(size_t(y) * size_t(w) + size_t(x)) * 3]; }
};
// The share of an image's pixels (RGB) for which `is` holds.
template <class Is>
double share(const Image& im, Is&& is) {
  size_t n = 0;
  for (int y = 0; y < im.h; ++y)
    for (int x = 0; x < im.w; ++x) n += is(im.at(x, y)) ? 1 : 0;
  return double(n) / double(std::max(1, im.w * im.h));
}

Image load(const fs::path& p) {
  Image im;
  int n = 0;
  unsigned char* d = stbi_load(p.string().c_str(), &im.w, &im.h, &n, 3);
  if (d) im.rgb.assign(d, d + size_t(im.w) * size_t(im.h) * 3);
  stbi_image_free(d);
  return im;
}

class Viewer : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    if (!have_xvfb()) return;
    dir_ = new TempDir();
    const std::string scene = std::string(TRIAGE_SOURCE_DIR) + "/content/scenes/example-room.json";
    cook_ = run("triage-cook " + scene + " -o " + (*dir_ / "room.pack") + " --radiosity-eps 2e-3");
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }
  void SetUp() override {
    if (!have_xvfb()) GTEST_SKIP() << "no xvfb-run (Debian's xvfb): the windowed viewer is not tested here";
    ASSERT_EQ(cook_.status, 0) << cook_.output;
  }
  // triage-view PACK ARGS in a window of a fresh Xvfb server.
  static RunResult viewer(const std::string& args, const std::string& pack = "room.pack") {
    return triage::test::run_command("xvfb-run -a -s '-screen 0 1024x768x24' " + std::string(TRIAGE_BIN_DIR) +
                                     "/triage-view " + (*dir_ / pack) + " " + args);
  }
  static TempDir* dir_;
  static RunResult cook_;
};
TempDir* Viewer::dir_ = nullptr;
RunResult Viewer::cook_;

}  // namespace

TEST_F(Viewer, AScreenshotOfAPoseIsTheHeadlessRenderOfIt) {
  // Gold residency (every level, no streaming): the same pose gives the same image.
  const RunResult v = viewer(
      "--policy gold --path walk --time 4 --frames 3 --no-hud --width 320 --height 240 "
      "--screenshot " +
      (*dir_ / "window.png"));
  ASSERT_EQ(v.status, 0) << v.output;
  const RunResult h = run("triage-run --pack " + (*dir_ / "room.pack") +
                          " --path walk --time 4 --width 320 "
                          "--height 240 --out " +
                          (*dir_ / "headless"));
  ASSERT_EQ(h.status, 0) << h.output;
  const Image a = load(dir_->path / "window.png"), b = load(dir_->path / "headless" / "mesh.png");
  ASSERT_EQ(a.w, 320);
  ASSERT_EQ(a.h, 240);
  ASSERT_EQ(b.w, a.w);
  ASSERT_EQ(b.h, a.h);
  // Tolerance: the window's framebuffer gets the frame by a blit; at most 1 code of difference
  // on average and under 0.5 % of the pixels more than 8 codes apart.
  double sum = 0;
  size_t far = 0;
  for (size_t i = 0; i < a.rgb.size(); ++i) {
    const int d = std::abs(int(a.rgb[i]) - int(b.rgb[i]));
    sum += d;
    far += d > 8;
  }
  EXPECT_LT(sum / double(a.rgb.size()), 1.0) << "mean difference, codes";
  EXPECT_LT(double(far) / double(a.rgb.size()), 0.005) << "share of values more than 8 codes apart";
}

TEST_F(Viewer, TheHudsBarsShowTheRunsBudgets) {
  const RunResult v = viewer(
      "--path walk --time 4 --frames 20 --texture-pool-mib 1 --width 640 --height 480 "
      "--screenshot " +
      (*dir_ / "hud.png") + " --stats " + (*dir_ / "hud.json"));
  ASSERT_EQ(v.status, 0) << v.output;
  const nlohmann::json j = nlohmann::json::parse(slurp(dir_->path / "hud.json"));
  const double used = j["texture_pool"]["used"].get<double>(),
               limit = j["texture_pool"]["limit"].get<double>();
  ASSERT_EQ(limit, 1048576.0);
  ASSERT_GT(used, 0.0);
  EXPECT_LE(used, limit) << "the pool is never exceeded";
  EXPECT_EQ(j["budget_violations"], 0);
  // The texture pool's bar (docs/viewer.md: the first row, x 106..286, y 10..20): its filled
  // part, counted along the bar's middle row, is used / limit of its inner width.
  const Image im = load(dir_->path / "hud.png");
  ASSERT_EQ(im.w, 640);
  int filled = 0;
  for (int x = 107; x < 285; ++x) {
    const uint8_t* p = im.at(x, 15);
    filled += p[2] > p[0] + 60 && p[2] > 120;  // the pool's blue
  }
  EXPECT_NEAR(filled, 178.0 * used / limit, 3.0) << "filled pixels against " << used << " / " << limit;
}

TEST_F(Viewer, TheAccuracyViewShowsTheShortColoursWhereLevelsWereCut) {
  auto short_share = [](const Image& im) {  // red (2+ short) or orange (1 short)
    return share(im, [](const uint8_t* p) { return p[0] > 50 && p[0] > 1.2 * p[1] && p[0] > 2 * p[2]; });
  };
  // A pool far below what the view wants (64 KiB; the view holds 0.6 MiB at its wanted levels):
  // the manager cuts levels, and they show short.
  const RunResult cut = viewer(
      "--path walk --time 4 --frames 10 --texture-pool-mib 0.0625 --view accuracy "
      "--no-hud --width 320 --height 240 --screenshot " +
      (*dir_ / "cut.png"));
  ASSERT_EQ(cut.status, 0) << cut.output;
  // The gold standard: every level resident, nothing short.
  const RunResult gold = viewer(
      "--policy gold --path walk --time 4 --frames 3 --view accuracy --no-hud "
      "--width 320 --height 240 --screenshot " +
      (*dir_ / "gold.png"));
  ASSERT_EQ(gold.status, 0) << gold.output;
  const double s_cut = short_share(load(dir_->path / "cut.png")),
               s_gold = short_share(load(dir_->path / "gold.png"));
  EXPECT_GT(s_cut, 0.05) << "short colours with a 64 KiB pool (measured 11.5 % of the frame)";
  EXPECT_LT(s_gold, 0.005) << "short colours with every level resident";
}

TEST_F(Viewer, ScriptedKeysFlyTheCameraAndSwitchTheView) {
  const RunResult still = viewer(
      "--path walk --time 4 --frames 16 --no-hud --width 160 --height 120 --stats " + (*dir_ / "still.json"));
  ASSERT_EQ(still.status, 0) << still.output;
  const RunResult moved = viewer(
      "--path walk --time 4 --frames 16 --no-hud --width 160 --height 120 "
      "--keys 2:+W,12:-W,14:V,15:M --stats " +
      (*dir_ / "moved.json"));
  ASSERT_EQ(moved.status, 0) << moved.output;
  const nlohmann::json a = nlohmann::json::parse(slurp(dir_->path / "still.json"));
  const nlohmann::json b = nlohmann::json::parse(slurp(dir_->path / "moved.json"));
  EXPECT_TRUE(a["on_path"].get<bool>());
  EXPECT_FALSE(b["on_path"].get<bool>()) << "W takes the camera off the path";
  double d2 = 0;
  for (int k = 0; k < 3; ++k) d2 += std::pow(b["camera"][k].get<double>() - a["camera"][k].get<double>(), 2);
  EXPECT_GT(std::sqrt(d2), 0.1) << "10 frames of W at 1/30 s each fly the camera forward";
  EXPECT_EQ(b["view"], "accuracy") << "V switches to the accuracy view";
  EXPECT_EQ(a["view"], "shaded");
}

TEST_F(Viewer, BadPackAndNoDisplayAreNamedErrors) {
  std::ofstream(dir_->path / "junk.pack") << "not a pack";
  const RunResult bad = viewer("--frames 1", "junk.pack");
  EXPECT_EQ(bad.status, 1) << bad.output;
  EXPECT_NE(bad.output.find("triage-view: error: "), std::string::npos) << bad.output;
  EXPECT_NE(bad.output.find("PackTruncated"), std::string::npos) << bad.output;
  // No display: no X server, no Wayland (SDL's offscreen fallback is not taken for one).
  const RunResult nodisplay = run("triage-view " + (*dir_ / "room.pack") + " --frames 1",
                                  "-u DISPLAY -u WAYLAND_DISPLAY -u SDL_VIDEODRIVER");
  EXPECT_EQ(nodisplay.status, 1) << nodisplay.output;
  EXPECT_NE(nodisplay.output.find("triage-view: error: no display"), std::string::npos) << nodisplay.output;
  const RunResult usage = run("triage-view " + (*dir_ / "room.pack") + " --keys 3:NoSuchKey");
  EXPECT_EQ(usage.status, 2) << usage.output;
}

TEST_F(Viewer, TheGameLoopOpensAWindowWhereThereIsADisplayAndStaysHeadlessElsewhere) {
  const RunResult windowed =
      triage::test::run_command("xvfb-run -a " + std::string(TRIAGE_BIN_DIR) + "/triage-game-loop --pack " +
                                (*dir_ / "room.pack") + " --path walk --frames 31");
  ASSERT_EQ(windowed.status, 0) << windowed.output;
  // The shared options' frame (triage/options.h): 1024 x 768 in every program.
  EXPECT_NE(windowed.output.find("window: 1024x768, SDL video driver x11"), std::string::npos)
      << windowed.output;
  EXPECT_NE(windowed.output.find("done: 31 frames"), std::string::npos) << windowed.output;
  const RunResult headless = run("triage-game-loop --pack " + (*dir_ / "room.pack") +
                                     " --path walk --frames 31 --width 640 --height 480",
                                 "-u DISPLAY -u WAYLAND_DISPLAY");
  ASSERT_EQ(headless.status, 0) << headless.output;
  EXPECT_NE(headless.output.find("(headless)"), std::string::npos) << headless.output;
  EXPECT_NE(headless.output.find("done: 31 frames"), std::string::npos) << headless.output;
}

// --pace: the viewer keeps to --fps frames a second and gives each frame's wait to
// Renderer::idle, where the ID map is treated and the streaming goes on (as triage-game-loop
// --pace). 5 frames a second and a small frame, so that even a sanitizer build, whose frames
// here can take more than 33 ms, leaves most of each 200 ms to the wait.
TEST_F(Viewer, APacedViewerStreamsInItsWaits) {
  const RunResult paced = viewer(
      "--path walk --time 4 --frames 12 --fps 5 --no-hud --width 160 --height 120 --texture-pool-mib 1 "
      "--pace "
      "--stats " +
      (*dir_ / "paced.json"));
  ASSERT_EQ(paced.status, 0) << paced.output;
  const nlohmann::json p = nlohmann::json::parse(slurp(dir_->path / "paced.json"));
  EXPECT_TRUE(p["paced"].get<bool>());
  EXPECT_GT(p["wait_ms_total"].get<double>(), 300.0) << "12 waits of up to 200 ms";
  EXPECT_GT(p["idle_ms_total"].get<double>(), 0.0) << "texture work in the waits";
  EXPECT_EQ(p["budget_violations"], 0);
  const RunResult plain = viewer(
      "--path walk --time 4 --frames 5 --no-hud --width 160 --height 120 --stats " + (*dir_ / "plain.json"));
  ASSERT_EQ(plain.status, 0) << plain.output;
  const nlohmann::json q = nlohmann::json::parse(slurp(dir_->path / "plain.json"));
  EXPECT_FALSE(q["paced"].get<bool>());
  EXPECT_EQ(q["wait_ms_total"].get<double>(), 0.0);
  EXPECT_EQ(q["idle_ms_total"].get<double>(), 0.0);
}

TEST_F(Viewer, PoolKeysMoveTheDecisionsAndPauseStopsTheStreaming) {
  // 1 MiB holds the view's wanted levels (0.6 MiB); three PageDowns bring the decisions' pool to
  // 0.8³ of it, and the textures follow within the frames left.
  const RunResult shrunk = viewer(
      "--path walk --time 4 --frames 40 --no-hud --width 320 --height 240 "
      "--texture-pool-mib 1 --keys 2:PageDown,3:PageDown,4:PageDown --stats " +
      (*dir_ / "shrunk.json"));
  ASSERT_EQ(shrunk.status, 0) << shrunk.output;
  const nlohmann::json s = nlohmann::json::parse(slurp(dir_->path / "shrunk.json"));
  EXPECT_EQ(s["texture_pool_target"].get<uint64_t>(), 536870u) << "1 MiB × 0.8 × 0.8 × 0.8";
  EXPECT_EQ(s["texture_pool"]["limit"].get<uint64_t>(), 1048576u) << "the hard budget stays";
  EXPECT_LE(s["texture_pool"]["used"].get<uint64_t>(), 536870u) << "resident within the new pool";
  EXPECT_EQ(s["budget_violations"], 0);
  // P at the first frame: nothing streams, the textures stay at the tails they were loaded with.
  const RunResult paused = viewer(
      "--path walk --time 4 --frames 20 --no-hud --width 160 --height 120 --keys 0:P "
      "--stats " +
      (*dir_ / "paused.json"));
  ASSERT_EQ(paused.status, 0) << paused.output;
  const RunResult live = viewer(
      "--path walk --time 4 --frames 20 --no-hud --width 160 --height 120 --stats " + (*dir_ / "live.json"));
  ASSERT_EQ(live.status, 0) << live.output;
  const nlohmann::json p = nlohmann::json::parse(slurp(dir_->path / "paused.json"));
  const nlohmann::json l = nlohmann::json::parse(slurp(dir_->path / "live.json"));
  EXPECT_TRUE(p["streaming_paused"].get<bool>());
  EXPECT_FALSE(l["streaming_paused"].get<bool>());
  EXPECT_LT(p["texture_pool"]["peak"].get<uint64_t>(), l["texture_pool"]["peak"].get<uint64_t>())
      << "paused: the wanted levels never came in";
}

TEST_F(Viewer, TheEnvMapViewShowsWhichGlossyObjectsHaveTheirOwnMap) {
  // The room's two glossy objects (a wooden table, a chrome vase): with 8 slots both get their
  // own map; with 1, the one ranked lower reflects the shared fallback.
  auto shares = [](const Image& im, double* own, double* fallback) {
    *own = share(im, [](const uint8_t* p) { return p[1] > 80 && p[1] > p[0] + 50 && p[1] > p[2] + 30; });
    *fallback = share(im, [](const uint8_t* p) {
      return p[0] > 100 && p[0] > p[2] + 80 && p[1] > p[2] + 40 && p[0] > p[1];
    });
  };
  for (int slots : {8, 1}) {
    const std::string png = "env" + std::to_string(slots) + ".png";
    const RunResult v = viewer(
        "--path walk --time 4 --frames 10 --no-hud --width 320 --height 240 --view envmaps "
        "--envmap-slots " +
        std::to_string(slots) + " --screenshot " + (*dir_ / png));
    ASSERT_EQ(v.status, 0) << v.output;
    double own = 0, fallback = 0;
    shares(load(dir_->path / png), &own, &fallback);
    EXPECT_GT(own, 0.01) << slots << " slots: an object with its own map";
    if (slots == 8)
      EXPECT_LT(fallback, 0.001) << "8 slots: no object on the fallback";
    else
      EXPECT_GT(fallback, 0.01) << "1 slot: the other glossy object on the fallback";
  }
}
