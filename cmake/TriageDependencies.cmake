# Every dependency is a Debian package found on the system; nothing is vendored or
# downloaded. tools/setup-deps.sh installs the packages named here.
find_package(PkgConfig REQUIRED)
find_package(glm REQUIRED)                    # libglm-dev
find_package(nlohmann_json 3 REQUIRED)        # nlohmann-json3-dev
find_package(zstd REQUIRED)                   # libzstd-dev
find_package(astcenc REQUIRED)                # libastcenc-dev: ARM's ASTC encoder (the cook)
find_package(embree 3 REQUIRED)               # libembree-dev: Intel Embree, the cook's ray casting
pkg_check_modules(STB REQUIRED IMPORTED_TARGET stb)          # libstb-dev
pkg_check_modules(XXHASH REQUIRED IMPORTED_TARGET libxxhash) # libxxhash-dev
pkg_check_modules(EGL REQUIRED IMPORTED_TARGET egl)          # libegl-dev
pkg_check_modules(GLESV2 REQUIRED IMPORTED_TARGET glesv2)    # libgles-dev
pkg_check_modules(TINYOBJ REQUIRED IMPORTED_TARGET tinyobjloader)  # libtinyobjloader-dev
pkg_check_modules(SDL2 REQUIRED IMPORTED_TARGET sdl2)        # libsdl2-dev: triage-view's window
# libjxl-dev 0.7: Butteraugli's C API (jxl/butteraugli.h) and its thread runner, the evaluation's judge
pkg_check_modules(JXL REQUIRED IMPORTED_TARGET libjxl libjxl_threads)
find_package(Threads REQUIRED)

if(TARGET zstd::libzstd_shared)
  set(TRIAGE_ZSTD_TARGET zstd::libzstd_shared)
else()
  set(TRIAGE_ZSTD_TARGET zstd::libzstd_static)
endif()

if(TRIAGE_BUILD_TESTS)
  find_package(GTest REQUIRED)                # libgtest-dev
endif()
if(TRIAGE_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)            # libbenchmark-dev
endif()
