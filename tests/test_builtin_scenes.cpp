// The built-in scenes: what the gallery promises, and that each built-in cooks and renders
// (through the tools, as `make demo` runs them). Labelled slow: the gallery cooks 43 textures.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include "builtin_scenes.h"
#include "triage/engine_desc.h"

namespace fs = std::filesystem;
using namespace triage;

namespace {
int run(const std::string& args, std::string* output) {
  const std::string cmd = std::string(TRIAGE_BIN_DIR) + "/" + args + " 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return -1;
  char buf[4096];
  size_t n;
  while ((n = fread(buf, 1, sizeof buf, p)) > 0) output->append(buf, n);
  const int st = pclose(p);
  return WIFEXITED(st) ? WEXITSTATUS(st) : 128;
}
uint64_t chain_bytes(uint64_t size) {
  uint64_t b = 0;
  for (uint64_t s = size; s >= 1; s /= 2) b += s * s * 4;
  return b;
}
}  // namespace

TEST(Gallery, PromisesOfTheScene) {
  const nlohmann::json g = nlohmann::json::parse(cook::gallery_scene_json());
  uint64_t bytes = 0;
  size_t n512 = 0, n1024 = 0;
  for (const auto& [name, t] : g["textures"].items()) {
    const uint64_t size = t["size"].get<uint64_t>();
    bytes += chain_bytes(size);
    n512 += size == 512;
    n1024 += size == 1024;
  }
  EXPECT_GE(g["textures"].size(), 35u) << "about 40 distinct textures";
  EXPECT_GT(n512, 0u);
  EXPECT_GT(n1024, 30u);
  EXPECT_GE(bytes, 4 * EngineLimits::kDefaultTexturePoolBytes)
      << "textures take at least 4x the default pool";
  EXPECT_TRUE(g["textures"].contains("the_painting"));
  // The walk tours all four rooms and ends close up to the painting.
  const auto& walk = g["paths"]["walk"];
  ASSERT_GE(walk.size(), 8u);
  std::set<int> rooms;
  for (const auto& k : walk) rooms.insert(int(std::lround(k["position"][0].get<float>() / 12.0f)));
  EXPECT_EQ(rooms.size(), 4u);
  float painting_x = 0;
  for (const auto& o : g["objects"])
    if (o["name"] == "painting") painting_x = o["polygons"][0]["p"][0][0].get<float>();
  const auto& last = walk.back();
  EXPECT_LT(std::fabs(last["position"][0].get<float>() - painting_x), 1.0f)
      << "the walk ends within a metre of the painting";
  size_t lamps = 0;
  for (const auto& o : g["objects"]) lamps += o["material"] == "lamp";
  EXPECT_GE(lamps, 8u) << "ceiling lights as emitters";
}

TEST(Chess, PromisesOfTheScene) {
  const nlohmann::json c = nlohmann::json::parse(cook::chess_scene_json());
  size_t pieces = 0;
  std::set<std::string> piece_materials;
  for (const auto& o : c["objects"])
    if (o.contains("revolution")) {
      ++pieces;
      piece_materials.insert(o["material"].get<std::string>());
    }
  EXPECT_EQ(pieces, 32u) << "32 pieces as surfaces of revolution";
  for (const char* m : {"chrome", "silver", "copper", "varnished_wood", "marble"})
    EXPECT_TRUE(piece_materials.count(m)) << m;
  EXPECT_EQ(c["materials"]["chrome"]["rd"].get<float>(), 0.0f) << "pure specular";
  EXPECT_GT(c["materials"]["varnished_wood"]["rd"].get<float>(), 0.0f);
  EXPECT_GT(c["materials"]["varnished_wood"]["rs"].get<float>(), 0.0f);
  // The orbit closes in on the board.
  const auto& orbit = c["paths"]["orbit"];
  auto dist = [](const nlohmann::json& k) {
    const float x = k["position"][0], z = k["position"][2];
    return std::sqrt(x * x + z * z);
  };
  EXPECT_LT(dist(orbit.back()), 0.6f * dist(orbit.front()));
}

TEST(BuiltinScenes, EachCooksAndRenders) {
  char tmpl[] = "/tmp/triage-builtin-XXXXXX";
  const fs::path dir = mkdtemp(tmpl);
  for (const char* name : {"gallery", "chess", "cornell"}) {
    const std::string pack = (dir / (std::string(name) + ".pack")).string();
    std::string out;
    const int rc = run(std::string("triage-cook builtin:") + name + " -o " + pack, &out);
    if (rc != 0 && std::string(name) == "cornell" && out.find("FileNotFound") != std::string::npos) {
      std::printf("skipping cornell: no ../shared/content (%s)\n", out.c_str());
      continue;
    }
    ASSERT_EQ(rc, 0) << out;
    std::string view;
    ASSERT_EQ(
        run("triage-run --pack " + pack + " --out " + (dir / name).string() + " --width 160 --height 120",
            &view),
        0)
        << view;
    EXPECT_TRUE(fs::exists(dir / name / "mesh.png")) << name;
  }
  std::string walk;
  ASSERT_EQ(run("triage-run --pack " + (dir / "gallery.pack").string() +
                    " --path walk --fps 1 --gold --width 160 --height 120 --out " + (dir / "walk").string(),
                &walk),
            0)
      << walk;
  std::ifstream f(dir / "walk" / "summary.json");
  std::stringstream s;
  s << f.rdbuf();
  EXPECT_NE(s.str().find("\"frames\": 43"), std::string::npos) << s.str();
  fs::remove_all(dir);
}
