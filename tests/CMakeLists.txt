include(GoogleTest)

add_library(triage_test_support STATIC support/alloc_counter.cpp)
target_include_directories(triage_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})

function(triage_test name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE triage_content triage_platform_gl triage_test_support GTest::gtest_main PkgConfig::STB)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  triage_warnings(${name})
  # One label per program; the full-size Cornell run is labelled `slow` (the debug
  # preset excludes it). gtest_discover_tests cannot pass a list here.
  set(label ${name})
  if(name STREQUAL "test_cornell" OR name STREQUAL "test_builtin_scenes" OR name STREQUAL "test_sponza")
    set(label slow)
  elseif(name STREQUAL "test_mesh_criterion" OR name STREQUAL "test_judge_real")
    # Measurements that take minutes: image quality of full-size cooks (the Sponza's 57 779
    # leaves; the same code runs under the sanitizers in RunCli.MeshCompare*) and the tables
    # judged by Butteraugli on the shared textures. `make measure` runs them (ctest --preset
    # measure); `make test` leaves them out.
    set(label measure)
  elseif(name STREQUAL "test_soak")
    set(label soak)
  endif()
  if(DEFINED setup_case_${name})
    # The suite's shared set-up (support/shared_run.h) runs first, in its own case, as a ctest
    # fixture: the other cases start once it is done (ctest runs other programs' tests
    # meanwhile) and read what it made, instead of waiting on its lock in a ctest slot. Its
    # COST starts it among the first (a clean build has no cost data to order by).
    set(setup ${setup_case_${name}})
    add_test(NAME ${setup} COMMAND ${name} --gtest_filter=${setup})
    set_tests_properties(${setup} PROPERTIES LABELS ${label} FIXTURES_SETUP ${name} COST 1000)
    gtest_discover_tests(${name} TEST_FILTER -${setup} DISCOVERY_TIMEOUT 60
                         PROPERTIES LABELS ${label} FIXTURES_REQUIRED ${name})
  else()
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS ${label})
  endif()
endfunction()
# The case that makes a suite's shared set-up, per program (triage_test above).
set(setup_case_test_builtin_scenes Builtin.EveryBuiltInSceneCooks)
set(setup_case_test_sponza Sponza.CooksWithRaysSunAndSkyAndShowsItsProgress)
set(setup_case_test_report Report.SummaryHasAnObjectPerPolicyWithTheContractedFields)
set(setup_case_test_residency Residency.IdMapLevelsMatchTheAnalyticLevelOfAFrontoParallelWall)

triage_test(test_core test_core.cpp)
triage_test(test_alloc test_alloc.cpp)
triage_test(test_mip test_mip.cpp)
triage_test(test_pack test_pack.cpp)
triage_test(test_gl test_gl.cpp)
triage_test(test_cli test_cli.cpp)
target_compile_definitions(test_cli PRIVATE TRIAGE_BIN_DIR="$<TARGET_FILE_DIR:triage-cook>" TRIAGE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(test_cli triage-cook triage-run)
target_link_libraries(test_cli PRIVATE nlohmann_json::nlohmann_json triage::gpu)
add_dependencies(test_cli triage-view triage-game-loop)
triage_test(test_cook_cache test_cook_cache.cpp)
triage_test(test_perception test_perception.cpp)
triage_test(test_judge test_judge.cpp)
triage_test(test_judge_real test_judge_real.cpp)
target_compile_definitions(test_judge_real PRIVATE TRIAGE_BIN_DIR="$<TARGET_FILE_DIR:triage-cook>"
                           TRIAGE_BUILD_DIR="${CMAKE_BINARY_DIR}" TRIAGE_SHARED_CONTENT_DIR="${PROJECT_SOURCE_DIR}/../shared/content")
add_dependencies(test_judge_real triage-cook)
target_link_libraries(test_judge_real PRIVATE nlohmann_json::nlohmann_json)
triage_test(test_real_content test_real_content.cpp)
target_compile_definitions(test_real_content PRIVATE TRIAGE_SHARED_CONTENT_DIR="${PROJECT_SOURCE_DIR}/../shared/content")

if(TRIAGE_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
triage_test(test_radiosity test_radiosity.cpp)
target_compile_definitions(test_radiosity PRIVATE TRIAGE_SHARED_CONTENT_DIR="${PROJECT_SOURCE_DIR}/../shared/content")
triage_test(test_cornell test_cornell.cpp)
target_compile_definitions(test_cornell PRIVATE TRIAGE_SHARED_CONTENT_DIR="${PROJECT_SOURCE_DIR}/../shared/content")
triage_test(test_large_scenes test_large_scenes.cpp)
target_compile_definitions(test_large_scenes PRIVATE TRIAGE_BIN_DIR="$<TARGET_FILE_DIR:triage-cook>")
triage_test(test_sponza test_sponza.cpp)
target_compile_definitions(test_sponza PRIVATE TRIAGE_BIN_DIR="$<TARGET_FILE_DIR:triage-cook>"
  TRIAGE_SOURCE_DIR="${PROJECT_SOURCE_DIR}" TRIAGE_SHARED_CONTENT_DIR="${PROJECT_SOURCE_DIR}/../shared/content")
add_dependencies(test_sponza triage-cook triage-run)
triage_test(test_mesh_criterion test_mesh_criterion.cpp)
target_compile_definitions(test_mesh_criterion PRIVATE TRIAGE_BIN_DIR="$<TARGET_FILE_DIR:triage-cook>"
  TRIAGE_SOURCE_DIR="${PROJECT_SOURCE_DIR}" TRIAGE_SHARED_CONTENT_DIR="${PROJECT_SOURCE_DIR}/../shared/content")
add_dependencies(test_mesh_criterion triage-cook triage-run)
triage_test(test_viewer test_viewer.cpp)
target_compile_definitions(test_viewer PRIVATE TRIAGE_BIN_DIR="$<TARGET_FILE_DIR:triage-cook>"
  TRIAGE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(test_viewer triage-cook triage-run triage-view triage-game-loop)
triage_test(test_scene test_scene.cpp)
target_compile_definitions(test_scene PRIVATE TRIAGE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
triage_test(test_culling test_culling.cpp)
triage_test(test_allocator test_allocator.cpp)
triage_test(test_texture_manager test_texture_manager.cpp)
# The residency state machine: linked against the core alone (no GL, no context).
add_executable(test_residency_machine test_residency_machine.cpp)
target_link_libraries(test_residency_machine PRIVATE triage_core GTest::gtest_main)
triage_warnings(test_residency_machine)
gtest_discover_tests(test_residency_machine DISCOVERY_TIMEOUT 60 PROPERTIES LABELS test_residency_machine)

add_executable(test_view_latency test_view_latency.cpp)
target_link_libraries(test_view_latency PRIVATE triage_core GTest::gtest_main)
triage_warnings(test_view_latency)
gtest_discover_tests(test_view_latency DISCOVERY_TIMEOUT 60 PROPERTIES LABELS test_view_latency)
triage_test(test_metrics test_metrics.cpp)
triage_test(test_envmap test_envmap.cpp)
triage_test(test_envmap_gl test_envmap_gl.cpp)
target_link_libraries(test_envmap_gl PRIVATE triage_gpu)
target_compile_definitions(test_envmap_gl PRIVATE TRIAGE_BIN_DIR="$<TARGET_FILE_DIR:triage-cook>"
  TRIAGE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(test_envmap_gl triage-cook)
target_link_libraries(test_envmap PRIVATE triage::content)
triage_test(test_report test_report.cpp)
target_compile_definitions(test_report PRIVATE TRIAGE_BIN_DIR="$<TARGET_FILE_DIR:triage-cook>" TRIAGE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(test_report triage-cook triage-run)
triage_test(test_streaming test_streaming.cpp)
target_link_libraries(test_streaming PRIVATE triage_gpu)
triage_test(test_residency test_residency.cpp)
target_link_libraries(test_residency PRIVATE triage_gpu)
target_compile_definitions(test_residency PRIVATE TRIAGE_BIN_DIR="$<TARGET_FILE_DIR:triage-cook>")
add_dependencies(test_residency triage-cook)
target_link_libraries(test_texture_manager PRIVATE triage::content)
triage_test(test_builtin_scenes test_builtin_scenes.cpp)
target_compile_definitions(test_builtin_scenes PRIVATE TRIAGE_BIN_DIR="$<TARGET_FILE_DIR:triage-cook>")
add_dependencies(test_builtin_scenes triage-cook triage-run)
target_link_libraries(test_builtin_scenes PRIVATE triage_gpu)
triage_test(test_golden test_golden.cpp)
target_compile_definitions(test_golden PRIVATE TRIAGE_BIN_DIR="$<TARGET_FILE_DIR:triage-cook>"
  TRIAGE_SOURCE_DIR="${PROJECT_SOURCE_DIR}" TRIAGE_BINARY_DIR="${CMAKE_CURRENT_BINARY_DIR}")
add_dependencies(test_golden triage-cook triage-run)
triage_test(test_api test_api.cpp)
target_link_libraries(test_api PRIVATE triage_engine)
target_compile_definitions(test_api PRIVATE TRIAGE_BIN_DIR="$<TARGET_FILE_DIR:triage-cook>"
  TRIAGE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(test_api triage-cook)
# The installed package, consumed by a separate project (labelled install: it configures and
# builds a second CMake project, and the sanitizer builds cannot link an unsanitized one).
add_test(NAME Install.ConsumerProjectBuildsAndRunsHeadless
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/install_consumer.sh ${CMAKE_BINARY_DIR} ${PROJECT_SOURCE_DIR})
set_tests_properties(Install.ConsumerProjectBuildsAndRunsHeadless PROPERTIES LABELS install TIMEOUT 600)
add_test(NAME Install.ABuildWithoutTheTestsHasNoFaultHooks
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/no_test_hooks.sh ${CMAKE_BINARY_DIR} ${PROJECT_SOURCE_DIR})
set_tests_properties(Install.ABuildWithoutTheTestsHasNoFaultHooks PROPERTIES LABELS install TIMEOUT 600)
add_subdirectory(fuzz)
triage_test(test_robustness test_robustness.cpp)
target_compile_definitions(test_robustness PRIVATE TRIAGE_BIN_DIR="$<TARGET_FILE_DIR:triage-cook>"
  TRIAGE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(test_robustness triage-cook triage-run)
triage_test(test_soak test_soak.cpp)
target_link_libraries(test_soak PRIVATE triage_gpu)
target_compile_definitions(test_soak PRIVATE TRIAGE_BIN_DIR="$<TARGET_FILE_DIR:triage-cook>")
add_dependencies(test_soak triage-cook)
# The layout's include rules: tools/check-layout.sh run as the tools are (TRIAGE_BIN_DIR); and
# the built programs' libraries (TRIAGE_PROGRAM_DIR: the cook links no GL).
triage_test(test_layout test_layout.cpp)
target_compile_definitions(test_layout PRIVATE TRIAGE_BIN_DIR="${PROJECT_SOURCE_DIR}/tools"
  TRIAGE_SOURCE_DIR="${PROJECT_SOURCE_DIR}" TRIAGE_PROGRAM_DIR="$<TARGET_FILE_DIR:triage-cook>")
add_dependencies(test_layout triage-cook triage-run)
