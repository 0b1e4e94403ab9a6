# The command-line programs. triage_cooklib holds the content tool's logic so that tests
# can drive it without a process.
add_library(triage_cooklib STATIC cook/image_import.cpp cook/pack_writer.cpp cook/obj_import.cpp cook/scene_cook.cpp cook/scene_json.cpp cook/builtin_scenes.cpp)
target_include_directories(triage_cooklib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/cook)
target_link_libraries(triage_cooklib
  PUBLIC triage::engine triage::platform triage::content
  PRIVATE PkgConfig::STB PkgConfig::TINYOBJ nlohmann_json::nlohmann_json ${TRIAGE_ZSTD_TARGET})
triage_warnings(triage_cooklib)

add_executable(triage-cook cook/main.cpp)
target_link_libraries(triage-cook PRIVATE triage_cooklib)
target_compile_definitions(triage-cook PRIVATE TRIAGE_DEFAULT_CONTENT_DIR="${PROJECT_SOURCE_DIR}/../shared/content")
triage_warnings(triage-cook)

# The renderer and the texture manager's GPU side, shared by triage-run and the GL tests.
add_library(triage_runlib STATIC run/contact_sheet.cpp run/scene_gpu.cpp run/streamer.cpp
  run/id_map.cpp run/residency.cpp run/compare.cpp run/report.cpp run/envmap_gpu.cpp
  run/envmap_control.cpp run/renderer.cpp)
# Its headers are internal (the public face is engine/include/triage/renderer.h).
target_include_directories(triage_runlib PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/run>)
target_link_libraries(triage_runlib PUBLIC triage::engine triage::platform PRIVATE nlohmann_json::nlohmann_json)
triage_warnings(triage_runlib)
add_executable(triage-run run/main.cpp)
target_link_libraries(triage-run PRIVATE triage_runlib nlohmann_json::nlohmann_json)
triage_warnings(triage-run)
