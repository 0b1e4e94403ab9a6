# platform/: what the operating system and the GL driver provide, in two targets.
#   triage::platform     clock, files (pread source, atomic writes), PNG output, threads.
#                        No GL: the content pipeline links it.
#   triage::platform_gl  headless EGL + GLES 3 context, checked GL calls, render targets and
#                        texture storage. The engine's GPU side links it.
triage_module(NAME platform DIR ${CMAKE_CURRENT_SOURCE_DIR} SOURCES
  src/clock.cpp
  src/file.cpp
  src/png.cpp
  src/threads.cpp
)
target_link_libraries(triage_platform
  PUBLIC triage::core
  PRIVATE PkgConfig::STB Threads::Threads)
# The tests' fault hooks (top-level TRIAGE_TEST_HOOKS): absent from a build without the tests.
target_compile_definitions(triage_platform PRIVATE TRIAGE_TEST_HOOKS=$<BOOL:${TRIAGE_TEST_HOOKS}>)

triage_module(NAME platform_gl SOURCES
  src/egl_context.cpp
  src/gl.cpp
)
target_link_libraries(triage_platform_gl PUBLIC triage::platform PkgConfig::EGL PkgConfig::GLESV2)
target_compile_definitions(triage_platform_gl PRIVATE TRIAGE_TEST_HOOKS=$<BOOL:${TRIAGE_TEST_HOOKS}>)
