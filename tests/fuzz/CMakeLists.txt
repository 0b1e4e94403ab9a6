# Fuzz targets (docs/robustness.md). With TRIAGE_FUZZ (the `fuzz` preset, clang) they link
# libFuzzer; in every other build each links a replay driver and runs over its seed corpus
# and kept regression inputs as an ordinary test.
set(TRIAGE_FUZZ_TARGETS pack scene obj image)
foreach(t ${TRIAGE_FUZZ_TARGETS})
  if(TRIAGE_FUZZ)
    add_executable(fuzz_${t} fuzz_${t}.cpp)
    target_link_options(fuzz_${t} PRIVATE -fsanitize=fuzzer)
  else()
    add_executable(fuzz_${t} fuzz_${t}.cpp replay_main.cpp)
    add_test(NAME Fuzz.${t}.SeedsAndRegressionsReplay
             COMMAND fuzz_${t} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${t} ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${t})
    set_tests_properties(Fuzz.${t}.SeedsAndRegressionsReplay PROPERTIES LABELS fuzz)
  endif()
  target_link_libraries(fuzz_${t} PRIVATE triage_content)
  triage_warnings(fuzz_${t})
endforeach()
