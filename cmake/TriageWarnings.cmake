# Strict warnings for Triage's own targets only (third-party headers are system includes).
function(triage_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wshadow
    -Wnon-virtual-dtor -Woverloaded-virtual -Wcast-align)
  if(TRIAGE_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
endfunction()
