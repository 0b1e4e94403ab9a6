# triage::content — built-in content sources (procedural textures, later scenes). No GL.
add_library(triage_content STATIC src/procedural.cpp)
add_library(triage::content ALIAS triage_content)
target_include_directories(triage_content PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(triage_content PUBLIC triage::engine)
triage_warnings(triage_content)
