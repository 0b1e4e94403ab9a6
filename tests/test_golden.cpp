// Golden images: small scenes rendered headless through the tools and compared with the
// reference PNGs in tests/golden/ (made by tools/update-golden.sh and reviewed by eye).
// Tolerance: every channel of every pixel within 4 of the reference (8-bit), with at most
// 0.5 % of pixels allowed beyond that for rasterisation differences at edges. On failure the
// difference image (|a - b| x 8) is written beside the render and its path printed.
#include <gtest/gtest.h>
#include <stb_image.h>
#include <stb_image_write.h>

#include <cstdio>
#include <filesystem>

namespace fs = std::filesystem;

namespace {
constexpr int kTolerance = 4;
constexpr double kOutlierShare = 0.005;

int run(const std::string& args) {
  const std::string cmd = std::string(TRIAGE_BIN_DIR) + "/" + args + " >/dev/null 2>&1";
  return std::system(cmd.c_str());
}

struct Image {
  int w = 0, h = 0;
  std::vector<unsigned char> px;
  bool load(const fs::path& p) {
    int c = 0;
    unsigned char* d = stbi_load(p.string().c_str(), &w, &h, &c, 4);
    if (!d) return false;
    px.assign(d, d + size_t(w) * h * 4);
    stbi_image_free(d);
    return true;
  }
};

void compare(const fs::path& got_path, const std::string& golden_name) {
  const fs::path golden = fs::path(TRIAGE_SOURCE_DIR) / "tests" / "golden" / golden_name;
  Image got, want;
  ASSERT_TRUE(want.load(golden)) << "missing reference " << golden;
  ASSERT_TRUE(got.load(got_path)) << "missing render " << got_path;
  ASSERT_EQ(got.w, want.w);
  ASSERT_EQ(got.h, want.h);
  size_t outliers = 0;
  int worst = 0;
  std::vector<unsigned char> diff(got.px.size());
  for (size_t i = 0; i < got.px.size(); i += 4) {
    int d = 0;
    for (int c = 0; c < 3; ++c) d = std::max(d, std::abs(int(got.px[i + c]) - int(want.px[i + c])));
    worst = std::max(worst, d);
    outliers += d > kTolerance;
    for (int c = 0; c < 3; ++c)
      diff[i + c] = (unsigned char)std::min(255, 8 * std::abs(int(got.px[i + c]) - int(want.px[i + c])));
    diff[i + 3] = 255;
  }
  const double share = double(outliers) / double(got.w * got.h);
  if (share > kOutlierShare) {
    const fs::path d = got_path.parent_path() / (golden_name + ".diff.png");
    stbi_write_png(d.string().c_str(), got.w, got.h, 4, diff.data(), got.w * 4);
    ADD_FAILURE() << golden_name << ": " << outliers << " pixels (" << 100 * share << " %) beyond "
                  << kTolerance << ", worst " << worst << "; difference image: " << d;
  }
}
}  // namespace

TEST(Golden, ExampleRoomAlongItsPath) {
  const fs::path dir = fs::path(TRIAGE_BINARY_DIR) / "golden-out";
  fs::create_directories(dir);
  const std::string scene = std::string(TRIAGE_SOURCE_DIR) + "/content/scenes/example-room.json";
  ASSERT_EQ(run("triage-cook " + scene + " -o " + (dir / "room.pack").string() + " --radiosity-eps 2e-3"), 0);
  for (int t : {0, 4, 8}) {
    const std::string name = "room-t" + std::to_string(t) + ".png";
    ASSERT_EQ(run("triage-run --pack " + (dir / "room.pack").string() + " --path walk --time " +
                  std::to_string(t) + " --width 160 --height 120 --out " + dir.string() + " --image " + name),
              0);
    compare(dir / name, name);
  }
}

// A chrome sphere (left) and a glossy one (right) in a room whose walls have six colours:
// the reflections as the environment maps render them, and what physics says of them.
TEST(Golden, ChromeAndGlossySpheresInAKnownEnvironment) {
  const fs::path dir = fs::path(TRIAGE_BINARY_DIR) / "golden-out";
  fs::create_directories(dir);
  const std::string scene = std::string(TRIAGE_SOURCE_DIR) + "/content/scenes/spheres.json";
  ASSERT_EQ(run("triage-cook " + scene + " -o " + (dir / "spheres.pack").string()), 0);
  ASSERT_EQ(
      run("triage-run --pack " + (dir / "spheres.pack").string() +
          " --path view --time 0 --width 160 --height 120 --out " + dir.string() + " --image spheres.png"),
      0);
  compare(dir / "spheres.png", "spheres.png");
  Image img;
  ASSERT_TRUE(img.load(dir / "spheres.png"));
  // The camera at z = 1.8 looks down −z at spheres of radius 0.3 centred at x = ±0.5: their
  // centres land at pixels (51, 60) and (109, 60), about 17 pixels in radius.
  auto mean = [&](int cx, int cy, int r, int c) {
    double s = 0;
    int n = 0;
    for (int y = cy - r; y <= cy + r; ++y)
      for (int x = cx - r; x <= cx + r; ++x, ++n) s += img.px[(size_t(y) * img.w + x) * 4 + c];
    return s / n;
  };
  // Facing the camera, a mirror shows what is behind the camera: the blue +z wall.
  EXPECT_GT(mean(51, 60, 2, 2), 1.5 * mean(51, 60, 2, 0)) << "blue over red at the chrome sphere's centre";
  EXPECT_GT(mean(51, 60, 2, 2), 1.5 * mean(51, 60, 2, 1)) << "blue over green at the chrome sphere's centre";
  // Its rim towards −x mirrors the green −x wall, towards +x the red +x wall.
  EXPECT_GT(mean(38, 60, 1, 1), mean(38, 60, 1, 0));
  EXPECT_GT(mean(64, 60, 1, 0), mean(64, 60, 1, 1));
  // The glossy lobe (n = 30) blurs the same reflection: its sharpest step between neighbouring
  // pixels across the sphere's middle rows is well below the mirror's.
  auto sharpest = [&](int cx) {
    int best = 0;
    for (int y = 58; y <= 62; ++y)
      for (int x = cx - 14; x < cx + 14; ++x) {
        int step = 0;
        for (int c = 0; c < 3; ++c)
          step += std::abs(int(img.px[(size_t(y) * img.w + x + 1) * 4 + c]) -
                           int(img.px[(size_t(y) * img.w + x) * 4 + c]));
        best = std::max(best, step);
      }
    return best;
  };
  EXPECT_LT(2 * sharpest(109), sharpest(51)) << "the glossy reflection is blurred, the mirror's is sharp";
}

TEST(Golden, TextureContactSheet) {
  const fs::path dir = fs::path(TRIAGE_BINARY_DIR) / "golden-out";
  fs::create_directories(dir);
  ASSERT_EQ(run("triage-cook builtin:textures --size 64 -o " + (dir / "tex.pack").string()), 0);
  ASSERT_EQ(run("triage-run --pack " + (dir / "tex.pack").string() + " --width 256 --height 192 --out " +
                dir.string() + " --image contact-64.png"),
            0);
  compare(dir / "contact-64.png", "contact-64.png");
}
