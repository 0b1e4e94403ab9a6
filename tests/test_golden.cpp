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

TEST(Golden, TextureContactSheet) {
  const fs::path dir = fs::path(TRIAGE_BINARY_DIR) / "golden-out";
  fs::create_directories(dir);
  ASSERT_EQ(run("triage-cook builtin:textures --size 64 -o " + (dir / "tex.pack").string()), 0);
  ASSERT_EQ(run("triage-run --pack " + (dir / "tex.pack").string() + " --width 256 --height 192 --out " +
                dir.string() + " --image contact-64.png"),
            0);
  compare(dir / "contact-64.png", "contact-64.png");
}
