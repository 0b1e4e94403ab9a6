// The Dabrovic Sponza atrium, real third-party content read from ../shared/content/ (never
// copied into the repository): content/scenes/sponza.json cooks (a lighter radiosity than
// `make sponza` so that the test stays short), its default path is `atrium`, and the
// comparison over the path's first 14 seconds at an eighth of the texture memory keeps every
// budget and stays close to the gold standard. Skips, saying so, where the content is absent.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "support/shared_run.h"
#include "support/tool_run.h"

namespace fs = std::filesystem;
using triage::test::content_dir;
using triage::test::file_stamp;
using triage::test::run;
using triage::test::RunResult;
using triage::test::shared_run;
using triage::test::SharedRun;
using triage::test::slurp;
using triage::test::TempDir;

namespace {
bool have_sponza() { return fs::exists(content_dir() / "dabrovic-sponza" / "sponza_lod.obj"); }
}  // namespace

class Sponza : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    if (!have_sponza()) return;
    dir_ = new TempDir();
    // Shared by the suite's processes (support/shared_run.h): each case reads the same cook
    // and the same comparison.
    const std::string scene = std::string(TRIAGE_SOURCE_DIR) + "/content/scenes/sponza.json";
    const std::string cook = "triage-cook " + scene +
                             " --radiosity-eps 1e-4 --link-rays 128 --elements 12000 --content-dir " +
                             content_dir().string();
    const SharedRun c = shared_run("sponza", cook + "|" + file_stamp(scene), [&](const fs::path& d) {
      return run(cook + " -o " + (d / "sponza.pack").string());
    });
    cook_ = c;
    pack_ = (c.dir / "sponza.pack").string();
    if (cook_.status != 0) return;
    // No --path: the pack's default path. --deterministic: the quality asserted below is the
    // budget's, not the machine's speed's (the streaming's uploads are bounded by the clock
    // otherwise, and a sanitizer build is several times slower).
    const std::string compare = "triage-run --compare --pack " + pack_ +
                                " --duration 14 --fps 2 --width 320 --height 240 --pool-fraction 0.125 "
                                "--deterministic";
    const SharedRun m = shared_run("sponza-compare", compare, [&](const fs::path& d) {
      return run(compare + " --out " + (d / "cmp").string());
    });
    compare_ = m;
    cmp_ = m.dir / "cmp";
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }
  void SetUp() override {
    if (!have_sponza()) GTEST_SKIP() << "no Sponza content at " << content_dir() / "dabrovic-sponza";
    ASSERT_EQ(cook_.status, 0) << cook_.output;
  }
  static TempDir* dir_;  // this process's own runs
  static RunResult cook_, compare_;
  static std::string pack_;
  static fs::path cmp_;
};
TempDir* Sponza::dir_ = nullptr;
RunResult Sponza::cook_, Sponza::compare_;
std::string Sponza::pack_;
fs::path Sponza::cmp_;

TEST_F(Sponza, CooksWithRaysSunAndSkyAndShowsItsProgress) {
  const std::string& log = cook_.output;
  EXPECT_NE(log.find("12854 polygons in 39 objects, 12 textures"), std::string::npos)
      << "12 852 triangles in 37 groups, the sky and the sun; the MTL names 12 colour maps" << log;
  EXPECT_NE(log.find("bump or normal maps: ignored"), std::string::npos) << log;
  EXPECT_NE(log.find("casting link rays: 100 %"), std::string::npos) << "progress while the rays are cast";
  EXPECT_NE(log.find("Monte Carlo"), std::string::npos) << log;
  const RunResult info = run("triage-cook --info " + pack_);
  ASSERT_EQ(info.status, 0) << info.output;
  EXPECT_NE(info.output.find("path atrium: 8 keys, 24.00 s"), std::string::npos) << info.output;
  // The textures that differ in case from the MTL's names were found.
  for (const char* t : {"sp_luk", "01_STUB", "vrata_kr", "prozor1", "reljef"})
    EXPECT_NE(info.output.find(t), std::string::npos) << t << "\n" << info.output;
}

TEST_F(Sponza, AtriumIsTheDefaultPath) {
  // Without --path the view is the default path's first pose: the same image as atrium's.
  const RunResult plain =
      run("triage-run --pack " + pack_ + " --out " + (*dir_ / "plain") + " --width 128 --height 96");
  ASSERT_EQ(plain.status, 0) << plain.output;
  const RunResult named = run("triage-run --pack " + pack_ + " --out " + (*dir_ / "named") +
                              " --path atrium --time 0 --width 128 --height 96");
  ASSERT_EQ(named.status, 0) << named.output;
  const std::string a = slurp(dir_->path / "plain" / "mesh.png"),
                    b = slurp(dir_->path / "named" / "mesh.png");
  ASSERT_FALSE(a.empty());
  EXPECT_TRUE(a == b) << "the default view is not atrium's start";
  ASSERT_EQ(compare_.status, 0) << compare_.output;
  const nlohmann::json j = nlohmann::json::parse(slurp(cmp_ / "summary.json"));
  EXPECT_EQ(j["path"], "atrium") << "--compare without --path walks the default path";
}

TEST_F(Sponza, ComparisonKeepsEveryBudgetAndStaysCloseToGold) {
  ASSERT_EQ(compare_.status, 0) << compare_.output;
  const nlohmann::json j = nlohmann::json::parse(slurp(cmp_ / "summary.json"));
  EXPECT_EQ(j["frames"].get<int>(), 29)
      << "14 s (the arcade, up to the window's close-up) at 2 frames a second";
  const uint64_t pool = j["texture_pool_bytes"].get<uint64_t>();
  const uint64_t full = j["full_texture_bytes"].get<uint64_t>();
  EXPECT_NEAR(double(pool), double(full) / 8, 1.0) << "an eighth of the texture memory";
  for (const auto& p : j["policies"]) {
    if (p["policy"] != "gold") {
      EXPECT_EQ(p["budget_violations"], 0) << p["policy"];
    }
    EXPECT_LE(p["gpu_bytes_peak"].get<uint64_t>(), p["gpu_bytes_limit"].get<uint64_t>()) << p["policy"];
    if (p["policy"] == "fits-all") {
      EXPECT_LT(p["deltaE_mean"].get<double>(), 0.15) << "everything fits: only the first frames stream in";
    }
    if (p["policy"] == "perceptual") {
      // Close to the gold standard: a mean CIELAB ΔE a tenth of a just-noticeable difference
      // (measured 0.10, p95 0.31, 0.5 % of pixels over one JND, SSIM 0.996 on llvmpipe;
      // screen-size gave 0.15 and visible-lru 0.16 on the same stretch).
      EXPECT_LT(p["deltaE_mean"].get<double>(), 0.25) << p.dump();
      EXPECT_LT(p["deltaE_p95"].get<double>(), 0.75) << p.dump();
      EXPECT_LT(p["jnd_pct"].get<double>(), 1.5) << p.dump();
      EXPECT_GT(p["ssim_mean"].get<double>(), 0.99) << p.dump();
    }
  }
  EXPECT_TRUE(fs::exists(cmp_ / "report.html"));
}
