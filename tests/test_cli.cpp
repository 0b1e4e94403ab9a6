// The tools as a user runs them: exit codes, messages, outputs on disk.
#include <gtest/gtest.h>
#include <stb_image.h>
#include <stb_image_write.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "support/tool_run.h"
#include "triage/options.h"

namespace fs = std::filesystem;

using triage::test::csv_column;
using triage::test::run;
using triage::test::RunResult;
using triage::test::slurp;
using triage::test::TempDir;

TEST(CookCli, CooksImagesAndTheSameInputsGiveTheSameBytes) {
  TempDir d;
  const uint8_t rgb[] = {255, 0, 0, 0, 255, 0, 0, 0, 255, 9, 9, 9, 1, 2, 3, 200, 100, 50};
  ASSERT_TRUE(stbi_write_png((d / "a.png").c_str(), 3, 2, 3, rgb, 9));
  ASSERT_TRUE(stbi_write_bmp((d / "b.bmp").c_str(), 2, 3, 3, rgb));
  RunResult r1 = run("triage-cook --texture " + (d / "a.png") + " --texture " + (d / "b.bmp") + " -o " +
                     (d / "one.pack"));
  ASSERT_EQ(r1.status, 0) << r1.output;
  RunResult r2 = run("triage-cook --texture " + (d / "a.png") + " --texture " + (d / "b.bmp") + " -o " +
                     (d / "two.pack"));
  ASSERT_EQ(r2.status, 0) << r2.output;
  EXPECT_EQ(slurp(d.path / "one.pack"), slurp(d.path / "two.pack"));
  RunResult info = run("triage-cook --info " + (d / "one.pack"));
  EXPECT_EQ(info.status, 0) << info.output;
  EXPECT_NE(info.output.find("2 textures"), std::string::npos) << info.output;
  EXPECT_NE(info.output.find("3x2"), std::string::npos) << info.output;
}

TEST(CookCli, BadInputFailsWithItsErrorAndKeepsExistingOutput) {
  TempDir d;
  const uint8_t rgb[] = {1, 2, 3, 4, 5, 6};
  ASSERT_TRUE(stbi_write_png((d / "ok.png").c_str(), 2, 1, 3, rgb, 6));
  ASSERT_EQ(run("triage-cook --texture " + (d / "ok.png") + " -o " + (d / "out.pack")).status, 0);
  const std::string good = slurp(d.path / "out.pack");

  RunResult missing = run("triage-cook --texture " + (d / "nope.png") + " -o " + (d / "out.pack"));
  EXPECT_EQ(missing.status, 1);
  EXPECT_NE(missing.output.find("FileNotFound"), std::string::npos) << missing.output;

  std::ofstream(d.path / "junk.png") << "this is not an image";
  RunResult junk = run("triage-cook --texture " + (d / "junk.png") + " -o " + (d / "out.pack"));
  EXPECT_EQ(junk.status, 1);
  EXPECT_NE(junk.output.find("ImageDecodeFailed"), std::string::npos) << junk.output;
  EXPECT_EQ(slurp(d.path / "out.pack"), good) << "a failed cook never touches the existing pack";

  RunResult usage = run("triage-cook --size -3 builtin:textures -o " + (d / "x.pack"));
  EXPECT_EQ(usage.status, 2) << usage.output;
  RunResult nowhere = run("triage-cook --texture " + (d / "ok.png") + " -o /nonexistent-dir/x.pack");
  EXPECT_EQ(nowhere.status, 1);
  EXPECT_NE(nowhere.output.find("FileWriteFailed"), std::string::npos) << nowhere.output;
}

TEST(CookCli, FullDiskLeavesNoPartialPack) {
  TempDir d;
  const uint8_t rgb[] = {1, 2, 3, 4, 5, 6};
  ASSERT_TRUE(stbi_write_png((d / "ok.png").c_str(), 2, 1, 3, rgb, 6));
  ASSERT_EQ(run("triage-cook --texture " + (d / "ok.png") + " -o " + (d / "out.pack")).status, 0);
  const std::string good = slurp(d.path / "out.pack");
  RunResult full =
      run("triage-cook builtin:textures --size 16 -o " + (d / "out.pack"), "TRIAGE_FAIL_WRITE_AFTER=100");
  EXPECT_EQ(full.status, 1) << full.output;
  EXPECT_NE(full.output.find("No space left"), std::string::npos) << full.output;
  EXPECT_EQ(slurp(d.path / "out.pack"), good);
  for (const auto& e : fs::directory_iterator(d.path))
    EXPECT_EQ(e.path().string().find(".tmp."), std::string::npos) << "temporary left behind: " << e.path();
}

TEST(RunCli, RendersHeadlessAndReportsTheRenderer) {
  TempDir d;
  ASSERT_EQ(run("triage-cook builtin:textures --size 64 -o " + (d / "t.pack")).status, 0);
  RunResult r =
      run("triage-run --pack " + (d / "t.pack") + " --out " + (d / "out") + " --width 320 --height 240");
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("GL_RENDERER:"), std::string::npos);
  EXPECT_TRUE(fs::exists(d.path / "out" / "contact.png"));
  const std::string summary = slurp(d.path / "out" / "summary.json");
  EXPECT_NE(summary.find("\"renderer\""), std::string::npos) << summary;
  EXPECT_NE(summary.find("\"textures\": 9"), std::string::npos) << summary;
}

TEST(RunCli, BadPackAndImpossibleBudgetAreNamed) {
  TempDir d;
  std::ofstream(d.path / "bad.pack") << std::string(200, 'x');
  RunResult bad = run("triage-run --pack " + (d / "bad.pack") + " --out " + (d / "o"));
  EXPECT_EQ(bad.status, 1);
  EXPECT_NE(bad.output.find("PackBadMagic"), std::string::npos) << bad.output;
  ASSERT_EQ(run("triage-cook builtin:textures --size 256 -o " + (d / "t.pack")).status, 0);
  RunResult small =
      run("triage-run --pack " + (d / "t.pack") + " --out " + (d / "o") + " --texture-pool-mib 1");
  EXPECT_EQ(small.status, 1);
  EXPECT_NE(small.output.find("TexturePoolFull"), std::string::npos) << small.output;
  RunResult neg =
      run("triage-run --pack " + (d / "t.pack") + " --out " + (d / "o") + " --texture-pool-mib -4");
  EXPECT_EQ(neg.status, 2);
}

// A scene's share of its texture memory is rarely a whole MiB: the pool takes fractions,
// rounded to the byte; what is not a number of MiB is a usage error.
TEST(RunCli, TexturePoolTakesFractionsOfAMiB) {
  TempDir d;
  ASSERT_EQ(run("triage-cook builtin:textures --size 256 -o " + (d / "t.pack")).status, 0);
  const std::string base = "triage-run --pack " + (d / "t.pack") + " --width 160 --height 120 --out ";
  RunResult r = run(base + (d / "a") + " --texture-pool-mib 8.64");
  ASSERT_EQ(r.status, 0) << r.output;
  const std::string summary = slurp(d.path / "a" / "summary.json");
  EXPECT_NE(summary.find("\"texture_pool_bytes\": 9059697"), std::string::npos) << "8.64 MiB: " << summary;
  for (const char* bad : {"8.6x", "0", "0.0001", "nan", "-1.5"}) {
    r = run(base + (d / "b") + " --texture-pool-mib " + bad);
    EXPECT_EQ(r.status, 2) << bad << ": " << r.output;
    EXPECT_NE(r.output.find("--texture-pool-mib must be a number of MiB"), std::string::npos) << r.output;
  }
}

TEST(RunCli, NoEglDisplayIsAClearErrorNotACrash) {
  TempDir d;
  ASSERT_EQ(run("triage-cook builtin:textures --size 8 -o " + (d / "t.pack")).status, 0);
  // Forcing a platform that does not exist leaves no display to open.
  RunResult r =
      run("triage-run --pack " + (d / "t.pack") + " --out " + (d / "o"), "TRIAGE_EGL_PLATFORM=none");
  EXPECT_EQ(r.status, 1) << r.output;
  EXPECT_NE(r.output.find("GlNoDisplay"), std::string::npos) << r.output;
}

TEST(CookCli, TablesCsvAndElevationMapsFollowTheContract) {
  TempDir d;
  // A 64x64 checker of 4-texel squares: a busy texture with a known chain of 7 levels.
  std::vector<uint8_t> px(64 * 64 * 3);
  for (int y = 0; y < 64; ++y)
    for (int x = 0; x < 64; ++x)
      for (int c = 0; c < 3; ++c) px[size_t(y * 64 + x) * 3 + c] = (((x / 4) + (y / 4)) & 1) ? 220 : 40;
  ASSERT_TRUE(stbi_write_png((d / "checker.png").c_str(), 64, 64, 3, px.data(), 64 * 3));
  RunResult r = run("triage-cook --texture " + (d / "checker.png") + " --tables " + (d / "t.csv") +
                    " --elevation-maps " + (d / "elev"));
  ASSERT_EQ(r.status, 0) << r.output;
  std::istringstream csv(slurp(d.path / "t.csv"));
  std::string line;
  std::getline(csv, line);
  EXPECT_EQ(line, "texture,format,level_m,level_j,spatial,elevation_mean,luminance_mean");
  std::map<std::string, int> level_rows, pair_rows;
  std::map<std::string, double> own_error;  // S_f(0, 0): the format's own error at level 0
  while (std::getline(csv, line)) {
    std::vector<std::string> f;
    std::stringstream ls(line);
    for (std::string cell; std::getline(ls, cell, ',');) f.push_back(cell);
    while (f.size() < 7) f.push_back("");
    EXPECT_EQ(f[0], "checker");
    if (f[3].empty()) {
      ++level_rows[f[1]];
      EXPECT_GE(std::stod(f[5]), 1.0);
      EXPECT_GT(std::stod(f[6]), 0.0);
    } else {
      ++pair_rows[f[1]];
      const int m = std::stoi(f[2]), j = std::stoi(f[3]);
      EXPECT_LE(m, j);
      if (f[1] == "rgba8") {
        EXPECT_LT(m, j) << "RGBA8 shows a level as stored: no m = j rows";
      }
      EXPECT_GE(std::stod(f[4]), 0.0);
      if (m == 0 && j == 0) own_error[f[1]] = std::stod(f[4]);
    }
  }
  // Every format by default, each with the chain's 7 levels.
  for (const char* fmt : {"rgba8", "astc4x4", "astc6x6", "astc8x8"}) {
    EXPECT_EQ(level_rows[fmt], 7) << fmt;
    EXPECT_EQ(pair_rows[fmt], std::string(fmt) == "rgba8" ? 7 * 6 / 2 : 7 * 8 / 2) << fmt;
  }
  // (two flat colours per block: ASTC holds this checker exactly, so both may be 0)
  EXPECT_GE(own_error["astc8x8"], own_error["astc4x4"]) << "bigger blocks never lose less";
  for (int m = 0; m < 7; ++m)
    EXPECT_TRUE(fs::exists(d.path / "elev" / ("checker_level" + std::to_string(m) + ".png"))) << m;
}

// --judge-tables (docs/perception.md): a directory of images and the generated textures scored,
// the CSV and JSON written, the summary printed; its mistakes are usage errors that write
// nothing; --table-term changes what a cook's tables hold.
TEST(CookCli, JudgeTablesScoresEveryApproximationAndNamesItsMistakes) {
  TempDir d;
  std::vector<uint8_t> px(48 * 40 * 3);
  for (int y = 0; y < 40; ++y)
    for (int x = 0; x < 48; ++x)
      for (int c = 0; c < 3; ++c)
        px[size_t(y * 48 + x) * 3 + c] = uint8_t((x * 37 + y * 91 + c * 50) % 200 + 20);
  fs::create_directories(d.path / "images");
  ASSERT_TRUE(stbi_write_png((d / "images/noise.png").c_str(), 48, 40, 3, px.data(), 48 * 3));
  const RunResult r =
      run("triage-cook --judge-tables " + (d / "images") +
          " builtin:spectra --size 32 --texture-formats rgba8,astc6x6 --judge-out " + (d / "j"));
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("rank correlation with Butteraugli"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("11/11 spectrum-b3.0-colour"), std::string::npos) << "progress per texture";
  std::istringstream csv(slurp(d.path / "j/judge.csv"));
  std::string line;
  std::getline(csv, line);
  EXPECT_EQ(line,
            "texture,format,display_level,first_level,width,height,spatial,butteraugli_3norm,butteraugli_max,"
            "luma_mad,deltaE_mean");
  std::map<std::string, int> per_texture;
  while (std::getline(csv, line)) {
    ++per_texture[line.substr(0, line.find(','))];
    EXPECT_TRUE(line.find(",rgba8,") != std::string::npos || line.find(",astc6x6,") != std::string::npos)
        << line;
  }
  EXPECT_EQ(per_texture.size(), 11u) << "the image and the ten spectra";
  // 32²: displayed levels 0..2 (32, 16, 8 texels): RGBA8 3 drops, ASTC 6×6 4 first levels each.
  EXPECT_EQ(per_texture["spectrum-b1.0-grey"], 3 * 7);
  const nlohmann::json j = nlohmann::json::parse(slurp(d.path / "j/judge.json"));
  EXPECT_EQ(j["textures"], 11);
  EXPECT_EQ(j["displayed_levels"].size(), 3u);
  for (const char* k : {"mean_rho_spatial", "agree_spatial", "pooled_rho_spatial", "pairs"})
    EXPECT_TRUE(j["displayed_levels"][0].contains(k)) << k;
  // Mistakes: exit 2, nothing written.
  for (const std::string& bad :
       {std::string("triage-cook --judge-tables builtin:nothing --judge-out ") + (d / "b1"),
        std::string("triage-cook --judge-tables builtin:spectra -o ") + (d / "b2.pack"),
        std::string("triage-cook --judge-out ") + (d / "b3") + " builtin:textures -o " + (d / "b3.pack"),
        std::string("triage-cook --judge-tables builtin:spectra --judge-sweep pooling=0.5 --judge-out ") +
            (d / "b4"),
        std::string("triage-cook builtin:textures --size 16 --table-term sharpness=2 -o ") +
            (d / "b5.pack")}) {
    const RunResult b = run(bad);
    EXPECT_EQ(b.status, 2) << bad << ": " << b.output;
  }
  for (const char* f : {"b1", "b2.pack", "b3", "b3.pack", "b4", "b5.pack"})
    EXPECT_FALSE(fs::exists(d.path / f)) << f;
  // --table-term: the same textures with METHOD.md's terms give other tables.
  ASSERT_EQ(run("triage-cook builtin:textures --size 32 --tables " + (d / "now.csv")).status, 0);
  ASSERT_EQ(run("triage-cook builtin:textures --size 32 --table-term chain-minimum=1 --table-term pooling=1 "
                "--tables " +
                (d / "before.csv"))
                .status,
            0);
  EXPECT_NE(slurp(d.path / "now.csv"), slurp(d.path / "before.csv"));
}

TEST(CookCli, ObjSceneCooksToTheRequestedElementCount) {
  TempDir d;
  // A closed box (faces pointing in) with an emissive patch on the ceiling.
  std::ofstream(d.path / "box.mtl")
      << "newmtl wall\nKd 0.6 0.6 0.6\nnewmtl lamp\nKd 0.5 0.5 0.5\nKe 10 10 10\n";
  std::ofstream(d.path / "box.obj")
      << "mtllib box.mtl\n"
         "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\n"
         "v 0.4 0.99 0.4\nv 0.6 0.99 0.4\nv 0.6 0.99 0.6\nv 0.4 0.99 0.6\n"
         "o room\nusemtl wall\n"
         "f 5 6 2 1\nf 3 7 8 4\nf 4 8 5 1\nf 6 7 3 2\nf 2 3 4 1\nf 8 7 6 5\n"
         "o lamp\nusemtl lamp\nf 9 10 11 12\n";
  RunResult r = run("triage-cook " + (d / "box.obj") + " -o " + (d / "box.pack") +
                    " --elements 301 --criterion photometric --radiosity-eps 1e-3");
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("radiosity:"), std::string::npos) << "progress and summary are shown";
  // Deterministic with two threads: the same scene cooks to the same bytes.
  RunResult again = run("triage-cook " + (d / "box.obj") + " -o " + (d / "box2.pack") +
                        " --elements 301 --criterion photometric --radiosity-eps 1e-3");
  ASSERT_EQ(again.status, 0) << again.output;
  EXPECT_EQ(slurp(d.path / "box.pack"), slurp(d.path / "box2.pack"));
  RunResult stats = run("triage-cook --mesh-stats " + (d / "box.pack"));
  ASSERT_EQ(stats.status, 0) << stats.output;
  EXPECT_NE(stats.output.find("room"), std::string::npos) << stats.output;
  EXPECT_NE(stats.output.find("lamp"), std::string::npos) << stats.output;
  // 301 is reached exactly when (leaves - 301) is a multiple of 3, else from below.
  const size_t at = stats.output.find("total");
  ASSERT_NE(at, std::string::npos);
  const int total = std::stoi(stats.output.substr(at + 5));
  EXPECT_LE(total, 301);
  EXPECT_GE(total, 299);
  // The renderer loads the mesh at the default count, and the element budget caps it.
  RunResult view =
      run("triage-run --pack " + (d / "box.pack") + " --out " + (d / "view") + " --width 160 --height 120");
  ASSERT_EQ(view.status, 0) << view.output;
  EXPECT_TRUE(fs::exists(d.path / "view" / "mesh.png"));
  EXPECT_NE(slurp(d.path / "view" / "summary.json").find("\"elements_shown\": " + std::to_string(total)),
            std::string::npos);
  RunResult capped = run("triage-run --pack " + (d / "box.pack") + " --out " + (d / "view2") +
                         " --width 160 --height 120 --elements 301 --max-elements 100");
  ASSERT_EQ(capped.status, 0) << capped.output;
  const std::string cs = slurp(d.path / "view2" / "summary.json");
  const size_t es = cs.find("\"elements_shown\": ");
  ASSERT_NE(es, std::string::npos) << cs;
  EXPECT_LE(std::stoi(cs.substr(es + 18)), 100) << cs;
  RunResult bad = run("triage-cook " + (d / "missing.obj") + " -o " + (d / "x.pack"));
  EXPECT_EQ(bad.status, 1);
  EXPECT_NE(bad.output.find("FileNotFound"), std::string::npos) << bad.output;
  RunResult crit = run("triage-cook " + (d / "box.obj") + " -o " + (d / "x.pack") + " --criterion fancy");
  EXPECT_EQ(crit.status, 2) << crit.output;
}

// --depfile: the pack and every file the scene was read from, for a build (triage_add_pack).
TEST(CookCli, DepfileNamesEveryInputTheSceneReads) {
  TempDir d;
  fs::create_directories(d.path / "my models");  // a space, escaped as make and Ninja read it
  std::ofstream(d.path / "my models" / "box.mtl") << "newmtl wall\nKd 0.6 0.6 0.6\nmap_Kd wall.png\n"
                                                  << "newmtl lamp\nKd 0.5 0.5 0.5\nKe 10 10 10\n";
  std::vector<unsigned char> px(8 * 8 * 3, 128);
  ASSERT_NE(stbi_write_png((d.path / "my models" / "wall.png").c_str(), 8, 8, 3, px.data(), 8 * 3), 0);
  std::ofstream(d.path / "my models" / "box.obj")
      << "mtllib box.mtl\n"
         "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\n"
         "v 0.4 0.99 0.4\nv 0.6 0.99 0.4\nv 0.6 0.99 0.6\nv 0.4 0.99 0.6\n"
         "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n"
         "o room\nusemtl wall\n"
         "f 5/1 6/2 2/3 1/4\nf 3/1 7/2 8/3 4/4\nf 4/1 8/2 5/3 1/4\nf 6/1 7/2 3/3 2/4\nf 2/1 3/2 4/3 1/4\nf "
         "8/1 7/2 6/3 5/4\n"
         "o lamp\nusemtl lamp\nf 9 10 11 12\n";
  const std::string obj = (d.path / "my models" / "box.obj").string();
  RunResult r = run("triage-cook '" + obj + "' -o " + (d / "box.pack") + " --radiosity-eps 1e-2 --depfile " +
                    (d / "box.pack.d"));
  ASSERT_EQ(r.status, 0) << r.output;
  const std::string dep = slurp(d.path / "box.pack.d");
  EXPECT_EQ(dep.rfind(d / "box.pack" + ":", 0), 0u) << dep;
  const std::string dir = (d.path / "my\\ models").string();
  for (const char* f : {"/box.obj", "/box.mtl", "/wall.png"})
    EXPECT_NE(dep.find(dir + f), std::string::npos) << f << "\n" << dep;
  // A scene file names itself; its procedural textures are no files.
  const std::string scene = std::string(TRIAGE_SOURCE_DIR) + "/content/scenes/example-room.json";
  RunResult room = run("triage-cook " + scene + " -o " + (d / "room.pack") +
                       " --radiosity-eps 5e-3 --depfile " + (d / "room.d"));
  ASSERT_EQ(room.status, 0) << room.output;
  EXPECT_EQ(slurp(d.path / "room.d"), d / "room.pack" + ": \\\n  " + scene + "\n");
  // Not for texture packs.
  RunResult tex =
      run("triage-cook builtin:textures --size 16 -o " + (d / "t.pack") + " --depfile " + (d / "t.d"));
  EXPECT_EQ(tex.status, 2) << tex.output;
  EXPECT_FALSE(fs::exists(d.path / "t.d"));
}

namespace {
// A box of two textured materials (wall.png, floor.png) and a lamp, in `dir`.
void write_two_texture_box(const fs::path& dir, uint8_t floor_grey) {
  std::ofstream(dir / "box.mtl") << "newmtl wall\nKd 0.6 0.6 0.6\nmap_Kd wall.png\n"
                                 << "newmtl floor\nKd 0.6 0.6 0.6\nmap_Kd floor.png\n"
                                 << "newmtl lamp\nKd 0.5 0.5 0.5\nKe 10 10 10\n";
  std::vector<unsigned char> px(16 * 16 * 3);
  for (size_t i = 0; i < px.size(); ++i) px[i] = uint8_t(64 + (i * 37) % 128);
  ASSERT_NE(stbi_write_png((dir / "wall.png").c_str(), 16, 16, 3, px.data(), 16 * 3), 0);
  for (size_t i = 0; i < px.size(); ++i) px[i] = uint8_t(floor_grey + (i * 11) % 32);
  ASSERT_NE(stbi_write_png((dir / "floor.png").c_str(), 16, 16, 3, px.data(), 16 * 3), 0);
  std::ofstream(dir / "box.obj")
      << "mtllib box.mtl\n"
         "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\n"
         "v 0.4 0.99 0.4\nv 0.6 0.99 0.4\nv 0.6 0.99 0.6\nv 0.4 0.99 0.6\n"
         "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n"
         "o room\nusemtl wall\n"
         "f 3/1 7/2 8/3 4/4\nf 4/1 8/2 5/3 1/4\nf 6/1 7/2 3/3 2/4\nf 2/1 3/2 4/3 1/4\n"
         "f 8/1 7/2 6/3 5/4\n"
         "o floor\nusemtl floor\nf 5/1 6/2 2/3 1/4\n"
         "o lamp\nusemtl lamp\nf 9 10 11 12\n";
}
}  // namespace

// docs/cooking.md: the cache's contract, as a user of --cache and TRIAGE_COOK_CACHE sees it.
// Every output is checked before any work: a scene's cook (minutes) or a walk stops at once,
// naming the flag and why, and writes nothing.
TEST(CookCli, AnUnwritableOutputStopsTheCommandBeforeAnyWork) {
  TempDir d;
  std::ofstream(d.path / "afile") << "x";  // a file where a folder should be (true for root too)
  const std::string bad = (d / "afile") + "/sub";
  struct Case {
    std::string cmd, flag;
  } cases[] = {
      {"triage-cook builtin:gallery -o " + (d / "g.pack") + " --depfile " + bad + "/d.d", "--depfile"},
      {"triage-cook builtin:gallery -o " + bad + "/g.pack", "-o"},
      {"triage-cook builtin:gallery -o " + (d / "g.pack") + " --cache " + bad, "--cache"},
      {"triage-cook builtin:textures --size 16 --tables " + bad + ".csv/t.csv", "--tables"},
      {"triage-cook builtin:textures --size 16 -o " + (d / "t.pack") + " --elevation-maps " + bad,
       "--elevation-maps"},
      {"triage-run --pack " + (d / "t.pack") + " --out " + bad, "--out"},
  };
  for (const Case& c : cases) {
    const RunResult r = run(c.cmd);
    EXPECT_EQ(r.status, 1) << c.cmd << "\n" << r.output;
    EXPECT_NE(r.output.find("FileWriteFailed"), std::string::npos) << r.output;
    EXPECT_NE(r.output.find(c.flag + ": "), std::string::npos) << r.output;
    // Nothing done first: no scene read, no texture cooked, no GL context made. The paths are
    // taken out first: mkdtemp's six random letters can end in "1", and "…1/afile" is no work.
    std::string said = r.output;
    for (size_t at; (at = said.find(d.path.string())) != std::string::npos;)
      said.erase(at, d.path.string().size());
    for (const char* work : {"polygons in", "1/", "GL_RENDERER", "wrote"})
      EXPECT_EQ(said.find(work), std::string::npos) << work << ": " << r.output;
  }
  EXPECT_FALSE(fs::exists(d.path / "g.pack"));
  EXPECT_FALSE(fs::exists(d.path / "t.pack"));
  // A folder that does not exist yet is fine for an output folder (made on demand), not for a
  // file's: the cook makes --elevation-maps, and a pack's folder must be there.
  const RunResult ok = run("triage-cook builtin:textures --size 16 -o " + (d / "t.pack") +
                           " --elevation-maps " + (d / "new/maps"));
  EXPECT_EQ(ok.status, 0) << ok.output;
  EXPECT_TRUE(fs::is_directory(d.path / "new" / "maps"));
  const RunResult nofolder = run("triage-cook builtin:textures --size 16 -o " + (d / "none/t.pack"));
  EXPECT_EQ(nofolder.status, 1) << nofolder.output;
  EXPECT_NE(nofolder.output.find("does not exist"), std::string::npos) << nofolder.output;
}

// One vocabulary (triage/options.h): the options every program that runs the engine takes are
// parsed by one parser, so triage-run, triage-view and the game loop accept the same values and
// refuse the same ones with the same words (exit 2). An accepted value goes on to the missing
// pack (exit 1: nothing about the option).
TEST(RuntimeCli, TheSharedOptionsHaveOneRangeAndOneErrorInEveryProgram) {
  TempDir d;
  const std::string pack = (d / "missing.pack");
  const std::string programs[] = {"triage-run --path walk --out " + (d / "out") + " --pack " + pack,
                                  "triage-view --pack " + pack, "triage-game-loop --headless --pack " + pack};
  struct Case {
    const char* flag;
    const char* good;
    const char* bad;
    const char* error;
  } cases[] = {
      {"--width", "16", "15", "--width must be an integer in 16..8192"},
      {"--height", "8192", "8193", "--height must be an integer in 16..8192"},
      {"--texture-pool-mib", "0.001", "0.0005", "--texture-pool-mib must be a number of MiB in 0.001..65536"},
      {"--upload-mib-per-frame", "0.5", "5000",
       "--upload-mib-per-frame must be a number of MiB in 0.001..4096"},
      {"--envmap-slots", "256", "0", "--envmap-slots must be an integer in 1..256"},
      {"--io-workers", "8", "9", "--io-workers must be an integer in 1..8"},
      {"--policy", "screen-size", "best", "--policy must be gold, perceptual, visible-lru or screen-size"},
      {"--mode", "steady", "fast", "--mode must be frame-rate or steady"},
      {"--texture-formats", "astc4x4,rgba8", "rgba8,rgba8", "--texture-formats must be pack formats"},
      {"--target-ms", "1", "0.5", "--target-ms must be a frame time in 1..10000 ms"},
      {"--envmap-policy", "largest-first", "some",
       "--envmap-policy must be perceptual, largest-first or all"},
      {"--id-map-scale", "16", "17", "--id-map-scale must be an integer in 1..16"},
      {"--id-map-every", "60", "0", "--id-map-every must be an integer in 1..60"},
      {"--predict-frames", "0", "31", "--predict-frames must be a number of frames in [0, 30]"},
      {"--guard-band", "2", "0.9", "--guard-band must be a field-of-view scale in [1, 2]"},
      {"--coverage-history", "8", "9", "--coverage-history must be an integer in 1..8"},
      {"--elements", "100", "0", "--elements must be an integer in 1..67108864"},
      {"--max-elements", "67108864", "67108865", "--max-elements must be an integer in 1..67108864"},
      {"--criterion", "perceptual", "best", "--criterion must be photometric or perceptual"},
      {"--view", "mip", "depth", "--view must be shaded, accuracy, ids, envmaps or mip"},
  };
  for (const std::string& prog : programs) {
    for (const Case& c : cases) {
      const RunResult bad = run(prog + " " + c.flag + " " + c.bad, "-u DISPLAY -u WAYLAND_DISPLAY");
      EXPECT_EQ(bad.status, 2) << prog << " " << c.flag << " " << c.bad << "\n" << bad.output;
      EXPECT_NE(bad.output.find(c.error), std::string::npos) << prog << "\n" << bad.output;
      const RunResult good = run(prog + " " + c.flag + " " + c.good, "-u DISPLAY -u WAYLAND_DISPLAY");
      EXPECT_EQ(good.status, 1) << prog << " " << c.flag << " " << c.good << "\n" << good.output;
      EXPECT_EQ(good.output.find(" must be "), std::string::npos) << good.output;
    }
    const RunResult missing = run(prog + " --envmap-slots", "-u DISPLAY");
    EXPECT_EQ(missing.status, 2) << missing.output;
    EXPECT_NE(missing.output.find("--envmap-slots needs a value"), std::string::npos) << missing.output;
  }
  // Each --help lists every shared option; the old spellings still work, with a note.
  for (const char* prog : {"triage-run", "triage-view", "triage-game-loop"}) {
    const RunResult help = run(std::string(prog) + " --help");
    EXPECT_EQ(help.status, 0) << prog;
    for (uint32_t b = 1; b <= triage::kOptLast; b <<= 1)
      EXPECT_NE(help.output.find(triage::runtime_option_flag(b)), std::string::npos)
          << prog << " " << triage::runtime_option_flag(b);
  }
  const RunResult old_view = run("triage-view " + pack, "-u DISPLAY -u WAYLAND_DISPLAY");
  EXPECT_NE(old_view.output.find("a positional PACK is deprecated: use --pack"), std::string::npos)
      << old_view.output;
  const RunResult old_loop = run("triage-game-loop --headless " + pack + " walk --pool-mib 2");
  EXPECT_NE(old_loop.output.find("--pool-mib is deprecated: use --texture-pool-mib"), std::string::npos)
      << old_loop.output;
  EXPECT_NE(old_loop.output.find("a positional PATH is deprecated"), std::string::npos) << old_loop.output;
  // triage-run's --view contact|mesh and --debug-view: --contact-sheet, the default, --view mip|ids.
  const RunResult old_contact = run(programs[0] + " --view contact");
  EXPECT_NE(old_contact.output.find("--view contact is deprecated: use --contact-sheet"), std::string::npos)
      << old_contact.output;
  const RunResult old_debug = run(programs[0] + " --debug-view mip");
  EXPECT_NE(old_debug.output.find("--debug-view is deprecated: use --view mip"), std::string::npos)
      << old_debug.output;
  // A flag the chosen mode would ignore is an error, named.
  const RunResult cmp = run(programs[0] + " --compare --mode steady");
  EXPECT_EQ(cmp.status, 2) << cmp.output;
  EXPECT_NE(cmp.output.find("--mode has no effect with --compare"), std::string::npos) << cmp.output;
  const RunResult cull = run(programs[0] + " --compare --no-culling");
  EXPECT_EQ(cull.status, 2) << cull.output;
  const RunResult mc = run(programs[0] + " --mesh-compare 100 --texture-pool-mib 4");
  EXPECT_EQ(mc.status, 2) << mc.output;
  EXPECT_NE(mc.output.find("--texture-pool-mib has no effect with --mesh-compare"), std::string::npos)
      << mc.output;
}

TEST(CookCli, TheCacheGivesTheSamePackAndRebuildsOnlyWhatChanged) {
  TempDir d;
  write_two_texture_box(d.path, 100);
  const std::string cook = "triage-cook " + (d / "box.obj") + " --radiosity-eps 1e-2 ";
  // One thread or two (--jobs): the same bytes.
  ASSERT_EQ(run(cook + "-o " + (d / "scratch.pack") + " --jobs 1").status, 0);
  EXPECT_EQ(run(cook + "-o " + (d / "j0.pack") + " --jobs 0").status, 2);
  // A cold cache: everything cooked, the same pack as without one.
  RunResult cold = run(cook + "-o " + (d / "cold.pack") + " --jobs 2 --cache " + (d / "cache"));
  ASSERT_EQ(cold.status, 0) << cold.output;
  EXPECT_NE(cold.output.find("textures: 2 cooked, 0 from the cache"), std::string::npos) << cold.output;
  EXPECT_EQ(slurp(d.path / "cold.pack"), slurp(d.path / "scratch.pack"));
  // Warm, through the environment variable: no texture or radiosity work, the same bytes.
  RunResult warm = run(cook + "-o " + (d / "warm.pack"), "TRIAGE_COOK_CACHE=" + (d / "cache"));
  ASSERT_EQ(warm.status, 0) << warm.output;
  EXPECT_NE(warm.output.find("textures: 0 cooked, 2 from the cache"), std::string::npos) << warm.output;
  EXPECT_NE(warm.output.find("[radiosity] from the cache"), std::string::npos) << warm.output;
  EXPECT_EQ(warm.output.find("refining links"), std::string::npos) << warm.output;
  EXPECT_EQ(slurp(d.path / "warm.pack"), slurp(d.path / "scratch.pack"));
  // --no-cache sets the variable aside.
  RunResult none =
      run(cook + "-o " + (d / "none.pack") + " --no-cache", "TRIAGE_COOK_CACHE=" + (d / "cache"));
  ASSERT_EQ(none.status, 0) << none.output;
  EXPECT_EQ(none.output.find("from the cache"), std::string::npos) << none.output;

  // One texture changed: it alone is cooked again; its mean moved the floor's reflectance, so
  // the radiosity is solved again too. The pack is the changed scene's from scratch.
  write_two_texture_box(d.path, 140);
  ASSERT_EQ(run(cook + "-o " + (d / "scratch2.pack")).status, 0);
  RunResult changed = run(cook + "-o " + (d / "changed.pack") + " --cache " + (d / "cache"));
  ASSERT_EQ(changed.status, 0) << changed.output;
  EXPECT_NE(changed.output.find("textures: 1 cooked, 1 from the cache"), std::string::npos) << changed.output;
  EXPECT_NE(changed.output.find("floor"), std::string::npos);
  EXPECT_EQ(changed.output.find("[radiosity] from the cache"), std::string::npos) << changed.output;
  EXPECT_EQ(slurp(d.path / "changed.pack"), slurp(d.path / "scratch2.pack"));
  EXPECT_NE(slurp(d.path / "changed.pack"), slurp(d.path / "scratch.pack"));

  // Damaged entries: found, named, removed and rebuilt; the pack is still the same.
  size_t damaged = 0;
  for (const auto& f : fs::recursive_directory_iterator(d.path / "cache")) {
    if (!f.is_regular_file()) continue;
    if (damaged++ % 2 == 0) {
      fs::resize_file(f.path(), fs::file_size(f.path()) / 2);
    } else {
      std::fstream io(f.path(), std::ios::in | std::ios::out | std::ios::binary);
      io.seekp(std::streamoff(fs::file_size(f.path()) - 3));
      io.put('\x5a');
    }
  }
  ASSERT_GE(damaged, 3u);  // textures of both floors, the wall, and the radiosity entries
  RunResult repair = run(cook + "-o " + (d / "repaired.pack") + " --cache " + (d / "cache"));
  ASSERT_EQ(repair.status, 0) << repair.output;
  EXPECT_NE(repair.output.find("corrupt cache entry"), std::string::npos) << repair.output;
  EXPECT_NE(repair.output.find("rebuilding it"), std::string::npos) << repair.output;
  EXPECT_EQ(slurp(d.path / "repaired.pack"), slurp(d.path / "scratch2.pack"));
  RunResult again = run(cook + "-o " + (d / "again.pack") + " --cache " + (d / "cache"));
  EXPECT_NE(again.output.find("textures: 0 cooked, 2 from the cache"), std::string::npos) << again.output;
  EXPECT_NE(again.output.find("0 corrupt entries"), std::string::npos) << again.output;

  // A cache directory that cannot be made: a named error, nothing written.
  RunResult bad = run(cook + "-o " + (d / "bad.pack") + " --cache /proc/no-such-dir/cache");
  EXPECT_EQ(bad.status, 1) << bad.output;
  EXPECT_NE(bad.output.find("FileWriteFailed"), std::string::npos) << bad.output;
  EXPECT_FALSE(fs::exists(d.path / "bad.pack"));
}

namespace {
// content/scenes/example-room.json cooked to d/room.pack (a coarse radiosity: fast).
RunResult cook_example_room(const TempDir& d) {
  return run("triage-cook " + std::string(TRIAGE_SOURCE_DIR) + "/content/scenes/example-room.json -o " +
             (d / "room.pack") + " --radiosity-eps 2e-3");
}
}  // namespace

TEST(CookCli, JsonSceneCooksWithItsPathAndRendersFromIt) {
  TempDir d;
  RunResult r = cook_example_room(d);
  ASSERT_EQ(r.status, 0) << r.output;
  RunResult info = run("triage-cook --info " + (d / "room.pack"));
  EXPECT_NE(info.output.find("path walk"), std::string::npos) << info.output;
  RunResult view = run("triage-run --pack " + (d / "room.pack") + " --out " + (d / "v") +
                       " --width 96 --height 72 --path walk --time 4");
  ASSERT_EQ(view.status, 0) << view.output;
  EXPECT_TRUE(fs::exists(d.path / "v" / "mesh.png"));
  RunResult nopath =
      run("triage-run --pack " + (d / "room.pack") + " --out " + (d / "v") + " --path nowhere");
  EXPECT_EQ(nopath.status, 1);
  EXPECT_NE(nopath.output.find("no camera path named 'nowhere'"), std::string::npos) << nopath.output;
  // A malformed scene: the error names the file and the field, exit 1.
  std::ofstream(d.path / "bad.json") << R"({"materials": {"m": {"rd": 2}}, "objects": []})";
  RunResult bad = run("triage-cook " + (d / "bad.json") + " -o " + (d / "bad.pack"));
  EXPECT_EQ(bad.status, 1);
  EXPECT_NE(bad.output.find("SceneInvalid"), std::string::npos) << bad.output;
  EXPECT_NE(bad.output.find("materials.m.rd"), std::string::npos) << bad.output;
  EXPECT_FALSE(fs::exists(d.path / "bad.pack"));
}

// The mesh comparison and the cook's pick on a small room (tests/test_mesh_criterion.cpp
// measures the real scenes; this one runs in every build, the sanitizers' included).
TEST(RunCli, MeshCompareWritesEveryViewAndTheCookPicksByIt) {
  TempDir d;
  const std::string scene = std::string(TRIAGE_SOURCE_DIR) + "/content/scenes/example-room.json";
  RunResult cook = run("triage-cook " + scene + " -o " + (d / "room.pack") +
                       " --radiosity-eps 2e-3 --elements 600 --criterion auto");
  ASSERT_EQ(cook.status, 0) << cook.output;
  EXPECT_NE(cook.output.find("criterion auto: at "), std::string::npos) << cook.output;
  EXPECT_TRUE(fs::exists(d.path / "room-criterion" / "report.html"));
  // The pick is triage-run's (the cook links no GL): its criterion.json names the order, and
  // the pack's default is that order (triage-cook --mesh-stats reads it back).
  const std::string pick = slurp(d.path / "room-criterion" / "criterion.json");
  const bool photometric = pick.find("\"criterion\": \"photometric\"") != std::string::npos;
  EXPECT_TRUE(photometric || pick.find("\"criterion\": \"perceptual\"") != std::string::npos) << pick;
  EXPECT_FALSE(fs::exists(d.path / "room-criterion" / "measured.pack")) << "the measured copy is removed";
  RunResult stats = run("triage-cook --mesh-stats " + (d / "room.pack"));
  ASSERT_EQ(stats.status, 0) << stats.output;
  EXPECT_NE(
      stats.output.find(std::string("loaded by default (") + (photometric ? "photometric)" : "perceptual)")),
      std::string::npos)
      << stats.output;
  // Without a triage-run to start: a named error, exit 1, and no pack written.
  RunResult norun = run("triage-cook " + scene + " -o " + (d / "room2.pack") +
                            " --radiosity-eps 2e-3 --elements 600 --criterion auto",
                        "TRIAGE_RUN=" + (d / "no-such-program"));
  EXPECT_EQ(norun.status, 1) << norun.output;
  EXPECT_NE(norun.output.find("cannot start"), std::string::npos) << norun.output;
  EXPECT_FALSE(fs::exists(d.path / "room2.pack"));
  RunResult cmp = run("triage-run --pack " + (d / "room.pack") +
                      " --mesh-compare 300,600 --views 2 --width 96 --height 72 --out " + (d / "mc"));
  ASSERT_EQ(cmp.status, 0) << cmp.output;
  EXPECT_NE(cmp.output.find("[4/4] perceptual"), std::string::npos) << "progress per criterion and count";
  for (const char* f : {"report.html", "summary.json", "mesh-compare.csv", "full-v0.png", "full-v1.png",
                        "photometric-300-v1.png", "perceptual-600-v0-de.png"})
    EXPECT_TRUE(fs::exists(d.path / "mc" / f)) << f;
  const std::string csv = slurp(d.path / "mc" / "mesh-compare.csv");
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 1 + 2 * 2 * 2) << "a row per criterion, count and view";
  // Bad counts: a named usage error, or the pack's range, and nothing written.
  RunResult junk = run("triage-run --pack " + (d / "room.pack") + " --mesh-compare 300,x --out " + (d / "m"));
  EXPECT_EQ(junk.status, 2) << junk.output;
  EXPECT_NE(junk.output.find("--mesh-compare takes element counts"), std::string::npos) << junk.output;
  RunResult big =
      run("triage-run --pack " + (d / "room.pack") + " --mesh-compare 300,90000000 --out " + (d / "m"));
  EXPECT_EQ(big.status, 1) << big.output;
  EXPECT_NE(big.output.find("must be in 1.."), std::string::npos) << big.output;
  EXPECT_FALSE(fs::exists(d.path / "m")) << "nothing measured, nothing written";
}

TEST(RunCli, WalkthroughWritesTimedFramesAndCullingDropsNothingVisible) {
  TempDir d;
  ASSERT_EQ(cook_example_room(d).status, 0);
  // --gold: every level resident, so the frames depend on culling alone (a walk's default,
  // perceptual, streams at the clock's pace).
  const std::string base = "triage-run --pack " + (d / "room.pack") +
                           " --path walk --gold --fps 2 --frames --width 96 --height 72";
  RunResult on = run(base + " --out " + (d / "on"));
  ASSERT_EQ(on.status, 0) << on.output;
  RunResult off = run(base + " --no-culling --out " + (d / "off"));
  ASSERT_EQ(off.status, 0) << off.output;
  // 8 s of path at 2 frames per second: frames 0..16.
  std::istringstream csv(slurp(d.path / "on" / "frames.csv"));
  std::string line;
  std::getline(csv, line);
  EXPECT_EQ(line.rfind("frame,time_s,frame_ms,triangles,objects_drawn,objects_culled,", 0), 0u) << line;
  int rows = 0, culled_frames = 0;
  while (std::getline(csv, line)) {
    ++rows;
    size_t at = 0;
    for (int c = 0; c < 5; ++c) at = line.find(',', at) + 1;  // column 5: objects_culled
    culled_frames += line.substr(at, line.find(',', at) - at) != "0";
  }
  EXPECT_EQ(rows, 17);
  EXPECT_GT(culled_frames, 0) << "the walk looks away from some objects";
  const std::string summary = slurp(d.path / "on" / "summary.json");
  for (const char* key : {"\"scene\": \"room\"", "\"pack\"", "\"path\": \"walk\"", "\"frames\": 17",
                          "\"frame_ms_median\"", "\"frame_ms_p95\"", "\"renderer\""}) {
    EXPECT_NE(summary.find(key), std::string::npos) << key << " in " << summary;
  }
  // Culling never changes the image: every frame is byte-identical with culling off.
  for (int f = 0; f < 17; ++f) {
    char name[16];
    std::snprintf(name, sizeof name, "%05d.png", f);
    ASSERT_TRUE(fs::exists(d.path / "on" / "frames" / name)) << name;
    EXPECT_EQ(slurp(d.path / "on" / "frames" / name), slurp(d.path / "off" / "frames" / name)) << name;
  }
}

// --pace: frame f of a walk waits until f/F s after frame 0, as a game at F frames a second
// waits for the display; 8 s of path at 2 frames a second cannot end sooner than 8 s. The
// streaming works in the wait (the ID map treated, reads uploaded): its time is the frames'.
// (No environment maps: their refresh may take a frame's whole slice, which leaves the wait
// nothing to run in.)
TEST(RunCli, APacedWalkTakesThePathsOwnTime) {
  TempDir d;
  ASSERT_EQ(cook_example_room(d).status, 0);
  const std::string base =
      "triage-run --pack " + (d / "room.pack") + " --path walk --fps 2 --width 96 --height 72 --no-envmaps";
  const auto t0 = std::chrono::steady_clock::now();
  RunResult paced = run(base + " --pace --out " + (d / "paced"));
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_EQ(paced.status, 0) << paced.output;
  EXPECT_GE(seconds, 8.0) << "frame 16 waits for 8 s of path";
  const nlohmann::json j = nlohmann::json::parse(slurp(d.path / "paced" / "summary.json"));
  EXPECT_EQ(j["paced"], true);
  EXPECT_EQ(j["frames"], 17);
  // The player's view measured in every walk: each frame's read-back matched.
  EXPECT_EQ(j["view_frames_dropped"], 0);
  EXPECT_GE(j["view_frames_observed"].get<int>(), 13);
  EXPECT_GT(j["idle_cpu_ms_total"].get<double>(), 0.0) << "the waits ran the streaming";
  // A wait whose runs ended past the next frame's time is counted (of 16 waits).
  ASSERT_TRUE(j.contains("waits_late"));
  EXPECT_LE(j["waits_late"].get<int>(), 16);
  const std::string csv = slurp(d.path / "paced" / "frames.csv");
  const std::vector<double> idle = csv_column(csv, "idle_ms");
  ASSERT_EQ(idle.size(), 17u);
  EXPECT_EQ(idle.back(), 0.0) << "the last frame has no wait after it";
  EXPECT_EQ(csv_column(csv, "idle_late_ms").size(), 17u);
  // Each frame's map is back in the wait after it (or the pump before): treated there, age 0.
  const std::vector<double> age = csv_column(csv, "map_age");
  ASSERT_EQ(age.size(), 17u);
  const auto treated = std::count_if(age.begin(), age.end(), [](double a) { return a >= 0; }),
             own = std::count(age.begin(), age.end(), 0.0);
  EXPECT_GT(treated, 8) << "an ID pass every frame";
  EXPECT_GT(2 * own, treated) << "most maps waited for the next frame's update";
  RunResult plain = run(base + " --out " + (d / "plain"));
  ASSERT_EQ(plain.status, 0) << plain.output;
  const nlohmann::json p = nlohmann::json::parse(slurp(d.path / "plain" / "summary.json"));
  EXPECT_EQ(p["paced"], false);
  EXPECT_EQ(p["idle_ms_total"], 0.0) << "frames back to back: no wait";
}

TEST(RunCli, ResidentSubPyramidIsWhatThePoolPaysFor) {
  TempDir d;
  ASSERT_EQ(cook_example_room(d).status, 0);
  const std::string base =
      "triage-run --pack " + (d / "room.pack") + " --path walk --time 4 --width 128 --height 96";
  ASSERT_EQ(run(base + " --out " + (d / "gold") + " --gold").status, 0);
  ASSERT_EQ(run(base + " --out " + (d / "drop") + " --drop-levels 3").status, 0);
  auto peak = [&](const char* dir) {
    const std::string s = slurp(d.path / dir / "summary.json");
    const size_t at = s.find("\"resident_peak_bytes\": ");
    return at == std::string::npos ? 0.0 : std::stod(s.substr(at + 23));
  };
  const double gold = peak("gold"), drop = peak("drop");
  ASSERT_GT(gold, 0);
  // Square power-of-two chains: without levels 0..2 a chain keeps 1/64 of its storage, and
  // the pool is charged exactly what the GL storage holds.
  EXPECT_NEAR(drop / gold, 1.0 / 64.0, 0.002) << drop << " of " << gold;
  EXPECT_TRUE(slurp(d.path / "gold" / "mesh.png") != slurp(d.path / "drop" / "mesh.png"))
      << "the coarser levels are what is sampled";
}

namespace {
double json_number(const std::string& json, const std::string& key) {
  const size_t at = json.find("\"" + key + "\": ");
  return at == std::string::npos ? -1.0 : std::stod(json.substr(at + key.size() + 4));
}
}  // namespace

TEST(RunCli, PolicyWalkReportsTheManagerAndKeepsItsBudgets) {
  TempDir d;
  ASSERT_EQ(cook_example_room(d).status, 0);
  const std::string base =
      "triage-run --pack " + (d / "room.pack") +
      " --path walk --fps 6 --width 320 --height 240 --texture-pool-mib 1 --upload-mib-per-frame 1";
  for (const char* policy : {"perceptual", "screen-size", "visible-lru"}) {
    const std::string out = d / policy;
    RunResult r = run(base + " --policy " + policy + " --out " + out);
    ASSERT_EQ(r.status, 0) << r.output;
    const std::string summary = slurp(fs::path(out) / "summary.json");
    for (const char* key :
         {"\"policy\"", "\"mode\": \"frame-rate\"", "\"texture_pool_bytes\": 1048576",
          "\"resident_peak_bytes\"", "\"budget_violations\": 0", "\"upload_bytes_total\"",
          "\"allocator_ms_median\"", "\"gap_bound_max\"", "\"gpu_bytes_peak\"", "\"gpu_budgets\""})
      EXPECT_NE(summary.find(key), std::string::npos) << key << " in " << summary;
    EXPECT_NE(summary.find(std::string("\"policy\": \"") + policy + "\""), std::string::npos) << summary;
    EXPECT_LE(json_number(summary, "resident_peak_bytes"), 1048576.0);
    EXPECT_GT(json_number(summary, "gpu_bytes_peak"), json_number(summary, "resident_peak_bytes"));
    EXPECT_LE(json_number(summary, "gpu_bytes_peak"), json_number(summary, "gpu_bytes_limit"));
    const std::string csv = slurp(fs::path(out) / "frames.csv");
    for (const char* col : {"allocator_ms", "uploaded_bytes", "resident_bytes", "Q", "gap_bound"})
      EXPECT_FALSE(csv_column(csv, col).empty()) << col;
    const std::vector<double> up = csv_column(csv, "uploaded_bytes"), res = csv_column(csv, "resident_bytes");
    double up_total = 0;
    for (size_t f = 0; f < up.size(); ++f) {
      up_total += up[f];
      if (std::string(policy) != "visible-lru") {
        EXPECT_LE(up[f], 1048576.0) << policy << " frame " << f;
      }
      EXPECT_LE(res[f], 1048576.0) << policy << " frame " << f;
    }
    EXPECT_DOUBLE_EQ(up_total, json_number(summary, "upload_bytes_total"));
    // One finest-resident-level column per texture the scene shows (Figure 13-B).
    EXPECT_NE(csv.find(",level:"), std::string::npos);
  }
}

namespace {
// A textured wall (a procedural tiles texture of `size`²) under a lamp, with a path `look` of
// `seconds` seconds from 2 m in front of it.
void write_wall_scene(const fs::path& file, int size, int seconds) {
  std::ofstream(file) << R"({
    "textures": {"t": {"procedural": "tiles", "size": )"
                      << size << R"(, "seed": 1}},
    "materials": {"m": {"texture": "t"}, "lamp": {"color": [1, 1, 1], "emission": [20, 20, 20]}},
    "objects": [
      {"name": "wall", "material": "m", "polygons": [{"p": [[-2,-2,0],[2,-2,0],[2,2,0],[-2,2,0]], "uv": [[0,0],[1,0],[1,1],[0,1]]}]},
      {"name": "lamp", "material": "lamp", "polygons": [{"p": [[-0.5,1.9,1],[0.5,1.9,1],[0.5,1.9,2],[-0.5,1.9,2]]}]}],
    "paths": {"look": [{"t": 0, "position": [0, 0, 2], "look_at": [0, 0, 0]}, {"t": )"
                      << seconds << R"(, "position": [0, 0.1, 2], "look_at": [0, 0, 0]}],
              "zoom": [{"t": 0, "position": [0, 0, 8], "look_at": [0, 0, 0]}, {"t": )"
                      << seconds << R"(, "position": [0, 0, 0.5], "look_at": [0, 0, 0]}]},
    "radiosity": {"epsilon": 1e-2, "elements": 100}})";
}
// That scene, cooked to d/wall.pack.
RunResult cook_wall_pack(const TempDir& d, int size, int seconds) {
  write_wall_scene(d.path / "wall.json", size, seconds);
  return run("triage-cook " + (d / "wall.json") + " -o " + (d / "wall.pack"));
}
}  // namespace

TEST(RunCli, DebugViewsShowResidencyAgainstTheGoldStandard) {
  TempDir d;
  // A 1024² wall (5.6 MB of levels) seen from 2 m, under a lamp.
  ASSERT_EQ(cook_wall_pack(d, 1024, 2).status, 0);
  const std::string base =
      "triage-run --pack " + (d / "wall.pack") + " --path look --time 1.5 --width 640 --height 480";
  ASSERT_EQ(run(base + " --gold --view mip --out " + (d / "gold")).status, 0);
  ASSERT_EQ(
      run(base + " --policy screen-size --texture-pool-mib 1 --texture-formats rgba8 --view mip --out " +
          (d / "cut"))
          .status,
      0);
  // With ASTC allowed the same pool keeps every level the gold standard samples, in blocks.
  ASSERT_EQ(run(base + " --policy screen-size --texture-pool-mib 1 --view mip --out " + (d / "astc")).status,
            0);
  ASSERT_EQ(run(base + " --gold --view ids --out " + (d / "ids")).status, 0);
  ASSERT_EQ(run(base + " --gold --out " + (d / "plain")).status, 0);
  auto red_share = [&](const std::string& dir) {
    int w = 0, h = 0, n = 0;
    unsigned char* px = stbi_load((fs::path(dir) / "mesh.png").c_str(), &w, &h, &n, 3);
    if (!px) return -1.0;
    int red = 0;
    for (int i = 0; i < w * h; ++i) red += px[i * 3] > 2 * px[i * 3 + 1] + 20;
    stbi_image_free(px);
    return double(red) / double(w * h);
  };
  EXPECT_EQ(red_share(d / "gold"), 0.0) << "gold: every level resident, nothing cut";
  EXPECT_GT(red_share(d / "cut"), 0.05) << "a 1 MiB pool cuts levels the gold standard samples";
  auto blue_share = [&](const std::string& dir) {
    int w = 0, h = 0, n = 0;
    unsigned char* px = stbi_load((fs::path(dir) / "mesh.png").c_str(), &w, &h, &n, 3);
    if (!px) return -1.0;
    int blue = 0;
    for (int i = 0; i < w * h; ++i)
      blue += px[i * 3 + 2] > px[i * 3 + 1] && px[i * 3 + 2] > 2 * px[i * 3] + 20;
    stbi_image_free(px);
    return double(blue) / double(w * h);
  };
  EXPECT_EQ(blue_share(d / "gold"), 0.0) << "gold samples RGBA8";
  EXPECT_LT(red_share(d / "astc"), red_share(d / "cut")) << "compression instead of cut levels";
  EXPECT_GT(blue_share(d / "astc"), 0.05) << "the debug view shows the textures held as ASTC";
  EXPECT_NE(slurp(d.path / "ids" / "mesh.png"), slurp(d.path / "plain" / "mesh.png"));
}

TEST(RunCli, PolicyMistakesAreNamed) {
  TempDir d;
  const std::string pack = d / "none.pack";
  const std::string base = "triage-run --pack " + pack + " --out " + (d / "o");
  const std::pair<std::string, std::string> cases[] = {
      {" --policy lru --path walk", "--policy must be gold, perceptual, visible-lru or screen-size"},
      {" --policy perceptual", "--policy needs a walkthrough"},
      {" --gold --policy perceptual --path walk", "--gold contradicts --policy perceptual"},
      {" --mode fast --path walk", "--mode must be frame-rate or steady"},
      {" --upload-mib-per-frame 0 --path walk",
       "--upload-mib-per-frame must be a number of MiB in 0.001..4096"},
      {" --view depth", "--view must be shaded, accuracy, ids, envmaps or mip"},
      {" --debug-view depth", "--debug-view must be mip or ids"},
      {" --policy perceptual --drop-levels 2 --path walk", "--drop-levels is a residency of its own"},
      {" --id-map-scale 0 --path walk", "--id-map-scale must be an integer in 1..16"},
      {" --compare --policy perceptual --path walk", "--compare runs every policy itself"},
      {" --compare --bus-gb-per-s 0 --path walk", "--bus-gb-per-s must be in 0.001..10000"},
  };
  for (const auto& [args, message] : cases) {
    RunResult r = run(base + args);
    EXPECT_EQ(r.status, 2) << args << ": " << r.output;
    EXPECT_NE(r.output.find(message), std::string::npos) << args << ": " << r.output;
  }
}

// --variants: a comparison of only the variants named (beside gold, the reference), for
// quick A/B runs; a name the run has not is refused before any frame.
TEST(RunCli, CompareRunsOnlyTheVariantsNamed) {
  TempDir d;
  ASSERT_EQ(cook_wall_pack(d, 128, 1).status, 0);
  const std::string base = "triage-run --compare --pack " + (d / "wall.pack") +
                           " --path look --width 80 --height 60 --fps 10 --duration 0.5 --deterministic";
  RunResult two = run(base + " --variants visible-lru,perceptual-steady --no-recency --out " + (d / "two"));
  ASSERT_EQ(two.status, 0) << two.output;
  const std::string summary = slurp(d.path / "two" / "summary.json");
  EXPECT_NE(summary.find("\"policy\": \"gold\""), std::string::npos) << summary;
  EXPECT_NE(summary.find("\"policy\": \"visible-lru\""), std::string::npos);
  EXPECT_NE(summary.find("\"policy\": \"perceptual-steady\""), std::string::npos);
  EXPECT_EQ(summary.find("\"policy\": \"fits-all\""), std::string::npos) << "not named: not run";
  EXPECT_EQ(summary.find("\"policy\": \"perceptual\""), std::string::npos);
  EXPECT_NE(summary.find("\"hidden_recency\": false"), std::string::npos);
  // Without screen-size the texture bars are drawn for perceptual alone.
  RunResult alone = run(base + " --variants perceptual --out " + (d / "alone"));
  ASSERT_EQ(alone.status, 0) << alone.output;
  const std::string report = slurp(d.path / "alone" / "report.html");
  EXPECT_NE(report.find("perceptual: level"), std::string::npos);
  EXPECT_EQ(report.find("screen-size: level"), std::string::npos);
  RunResult bad = run(base + " --variants visible-lru,nope --out " + (d / "bad"));
  EXPECT_EQ(bad.status, 1) << bad.output;
  EXPECT_NE(bad.output.find("--variants: no variant 'nope'"), std::string::npos) << bad.output;
  EXPECT_FALSE(fs::exists(d.path / "bad" / "summary.json"));
}

// The game loop's --pace: 30 frames a second, no faster, the wait before each frame given to
// Renderer::idle; 30 frames cannot take less than 29/30 s, and the waits did texture work
// (the camera closes in on a 1024² wall in a 2 MiB pool, 128 KiB a frame: finer levels are
// wanted all along, and what the pump after a frame has not uploaded, its wait does). The image
// is small (160x120) so that a frame leaves a wait of its 33 ms even in a sanitizer
// build beside other tests (at the default 1024x768 one took 34 ms there, and left none).
TEST(RunCli, APacedGameLoopKeepsItsRateAndStreamsInTheWait) {
  TempDir d;
  ASSERT_EQ(cook_wall_pack(d, 1024, 1).status, 0);
  const std::string loop =
      "triage-game-loop --headless --pack " + (d / "wall.pack") +
      " --path zoom --frames 30 --no-envmaps --texture-pool-mib 2 --upload-mib-per-frame 0.125 --width 160 "
      "--height 120";
  const auto t0 = std::chrono::steady_clock::now();
  const RunResult paced = run(loop + " --pace");
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_EQ(paced.status, 0) << paced.output;
  EXPECT_GE(seconds, 29.0 / 30.0);
  const size_t at = paced.output.find("paced at 30 frames a second: ");
  ASSERT_NE(at, std::string::npos) << paced.output;
  EXPECT_GT(std::atof(paced.output.c_str() + at + 29), 0.0) << paced.output;
  const size_t waits = paced.output.find(" ms of texture work in ", at);
  ASSERT_NE(waits, std::string::npos) << paced.output;
  EXPECT_GT(std::atof(paced.output.c_str() + waits + 23), 100.0)
      << "29 waits of a 33 ms frame: " << paced.output;
  const RunResult plain = run(loop);
  ASSERT_EQ(plain.status, 0) << plain.output;
  EXPECT_EQ(plain.output.find("paced at"), std::string::npos);
}

// --compare --pace: each variant runs as a game at --fps, its streaming going on in the wait for
// the next frame (summary: "paced", each variant's idle time); without it, frames back to back.
// The camera closes in on a 1024² wall at 128 KiB a frame, so there is streaming left for the
// waits after each frame's pump.
TEST(RunCli, APacedComparisonStreamsInEachVariantsWait) {
  TempDir d;
  ASSERT_EQ(cook_wall_pack(d, 1024, 1).status, 0);
  const std::string base = "triage-run --compare --pack " + (d / "wall.pack") +
                           " --path zoom --width 80 --height 60 --fps 10 --duration 1 --variants perceptual "
                           "--upload-mib-per-frame 0.125";
  for (const bool paced : {true, false}) {
    const std::string out = d / (paced ? "paced" : "plain");
    RunResult r = run(base + (paced ? " --pace" : "") + " --out " + out);
    ASSERT_EQ(r.status, 0) << r.output;
    const auto j = nlohmann::json::parse(slurp(fs::path(out) / "summary.json"));
    EXPECT_EQ(j["paced"], paced);
    const nlohmann::json* perceptual = nullptr;
    for (const auto& p : j["policies"])
      if (p["policy"] == "perceptual") perceptual = &p;
    ASSERT_NE(perceptual, nullptr);
    if (paced) {
      EXPECT_GT((*perceptual)["idle_cpu_ms_total"].get<double>(), 0.0) << "its waits ran the streaming";
    } else {
      EXPECT_EQ((*perceptual)["idle_ms_total"], 0.0);
    }
  }
}

// A context without copy-image (GLES 3.0 and 3.1, the embedded devices this engine is for):
// TRIAGE_GL_NO_COPY_IMAGE=1 makes this one say so (platform/gl.h), summary.json says it, the
// budgets hold, and the shipped loop (no --deterministic) streams every change of level through
// the same bounded path: refills filled by the frames' budgeted uploads, and not one wait inside
// a frame (frame_waits counts where the streaming would wait for the uploader or a read; each
// shrink here was a synchronous reload before issue 36).
TEST(RunCli, WithoutCopyImageNoFrameWaits) {
  TempDir d;
  ASSERT_EQ(cook_example_room(d).status, 0);
  const std::string walk = "triage-run --pack " + (d / "room.pack") +
                           " --path walk --policy perceptual --texture-pool-mib 2 --width 192 --height 144 "
                           "--fps 5 --out ";
  ASSERT_EQ(run(walk + (d / "with")).status, 0);
  RunResult off = run(walk + (d / "without"), "TRIAGE_GL_NO_COPY_IMAGE=1");
  ASSERT_EQ(off.status, 0) << off.output;
  const auto with = nlohmann::json::parse(slurp(d.path / "with" / "summary.json"));
  const auto without = nlohmann::json::parse(slurp(d.path / "without" / "summary.json"));
  EXPECT_TRUE(with["copy_image"].get<bool>());
  EXPECT_FALSE(without["copy_image"].get<bool>());
  EXPECT_EQ(without["budget_violations"], 0);
  EXPECT_EQ(with["budget_violations"], 0);
  EXPECT_GT(without["refills"].get<uint64_t>(), 0u)
      << "the room's changes of level refill without copy-image";
  EXPECT_EQ(with["refills"].get<uint64_t>(), 0u) << "with copy-image they copy";
  EXPECT_EQ(without["frame_waits"].get<uint64_t>(), 0u);
  EXPECT_EQ(without["frames_that_waited"].get<uint64_t>(), 0u);
  EXPECT_EQ(with["frame_waits"].get<uint64_t>(), 0u);
}

// A context without ASTC: a pack that also stores RGBA8 falls back to it (and says so in
// summary.json); a pack stored only as ASTC is refused with a named error, never garbage.
// (TRIAGE_GL_NO_ASTC=1 makes this context report no ASTC, platform/gl.h.)
TEST(RunCli, WithoutAstcInTheContextRgba8ServesOrTheRunStopsWithANamedError) {
  TempDir d;
  write_wall_scene(d.path / "wall.json", 128, 1);
  ASSERT_EQ(run("triage-cook " + (d / "wall.json") + " -o " + (d / "all.pack")).status, 0);
  ASSERT_EQ(
      run("triage-cook " + (d / "wall.json") + " --texture-formats astc6x6 -o " + (d / "astc.pack")).status,
      0);
  const std::string walk =
      " --path look --width 160 --height 120 --policy perceptual --texture-pool-mib 0.05";
  RunResult ok = run("triage-run --pack " + (d / "all.pack") + walk + " --out " + (d / "fallback"),
                     "TRIAGE_GL_NO_ASTC=1");
  ASSERT_EQ(ok.status, 0) << ok.output;
  const std::string summary = slurp(d.path / "fallback" / "summary.json");
  EXPECT_NE(summary.find("\"texture_formats\""), std::string::npos);
  EXPECT_NE(summary.find("\"texture_formats_used\": [\n    \"rgba8\"\n  ]"), std::string::npos) << summary;
  RunResult bad = run("triage-run --pack " + (d / "astc.pack") + walk + " --out " + (d / "refused"),
                      "TRIAGE_GL_NO_ASTC=1");
  EXPECT_NE(bad.status, 0);
  EXPECT_NE(bad.output.find("FormatUnsupported"), std::string::npos) << bad.output;
  EXPECT_NE(bad.output.find("cannot sample ASTC"), std::string::npos) << bad.output;
  EXPECT_FALSE(fs::exists(d.path / "refused" / "summary.json"));
  // With the context's ASTC the same pack runs, and the gold standard is its best format.
  RunResult astc = run("triage-run --pack " + (d / "astc.pack") + walk + " --out " + (d / "astc"));
  EXPECT_EQ(astc.status, 0) << astc.output;
  // A run limited to a format the pack does not store is the same named error.
  RunResult none =
      run("triage-run --pack " + (d / "astc.pack") + walk + " --texture-formats rgba8 --out " + (d / "none"));
  EXPECT_NE(none.status, 0);
  EXPECT_NE(none.output.find("FormatUnsupported"), std::string::npos) << none.output;
  // And the option itself is checked.
  RunResult typo = run("triage-run --pack " + (d / "all.pack") + walk + " --texture-formats astc5x5 --out " +
                       (d / "typo"));
  EXPECT_EQ(typo.status, 2);
  EXPECT_NE(typo.output.find("unknown texture format 'astc5x5'"), std::string::npos) << typo.output;
}
