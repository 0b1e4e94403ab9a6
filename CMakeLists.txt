cmake_minimum_required(VERSION 3.25)
project(triage VERSION 0.1.0 LANGUAGES C CXX)

# Triage: perceptually-driven resource allocation for fixed-budget rendering.
# Module dependency rules (docs/architecture.md):
#   engine (core: no GL, no OS calls)  <-  platform (EGL/GLES, clock, files)  <-  tools
#   content (built-in procedural sources) depends on engine only.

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
option(TRIAGE_BUILD_TESTS "Build the GoogleTest suites" ON)
option(TRIAGE_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)

include(cmake/TriageDependencies.cmake)
include(cmake/TriageWarnings.cmake)

if(TRIAGE_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

add_subdirectory(engine)
add_subdirectory(platform)
add_subdirectory(content)
add_subdirectory(tools)

if(TRIAGE_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
