# triage::platform — EGL/GLES 3 and OS services (clock, files, PNG). Depends on the core.
add_library(triage_platform STATIC
  src/clock.cpp
  src/file.cpp
  src/egl_context.cpp
  src/gl.cpp
  src/png.cpp
  src/threads.cpp
)
add_library(triage::platform ALIAS triage_platform)
target_include_directories(triage_platform PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:include>)
target_link_libraries(triage_platform
  PUBLIC triage::engine PkgConfig::EGL PkgConfig::GLESV2
  PRIVATE PkgConfig::STB Threads::Threads)
triage_warnings(triage_platform)
