# triage::engine — the core: allocator, metrics, radiosity, pack loading. No GL, no OS calls.
add_library(triage_engine STATIC
  src/error.cpp
  src/engine_desc.cpp
  src/engine_core.cpp
  src/scheduler.cpp
  src/pack_reader.cpp
  src/color.cpp
  src/image.cpp
  src/mip.cpp
  src/perception.cpp
  src/elevation.cpp
  src/radiosity.cpp
  src/simplify.cpp
  src/camera_path.cpp
  src/culling.cpp
  src/allocator.cpp
  src/texture_manager.cpp
  src/image_metrics.cpp
  src/envmap.cpp
)
add_library(triage::engine ALIAS triage_engine)
target_include_directories(triage_engine PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:include>)
target_link_libraries(triage_engine
  PUBLIC glm::glm
  PRIVATE ${TRIAGE_ZSTD_TARGET} PkgConfig::XXHASH)
triage_warnings(triage_engine)
