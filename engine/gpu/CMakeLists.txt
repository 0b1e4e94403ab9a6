# triage::gpu — the engine's GPU side: scene drawing, the TextureIDMap pass, the texture
# streamer, the residency controller, env-map capture, prefilter and control, and the public
# Renderer (triage/renderer.h) on one gpu::Runtime (triage/gpu/runtime.h). Its headers are triage/gpu/*.h.
triage_module(NAME gpu DIR ${CMAKE_CURRENT_SOURCE_DIR} SOURCES
  src/scene_gpu.cpp
  src/streamer.cpp
  src/stream_io.cpp
  src/gl_uploader.cpp
  src/id_map.cpp
  src/residency.cpp
  src/envmap_gpu.cpp
  src/envmap_control.cpp
  src/renderer.cpp
  src/runtime.cpp
  src/hud.cpp
  src/gl_formats.cpp
  src/options.cpp
)
target_link_libraries(triage_gpu PUBLIC triage::core triage::platform_gl PRIVATE Threads::Threads PkgConfig::STB)
