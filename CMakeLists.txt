cmake_minimum_required(VERSION 3.25)
project(triage VERSION 0.1.0 LANGUAGES C CXX)

# Triage: perceptually-driven resource allocation for fixed-budget rendering.
# Modules and what each may use (docs/architecture.md; tools/check-layout.sh enforces it):
#   engine/core (triage::core: no GL, no OS calls)
#   platform    (triage::platform: clock, files, threads; triage::platform_gl: EGL + GLES 3)
#   engine/gpu  (triage::gpu: the frame loop on the GPU, the Renderer)   -> core, platform_gl
#   content     (triage::content: the cook pipeline)                     -> core, platform
#   tools       (the programs and the evaluation harness)                -> everything

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)

option(TRIAGE_WERROR "Treat warnings as errors on Triage's own code" ON)
option(TRIAGE_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(TRIAGE_TSAN "Build with ThreadSanitizer" OFF)
option(TRIAGE_BUILD_TESTS "Build the GoogleTest suites" ON)
# The environment hooks the tests simulate faults with (TRIAGE_FAIL_WRITE_AFTER: a full disk;
# TRIAGE_GL_NO_ASTC: a context without ASTC): compiled in only where the tests are built.
option(TRIAGE_TEST_HOOKS "Honour the tests' fault-simulating environment variables" ${TRIAGE_BUILD_TESTS})
if(TRIAGE_BUILD_TESTS AND NOT TRIAGE_TEST_HOOKS)
  message(FATAL_ERROR "TRIAGE_BUILD_TESTS needs TRIAGE_TEST_HOOKS: the tests simulate faults through them")
endif()
option(TRIAGE_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)
option(TRIAGE_FUZZ "Build the libFuzzer targets (clang) instead of their replay drivers" OFF)

include(cmake/TriageDependencies.cmake)
include(cmake/TriageWarnings.cmake)
include(cmake/TriageModule.cmake)

if(TRIAGE_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
if(TRIAGE_TSAN)
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer)
  add_link_options(-fsanitize=thread)
endif()
if(TRIAGE_FUZZ)  # every library instrumented for coverage; the targets link libFuzzer's main
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer
                      -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

# The layout's rules, checked on every build (and by make lint): the engine core includes no
# GL or EGL header, engine/ nothing from content/ or tools/, content/ nothing of GL or tools/.
add_custom_target(check_layout ALL
  COMMAND bash ${PROJECT_SOURCE_DIR}/tools/check-layout.sh ${PROJECT_SOURCE_DIR}
  COMMENT "Checking the module layout (tools/check-layout.sh)" VERBATIM)

add_subdirectory(engine)
add_subdirectory(platform)
add_subdirectory(content)
add_subdirectory(tools)

# The library a game links (docs/api.md): core, platform and the GPU side. Installed as
# triage::engine with headers and a CMake package config (find_package(triage)).
add_library(triage_engine INTERFACE)
add_library(triage::engine ALIAS triage_engine)
target_link_libraries(triage_engine INTERFACE triage::core triage::platform triage::platform_gl triage::gpu)
add_executable(triage-game-loop examples/game_loop/main.cpp)
target_link_libraries(triage-game-loop PRIVATE triage::engine PkgConfig::SDL2)
target_compile_definitions(triage-game-loop PRIVATE TRIAGE_GAME_LOOP_WINDOW=1)
triage_warnings(triage-game-loop)

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
# The installed package's components follow the folders: triage::core, triage::gpu,
# triage::platform, triage::platform_gl, triage::engine (a game) and triage::content (a
# studio's own pipeline).
set_target_properties(triage_core PROPERTIES EXPORT_NAME core)
set_target_properties(triage_gpu PROPERTIES EXPORT_NAME gpu)
set_target_properties(triage_platform PROPERTIES EXPORT_NAME platform)
set_target_properties(triage_platform_gl PROPERTIES EXPORT_NAME platform_gl)
set_target_properties(triage_engine PROPERTIES EXPORT_NAME engine)
set_target_properties(triage_content PROPERTIES EXPORT_NAME content)
install(TARGETS triage_core triage_gpu triage_platform triage_platform_gl triage_engine triage_content
        EXPORT triageTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY engine/core/include/ engine/gpu/include/ platform/include/ content/include/
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT triageTargets NAMESPACE triage:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/triage)
configure_package_config_file(cmake/triageConfig.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/triageConfig.cmake
                              INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/triage
                              PATH_VARS CMAKE_INSTALL_BINDIR)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/triageConfigVersion.cmake
                                 COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/triageConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/triageConfigVersion.cmake
              cmake/triageCook.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/triage)
install(TARGETS triage-cook triage-run triage-view triage-game-loop RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

if(TRIAGE_BUILD_TESTS OR TRIAGE_FUZZ)
  enable_testing()
endif()
if(TRIAGE_BUILD_TESTS)
  add_subdirectory(tests)
elseif(TRIAGE_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
