// Built-in scenes, generated deterministically as scene-format JSON (docs/scene-format.md)
// and read back through the same parser as any user scene.
#pragma once

#include <string>

namespace triage::content {

// `gallery`: four rooms joined by corridors, about 40 distinct 1024² (and some 512²) textures
// on floors, walls and hung panels, a large detailed painting at the end of the last room,
// ceiling lights; path `walk` tours the rooms and walks up close to the painting. Its
// textures' full chains take more than 4x the default texture pool.
// texture_factor k > 1 (`gallery-x10`: k = 10): every textured quad is cut into k strips,
// each with its own texture of the same kind at a quarter of the side, for scaling runs.
std::string gallery_scene_json(int texture_factor = 1);

// `chess`: a chessboard on a wooden table in a small room, 32 pieces as surfaces of
// revolution in several materials (pure specular chrome, glossy silver, low-gloss copper,
// varnished wood with rd and rs > 0, marble); path `orbit` circles in towards the board.
std::string chess_scene_json();

}  // namespace triage::content
