# triage_add_pack: cooking a pack as a build step of the game's own CMake project
# (docs/cooking.md). Installed with the package; find_package(triage) includes it.
#
#   triage_add_pack(NAME <target> SCENE <scene.json | model.obj | builtin:NAME> OUTPUT <pack>
#                   [CONTENT_DIR <dir>] [CACHE <dir>] [OPTIONS <triage-cook options>...] [ALL])
#
# A custom command runs the installed triage-cook with --depfile, so the build knows every
# file the scene pulls in (the scene file, OBJ, MTL, images): it re-cooks the pack when one of
# them, the options or triage-cook itself changes, and not otherwise. Several packs cook in
# parallel as any build steps do (each cook also uses every core for its own work).
# CACHE (or the variable TRIAGE_COOK_CACHE for every call) is the cook's per-asset cache
# (triage-cook --cache): a re-cook reads back each texture and the radiosity whose inputs did
# not change. Without either, the cook still honours a TRIAGE_COOK_CACHE environment variable.
# <target> is a custom target that depends on the pack (built by default with ALL).
function(triage_add_pack)
  cmake_parse_arguments(PARSE_ARGV 0 P "ALL" "NAME;SCENE;OUTPUT;CONTENT_DIR;CACHE" "OPTIONS")
  if(NOT P_NAME OR NOT P_SCENE OR NOT P_OUTPUT)
    message(FATAL_ERROR "triage_add_pack: NAME, SCENE and OUTPUT are required")
  endif()
  if(NOT TRIAGE_COOK_EXECUTABLE)
    message(FATAL_ERROR "triage_add_pack: TRIAGE_COOK_EXECUTABLE is not set (find_package(triage) sets it)")
  endif()
  set(out "${P_OUTPUT}")
  if(NOT IS_ABSOLUTE "${out}")
    set(out "${CMAKE_CURRENT_BINARY_DIR}/${out}")
  endif()
  set(scene "${P_SCENE}")
  set(scene_dep "")
  if(NOT scene MATCHES "^builtin:")
    if(NOT IS_ABSOLUTE "${scene}")
      set(scene "${CMAKE_CURRENT_SOURCE_DIR}/${scene}")
    endif()
    set(scene_dep "${scene}")
  endif()
  set(content "")
  if(P_CONTENT_DIR)
    set(content --content-dir "${P_CONTENT_DIR}")
  endif()
  set(cache "")
  if(P_CACHE)
    set(cache --cache "${P_CACHE}")
  elseif(TRIAGE_COOK_CACHE)
    set(cache --cache "${TRIAGE_COOK_CACHE}")
  endif()
  add_custom_command(
    OUTPUT "${out}"
    COMMAND "${TRIAGE_COOK_EXECUTABLE}" "${scene}" -o "${out}" --depfile "${out}.d" ${content} ${cache} ${P_OPTIONS}
    DEPENDS ${scene_dep} "${TRIAGE_COOK_EXECUTABLE}"
    DEPFILE "${out}.d"
    COMMENT "Cooking ${P_NAME}: ${P_SCENE}"
    VERBATIM)
  set(all "")
  if(P_ALL)
    set(all ALL)
  endif()
  add_custom_target(${P_NAME} ${all} DEPENDS "${out}")
endfunction()
