# platform/: what the operating system and the GL driver provide, in two targets.
#   triage::platform     clock, files (pread source, atomic writes), PNG output, threads.
#                        No GL: the content pipeline links it.
#   triage::platform_gl  headless EGL + GLES 3 context, checked GL calls, render targets and
#                        texture storage. The engine's GPU side links it.
add_library(triage_platform STATIC
  src/clock.cpp
  src/file.cpp
  src/png.cpp
  src/threads.cpp
)
add_library(triage::platform ALIAS triage_platform)
target_include_directories(triage_platform PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:include>)
target_link_libraries(triage_platform
  PUBLIC triage::core
  PRIVATE PkgConfig::STB Threads::Threads)
triage_warnings(triage_platform)

add_library(triage_platform_gl STATIC
  src/egl_context.cpp
  src/gl.cpp
)
add_library(triage::platform_gl ALIAS triage_platform_gl)
target_link_libraries(triage_platform_gl PUBLIC triage::platform PkgConfig::EGL PkgConfig::GLESV2)
triage_warnings(triage_platform_gl)
