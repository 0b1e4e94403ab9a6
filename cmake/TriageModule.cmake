# One of Triage's module libraries (docs/architecture.md): a static library `triage_<name>`,
# its alias `triage::<name>` (the installed component's name), its public headers in
# `<module dir>/include` (installed under include/), strict warnings.
#   triage_module(NAME name DIR dir SOURCES src...)
function(triage_module)
  cmake_parse_arguments(M "" "NAME;DIR" "SOURCES" ${ARGN})
  add_library(triage_${M_NAME} STATIC ${M_SOURCES})
  add_library(triage::${M_NAME} ALIAS triage_${M_NAME})
  if(M_DIR)
    target_include_directories(triage_${M_NAME} PUBLIC
      $<BUILD_INTERFACE:${M_DIR}/include>
      $<INSTALL_INTERFACE:include>)
  endif()
  triage_warnings(triage_${M_NAME})
endfunction()
