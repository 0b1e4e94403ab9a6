# triage::gpu — the engine's GPU side: scene drawing, the TextureIDMap pass, the texture
# streamer, the residency controller, env-map capture, prefilter and control, and the public
# Renderer (triage/renderer.h) on them. Its headers are triage/gpu/*.h.
add_library(triage_gpu STATIC
  src/scene_gpu.cpp
  src/streamer.cpp
  src/id_map.cpp
  src/residency.cpp
  src/envmap_gpu.cpp
  src/envmap_control.cpp
  src/renderer.cpp
)
add_library(triage::gpu ALIAS triage_gpu)
target_include_directories(triage_gpu PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:include>)
target_link_libraries(triage_gpu PUBLIC triage::core triage::platform_gl)
triage_warnings(triage_gpu)
