// The scene format (docs/scene-format.md) and camera paths.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <set>

#include "triage/byte_source.h"
#include "triage/bytes.h"
#include "triage/camera_path.h"
#include "triage/content/elevation.h"
#include "triage/content/pack_writer.h"
#include "triage/content/scene_cook.h"
#include "triage/content/scene_json.h"
#include "triage/engine_desc.h"
#include "triage/pack_reader.h"

using namespace triage;
using namespace triage::content;
using glm::vec3;

namespace {
const std::string kExample = std::string(TRIAGE_SOURCE_DIR) + "/content/scenes/example-room.json";

// A minimal valid scene; tests break one thing at a time.
std::string scene(const std::string& materials, const std::string& objects, const std::string& extra = "") {
  return "{\"materials\": " + materials + ", \"objects\": " + objects + (extra.empty() ? "" : ", " + extra) +
         "}";
}
const std::string kMat = R"({"m": {"color": [0.5, 0.5, 0.5]}})";
const std::string kQuad =
    R"([{"name": "q", "material": "m", "polygons": [{"p": [[0,0,0],[1,0,0],[1,1,0],[0,1,0]]}]}])";
}  // namespace

TEST(SceneFormat, TheDocumentedExampleParses) {
  content::SceneDoc doc;
  std::string detail;
  std::vector<std::string> warnings;
  ASSERT_EQ(content::load_scene(kExample, doc, &detail, &warnings), Error::Ok) << detail;
  EXPECT_TRUE(warnings.empty()) << warnings.front();
  EXPECT_EQ(doc.name, "example-room");
  EXPECT_EQ(doc.source.textures.size(), 3u);
  EXPECT_EQ(doc.materials.size(), 6u);
  EXPECT_EQ(doc.source.objects.size(), 6u);
  ASSERT_EQ(doc.paths.size(), 1u);
  EXPECT_EQ(doc.paths[0].name, "walk");
  EXPECT_EQ(doc.paths[0].keys.size(), 3u);
  EXPECT_EQ(doc.budgets.texture_pool_mib, 8u);
  EXPECT_EQ(doc.budgets.max_elements, 6000u);
  EXPECT_EQ(doc.radiosity.elements, 3000u);
  EXPECT_FLOAT_EQ(doc.radiosity.solver.bf_epsilon, 2e-4f);
  // The box is 6 quads, the revolution 16 segments of 4 profile spans (apex spans are triangles).
  size_t room = 0, vase = 0, vase_tris = 0;
  for (const auto& p : doc.source.scene.polygons) {
    room += p.object == 0;
    vase += p.object == 5;
    vase_tris += p.object == 5 && p.vertex_count == 3;
  }
  EXPECT_EQ(room, 6u);
  EXPECT_EQ(vase, 64u);
  EXPECT_EQ(vase_tris, 16u);
  ASSERT_EQ(doc.vertex_normals.size(), doc.source.scene.polygons.size() * 4);
  // Materials: rd + rs, emission, reflectance = rd × colour × texture mean.
  // (Object members are kept in name order, so materials are looked up by name.)
  const auto it = std::find_if(doc.materials.begin(), doc.materials.end(),
                               [](const auto& m) { return m.name == "wood"; });
  ASSERT_NE(it, doc.materials.end());
  const auto& wood = *it;
  EXPECT_FLOAT_EQ(wood.rd, 0.7f);
  EXPECT_FLOAT_EQ(wood.rs, 0.3f);
  EXPECT_FLOAT_EQ(wood.phong, 40.0f);
  for (size_t i = 0; i < doc.source.scene.polygons.size(); ++i) {
    const auto& p = doc.source.scene.polygons[i];
    const auto& m = doc.materials[doc.polygon_material[i]];
    EXPECT_LE(p.reflectance.r, m.rd * m.color.r + 1e-6f);
    if (m.name == "lamp") {
      EXPECT_EQ(p.emission, vec3(12, 11, 9));
    }
    if (m.name == "chrome") {
      EXPECT_EQ(p.reflectance, vec3(0.0f)) << "pure specular reflects no diffuse light";
    }
  }
  // The inward room faces in: its floor's normal points up.
  bool floor_up = false;
  for (const auto& p : doc.source.scene.polygons)
    if (p.object == 0 && radiosity::polygon_normal(p).y > 0.99f && p.p[0].y < 0.01f) floor_up = true;
  EXPECT_TRUE(floor_up);
}

TEST(SceneFormat, MalformedScenesEachGetTheirOwnError) {
  struct Case {
    std::string text;
    std::string expect;  // in the message, after "file: "
  };
  const std::vector<Case> cases = {
      {"{not json", "(syntax): not valid JSON"},
      {R"({"scene": 1e999})", "(syntax): not valid JSON: [json.exception.out_of_range.406] number overflow"},
      {"[1, 2]", "(top level): must be an object"},
      {R"({"objects": [] })", "materials: must be a non-empty object"},
      {"{\"materials\": " + kMat + "}", "objects: must be a non-empty array"},
      {scene(kMat, R"([{"material": "nope", "box": {"min": [0,0,0], "max": [1,1,1]}}])"),
       "objects[0].material: unknown material \"nope\""},
      {scene(R"({"m": {"rd": 1.5}})", kQuad), "materials.m.rd: must be in"},
      {scene(R"({"m": {"rd": 0.8, "rs": 0.5}})", kQuad), "materials.m: rd + rs must not exceed 1"},
      {scene(kMat, kQuad, R"("textures": {"t": {"size": 64}})"), "textures.t: needs exactly one of"},
      {scene(kMat, kQuad, R"("textures": {"t": {"procedural": "tiles", "seed": 18446744073709551615}})"),
       "textures.t.seed: must be in 0..4294967295"},
      {scene(kMat, kQuad, R"("textures": {"t": {"procedural": "velvet"}})"),
       "textures.t.procedural: unknown kind 'velvet'"},
      {scene(kMat, R"([{"material": "m", "polygons": [{"p": [[0,0,0],[1,0,0],[1,1,0],[0,1,0],[0,2,0]]}]}])"),
       "objects[0].polygons[0].p: must list 3 or 4 corners, got 5"},
      {scene(kMat, R"([{"material": "m", "polygons": [{"p": [[0,0,0],[1,0,"x"],[1,1,0]]}]}])"),
       "objects[0].polygons[0].p[1][2]: must be a number"},
      {scene(kMat, kQuad, R"("paths": {"walk": []})"), "paths.walk: must be a non-empty array"},
      {scene(
           kMat, kQuad,
           R"("paths": {"walk": [{"t": 1, "position": [0,0,1], "look_at": [0,0,0]}, {"t": 1, "position": [0,0,2], "look_at": [0,0,0]}]})"),
       "paths.walk[1].t: times must increase"},
      {scene(kMat, kQuad, R"("budgets": {"texture_pool_mib": -4})"),
       "budgets.texture_pool_mib: must not be negative"},
      {scene(
           kMat,
           R"([{"material": "m", "mesh": {"positions": [[0,0,0],[1,0,0],[0,1,0]], "triangles": [[0,1,7]]}}])"),
       "objects[0].mesh.triangles[0][2]: must be in 0..2"},
      {scene(kMat, R"([{"material": "m", "revolution": {"profile": [[1,0],[0,1]], "segments": 2}}])"),
       "objects[0].revolution.segments: must be in 3..1024"},
      {scene(kMat, R"([{"name": "a", "material": "m", "box": {"min": [0,0,0], "max": [1,1,1]}},
                       {"name": "a", "material": "m", "box": {"min": [2,0,0], "max": [3,1,1]}}])"),
       "objects[1].name: 'a' is already used"},
      {scene(kMat, R"([{"material": "m", "box": {"min": [0,0,0], "max": [1,0,1]}}])"),
       "objects[0].box: max must exceed min on every axis"},
      {scene(kMat, kQuad, R"("radiosity": {"criterion": "fancy"})"), "radiosity.criterion: must be"},
  };
  std::set<std::string> messages;
  for (const Case& c : cases) {
    content::SceneDoc doc;
    std::string detail;
    EXPECT_EQ(content::parse_scene(c.text, "bad.json", doc, &detail), Error::SceneInvalid) << c.text;
    EXPECT_EQ(detail.rfind("bad.json: ", 0), 0u) << "names the file: " << detail;
    EXPECT_NE(detail.find(c.expect), std::string::npos)
        << "want '" << c.expect << "', got '" << detail << "'";
    messages.insert(detail);
  }
  EXPECT_EQ(messages.size(), cases.size()) << "every case has its own message";
}

TEST(SceneFormat, MissingTextureFileNamesFileAndField) {
  content::SceneDoc doc;
  std::string detail;
  const Error e = content::parse_scene(scene(kMat, kQuad, R"("textures": {"t": {"file": "no-such.png"}})"),
                                       "/tmp/s.json", doc, &detail);
  EXPECT_EQ(e, Error::FileNotFound);
  EXPECT_NE(detail.find("/tmp/s.json: textures.t.file"), std::string::npos) << detail;
}

TEST(SceneFormat, UnknownFieldsAreWarnedNotFatal) {
  content::SceneDoc doc;
  std::string detail;
  std::vector<std::string> warnings;
  const std::string text =
      R"({"materials": {"m": {"colour": [1,1,1]}}, "objects": )" + kQuad + R"(, "lights": 3})";
  ASSERT_EQ(content::parse_scene(text, "w.json", doc, &detail, &warnings), Error::Ok) << detail;
  ASSERT_EQ(warnings.size(), 2u);
  const std::string all = warnings[0] + "\n" + warnings[1];
  EXPECT_NE(all.find("w.json: materials.m.colour: unknown field"), std::string::npos) << all;
  EXPECT_NE(all.find("w.json: (top level).lights: unknown field"), std::string::npos) << all;
}

namespace {
const CameraKey kKeys[] = {{0.0f, {0, 1, 5}, {0, 1, 0}},
                           {2.0f, {3, 1, 3}, {0, 0.5f, 0}},
                           {5.0f, {3, 2, -1}, {1, 1, 0}},
                           {6.0f, {0, 1.5f, -3}, {0, 1, 0}}};
}

TEST(CameraPath, PassesThroughKeysAndClamps) {
  for (const CameraKey& k : kKeys) {
    const CameraPose p = evaluate_path(kKeys, 4, k.t);
    EXPECT_NEAR(glm::distance(p.position, k.position), 0.0f, 1e-5f) << k.t;
    EXPECT_NEAR(glm::distance(p.look_at, k.look_at), 0.0f, 1e-5f) << k.t;
  }
  EXPECT_EQ(evaluate_path(kKeys, 4, -3.0f).position, kKeys[0].position);
  EXPECT_EQ(evaluate_path(kKeys, 4, 99.0f).position, kKeys[3].position);
  EXPECT_FLOAT_EQ(path_duration(kKeys, 4), 6.0f);
  EXPECT_EQ(evaluate_path(kKeys, 1, 4.0f).position, kKeys[0].position) << "one key: a still camera";
}

TEST(CameraPath, SmoothAcrossKeysAndEasesAtTheEnds) {
  const float h = 1e-3f;
  auto vel = [&](float t) {
    return (evaluate_path(kKeys, 4, t + h).position - evaluate_path(kKeys, 4, t - h).position) / (2 * h);
  };
  for (float t : {2.0f, 5.0f}) {
    // One-sided velocities just before and after the key agree (C1).
    const vec3 before = (evaluate_path(kKeys, 4, t).position - evaluate_path(kKeys, 4, t - h).position) / h;
    const vec3 after = (evaluate_path(kKeys, 4, t + h).position - evaluate_path(kKeys, 4, t).position) / h;
    EXPECT_NEAR(glm::distance(before, after), 0.0f, 0.05f * (1 + glm::length(before))) << t;
  }
  EXPECT_NEAR(glm::length(vel(0.0f + h)), 0.0f, 0.05f) << "starts at rest";
  EXPECT_NEAR(glm::length(vel(6.0f - h)), 0.0f, 0.05f) << "stops at rest";
  // No jumps anywhere.
  for (float t = 0; t < 6.0f; t += 0.01f)
    ASSERT_LT(glm::distance(evaluate_path(kKeys, 4, t).position, evaluate_path(kKeys, 4, t + 0.01f).position),
              0.1f)
        << t;
}

TEST(CameraPath, OrientationLooksAtTheTarget) {
  for (float t = 0; t <= 6.0f; t += 0.37f) {
    const CameraPose p = evaluate_path(kKeys, 4, t);
    const vec3 forward = p.orientation * vec3(0, 0, -1);
    EXPECT_NEAR(glm::distance(forward, glm::normalize(p.look_at - p.position)), 0.0f, 1e-4f) << t;
    const vec3 up = p.orientation * vec3(0, 1, 0);
    EXPECT_GT(up.y, 0.0f) << "upright";
    const glm::vec4 target = p.view() * glm::vec4(p.look_at, 1.0f);
    EXPECT_NEAR(target.x, 0.0f, 1e-4f);
    EXPECT_NEAR(target.y, 0.0f, 1e-4f);
    EXPECT_LT(target.z, 0.0f) << "in front of the camera";
  }
}

TEST(CameraPath, PackRoundTripAndValidation) {
  content::PackBuilder b;
  content::CookedTexture t;
  ImageF img(4, 4);
  for (float& v : img.texels) v = 0.5f;
  ASSERT_EQ(content::cook_texture("grey", img, t), Error::Ok);
  ASSERT_EQ(b.add_texture(std::move(t)), Error::Ok);
  const std::vector<CameraKey> keys(std::begin(kKeys), std::end(kKeys));
  ASSERT_EQ(b.add_path("tour", keys), Error::Ok);
  ASSERT_EQ(b.add_path("still", {kKeys[1]}), Error::Ok);
  EXPECT_EQ(b.add_path("tour", keys), Error::InvalidArgument) << "duplicate name";
  EXPECT_EQ(b.add_path("empty", {}), Error::InvalidArgument);
  EXPECT_EQ(b.add_path("back", {kKeys[1], kKeys[0]}), Error::InvalidArgument) << "time going backwards";
  const std::vector<uint8_t> bytes = b.build();
  std::vector<uint8_t> mem(4 << 20);
  LinearArena arena(mem.data(), mem.size());
  MemorySource src(bytes.data(), bytes.size());
  PackReader r;
  ASSERT_EQ(r.open(src, arena, resolve_desc(EngineDesc{}).value), Error::Ok);
  ASSERT_EQ(r.path_count(), 2u);
  EXPECT_EQ(r.find_path("still"), 1);
  EXPECT_EQ(r.find_path("nope"), -1);
  ASSERT_EQ(r.path_key_count(0), 4u);
  for (uint32_t k = 0; k < 4; ++k) {
    EXPECT_FLOAT_EQ(r.path_keys(0)[k].t, kKeys[k].t);
    EXPECT_EQ(r.path_keys(0)[k].position, kKeys[k].position);
    EXPECT_EQ(r.path_keys(0)[k].look_at, kKeys[k].look_at);
  }
}

// The example room's materials reach the pack: the varnished wood's rd 0.7, rs 0.3, n 40, the
// chrome's pure specular, and the interpolated normals of the revolved vase.
TEST(SceneFormat, MaterialsAndNormalsReachThePack) {
  content::SceneDoc doc;
  std::string detail;
  std::vector<std::string> warnings;
  ASSERT_EQ(content::load_scene(kExample, doc, &detail, &warnings), Error::Ok) << detail;
  ASSERT_EQ(doc.source.shading.size(), doc.source.scene.polygons.size());
  content::RadiosityCook params;
  params.solver.bf_epsilon = 5e-3f;
  content::CookedRadiosity r;
  std::vector<std::vector<GreyImage>> elevation0;  // level 0 only
  for (const auto& t : doc.source.textures) elevation0.push_back({elevation_map(luminance_image(t.image))});
  ASSERT_EQ(content::cook_radiosity(doc.source, elevation0, params, r, &detail), Error::Ok) << detail;
  content::PackBuilder b;
  for (const auto& t : doc.source.textures) {
    content::CookedTexture ct;
    ASSERT_EQ(content::cook_texture(t.name, t.image, ct), Error::Ok);
    ASSERT_EQ(b.add_texture(std::move(ct)), Error::Ok);
  }
  b.set_radiosity(&r);
  const std::vector<uint8_t> bytes = b.build();
  MemorySource src(bytes.data(), bytes.size());
  std::vector<uint8_t> mem(32 << 20);
  LinearArena arena(mem.data(), mem.size());
  PackReader reader;
  ASSERT_EQ(reader.open(src, arena, resolve_desc(EngineDesc{}).value), Error::Ok);
  ASSERT_NE(reader.polygon_shading(), nullptr);
  size_t wood = 0, chrome = 0, curved = 0;
  for (size_t i = 0; i < doc.source.scene.polygons.size(); ++i) {
    const SurfaceShading& sh = reader.polygon_shading()[i];
    const std::string& m = doc.materials[doc.polygon_material[i]].name;
    if (m == "wood") {
      ++wood;
      EXPECT_FLOAT_EQ(sh.rd, 0.7f);
      EXPECT_FLOAT_EQ(sh.rs, 0.3f);
      EXPECT_FLOAT_EQ(sh.phong, 40.0f);
    }
    if (m == "chrome") {
      ++chrome;
      EXPECT_EQ(sh.rd, 0.0f);
      EXPECT_FLOAT_EQ(sh.rs, 1.0f);
    }
    for (int k = 0; k < 4; ++k) {
      EXPECT_EQ(sh.normal[k], doc.vertex_normals[i * 4 + k]);
      curved += k > 0 && glm::distance(sh.normal[k], sh.normal[0]) > 1e-3f;
    }
  }
  EXPECT_GT(wood, 0u);
  EXPECT_GT(chrome, 0u);
  EXPECT_GT(curved, 0u) << "the vase's normals vary across its polygons";
}
