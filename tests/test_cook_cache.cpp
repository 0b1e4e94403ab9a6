// The cook's cache (content/include/triage/content/cook_cache.h): what a step stores reads back
// the same, keys change with every input that shapes a step, and an entry that is not whole
// and right is never used.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "support/radiosity_scenes.h"
#include "support/temp_dir.h"
#include "triage/content/cook_cache.h"
#include "triage/content/procedural.h"
#include "triage/content/scene_cook.h"
#include "triage/platform/file.h"

using namespace triage;
using namespace triage::content;
namespace fs = std::filesystem;
using triage::test::TempDir;

namespace {

ImageF small_texture(uint32_t seed) {
  ImageF img(16, 16);
  for (size_t i = 0; i < img.texels.size(); ++i)
    img.texels[i] = float((i * 2654435761u + seed) % 997) / 997.0f;
  return img;
}

TextureCookOptions two_formats() {
  TextureCookOptions o;
  o.formats = {pack::kFormatRgba8Srgb, pack::kFormatAstc4x4Srgb};
  return o;
}

}  // namespace

TEST(CookCache, ATextureStepReadsBackAsCooked) {
  CookedTexture t;
  std::vector<GreyImage> maps;
  ASSERT_EQ(cook_texture("bricks", small_texture(1), t, two_formats(), &maps), Error::Ok);
  const std::vector<uint8_t> payload = encode_texture_step(t, maps);
  CookedTexture back;
  std::vector<GreyImage> back_maps;
  ASSERT_TRUE(decode_texture_step(payload, &back, &back_maps));
  EXPECT_EQ(back.name, "bricks");
  EXPECT_EQ(back.table.spatial, t.table.spatial);
  EXPECT_EQ(back.table.luminance_quartiles, t.table.luminance_quartiles);
  ASSERT_EQ(back.formats.size(), t.formats.size());
  for (size_t f = 0; f < t.formats.size(); ++f) {
    ASSERT_EQ(back.formats[f].levels.size(), t.formats[f].levels.size());
    for (size_t l = 0; l < t.formats[f].levels.size(); ++l)
      EXPECT_EQ(back.formats[f].levels[l].compressed, t.formats[f].levels[l].compressed);
    EXPECT_EQ(back.formats[f].spatial, t.formats[f].spatial);
  }
  ASSERT_EQ(back_maps.size(), maps.size());
  EXPECT_EQ(back_maps.back().v, maps.back().v);
  // Encoding what was read gives the same bytes: nothing is lost or reordered.
  EXPECT_EQ(encode_texture_step(back, back_maps), payload);
  // Every prefix is refused (a count or a length that overruns), never read past.
  for (size_t n = 0; n < payload.size(); n += 1 + n / 8) {
    const std::vector<uint8_t> cut(payload.begin(), payload.begin() + long(n));
    EXPECT_FALSE(decode_texture_step(cut, &back, &back_maps)) << n;
  }
}

TEST(CookCache, TheTextureKeyChangesWithEveryInputThatShapesTheStep) {
  const CacheKey tool{1, 2};
  const ImageF img = small_texture(1);
  const CacheKey k = texture_step_key(tool, "bricks", img, two_formats());
  EXPECT_EQ(texture_step_key(tool, "bricks", img, two_formats()), k);
  ImageF one_texel = img;
  one_texel.texels[37] += 1e-6f;
  EXPECT_FALSE(texture_step_key(tool, "bricks", one_texel, two_formats()) == k);
  EXPECT_FALSE(texture_step_key(tool, "brick", img, two_formats()) == k);
  EXPECT_FALSE(texture_step_key(CacheKey{1, 3}, "bricks", img, two_formats()) == k);
  TextureCookOptions o = two_formats();
  o.formats = {pack::kFormatRgba8Srgb};
  EXPECT_FALSE(texture_step_key(tool, "bricks", img, o) == k);
  o = two_formats();
  o.effort = AstcEffort::Thorough;
  EXPECT_FALSE(texture_step_key(tool, "bricks", img, o) == k);
  o = two_formats();
  o.params.viewing.display_width_px = 1280.0f;
  EXPECT_FALSE(texture_step_key(tool, "bricks", img, o) == k);
}

TEST(CookCache, ARadiositySolutionReadsBackAndItsKeyFollowsTheScene) {
  const radiosity::Scene scene = test::tiled_box(2, glm::vec3(4.0f));
  radiosity::Params p;
  p.bf_epsilon = 1e-3f;
  p.min_area = 1e-3f;
  const radiosity::Solution s = radiosity::solve(scene, p);
  const std::vector<uint8_t> payload = encode_radiosity_step(s);
  radiosity::Solution back;
  ASSERT_TRUE(decode_radiosity_step(payload, &back));
  ASSERT_EQ(back.elements.size(), s.elements.size());
  for (size_t i = 0; i < s.elements.size(); ++i) {
    EXPECT_EQ(back.elements[i].radiosity, s.elements[i].radiosity);
    EXPECT_EQ(back.elements[i].first_child, s.elements[i].first_child);
  }
  EXPECT_EQ(back.leaf_count, s.leaf_count);
  EXPECT_EQ(back.link_count, s.link_count);
  for (size_t n = 0; n < payload.size(); n += 1 + n / 8) {
    const std::vector<uint8_t> cut(payload.begin(), payload.begin() + long(n));
    EXPECT_FALSE(decode_radiosity_step(cut, &back)) << n;
  }
  // A child index beyond the elements: the hierarchy does not hold, refused.
  radiosity::Solution broken = s;
  broken.elements[0].first_child = uint32_t(s.elements.size());
  EXPECT_FALSE(decode_radiosity_step(encode_radiosity_step(broken), &back));

  // A solution read back is checked against the scene it is for before anything uses it.
  SceneSource src;
  src.scene = scene;
  src.objects.assign(6, "face");
  RadiosityCook cook;
  cook.solver = p;
  CookedRadiosity cooked;
  std::string why;
  radiosity::Solution same = s;
  EXPECT_EQ(finish_radiosity(src, {}, cook, std::move(same), 0.0, cooked, &why), Error::Ok) << why;
  EXPECT_EQ(cooked.leaf_count, s.leaf_count);
  radiosity::Solution other = radiosity::solve(test::tiled_box(3, glm::vec3(4.0f)), p);
  EXPECT_EQ(finish_radiosity(src, {}, cook, std::move(other), 0.0, cooked, &why), Error::InvalidArgument);
  EXPECT_NE(why.find("not of this scene"), std::string::npos) << why;
  radiosity::Solution stray = s;
  stray.elements.back().polygon = uint32_t(scene.polygons.size());
  EXPECT_EQ(finish_radiosity(src, {}, cook, std::move(stray), 0.0, cooked, &why), Error::InvalidArgument);
  EXPECT_NE(why.find("names polygon"), std::string::npos) << why;

  const CacheKey tool{7, 8};
  const CacheKey k = radiosity_step_key(tool, scene, p);
  EXPECT_EQ(radiosity_step_key(tool, scene, p), k);
  radiosity::Scene moved = scene;
  moved.polygons[3].reflectance.y += 0.01f;
  EXPECT_FALSE(radiosity_step_key(tool, moved, p) == k);
  radiosity::Params q = p;
  q.seed = 2;
  EXPECT_FALSE(radiosity_step_key(tool, scene, q) == k);
  q = p;
  q.parallel = {};  // how it runs is not what it computes
  q.progress = [](const radiosity::Progress&, void*) {};
  EXPECT_EQ(radiosity_step_key(tool, scene, q), k);
}

TEST(CookCache, AnEntryThatIsNotWholeAndRightIsRemovedNeverUsed) {
  TempDir d("triage-cache");
  CookCache cache;
  std::string why;
  ASSERT_EQ(cache.open(d / "cache", &why), Error::Ok) << why;
  const CacheKey key{0x1234, 0x5678};
  std::vector<uint8_t> payload(1000);
  for (size_t i = 0; i < payload.size(); ++i) payload[i] = uint8_t(i * 7);
  std::vector<uint8_t> got;
  std::string note;
  EXPECT_FALSE(cache.get(kTextureStep, key, &got, &note));  // none yet
  EXPECT_TRUE(note.empty());
  const std::string path = cache.entry_path(kTextureStep, key);
  std::vector<uint8_t> whole;
  auto restore = [&] {
    ASSERT_EQ(cache.put(kTextureStep, key, payload, &why), Error::Ok) << why;
    ASSERT_EQ(platform::read_file(path, whole), Error::Ok);
  };
  restore();
  ASSERT_TRUE(cache.get(kTextureStep, key, &got, &note));
  EXPECT_EQ(got, payload);

  struct Damage {
    const char* what;
    void (*apply)(std::vector<uint8_t>&);
    const char* says;
  };
  const Damage damages[] = {
      {"cut short", [](std::vector<uint8_t>& f) { f.resize(f.size() - 1); }, "length"},
      {"extended", [](std::vector<uint8_t>& f) { f.push_back(0); }, "length"},
      {"a payload byte flipped", [](std::vector<uint8_t>& f) { f[f.size() / 2] ^= 0x40; }, "checksum"},
      {"the header cut", [](std::vector<uint8_t>& f) { f.resize(20); }, "header"},
      {"another magic", [](std::vector<uint8_t>& f) { f[0] = 'X'; }, "not a cache entry"},
      {"another key", [](std::vector<uint8_t>& f) { f[8 + 16] ^= 1; }, "another step or key"},
  };
  for (const Damage& dmg : damages) {
    std::vector<uint8_t> f = whole;
    dmg.apply(f);
    std::ofstream(path, std::ios::binary | std::ios::trunc)
        .write(reinterpret_cast<const char*>(f.data()), std::streamsize(f.size()));
    note.clear();
    EXPECT_FALSE(cache.get(kTextureStep, key, &got, &note)) << dmg.what;
    EXPECT_NE(note.find(dmg.says), std::string::npos) << dmg.what << ": " << note;
    EXPECT_FALSE(fs::exists(path)) << dmg.what << ": the entry must be removed";
    restore();
  }
  // Under another step's name the same key is another entry.
  EXPECT_FALSE(cache.get(kRadiosityStep, key, &got, &note));
  EXPECT_EQ(cache.corrupt(), 6u);
  // A cache that cannot be made is a named error, not a cook without one.
  CookCache bad;
  EXPECT_EQ(bad.open("/proc/triage-no-such-dir/cache", &why), Error::FileWriteFailed);
  EXPECT_FALSE(why.empty());
}
