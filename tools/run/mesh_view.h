// A view of a pack's radiosity mesh: the displayed elements at N (the engine's element
// budget caps N), Gouraud-interpolated vertex radiosity times the diffuse texture, from a
// camera that frames the scene. The walkthrough renderer builds on the same pieces.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "triage/camera_path.h"
#include "triage/engine_core.h"
#include "triage/error.h"
#include "triage/pack_reader.h"

namespace triage::run {

struct MeshViewOptions {
  int width = 640, height = 480;
  uint32_t elements = 0;    // 0 = the pack's default count
  int criterion = -1;       // -1 = the pack's, 0 photometric, 1 perceptual
  bool edges = false;       // draw element outlines (to see the mesh)
  bool use_camera = false;  // view from `camera` (a path pose) instead of framing the scene
  CameraPose camera{};
  float fov_y_deg = 60.0f;  // with use_camera
};

struct MeshViewResult {
  uint32_t elements_shown = 0;
  uint32_t elements_full = 0;
  uint32_t triangles = 0;
  double render_ms = 0;
  std::vector<uint8_t> rgba;
};

// Needs a current GLES 3 context. ElementBudgetExceeded never happens: N is capped to the
// element budget, which is taken for the mesh (and given back after).
Error render_mesh_view(EngineCore& engine, PackReader& pack, const MeshViewOptions& opt, MeshViewResult& out,
                       std::string* detail);

}  // namespace triage::run
