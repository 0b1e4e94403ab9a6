# tools/: the programs only, and the evaluation harness they share with the tests.
#   eval/  triage_eval  comparison of the policies against the gold standard, the HTML
#                       report, the contact sheet (not installed: not part of a game)
#   cook/  triage-cook  the content tool, on triage::content alone: no GL (--criterion auto
#                       runs triage-run --pick-criterion, another process, to render the mesh)
#   run/   triage-run   the headless runner, on triage::engine and eval/
add_library(triage_eval STATIC eval/contact_sheet.cpp eval/compare.cpp eval/mesh_compare.cpp eval/report.cpp)
target_include_directories(triage_eval PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(triage_eval PUBLIC triage::gpu triage::content PRIVATE nlohmann_json::nlohmann_json)
triage_warnings(triage_eval)

add_executable(triage-cook cook/main.cpp)
target_link_libraries(triage-cook PRIVATE triage::content nlohmann_json::nlohmann_json)
target_compile_definitions(triage-cook PRIVATE TRIAGE_DEFAULT_CONTENT_DIR="${PROJECT_SOURCE_DIR}/../shared/content"
                                           TRIAGE_VERSION="${PROJECT_VERSION}")
triage_warnings(triage-cook)

add_executable(triage-run run/main.cpp)
target_link_libraries(triage-run PRIVATE triage_eval nlohmann_json::nlohmann_json)
triage_warnings(triage-run)

# view/  triage-view  the windowed viewer (SDL2), on triage::engine (docs/viewer.md)
add_executable(triage-view view/main.cpp)
target_link_libraries(triage-view PRIVATE triage::gpu PkgConfig::SDL2 nlohmann_json::nlohmann_json)
triage_warnings(triage-view)
