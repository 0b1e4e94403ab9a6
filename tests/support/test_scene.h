// The texture manager's GL test scene, cooked once per build of the tools and shared by the
// processes of test_residency and test_soak (support/shared_run.h).
#pragma once

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include "support/shared_run.h"

namespace triage::test {

// A 4 m wall (1024² tiles, uv 0..1) at z = 0; a hidden panel behind it at z = -1; a long
// floor; side walls with four more textures; a lamp; two small glossy boxes by the side
// walls (their environment maps run with the texture manager).
inline const char* kScene = R"({
  "scene": "idmap-test",
  "textures": {
    "wall": {"procedural": "tiles", "size": 1024, "seed": 1},
    "hidden": {"procedural": "marble", "size": 256, "seed": 2},
    "floor": {"procedural": "wood_tiles", "size": 512, "seed": 3},
    "s1": {"procedural": "brick", "size": 512, "seed": 4},
    "s2": {"procedural": "carpet", "size": 512, "seed": 5},
    "s3": {"procedural": "fabric", "size": 256, "seed": 6},
    "s4": {"procedural": "wallpaper", "size": 256, "seed": 7}
  },
  "materials": {
    "wall": {"texture": "wall"}, "hidden": {"texture": "hidden"}, "floor": {"texture": "floor"},
    "s1": {"texture": "s1"}, "s2": {"texture": "s2"}, "s3": {"texture": "s3"}, "s4": {"texture": "s4"},
    "lamp": {"color": [1, 1, 1], "emission": [20, 20, 20]},
    "chrome": {"color": [0.9, 0.9, 0.9], "rd": 0, "rs": 1, "phong": 1000},
    "satin": {"color": [0.6, 0.5, 0.4], "rd": 0.5, "rs": 0.5, "phong": 20}
  },
  "objects": [
    {"name": "wall", "material": "wall", "polygons": [{"p": [[-2,-2,0],[2,-2,0],[2,2,0],[-2,2,0]], "uv": [[0,0],[1,0],[1,1],[0,1]]}]},
    {"name": "hidden", "material": "hidden", "polygons": [{"p": [[-1,-1,-1],[1,-1,-1],[1,1,-1],[-1,1,-1]], "uv": [[0,0],[1,0],[1,1],[0,1]]}]},
    {"name": "floor", "material": "floor", "polygons": [{"p": [[-2,-2,0],[-2,-2,16],[2,-2,16],[2,-2,0]], "uv": [[0,0],[0,8],[2,8],[2,0]]}]},
    {"name": "left1", "material": "s1", "polygons": [{"p": [[-2,-2,8],[-2,-2,0],[-2,2,0],[-2,2,8]], "uv": [[0,0],[2,0],[2,1],[0,1]]}]},
    {"name": "left2", "material": "s2", "polygons": [{"p": [[-2,-2,16],[-2,-2,8],[-2,2,8],[-2,2,16]], "uv": [[0,0],[2,0],[2,1],[0,1]]}]},
    {"name": "right1", "material": "s3", "polygons": [{"p": [[2,-2,0],[2,-2,8],[2,2,8],[2,2,0]], "uv": [[0,0],[2,0],[2,1],[0,1]]}]},
    {"name": "right2", "material": "s4", "polygons": [{"p": [[2,-2,8],[2,-2,16],[2,2,16],[2,2,8]], "uv": [[0,0],[2,0],[2,1],[0,1]]}]},
    {"name": "lamp", "material": "lamp", "polygons": [{"p": [[-0.5,1.99,4],[0.5,1.99,4],[0.5,1.99,5],[-0.5,1.99,5]]}]},
    {"name": "chrome_box", "material": "chrome", "box": {"min": [1.4, -2, 9], "max": [1.8, -1.6, 9.4]}},
    {"name": "satin_box", "material": "satin", "box": {"min": [-1.8, -2, 11], "max": [-1.4, -1.6, 11.4]}}
  ],
  "paths": {"walk": [{"t": 0, "position": [0, 0, 14], "look_at": [0, 0, 0]}, {"t": 4, "position": [0, 0, 1.5], "look_at": [0, 0, 0]}]},
  "radiosity": {"epsilon": 1e-3, "elements": 400}
})";

inline std::string cooked_pack() {
  static std::string path;
  if (!path.empty()) return path;
  const SharedRun r = shared_run("residency-scene", kScene, [](const std::filesystem::path& dir) {
    std::ofstream(dir / "scene.json") << kScene;
    return run("triage-cook " + (dir / "scene.json").string() + " -o " + (dir / "scene.pack").string());
  });
  if (r.status == 0)
    path = (r.dir / "scene.pack").string();
  else
    std::fprintf(stderr, "the test scene did not cook:\n%s\n", r.output.c_str());
  return path;
}

}  // namespace triage::test
