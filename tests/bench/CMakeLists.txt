# Google Benchmark programs: targets measured in timed runs, never asserted in unit tests.
# `make bench` runs them all and keeps JSON results in build/bench/.
function(triage_bench name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE triage_content triage_platform_gl benchmark::benchmark)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/tests)
  target_compile_definitions(${name} PRIVATE TRIAGE_SHARED_CONTENT_DIR="${PROJECT_SOURCE_DIR}/../shared/content")
  triage_warnings(${name})
  # Smoke run in ctest (one short repetition) so a broken benchmark is caught; timings from
  # `make bench` only.
  add_test(NAME ${name}.smoke COMMAND ${name} --benchmark_min_time=0.001 --benchmark_repetitions=1)
  set_tests_properties(${name}.smoke PROPERTIES LABELS "bench;slow" TIMEOUT 300)
endfunction()

triage_bench(bench_perception bench_perception.cpp)
triage_bench(bench_radiosity bench_radiosity.cpp)
triage_bench(bench_allocator bench_allocator.cpp)
target_link_libraries(bench_allocator PRIVATE triage::content)
