#include "triage/content/builtin_scenes.h"

#include <nlohmann/json.hpp>

#include <array>
#include <cmath>
#include <vector>

namespace triage::content {

using nlohmann::json;

namespace {

using V3 = std::array<float, 3>;

json quad(V3 a, V3 b, V3 c, V3 d, float u_len, float v_len) {
  // a, b along the bottom edge: texture row 0 (the image's top) goes to the top edge.
  return json{{"p", {a, b, c, d}}, {"uv", {{0, v_len}, {u_len, v_len}, {u_len, 0}, {0, 0}}}};
}

struct Gallery {
  json textures = json::object(), materials = json::object(), objects = json::array();
  // texture_factor k > 1: every textured quad becomes k strips, each with a texture of its
  // own (the same kind, a new seed, a quarter of the side): k times the textures.
  int texture_factor = 1;
  int serial = 100000;

  std::string texture(const char* kind, int size, int seed) {
    std::string name = std::string(kind) + "_" + std::to_string(seed);
    textures[name] = {{"procedural", kind}, {"size", size}, {"seed", seed}};
    return name;
  }
  std::string material(const std::string& tex, float rd = 0.85f) {
    std::string name = "m_" + tex;
    materials[name] = {{"texture", tex}, {"rd", rd}};
    return name;
  }
  void object(const std::string& name, const std::string& mat, json polys) {
    // `{quad(...)}` with one quad is an array under g++ but a copy of the quad under clang
    // (a one-element braced list initialising a json): make it the array in both.
    if (polys.is_object()) polys = json::array({polys});
    const auto m = materials.find(mat);
    if (texture_factor > 1 && m != materials.end() && m->contains("texture")) {
      const std::string tex_name = (*m)["texture"].get<std::string>();
      const json tex = textures[tex_name];
      const std::string kind = tex["procedural"].get<std::string>();
      const int size = std::max(64, tex["size"].get<int>() / 4);
      const float rd = (*m)["rd"].get<float>();
      const int k = texture_factor;
      int strip = 0;
      for (const json& q : polys) {
        const auto P = q["p"].get<std::vector<V3>>();
        const auto UV = q["uv"].get<std::vector<std::array<float, 2>>>();
        const float u_len = UV[1][0], v_len = UV[0][1];
        for (int i = 0; i < k; ++i) {
          auto lerp = [](V3 a, V3 b, float t) {
            return V3{a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t, a[2] + (b[2] - a[2]) * t};
          };
          const float t0 = float(i) / float(k), t1 = float(i + 1) / float(k);
          const std::string sm = material(texture(kind.c_str(), size, serial++), rd);
          objects.push_back({{"name", name + "_" + std::to_string(strip++)},
                             {"material", sm},
                             {"polygons", json::array({quad(lerp(P[0], P[1], t0), lerp(P[0], P[1], t1),
                                                            lerp(P[3], P[2], t1), lerp(P[3], P[2], t0),
                                                            u_len / float(k), v_len)})}});
        }
      }
      // The whole-quad material and texture were made for this object alone: the strips
      // replace them.
      materials.erase(mat);
      textures.erase(tex_name);
      return;
    }
    objects.push_back({{"name", name}, {"material", mat}, {"polygons", std::move(polys)}});
  }
};

}  // namespace

std::string gallery_scene_json(int texture_factor) {
  Gallery g;
  g.texture_factor = std::max(1, texture_factor);
  const float room = 8.0f, h = 3.5f, corridor_len = 4.0f, door = 1.0f, door_h = 2.8f;
  const float pitch = room + corridor_len;
  const char* floor_kinds[] = {"tiles", "marble", "wood_tiles", "carpet"};
  const char* wall_kinds[] = {"wallpaper", "brick", "fabric", "marble"};
  const char* panel_kinds[] = {"painting", "fabric", "wallpaper", "carpet"};
  g.materials["ceiling"] = {{"color", {0.85, 0.84, 0.80}}};
  g.materials["lamp"] = {{"color", {1, 1, 1}}, {"emission", {14, 13, 11}}};
  int seed = 10;
  for (int r = 0; r < 4; ++r) {
    const float x0 = float(r) * pitch - room / 2, x1 = x0 + room, z0 = -room / 2, z1 = room / 2;
    const std::string id = "room" + std::to_string(r);
    g.object(id + "_floor", g.material(g.texture(floor_kinds[r], 1024, seed++), 0.8f),
             {quad({x0, 0, z0}, {x0, 0, z1}, {x1, 0, z1}, {x1, 0, z0}, 4, 4)});
    g.object(id + "_ceiling", "ceiling", {quad({x0, h, z0}, {x1, h, z0}, {x1, h, z1}, {x0, h, z1}, 1, 1)});
    // Two lamps per room.
    for (int l = 0; l < 2; ++l) {
      const float cz = l == 0 ? -2.0f : 2.0f, cx = x0 + room / 2;
      g.object(id + "_lamp" + std::to_string(l), "lamp",
               {quad({cx - 0.5f, h - 0.01f, cz - 0.5f}, {cx + 0.5f, h - 0.01f, cz - 0.5f},
                     {cx + 0.5f, h - 0.01f, cz + 0.5f}, {cx - 0.5f, h - 0.01f, cz + 0.5f}, 1, 1)});
    }
    // Walls at z = z0 (facing +z) and z = z1 (facing -z): whole, with two hung panels each.
    for (int side = 0; side < 2; ++side) {
      const float z = side == 0 ? z0 : z1;
      const std::string mat = g.material(g.texture(wall_kinds[(r + side) % 4], 1024, seed++));
      json wall = side == 0 ? json::array({quad({x0, 0, z}, {x1, 0, z}, {x1, h, z}, {x0, h, z}, 4, 1.75f)})
                            : json::array({quad({x1, 0, z}, {x0, 0, z}, {x0, h, z}, {x1, h, z}, 4, 1.75f)});
      g.object(id + "_wall" + std::to_string(side), mat, wall);
      for (int p = 0; p < 2; ++p) {
        const float pz = side == 0 ? z + 0.02f : z - 0.02f;
        const float px0 = x0 + 1.2f + float(p) * 3.6f, px1 = px0 + 2.0f;
        const std::string pm = g.material(g.texture(panel_kinds[(r + p + side) % 4], 1024, seed++), 0.8f);
        g.object(
            id + "_panel" + std::to_string(side) + std::to_string(p), pm,
            {side == 0 ? quad({px0, 0.9f, pz}, {px1, 0.9f, pz}, {px1, 2.4f, pz}, {px0, 2.4f, pz}, 1, 1)
                       : quad({px1, 0.9f, pz}, {px0, 0.9f, pz}, {px0, 2.4f, pz}, {px1, 2.4f, pz}, 1, 1)});
      }
    }
    // End walls at x = x0 (facing +x) and x = x1 (facing -x), with a door where a corridor joins.
    for (int end = 0; end < 2; ++end) {
      const float x = end == 0 ? x0 : x1;
      const bool has_door = (end == 0 && r > 0) || (end == 1 && r < 3);
      const std::string mat = g.material(g.texture(wall_kinds[(r + 2 + end) % 4], 1024, seed++));
      auto piece = [&](float za, float zb, float ya, float yb) {
        return end == 0
                   ? quad({x, ya, zb}, {x, ya, za}, {x, yb, za}, {x, yb, zb}, (zb - za) / 2, (yb - ya) / 2)
                   : quad({x, ya, za}, {x, ya, zb}, {x, yb, zb}, {x, yb, za}, (zb - za) / 2, (yb - ya) / 2);
      };
      json wall = json::array();
      if (has_door) {
        wall.push_back(piece(z0, -door, 0, h));
        wall.push_back(piece(door, z1, 0, h));
        wall.push_back(piece(-door, door, door_h, h));
      } else {
        wall.push_back(piece(z0, z1, 0, h));
      }
      g.object(id + "_end" + std::to_string(end), mat, wall);
    }
    // The painting: large and detailed, on the last room's far wall.
    if (r == 3) {
      g.textures["the_painting"] = {{"procedural", "painting"}, {"size", 2048}, {"seed", 1503}};
      g.materials["m_the_painting"] = {{"texture", "the_painting"}, {"rd", 0.85}};
      const float x = x1 - 0.02f;
      g.object("painting", "m_the_painting",
               {quad({x, 0.8f, -1.5f}, {x, 0.8f, 1.5f}, {x, 2.8f, 1.5f}, {x, 2.8f, -1.5f}, 1, 1)});
    }
    // The corridor to the next room.
    if (r < 3) {
      const float cx0 = x1, cx1 = x1 + corridor_len;
      const std::string cid = "corridor" + std::to_string(r);
      g.object(cid + "_floor", g.material(g.texture("plain_wood", 512, seed++), 0.8f),
               {quad({cx0, 0, -door}, {cx0, 0, door}, {cx1, 0, door}, {cx1, 0, -door}, 2, 1)});
      g.object(
          cid + "_ceiling", "ceiling",
          {quad({cx0, door_h, -door}, {cx1, door_h, -door}, {cx1, door_h, door}, {cx0, door_h, door}, 1, 1)});
      const std::string wm = g.material(g.texture("brick", 1024, seed++));
      g.object(cid + "_walls", wm,
               {quad({cx0, 0, -door}, {cx1, 0, -door}, {cx1, door_h, -door}, {cx0, door_h, -door}, 2, 1.4f),
                quad({cx1, 0, door}, {cx0, 0, door}, {cx0, door_h, door}, {cx1, door_h, door}, 2, 1.4f)});
      // A hung panel on each corridor wall.
      for (int side = 0; side < 2; ++side) {
        const float pz = side == 0 ? -door + 0.02f : door - 0.02f;
        const float px0 = cx0 + 1.2f, px1 = px0 + 1.6f;
        const std::string pm = g.material(g.texture(panel_kinds[(r + side + 1) % 4], 1024, seed++), 0.8f);
        g.object(
            cid + "_panel" + std::to_string(side), pm,
            {side == 0 ? quad({px0, 0.9f, pz}, {px1, 0.9f, pz}, {px1, 2.1f, pz}, {px0, 2.1f, pz}, 1, 1)
                       : quad({px1, 0.9f, pz}, {px0, 0.9f, pz}, {px0, 2.1f, pz}, {px1, 2.1f, pz}, 1, 1)});
      }
      g.object(cid + "_lamp", "lamp",
               {quad({cx0 + 1.5f, door_h - 0.01f, -0.3f}, {cx0 + 2.5f, door_h - 0.01f, -0.3f},
                     {cx0 + 2.5f, door_h - 0.01f, 0.3f}, {cx0 + 1.5f, door_h - 0.01f, 0.3f}, 1, 1)});
    }
  }
  // The tour: through each room, along its panels, into the next, and up to the painting.
  json keys = json::array();
  float t = 0;
  auto key = [&](V3 p, V3 look, float dt) {
    t += dt;
    keys.push_back({{"t", t}, {"position", p}, {"look_at", look}});
  };
  key({-3.0f, 1.6f, 0.0f}, {0.0f, 1.5f, -4.0f}, 0);
  for (int r = 0; r < 4; ++r) {
    const float cx = float(r) * pitch;
    key({cx - 1.5f, 1.6f, 1.5f}, {cx, 1.6f, -4.0f}, r == 0 ? 3.0f : 4.0f);
    key({cx + 1.5f, 1.6f, -1.5f}, {cx, 1.6f, 4.0f}, 3.0f);
    if (r < 3) key({cx + 5.0f, 1.6f, 0.0f}, {cx + 9.0f, 1.6f, 0.0f}, 3.0f);
  }
  const float px = 3 * pitch + room / 2;
  key({px - 3.0f, 1.7f, 0.0f}, {px, 1.8f, 0.0f}, 3.0f);
  key({px - 0.6f, 1.8f, 0.0f}, {px, 1.8f, 0.0f}, 3.0f);  // close up to the painting
  const json scene = {
      {"scene",
       g.texture_factor > 1 ? "gallery-x" + std::to_string(g.texture_factor) : std::string("gallery")},
      {"textures", g.textures},
      {"materials", g.materials},
      {"objects", g.objects},
      {"paths", {{"walk", keys}}},
      {"budgets", {{"texture_pool_mib", 64}, {"upload_mib_per_frame", 4}}},
      {"radiosity", {{"epsilon", 3e-5}, {"elements", 20000}, {"criterion", "perceptual"}}},
  };
  return scene.dump(1);
}

std::string chess_scene_json() {
  json textures = {
      {"table_wood", {{"procedural", "plain_wood"}, {"size", 1024}, {"seed", 21}}},
      {"board_light", {{"procedural", "marble"}, {"size", 512}, {"seed", 22}}},
      {"board_dark", {{"procedural", "marble"}, {"size", 512}, {"seed", 23}}},
      {"piece_marble", {{"procedural", "marble"}, {"size", 512}, {"seed", 24}}},
      {"walls", {{"procedural", "wallpaper"}, {"size", 512}, {"seed", 25}}},
      {"floor", {{"procedural", "wood_tiles"}, {"size", 1024}, {"seed", 26}}},
  };
  json materials = {
      {"walls", {{"texture", "walls"}, {"rd", 0.8}}},
      {"floor", {{"texture", "floor"}, {"rd", 0.8}}},
      {"ceiling", {{"color", {0.85, 0.85, 0.82}}}},
      {"lamp", {{"color", {1, 1, 1}}, {"emission", {10, 9.5, 9}}}},
      {"table", {{"texture", "table_wood"}, {"rd", 0.8}, {"rs", 0.2}, {"phong", 30}}},
      {"square_light", {{"texture", "board_light"}, {"rd", 0.9}, {"rs", 0.1}, {"phong", 60}}},
      {"square_dark",
       {{"texture", "board_dark"}, {"color", {0.35, 0.3, 0.28}}, {"rd", 0.9}, {"rs", 0.1}, {"phong", 60}}},
      // The pieces' materials, white and black sides.
      {"chrome", {{"color", {0.95, 0.95, 0.95}}, {"rd", 0.0}, {"rs", 1.0}, {"phong", 5000}}},
      {"silver", {{"color", {0.9, 0.9, 0.92}}, {"rd", 0.1}, {"rs", 0.9}, {"phong", 300}}},
      {"copper", {{"color", {0.85, 0.5, 0.35}}, {"rd", 0.4}, {"rs", 0.6}, {"phong", 15}}},
      {"varnished_wood", {{"texture", "table_wood"}, {"rd", 0.6}, {"rs", 0.4}, {"phong", 80}}},
      {"marble", {{"texture", "piece_marble"}, {"rd", 0.85}, {"rs", 0.15}, {"phong", 100}}},
      {"dark_wood",
       {{"texture", "table_wood"}, {"color", {0.35, 0.25, 0.2}}, {"rd", 0.6}, {"rs", 0.4}, {"phong", 80}}},
      {"dark_marble",
       {{"texture", "piece_marble"},
        {"color", {0.3, 0.3, 0.32}},
        {"rd", 0.85},
        {"rs", 0.15},
        {"phong", 100}}},
  };
  json objects = json::array();
  objects.push_back({{"name", "room"},
                     {"material", "walls"},
                     {"box", {{"min", {-3, 0, -3}}, {"max", {3, 2.6, 3}}, {"inward", true}}}});
  objects.push_back(
      {{"name", "floor"},
       {"material", "floor"},
       {"polygons", json::array({quad({-2.99f, 0.001f, 2.99f}, {2.99f, 0.001f, 2.99f},
                                      {2.99f, 0.001f, -2.99f}, {-2.99f, 0.001f, -2.99f}, 6, 6)})}});
  objects.push_back({{"name", "lamp"},
                     {"material", "lamp"},
                     {"polygons", json::array({quad({-0.4f, 2.59f, 0.4f}, {-0.4f, 2.59f, -0.4f},
                                                    {0.4f, 2.59f, -0.4f}, {0.4f, 2.59f, 0.4f}, 1, 1)})}});
  objects.push_back({{"name", "table"},
                     {"material", "table"},
                     {"box", {{"min", {-0.6, 0.70, -0.6}}, {"max", {0.6, 0.75, 0.6}}}}});
  // The board: 8 x 8 squares of 6 cm on the table.
  const float sq = 0.06f, top = 0.751f, b0 = -4 * sq;
  json light = json::array(), dark = json::array();
  for (int i = 0; i < 8; ++i)
    for (int j = 0; j < 8; ++j) {
      const float x0 = b0 + float(i) * sq, z0 = b0 + float(j) * sq;
      json q =
          quad({x0, top, z0 + sq}, {x0 + sq, top, z0 + sq}, {x0 + sq, top, z0}, {x0, top, z0}, 0.25f, 0.25f);
      ((i + j) % 2 ? light : dark).push_back(q);
    }
  objects.push_back({{"name", "board_light"}, {"material", "square_light"}, {"polygons", light}});
  objects.push_back({{"name", "board_dark"}, {"material", "square_dark"}, {"polygons", dark}});
  // Profiles [radius, height] in metres; 8 segments around keep the cook quick.
  const json pawn = {{0.018, 0},     {0.018, 0.006}, {0.009, 0.012}, {0.006, 0.028},
                     {0.011, 0.034}, {0.009, 0.044}, {0, 0.047}};
  const json rook = {{0.02, 0},      {0.02, 0.007},  {0.013, 0.014}, {0.012, 0.04},
                     {0.016, 0.046}, {0.016, 0.055}, {0, 0.055}};
  const json knight = {{0.02, 0},     {0.02, 0.007},  {0.012, 0.016}, {0.014, 0.035},
                       {0.009, 0.05}, {0.005, 0.058}, {0, 0.06}};
  const json bishop = {{0.02, 0},      {0.02, 0.007},  {0.01, 0.016}, {0.008, 0.04},
                       {0.012, 0.052}, {0.006, 0.064}, {0, 0.068}};
  const json queen = {{0.022, 0},     {0.022, 0.008}, {0.012, 0.018}, {0.009, 0.05},
                      {0.016, 0.066}, {0.01, 0.072},  {0, 0.076}};
  const json king = {{0.022, 0},    {0.022, 0.008}, {0.012, 0.018}, {0.009, 0.054},
                     {0.014, 0.07}, {0.005, 0.078}, {0, 0.085}};
  const json back_rank[8] = {rook, knight, bishop, queen, king, bishop, knight, rook};
  const char* names[8] = {"rook", "knight", "bishop", "queen", "king", "bishop", "knight", "rook"};
  // Materials by piece: queens chrome, kings and bishops silver, knights copper, rooks
  // marble, pawns varnished wood; the black side darker where the material allows.
  auto material = [](const std::string& piece, bool white) -> std::string {
    if (piece == "queen") return "chrome";
    if (piece == "king" || piece == "bishop") return "silver";
    if (piece == "knight") return "copper";
    if (piece == "rook") return white ? "marble" : "dark_marble";
    return white ? "varnished_wood" : "dark_wood";
  };
  int serial = 0;
  for (int side = 0; side < 2; ++side) {
    const bool white = side == 0;
    const float back = white ? b0 + 0.5f * sq : b0 + 7.5f * sq,
                front = white ? b0 + 1.5f * sq : b0 + 6.5f * sq;
    for (int f = 0; f < 8; ++f) {
      const float x = b0 + (float(f) + 0.5f) * sq;
      objects.push_back(
          {{"name", std::string(white ? "white_" : "black_") + names[f] + "_" + std::to_string(serial++)},
           {"material", material(names[f], white)},
           {"revolution", {{"profile", back_rank[f]}, {"segments", 8}, {"base", {x, top, back}}}}});
      objects.push_back(
          {{"name", std::string(white ? "white_" : "black_") + "pawn_" + std::to_string(serial++)},
           {"material", material("pawn", white)},
           {"revolution", {{"profile", pawn}, {"segments", 8}, {"base", {x, top, front}}}}});
    }
  }
  // The orbit: circling the board while closing in and coming down.
  json keys = json::array();
  for (int k = 0; k <= 8; ++k) {
    const float a = 0.8f * float(k), r = 2.2f - 0.22f * float(k), y = 1.6f - 0.08f * float(k);
    keys.push_back({{"t", 3.0f * float(k)},
                    {"position", {r * std::sin(a), y, r * std::cos(a)}},
                    {"look_at", {0, top, 0}}});
  }
  const json scene = {
      {"scene", "chess"},
      {"textures", textures},
      {"materials", materials},
      {"objects", objects},
      {"paths", {{"orbit", keys}}},
      {"budgets", {{"texture_pool_mib", 16}, {"envmap_slots", 8}}},
      {"radiosity", {{"epsilon", 2e-4}, {"elements", 20000}, {"criterion", "perceptual"}}},
  };
  return scene.dump(1);
}

}  // namespace triage::content
