# triage::core — the engine's run-time core. No GL, no EGL, no OS calls: time, bytes and
# parallelism are injected (tools/check-layout.sh fails the build on a GL or EGL include).
triage_module(NAME core DIR ${CMAKE_CURRENT_SOURCE_DIR} SOURCES
  src/error.cpp
  src/engine_desc.cpp
  src/engine_core.cpp
  src/scheduler.cpp
  src/pack_reader.cpp
  src/pack_format.cpp
  src/color.cpp
  src/perception.cpp
  src/mesh.cpp
  src/camera_path.cpp
  src/culling.cpp
  src/gpu_memory.cpp
  src/allocator.cpp
  src/texture_manager.cpp
  src/residency_machine.cpp
  src/envmap.cpp
  src/view_latency.cpp
)
target_link_libraries(triage_core
  PUBLIC glm::glm
  PRIVATE ${TRIAGE_ZSTD_TARGET} PkgConfig::XXHASH)
