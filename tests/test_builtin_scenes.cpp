// The built-in scenes: what the gallery promises, and that each built-in cooks and renders
// (through the tools, as `make demo` runs them). Labelled slow: the gallery cooks 43 textures.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "support/residency_world.h"
#include "support/shared_run.h"
#include "support/tool_run.h"
#include "triage/content/builtin_scenes.h"
#include "triage/engine_desc.h"
#include "triage/platform/egl_context.h"

namespace fs = std::filesystem;
using namespace triage;
using namespace triage::content;

namespace {
int run_tool(const std::string& args, std::string* output) {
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
  const nlohmann::json g = nlohmann::json::parse(content::gallery_scene_json());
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

TEST(Gallery, TheTimesTenVariantHasTenTimesTheTexturesInComparableMemory) {
  const nlohmann::json g = nlohmann::json::parse(content::gallery_scene_json());
  const nlohmann::json x = nlohmann::json::parse(content::gallery_scene_json(10));
  auto bytes = [](const nlohmann::json& s) {
    uint64_t b = 0;
    for (const auto& [name, t] : s["textures"].items()) b += chain_bytes(t["size"].get<uint64_t>());
    return b;
  };
  EXPECT_EQ(x["scene"], "gallery-x10");
  EXPECT_GE(x["textures"].size(), 10 * g["textures"].size());
  EXPECT_GE(x["textures"].size(), 400u);
  // A quarter of the side each: the memory stays in the gallery's range.
  EXPECT_LT(bytes(x), bytes(g));
  EXPECT_GT(bytes(x), bytes(g) / 4);
  // Same rooms, same walk.
  EXPECT_EQ(x["paths"], g["paths"]);
  for (const auto& o : x["objects"]) EXPECT_TRUE(o.contains("name"));
}

TEST(Chess, PromisesOfTheScene) {
  const nlohmann::json c = nlohmann::json::parse(content::chess_scene_json());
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

// The built-in scenes, cooked on first use and shared by the test processes for the cook
// binary that made them (support/shared_run.h; the gallery takes most of a minute to cook).
class Builtin : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    char tmpl[] = "/tmp/triage-builtin-XXXXXX";
    dir_ = mkdtemp(tmpl);
    gl_ = new platform::HeadlessGl();
    std::string detail;
    if (gl_->create(&detail) != Error::Ok) std::printf("no headless GL: %s\n", detail.c_str());
  }
  static void TearDownTestSuite() {
    delete gl_;
    gl_ = nullptr;
    fs::remove_all(dir_);
  }
  // "" when the scene cannot cook here (cornell without ../shared/content): skipped.
  static std::string pack(const std::string& name, bool optional = false) {
    const test::SharedRun r = test::shared_run("builtin-" + name, name, [&](const fs::path& d) {
      return test::run("triage-cook builtin:" + name + " -o " + (d / (name + ".pack")).string());
    });
    if (r.status != 0 && optional && r.output.find("FileNotFound") != std::string::npos) {
      std::printf("skipping %s: no ../shared/content (%s)\n", name.c_str(), r.output.c_str());
      return "";
    }
    EXPECT_EQ(r.status, 0) << name << " did not cook: " << r.output;
    return r.status == 0 ? (r.dir / (name + ".pack")).string() : "";
  }
  static fs::path dir_;
  static platform::HeadlessGl* gl_;
};
fs::path Builtin::dir_;
platform::HeadlessGl* Builtin::gl_ = nullptr;

// The suite's set-up case (tests/CMakeLists.txt: ctest runs it before the others, which read
// its packs).
TEST_F(Builtin, EveryBuiltInSceneCooks) {
  for (const char* name : {"gallery", "chess", "cornell"}) {
    const bool optional = std::string(name) == "cornell";  // needs ../shared/content
    const std::string p = pack(name, optional);
    if (!optional) {
      EXPECT_TRUE(fs::exists(p)) << name;
    }
  }
}

TEST_F(Builtin, EachCooksAndRenders) {
  for (const char* name : {"gallery", "chess", "cornell"}) {
    const bool optional = std::string(name) == "cornell";  // needs ../shared/content
    const std::string p = pack(name, optional);
    if (p.empty() && optional) continue;
    ASSERT_FALSE(p.empty());
    std::string view;
    ASSERT_EQ(
        run_tool("triage-run --pack " + p + " --out " + (dir_ / name).string() + " --width 160 --height 120",
                 &view),
        0)
        << view;
    EXPECT_TRUE(fs::exists(dir_ / name / "mesh.png")) << name;
  }
  std::string walk;
  ASSERT_EQ(
      run_tool("triage-run --pack " + pack("gallery") +
                   " --path walk --fps 1 --gold --width 160 --height 120 --out " + (dir_ / "walk").string(),
               &walk),
      0)
      << walk;
  std::ifstream f(dir_ / "walk" / "summary.json");
  std::stringstream s;
  s << f.rdbuf();
  EXPECT_NE(s.str().find("\"frames\": 43"), std::string::npos) << s.str();
}

// Every budgeted policy along the gallery walk at a quarter of its texture memory: the pool
// holds on every frame, and in frame-rate mode so does the upload budget.
TEST_F(Builtin, GalleryWalkKeepsEveryBudgetUnderEachPolicy) {
  const std::string p = pack("gallery");
  ASSERT_FALSE(p.empty());
  for (const char* policy : {"perceptual", "screen-size", "visible-lru"}) {
    const fs::path out = dir_ / (std::string("walk-") + policy);
    std::string log;
    ASSERT_EQ(run_tool("triage-run --pack " + p + " --path walk --fps 4 --policy " + policy +
                           " --texture-pool-mib 64 --upload-mib-per-frame 2 --width 320 --height 240 --out " +
                           out.string(),
                       &log),
              0)
        << log;
    std::ifstream f(out / "summary.json");
    const nlohmann::json j = nlohmann::json::parse(f);
    EXPECT_EQ(j["policy"], policy);
    EXPECT_EQ(j["budget_violations"], 0) << policy;
    EXPECT_LE(j["resident_peak_bytes"].get<uint64_t>(), 64ull << 20) << policy;
    EXPECT_GE(j["decisions"].get<uint32_t>(), j["frames"].get<uint32_t>() / 2 - 1)
        << policy;  // an ID map every frame (a decision at least every 2nd)
    // The default: the ID pass in every frame (FrameLoopDefaults::kIdMapEvery).
    EXPECT_EQ(j["id_map_every"], 1) << policy;
    const std::string csv = test::slurp(out / "frames.csv");
    const std::vector<double> uploaded = test::csv_column(csv, "uploaded_bytes"),
                              id_pass = test::csv_column(csv, "id_pass_ms");
    ASSERT_FALSE(uploaded.empty());
    ASSERT_EQ(id_pass.size(), uploaded.size());
    const double max_upload = *std::max_element(uploaded.begin(), uploaded.end());
    EXPECT_EQ(std::count_if(id_pass.begin(), id_pass.end(), [](double ms) { return ms > 0.0; }),
              std::ptrdiff_t(id_pass.size()))
        << policy << ": a frame without its ID pass";
    if (std::string(policy) != "visible-lru") {
      EXPECT_LE(max_upload, double(2ull << 20)) << policy;
    }
  }
}

// The paper's Figure 16 on the chess orbit: 35 glossy objects for 4 environment-map slots.
// Never more than 4 slots taken; the ranking changes as the camera circles in, and the pieces
// that lead it matter more when close. --deterministic: what the test sees must not depend on
// how fast this machine (or a sanitizer build) runs; the frame-time target's own behaviour is
// EnvMapGl.RefreshStepsAdaptToTheFrameTimeTarget's.
TEST_F(Builtin, ChessOrbitRanksTheEnvironmentMapsAsTheCameraMovesIn) {
  const std::string p = pack("chess");
  ASSERT_FALSE(p.empty());
  const fs::path out = dir_ / "chess-orbit";
  std::string log;
  ASSERT_EQ(run_tool("triage-run --pack " + p +
                         " --path orbit --fps 2 --policy perceptual --texture-pool-mib 8 --envmap-slots 4 "
                         "--deterministic --width 320 --height 240 --out " +
                         out.string(),
                     &log),
            0)
      << log;
  std::ifstream sf(out / "summary.json");
  const nlohmann::json summary = nlohmann::json::parse(sf);
  EXPECT_EQ(summary["glossy_objects"], 35);
  EXPECT_EQ(summary["envmap_slots"], 4);
  EXPECT_LE(summary["envmap_slots_peak"].get<int>(), 4);
  EXPECT_GT(summary["env_maps_completed"].get<int>(), 4);
  std::map<uint32_t, std::vector<nlohmann::json>> frames;
  std::ifstream ef(out / "estimates.jsonl");
  std::string line;
  while (std::getline(ef, line)) {
    nlohmann::json e = nlohmann::json::parse(line);
    frames[e["frame"].get<uint32_t>()].push_back(std::move(e));
  }
  ASSERT_EQ(frames.size(), summary["frames"].get<size_t>());
  for (const auto& [f, es] : frames) {
    ASSERT_EQ(es.size(), 35u) << "frame " << f;
    int slots = 0;
    for (const auto& e : es) slots += e["has_slot"].get<bool>() ? 1 : 0;
    EXPECT_LE(slots, 4) << "frame " << f;
  }
  // The four most missed maps at the start and at the end, pieces only (the table and the
  // board are large at every distance).
  auto leaders = [&](uint32_t f, double* loss) {
    std::vector<std::pair<double, std::string>> v;
    for (const auto& e : frames[f]) {
      const std::string name = e["object"];
      if (name.rfind("white_", 0) == 0 || name.rfind("black_", 0) == 0)
        v.emplace_back(-e["q_e"].get<double>(), name);
    }
    std::sort(v.rbegin(), v.rend());
    std::set<std::string> top;
    *loss = 0;
    for (size_t i = 0; i < 4; ++i) {
      top.insert(v[i].second);
      *loss += v[i].first;
    }
    return top;
  };
  double first_loss = 0, last_loss = 0, loss = 0;
  (void)leaders(2, &first_loss);
  const auto last = leaders(uint32_t(frames.size() - 1), &last_loss);
  // The leaders change somewhere along the orbit (with jittered ID maps the far pieces' small
  // coverage is seen from the start, so the first frames may already rank the last frame's
  // leaders first; some frame between ranks others).
  uint32_t changed = 0;
  for (uint32_t f = 2; f + 1 < frames.size(); ++f) changed += leaders(f, &loss) != last;
  EXPECT_GT(changed, 0u) << "the ranking changes along the orbit";
  EXPECT_GT(last_loss, 2.0 * first_loss) << "close up, the leading reflections matter more";
}

TEST_F(Builtin, RandomCamerasKeepEveryBudgetInTheGalleryAndTheChessRoom) {
  for (const char* name : {"gallery", "chess"}) {
    const std::string p = pack(name);
    ASSERT_FALSE(p.empty());
    // Pools from 5 % to 40 % of the scene's texture memory.
    EXPECT_EQ(test::check_budgets_over_random_cameras(p, 9, 24, 0.05, 0.4, 23), 9 * 24) << name;
  }
}
