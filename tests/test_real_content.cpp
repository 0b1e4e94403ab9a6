// Real third-party textures (../shared/content/, never copied into the repository): every
// image of the Dabrovic Sponza cooks, and its perception table behaves. Skips, saying so,
// where the content is absent.
#include <gtest/gtest.h>

#include <algorithm>
#include <cctype>
#include <filesystem>

#include "triage/content/image_import.h"
#include "triage/content/pack_writer.h"

namespace fs = std::filesystem;
using namespace triage;
using namespace triage::content;

namespace {
fs::path content_dir() {
  if (const char* env = std::getenv("TRIAGE_CONTENT_DIR")) return env;
  return TRIAGE_SHARED_CONTENT_DIR;
}
std::vector<fs::path> sponza_images() {
  std::vector<fs::path> out;
  const fs::path dir = content_dir() / "dabrovic-sponza";
  if (!fs::is_directory(dir)) return out;
  for (const auto& e : fs::directory_iterator(dir)) {
    std::string ext = e.path().extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(),
                   [](unsigned char c) { return char(std::tolower(c)); });
    if (ext == ".jpg" || ext == ".png") out.push_back(e.path());
  }
  std::sort(out.begin(), out.end());
  return out;
}
}  // namespace

TEST(RealContent, EverySponzaImageGetsATableThatGrowsWithJ) {
  const std::vector<fs::path> images = sponza_images();
  if (images.empty()) GTEST_SKIP() << "no Sponza content at " << content_dir() / "dabrovic-sponza";
  EXPECT_EQ(images.size(), 27u) << "19 colour maps (JPEG) and 8 normal maps (PNG)";
  for (const fs::path& p : images) {
    ImageF img;
    std::string detail;
    ASSERT_EQ(content::load_image(p.string(), img, nullptr, &detail), Error::Ok) << p << ": " << detail;
    content::CookedTexture t;
    ASSERT_EQ(content::cook_texture(p.stem().string(), img, t), Error::Ok) << p;
    const SpatialTable& tab = t.table;
    ASSERT_EQ(tab.levels, t.levels.size());
    ASSERT_GE(tab.levels, 2u);
    // Grows with j: never falls by more than float noise on the plateau of the last, uniform
    // levels (5e-4), and the coarsest approximation loses clearly more than the finest.
    for (uint32_t j = 2; j < tab.levels; ++j)
      EXPECT_GE(tab.s(0, j), tab.s(0, j - 1) - 5e-4f) << p << " j=" << j;
    EXPECT_GT(tab.s(0, tab.levels - 1), 2.0f * tab.s(0, 1)) << p;
    EXPECT_GT(tab.s(0, 1), 0.0f) << p;
    for (float e : tab.elevation_mean) EXPECT_TRUE(e >= 1.0f && e <= 10.0f) << p;
  }
}
