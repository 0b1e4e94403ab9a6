# triage::content — the content pipeline a cook links: image, OBJ/MTL and scene import,
# procedural and built-in content, mip chains, elevation maps and spatial tables,
# hierarchical radiosity, simplification orders, image metrics (ΔE, SSIM, Butteraugli through libjxl),
# the judge of the perception tables, ASTC encoding, pack writing. Content-time
# code: it may use the heap. No GL: it links the platform's files and threads only.
triage_module(NAME content DIR ${CMAKE_CURRENT_SOURCE_DIR} SOURCES
  src/procedural.cpp
  src/image.cpp
  src/mip.cpp
  src/elevation.cpp
  src/radiosity.cpp
  src/ray_scene.cpp
  src/simplify.cpp
  src/image_metrics.cpp
  src/butteraugli.cpp
  src/judge.cpp
  src/image_import.cpp
  src/obj_import.cpp
  src/scene_cook.cpp
  src/scene_json.cpp
  src/builtin_scenes.cpp
  src/pack_writer.cpp
  src/astc.cpp
  src/cook_cache.cpp
)
target_link_libraries(triage_content
  PUBLIC triage::core triage::platform
  PRIVATE PkgConfig::STB PkgConfig::XXHASH PkgConfig::TINYOBJ nlohmann_json::nlohmann_json ${TRIAGE_ZSTD_TARGET} astcenc::astcenc ${EMBREE_LIBRARIES}
          PkgConfig::JXL)
target_include_directories(triage_content SYSTEM PRIVATE ${EMBREE_INCLUDE_DIRS})
