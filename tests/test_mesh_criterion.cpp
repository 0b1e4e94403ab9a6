// The perceptual collapse order against the photometric one at equal element counts (issue 21,
// docs/radiosity.md), measured as a user measures it: triage-run --mesh-compare renders the
// mesh under each order and the full solution from the same views and compares them by the
// project's image metrics (CIELAB ΔE mean, share of pixels over one JND). The real Cornell box
// and the Dabrovic Sponza atrium come from ../shared/content/ (never copied into the
// repository); each test skips, saying so, where its content is absent.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>

#include "support/tool_run.h"

namespace fs = std::filesystem;
using triage::test::content_dir;
using triage::test::run;
using triage::test::RunResult;
using triage::test::slurp;
using triage::test::TempDir;

namespace {

struct Row {
  double de = 0, jnd = 0;
  uint32_t elements = 0;
};

// summary.json's rows by criterion and requested count.
std::map<std::pair<std::string, uint32_t>, Row> rows_of(const fs::path& dir) {
  std::map<std::pair<std::string, uint32_t>, Row> out;
  const nlohmann::json j = nlohmann::json::parse(slurp(dir / "summary.json"));
  for (const auto& r : j["rows"])
    out[{r["criterion"].get<std::string>(), r["requested"].get<uint32_t>()}] =
        Row{r["de_mean"].get<double>(), r["jnd_pct"].get<double>(), r["elements"].get<uint32_t>()};
  return out;
}

// At every count, the perceptual mesh is closer to the full solution than the photometric one:
// lower mean ΔE and fewer pixels over one JND.
void expect_perceptual_better(const fs::path& dir, const std::vector<uint32_t>& counts) {
  const auto rows = rows_of(dir);
  for (uint32_t n : counts) {
    ASSERT_TRUE(rows.count({"photometric", n}) && rows.count({"perceptual", n})) << n;
    const Row& photo = rows.at({"photometric", n});
    const Row& perc = rows.at({"perceptual", n});
    EXPECT_EQ(photo.elements, perc.elements) << "equal element counts at " << n;
    EXPECT_LT(perc.de, photo.de) << n << " elements: ΔE mean, perceptual against photometric";
    EXPECT_LT(perc.jnd, photo.jnd) << n << " elements: JND %, perceptual against photometric";
  }
}

std::string counts_arg(const std::vector<uint32_t>& counts) {
  std::string s;
  for (uint32_t n : counts) {
    if (!s.empty()) s.push_back(',');
    s.append(std::to_string(n));
  }
  return s;
}

bool have(const char* file) { return fs::exists(content_dir() / file); }

}  // namespace

TEST(MeshCriterion, CornellPerceptualBeatsPhotometricAt2000And5000And10000Elements) {
  if (!have("cornellbox/CornellBox-Original.obj")) GTEST_SKIP() << "no Cornell box in " << content_dir();
  TempDir dir;
  // --criterion auto measures both orders at the default count and keeps the better one.
  const RunResult cook = run("triage-cook builtin:cornell --elements 10000 --criterion auto -o " +
                             (dir / "cornell.pack") + " --content-dir " + content_dir().string());
  ASSERT_EQ(cook.status, 0) << cook.output;
  EXPECT_NE(cook.output.find("perceptual is the default"), std::string::npos) << cook.output;
  EXPECT_TRUE(fs::exists(dir.path / "cornell-criterion" / "report.html"))
      << "the cook's measurement is shown";
  const std::vector<uint32_t> counts = {2000, 5000, 10000};
  const RunResult cmp = run("triage-run --pack " + (dir / "cornell.pack") + " --mesh-compare " +
                            counts_arg(counts) + " --width 512 --height 384 --out " + (dir / "mc"));
  ASSERT_EQ(cmp.status, 0) << cmp.output;
  expect_perceptual_better(dir.path / "mc", counts);
  // What the user looks at: the report, every image and its ΔE map, one CSV row per criterion
  // and count (one view: the framing view).
  EXPECT_TRUE(fs::exists(dir.path / "mc" / "report.html"));
  EXPECT_TRUE(fs::exists(dir.path / "mc" / "full.png"));
  for (const char* c : {"photometric", "perceptual"})
    for (uint32_t n : counts) {
      EXPECT_TRUE(fs::exists(dir.path / "mc" / (std::string(c) + "-" + std::to_string(n) + ".png")))
          << c << n;
      EXPECT_TRUE(fs::exists(dir.path / "mc" / (std::string(c) + "-" + std::to_string(n) + "-de.png")))
          << c << n;
    }
  const std::string csv = slurp(dir.path / "mc" / "mesh-compare.csv");
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 1 + 6) << csv;
  const RunResult stats = run("triage-cook --mesh-stats " + (dir / "cornell.pack"));
  EXPECT_NE(stats.output.find("(perceptual)"), std::string::npos) << stats.output;
}

TEST(MeshCriterion, TheCookPicksPhotometricWhereItMeasuresBetter) {
  if (!have("cornellbox/CornellBox-Original.obj")) GTEST_SKIP() << "no Cornell box in " << content_dir();
  TempDir dir;
  // The paper's form of the perceptual criterion (level-0 masking, no area, the children's
  // step, no pooling) loses to the photometric order on the Cornell box (docs/radiosity.md):
  // with it, auto must keep the photometric order.
  const RunResult cook =
      run("triage-cook builtin:cornell --elements 10000 --criterion auto --perceptual-terms paper -o " +
          (dir / "cornell.pack") + " --content-dir " + content_dir().string());
  ASSERT_EQ(cook.status, 0) << cook.output;
  EXPECT_NE(cook.output.find("photometric is the default"), std::string::npos) << cook.output;
  const RunResult stats = run("triage-cook --mesh-stats " + (dir / "cornell.pack"));
  EXPECT_NE(stats.output.find("elements loaded by default (photometric)"), std::string::npos) << stats.output;
  // And the numbers it chose by are the ones triage-run measures on the pack.
  const RunResult cmp = run("triage-run --pack " + (dir / "cornell.pack") +
                            " --mesh-compare 10000 --width 512 --height 384 --out " + (dir / "mc"));
  ASSERT_EQ(cmp.status, 0) << cmp.output;
  const auto rows = rows_of(dir.path / "mc");
  EXPECT_LT(rows.at({"photometric", 10000}).de, rows.at({"perceptual", 10000}).de);
}

TEST(MeshCriterion, AtriumPerceptualBeatsPhotometricAtThreeCounts) {
  if (!have("dabrovic-sponza/sponza_lod.obj")) GTEST_SKIP() << "no Sponza in " << content_dir();
  TempDir dir;
  const RunResult cook =
      run("triage-cook " + std::string(TRIAGE_SOURCE_DIR) + "/content/scenes/sponza.json -o " +
          (dir / "sponza.pack") + " --content-dir " + content_dir().string());
  ASSERT_EQ(cook.status, 0) << cook.output;
  // 57 779 leaves over 12 854 polygons; 40 000 is the scene's default count. Nearer the
  // polygons' roots the two orders are within 1 % on ΔE (docs/radiosity.md: 16 000 is the
  // photometric order's by 0.4 %, 20 000 the perceptual's by 0.7 %).
  const std::vector<uint32_t> counts = {25000, 30000, 40000};
  // Four poses along the atrium path.
  const RunResult cmp = run("triage-run --pack " + (dir / "sponza.pack") + " --mesh-compare " +
                            counts_arg(counts) + " --width 512 --height 384 --out " + (dir / "mc"));
  ASSERT_EQ(cmp.status, 0) << cmp.output;
  EXPECT_NE(cmp.output.find("4 views"), std::string::npos) << cmp.output;
  expect_perceptual_better(dir.path / "mc", counts);
}
