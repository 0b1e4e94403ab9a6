# engine/: the run time a game links (docs/architecture.md).
#   core/  triage::core  memory, budgets, errors, the pack reader, the perception the frame
#                        needs, the allocator, texture-manager decisions, env-map ranking,
#                        load-time element choice. No GL, no EGL, no OS calls.
#   gpu/   triage::gpu   everything the frame loop runs on the GPU, and triage/renderer.h.
# triage::engine (the top-level CMakeLists.txt) is both, with the platform layer.
add_subdirectory(core)
add_subdirectory(gpu)
