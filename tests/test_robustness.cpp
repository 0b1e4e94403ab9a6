// What the tools promise under bad input, interruption and repetition (docs/robustness.md):
// a matrix of bad inputs, each with its own error, a non-zero exit and the existing good
// output untouched; triage-cook killed with real signals at random moments never leaves a
// partial pack; the same run twice gives the same decisions and bit-identical images.
#include <gtest/gtest.h>
#include <stb_image.h>
#include <stb_image_write.h>

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "triage/arena.h"
#include "triage/engine_desc.h"
#include "triage/pack_reader.h"
#include "triage/platform/file.h"

#include "support/tool_run.h"

extern char** environ;

namespace fs = std::filesystem;
using namespace triage;

using test::run;
using test::RunResult;
using test::slurp;
using test::TempDir;

namespace {
void spit(const fs::path& p, const std::string& bytes) { std::ofstream(p, std::ios::binary) << bytes; }

// Opens the pack with full validation (every section's checksum, every structure).
Error validate(const std::string& path) {
  static std::vector<uint8_t> memory(size_t(64) << 20);
  LinearArena arena;
  arena.reset_memory(memory.data(), memory.size());
  platform::FileSource src;
  if (Error e = src.open(path); e != Error::Ok) return e;
  PackReader pack;
  return pack.open(src, arena, resolve_desc(EngineDesc{}).value);
}

std::string scene(const char* name) { return std::string(TRIAGE_SOURCE_DIR) + "/content/scenes/" + name; }
}  // namespace

TEST(BadInput, TriageCookMatrix) {
  TempDir d;
  // The good output every failing case must leave untouched.
  ASSERT_EQ(run("triage-cook " + scene("spheres.json") + " -o " + (d / "out.pack")).status, 0);
  const std::string good = slurp(d.path / "out.pack");
  const uint8_t px[] = {10, 20, 30, 40, 50, 60, 70, 80, 90, 100, 110, 120};
  ASSERT_TRUE(stbi_write_png((d / "ok.png").c_str(), 2, 2, 3, px, 6));
  const std::string png = slurp(d.path / "ok.png");
  spit(d.path / "empty.png", "");
  spit(d.path / "truncated.png", png.substr(0, png.size() / 2));
  ASSERT_TRUE(stbi_write_jpg((d / "photo.jpg").c_str(), 2, 2, 3, px, 90));
  fs::copy_file(d.path / "photo.jpg", d.path / "mislabelled.png");  // a JPEG named .png
  fs::create_directories(d.path / "a-directory.png");
  // A PNG header that claims 100 000 × 4 texels (beyond the pack's limits) and no data.
  std::string huge = png.substr(0, 24);
  huge[16] = 0, huge[17] = 1, huge[18] = char(0x86), huge[19] = char(0xa0);  // width 100000
  spit(d.path / "huge.png", huge + png.substr(24));
  spit(d.path / "malformed.json", "{\"objects\": [ {\"name\": \"a\", }");
  spit(d.path / "wrong-type.json",
       R"({"materials": {"m": {"color": [0.5, 0.5, 0.5]}}, "objects": "a list"})");
  spit(d.path / "no-keys.json",
       R"({"materials": {"m": {"color": [0.5, 0.5, 0.5]}}, "objects": [{"name": "q", "material": "m",
           "polygons": [{"p": [[0,0,0],[1,0,0],[1,1,0],[0,1,0]]}]}], "paths": {"empty": []}})");
  spit(d.path / "missing-texture.json",
       R"({"textures": {"t": {"file": "nowhere.png"}}, "materials": {"m": {"texture": "t"}},
           "objects": [{"name": "q", "material": "m", "polygons": [{"p": [[0,0,0],[1,0,0],[1,1,0],[0,1,0]]}]}]})");
  struct Case {
    const char* what;
    std::string args;
    int status;
    const char* says;
  };
  const std::string o = " -o " + (d / "out.pack");
  const Case cases[] = {
      {"missing file", "--texture " + (d / "nope.png") + o, 1, "FileNotFound"},
      {"unreadable (a directory)", "--texture " + (d / "a-directory.png") + o, 1, "FileReadFailed"},
      {"zero-size image", "--texture " + (d / "empty.png") + o, 1, "ImageDecodeFailed"},
      {"truncated image", "--texture " + (d / "truncated.png") + o, 1, "ImageDecodeFailed"},
      {"image beyond the size limits", "--texture " + (d / "huge.png") + o, 1, "ImageTooLarge"},
      {"malformed JSON", (d / "malformed.json") + o, 1, "SceneInvalid"},
      {"wrong type", (d / "wrong-type.json") + o, 1, "objects: must be a non-empty array"},
      {"a path with no keys", (d / "no-keys.json") + o, 1, "paths.empty"},
      {"missing texture", (d / "missing-texture.json") + o, 1, "nowhere.png"},
      {"output directory that cannot be written", "--texture " + (d / "ok.png") + " -o /proc/triage.pack", 1,
       "FileWriteFailed"},
      {"unknown option", "--frobnicate" + o, 2, "frobnicate"},
  };
  for (const Case& c : cases) {
    const RunResult r = run("triage-cook " + c.args);
    EXPECT_EQ(r.status, c.status) << c.what << ": " << r.output;
    EXPECT_NE(r.output.find(c.says), std::string::npos) << c.what << ": " << r.output;
    EXPECT_EQ(r.output.find("Segmentation"), std::string::npos) << c.what;
    EXPECT_EQ(slurp(d.path / "out.pack"), good) << c.what << " touched the existing pack";
  }
  // Accepted and converted: a JPEG named .png (the content decides), 16-bit and grey images.
  const uint16_t deep[] = {0, 65535, 30000, 1000};
  std::string png16 = slurp(fs::path(TRIAGE_SOURCE_DIR) / "tests/fuzz/corpus/image/rgb16.png");
  spit(d.path / "deep.png", png16);
  (void)deep;
  for (const char* ok : {"mislabelled.png", "deep.png"}) {
    const RunResult r = run("triage-cook --texture " + (d / ok) + " -o " + (d / "accepted.pack"));
    EXPECT_EQ(r.status, 0) << ok << ": " << r.output;
    EXPECT_EQ(validate(d / "accepted.pack"), Error::Ok) << ok;
  }
  const uint8_t grey[] = {0, 64, 128, 255};
  ASSERT_TRUE(stbi_write_png((d / "grey.png").c_str(), 2, 2, 1, grey, 2));
  EXPECT_EQ(run("triage-cook --texture " + (d / "grey.png") + " -o " + (d / "grey.pack")).status, 0);
  // Unknown fields are warned about, not fatal.
  std::string text = slurp(scene("spheres.json"));
  text.insert(text.find('{') + 1, "\"flavour\": \"vanilla\", ");
  spit(d.path / "unknown-field.json", text);
  const RunResult warned = run("triage-cook " + (d / "unknown-field.json") + " -o " + (d / "warned.pack"));
  EXPECT_EQ(warned.status, 0) << warned.output;
  EXPECT_NE(warned.output.find("flavour"), std::string::npos) << warned.output;
}

TEST(BadInput, TriageRunMatrix) {
  TempDir d;
  ASSERT_EQ(run("triage-cook " + scene("spheres.json") + " -o " + (d / "good.pack")).status, 0);
  const std::string good = slurp(d.path / "good.pack");
  ASSERT_EQ(run("triage-run --pack " + (d / "good.pack") + " --out " + (d / "out")).status, 0);
  const std::string summary = slurp(d.path / "out" / "summary.json");
  spit(d.path / "truncated.pack", good.substr(0, good.size() - 100));
  std::string corrupt = good;
  corrupt[corrupt.size() / 2] ^= 0x5a;
  spit(d.path / "corrupt.pack", corrupt);
  spit(d.path / "foreign.pack", std::string("\x7f"
                                            "ELF") +
                                    std::string(4000, '\0'));
  std::string future = good;
  future[8] = char(99);  // the u32 format version after the 8-byte magic
  spit(d.path / "future.pack", future);
  spit(d.path / "empty.pack", "");
  struct Case {
    const char* what;
    std::string args;
    int status;
    const char* says;
  };
  const std::string out = " --out " + (d / "out");
  const std::string p = "--pack " + (d / "good.pack");
  const Case cases[] = {
      {"missing pack", "--pack " + (d / "nope.pack") + out, 1, "FileNotFound"},
      {"empty pack", "--pack " + (d / "empty.pack") + out, 1, "PackTruncated"},
      {"truncated pack", "--pack " + (d / "truncated.pack") + out, 1, "PackTruncated"},
      {"corrupt pack", "--pack " + (d / "corrupt.pack") + out, 1, "PackChecksumMismatch"},
      {"foreign file", "--pack " + (d / "foreign.pack") + out, 1, "PackBadMagic"},
      {"future version", "--pack " + (d / "future.pack") + out, 1, "PackVersionUnsupported"},
      {"pool too small for the coarsest levels",
       p + out +
           " --path view --policy perceptual --texture-pool-mib 1 "
           "--envmap-slots 1 --max-elements 10",
       1, "ElementBudgetExceeded"},
      {"zero budget", p + out + " --texture-pool-mib 0", 2, "--texture-pool-mib"},
      {"negative budget", p + out + " --upload-mib-per-frame -1", 2, "--upload-mib-per-frame"},
      {"absurd budget", p + out + " --texture-pool-mib 99999999999", 2, "--texture-pool-mib"},
      {"zero env-map slots", p + out + " --envmap-slots 0", 2, "--envmap-slots"},
      {"no such path", p + out + " --path nowhere", 1, "nowhere"},
      {"output directory that cannot be written", p + " --out /proc/triage-out", 1, "/proc/triage-out"},
      {"full disk", p + out + " --path view --policy perceptual", 1, "No space left"},
  };
  for (const Case& c : cases) {
    const RunResult r =
        run("triage-run " + c.args, std::string(c.what) == "full disk" ? "TRIAGE_FAIL_WRITE_AFTER=64" : "");
    EXPECT_EQ(r.status, c.status) << c.what << ": " << r.output;
    EXPECT_NE(r.output.find(c.says), std::string::npos) << c.what << ": " << r.output;
    EXPECT_EQ(slurp(d.path / "out" / "summary.json"), summary) << c.what << " touched the existing output";
  }
  EXPECT_EQ(slurp(d.path / "good.pack"), good);
  // A scene without textures walks under a policy (there is nothing to decide).
  const RunResult plain =
      run("triage-run " + p + " --out " + (d / "plain") + " --path view --policy perceptual");
  EXPECT_EQ(plain.status, 0) << plain.output;
}

// triage-cook killed at random moments (SIGKILL: no chance to clean up; SIGTERM and SIGINT:
// its handler removes the temporary): the output path always holds a whole, valid pack —
// the old one or the new one, never a part.
TEST(CrashSafety, KillingTheCookNeverLeavesAPartialPack) {
  TempDir d;
  const std::string out = d / "room.pack";
  ASSERT_EQ(run("triage-cook " + scene("spheres.json") + " -o " + out).status, 0);
  const std::string old_pack = slurp(out);
  // How long a cook of the example room takes here, to spread the kills over it.
  const auto t0 = std::chrono::steady_clock::now();
  ASSERT_EQ(run("triage-cook " + scene("example-room.json") + " -o " + (d / "timing.pack")).status, 0);
  const double cook_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  const std::string new_pack = slurp(d.path / "timing.pack");
  std::mt19937 rng(7);
  int replaced = 0, kept = 0;
  const int signals[] = {SIGKILL, SIGTERM, SIGINT};
  for (int trial = 0; trial < 12; ++trial) {
    const std::string bin = std::string(TRIAGE_BIN_DIR) + "/triage-cook";
    const std::string src = scene("example-room.json");
    std::vector<std::string> args = {bin, src, "-o", out};
    std::vector<char*> argv;
    for (std::string& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, 1, "/dev/null", O_WRONLY, 0);
    posix_spawn_file_actions_addopen(&fa, 2, "/dev/null", O_WRONLY, 0);
    pid_t pid = 0;
    ASSERT_EQ(posix_spawn(&pid, bin.c_str(), &fa, nullptr, argv.data(), environ), 0);
    posix_spawn_file_actions_destroy(&fa);
    // Up to 1.2 × the cook's time: some kills land after it finished.
    const double at = std::uniform_real_distribution<double>(0.0, 1.2 * cook_ms)(rng);
    std::this_thread::sleep_for(std::chrono::microseconds(int64_t(at * 1000)));
    const int sig = signals[trial % 3];
    kill(pid, sig);
    int status = 0;
    waitpid(pid, &status, 0);
    const std::string now = slurp(out);
    ASSERT_EQ(validate(out), Error::Ok) << "trial " << trial << ": signal " << sig << " at " << at << " ms";
    EXPECT_TRUE(now == old_pack || now == new_pack) << "trial " << trial;
    (now == old_pack ? kept : replaced) += 1;
    if (now != old_pack) spit(out, old_pack);  // the next trial starts from the old pack again
    if (sig != SIGKILL) {
      for (const auto& e : fs::directory_iterator(d.path))
        EXPECT_EQ(e.path().string().find(".tmp."), std::string::npos)
            << "signal " << sig << " left a temporary: " << e.path();
    } else {
      for (const auto& e : fs::directory_iterator(d.path))
        if (e.path().string().find(".tmp.") != std::string::npos) fs::remove(e.path());
    }
  }
  std::printf("12 kills: %d left the old pack, %d came after the new one was in place\n", kept, replaced);
  EXPECT_GT(kept, 0);
}

// The example room, cooked coarsely (fast) into d/room.pack.
bool cook_room(const TempDir& d) {
  return run("triage-cook " + scene("example-room.json") + " -o " + (d / "room.pack") +
             " --radiosity-eps 2e-3")
             .status == 0;
}

// The same pack, path, budget and policy, run twice: the same decisions (every level column
// of frames.csv, every upload) and bit-identical images.
TEST(Determinism, TheSameRunTwiceGivesTheSameDecisionsAndImages) {
  TempDir d;
  ASSERT_TRUE(cook_room(d));
  // One I/O worker, then three, then the GL work on the frame thread: a deterministic run
  // waits for each read its uploads need and for the upload thread at the end of each frame's
  // streaming, so how many threads read, which thread uploads, and when they finish, change
  // nothing.
  for (const char* out : {"a", "b", "c"}) {
    const RunResult r = run("triage-run --pack " + (d / "room.pack") + " --out " + (d / out) +
                            " --path walk --fps 5 --frames --width 160 --height 120 --policy perceptual "
                            "--texture-pool-mib 1 --upload-mib-per-frame 1 --envmap-slots 1 --deterministic" +
                            (out[0] == 'b' ? " --io-workers 3" : " --io-workers 1") +
                            (out[0] == 'c' ? " --upload-on-frame-thread" : ""));
    ASSERT_EQ(r.status, 0) << r.output;
  }
  EXPECT_NE(slurp(d.path / "b" / "summary.json").find("\"io_workers\": 3"), std::string::npos);
  EXPECT_NE(slurp(d.path / "a" / "summary.json").find("\"upload_thread\": true"), std::string::npos);
  EXPECT_NE(slurp(d.path / "c" / "summary.json").find("\"upload_thread\": false"), std::string::npos);
  // Columns that are not wall-clock times.
  auto decisions = [&](const char* out) {
    std::ifstream f(d.path / out / "frames.csv");
    std::string header, line, all;
    std::getline(f, header);
    std::vector<bool> keep;
    std::stringstream hs(header);
    for (std::string col; std::getline(hs, col, ',');)
      keep.push_back(col.find("_ms") == std::string::npos && col.find("ms_") == std::string::npos);
    while (std::getline(f, line)) {
      std::stringstream ls(line);
      size_t i = 0;
      for (std::string v; std::getline(ls, v, ','); ++i)
        if (i < keep.size() && keep[i]) all += v + ",";
      all += "\n";
    }
    return all;
  };
  const std::string a = decisions("a");
  EXPECT_GT(a.size(), 100u);
  for (const char* other_run : {"b", "c"}) {
    EXPECT_EQ(a, decisions(other_run)) << other_run;
    size_t images = 0;
    for (const auto& e : fs::directory_iterator(d.path / "a" / "frames")) {
      const fs::path other = d.path / other_run / "frames" / e.path().filename();
      ASSERT_TRUE(fs::exists(other)) << other;
      EXPECT_EQ(slurp(e.path()), slurp(other)) << other_run << ": " << e.path().filename() << " differs";
      ++images;
    }
    EXPECT_EQ(images, 41u);
    EXPECT_EQ(slurp(d.path / "a" / "estimates.jsonl"), slurp(d.path / other_run / "estimates.jsonl"));
  }
}

// The pack is cut short while a walk streams from it: the reads past the cut fail with a named
// error, the walk renders every frame with what is resident, writes its frames, CSV and
// summary (io_errors), and exits non-zero naming the error.
TEST(Robustness, APackCutShortMidWalkIsNamedAndTheWalkFinishes) {
  TempDir d;
  // A 1024² wall approached from 12 m to 0.6 m: finer levels are wanted all along the path.
  std::ofstream(d.path / "wall.json") << R"({
    "textures": {"t": {"procedural": "tiles", "size": 1024, "seed": 3}},
    "materials": {"m": {"texture": "t"}, "lamp": {"color": [1, 1, 1], "emission": [20, 20, 20]}},
    "objects": [
      {"name": "wall", "material": "m", "polygons": [{"p": [[-2,-2,0],[2,-2,0],[2,2,0],[-2,2,0]], "uv": [[0,0],[1,0],[1,1],[0,1]]}]},
      {"name": "lamp", "material": "lamp", "polygons": [{"p": [[-0.5,1.9,1],[0.5,1.9,1],[0.5,1.9,2],[-0.5,1.9,2]]}]}],
    "paths": {"in": [{"t": 0, "position": [0, 0, 12], "look_at": [0, 0, 0]}, {"t": 3, "position": [0, 0.1, 0.6], "look_at": [0, 0, 0]}]},
    "radiosity": {"epsilon": 1e-2, "elements": 100}})";
  ASSERT_EQ(run("triage-cook " + (d / "wall.json") + " -o " + (d / "wall.pack") + " --texture-formats rgba8")
                .status,
            0);
  const uint64_t full = fs::file_size(d.path / "wall.pack");
  const std::string cmd = std::string(TRIAGE_BIN_DIR) + "/triage-run --pack " + (d / "wall.pack") +
                          " --out " + (d / "walk") +
                          " --path in --fps 30 --frames --width 160 --height 120 --policy perceptual "
                          "--texture-pool-mib 8 --upload-mib-per-frame 1 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  ASSERT_NE(p, nullptr);
  std::string output;
  bool cut = false;
  for (int c; (c = std::fgetc(p)) != EOF;) {
    output += char(c);
    // The first frame is rendered (its progress line is out): cut the pack to its first KiB.
    if (!cut && output.find("frame 1/") != std::string::npos) {
      fs::resize_file(d.path / "wall.pack", 1024);
      cut = true;
    }
  }
  const int st = pclose(p);
  ASSERT_TRUE(cut) << output;
  ASSERT_TRUE(WIFEXITED(st));
  EXPECT_EQ(WEXITSTATUS(st), 1) << output;
  EXPECT_NE(output.find("PackTruncated"), std::string::npos) << output;
  EXPECT_NE(output.find("read(s) failed during the walk"), std::string::npos) << output;
  EXPECT_LT(fs::file_size(d.path / "wall.pack"), full);
  // Every frame rendered and written; the CSV and the summary say what failed.
  size_t images = 0;
  for (const auto& e : fs::directory_iterator(d.path / "walk" / "frames")) {
    int w = 0, h = 0, n = 0;
    unsigned char* px = stbi_load(e.path().c_str(), &w, &h, &n, 3);
    EXPECT_NE(px, nullptr) << e.path();
    EXPECT_EQ(w, 160);
    stbi_image_free(px);
    ++images;
  }
  EXPECT_EQ(images, 91u);
  const std::string csv = slurp(d.path / "walk" / "frames.csv");
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 92) << "a header and every frame";
  const std::string summary = slurp(d.path / "walk" / "summary.json");
  EXPECT_NE(summary.find("\"io_error\": \"PackTruncated\""), std::string::npos) << summary;
  EXPECT_EQ(summary.find("\"io_errors\": 0"), std::string::npos) << summary;
}

// The comparison honours --deterministic too: fixed work per frame, so a frame-time target for
// the maps' refresh (which otherwise follows the clock) is set aside. A run with a target far
// below every frame's time (which would hold the refresh to its minimum) gives every figure
// but the timings, and every image, of the run without one.
TEST(Determinism, TheComparisonSetsTheClockAsideUnderDeterministic) {
  TempDir d;
  ASSERT_TRUE(cook_room(d));
  for (const char* out : {"a", "b"}) {
    const RunResult r = run("triage-run --compare --pack " + (d / "room.pack") + " --out " + (d / out) +
                            " --path walk --fps 5 --duration 4 --width 160 --height 120 --texture-pool-mib 1"
                            " --envmap-slots 1 --deterministic" +
                            (out[0] == 'a' ? " --target-ms 1" : ""));
    ASSERT_EQ(r.status, 0) << r.output;
  }
  auto figures = [&](const char* out) {  // summary.json without its wall-clock lines
    std::stringstream in(slurp(d.path / out / "summary.json"));
    std::string all;
    for (std::string line; std::getline(in, line);)
      if (line.find("_ms") == std::string::npos && line.find("frames_over_target") == std::string::npos &&
          line.find("frames_over_slice") == std::string::npos &&  // (the clock's: how long frames took)
          line.find("_seconds") == std::string::npos)             // (how long Butteraugli and the loop took)
        all += line + "\n";
    return all;
  };
  const std::string a = figures("a");
  EXPECT_NE(a.find("\"deterministic\": true"), std::string::npos) << a;
  EXPECT_NE(a.find("\"deltaE_mean\""), std::string::npos) << a;
  EXPECT_NE(a.find("\"butteraugli_3norm_mean\""), std::string::npos) << a;
  EXPECT_EQ(a, figures("b"));
  size_t images = 0;
  for (const auto& e : fs::recursive_directory_iterator(d.path / "a" / "frames")) {
    if (e.path().extension() != ".png") continue;
    const fs::path other = d.path / "b" / fs::relative(e.path(), d.path / "a");
    ASSERT_TRUE(fs::exists(other)) << other;
    EXPECT_TRUE(slurp(e.path()) == slurp(other)) << e.path() << " differs";  // not the bytes: PNGs
    ++images;
  }
  EXPECT_GT(images, 3u);
}
