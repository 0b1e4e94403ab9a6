// The perception tables judged on real textures (make measure; docs/perception.md, "Judged by
// Butteraugli"): `triage-cook --judge-tables` on every image of ../shared/content/, then the
// issue's criteria read from its judge.json. Across textures at equal (format, j − d) the
// tables' S_f must rank the approximations as Butteraugli does better than the mean luma
// difference and CIELAB ΔE (mean ρ over the groups of each displayed level 0, 1, 2), and within
// a texture order its pairs of approximations as Butteraugli does at least as often as either.
// Skips where the content is absent. Writes build/measure/judge-shared/.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <cstdio>
#include <filesystem>
#include <fstream>

#include "support/tool_run.h"

namespace fs = std::filesystem;
using triage::test::content_dir;

TEST(JudgeRealContent, TheTablesRankApproximationsAsButteraugliDoesBetterThanTheNaiveMeasures) {
  if (!fs::is_directory(content_dir() / "dabrovic-sponza")) GTEST_SKIP() << "no content at " << content_dir();
  const fs::path out = fs::path(TRIAGE_BUILD_DIR) / "measure" / "judge-shared";
  const triage::test::RunResult r = triage::test::run("triage-cook --judge-tables " + content_dir().string() +
                                                      " --judge-out " + out.string());
  ASSERT_EQ(r.status, 0) << r.output;
  const std::string& log = r.output;
  std::printf("%s", log.substr(log.find("rank correlation")).c_str());
  std::ifstream f(out / "judge.json");
  const nlohmann::json j = nlohmann::json::parse(f);
  EXPECT_GE(j["textures"].get<int>(), 27) << "every image of the Sponza and the Cornell box's folders";
  ASSERT_EQ(j["displayed_levels"].size(), 3u);
  for (const auto& d : j["displayed_levels"]) {
    const int level = d["display_level"];
    EXPECT_GT(d["mean_rho_spatial"].get<double>(), d["mean_rho_luma_mad"].get<double>()) << "d=" << level;
    EXPECT_GT(d["mean_rho_spatial"].get<double>(), d["mean_rho_deltaE"].get<double>()) << "d=" << level;
    EXPECT_GE(d["agree_spatial"].get<double>(), d["agree_luma_mad"].get<double>()) << "d=" << level;
    EXPECT_GE(d["agree_spatial"].get<double>(), d["agree_deltaE"].get<double>()) << "d=" << level;
    EXPECT_GT(d["pairs"].get<int>(), 300) << "d=" << level;
  }
}
