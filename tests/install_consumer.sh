#!/usr/bin/env bash
# Installs Triage into a temporary prefix and builds a separate consumer project against the
# installed package (find_package(triage)): examples/game_loop and the complete program of
# docs/api.md on triage::engine, and a content-pipeline program on triage::content. The first
# two then run headless on a freshly cooked pack. The consumer also cooks a pack of its own through
# triage_add_pack (the installed CMake function), and a rebuild re-cooks it only when an input changes.
#   tests/install_consumer.sh BUILD_DIR SOURCE_DIR
set -euo pipefail
build=$1
src=$2
tmp=$(mktemp -d /tmp/triage-install-XXXXXX)
trap 'rm -rf "$tmp"' EXIT
echo "== cmake --install $build --prefix $tmp/prefix"
cmake --install "$build" --prefix "$tmp/prefix" > "$tmp/install.log"
test -f "$tmp/prefix/lib/cmake/triage/triageConfig.cmake"
test -f "$tmp/prefix/include/triage/renderer.h"
mkdir -p "$tmp/consumer"
cp "$src/examples/game_loop/CMakeLists.txt" "$src/examples/game_loop/main.cpp" "$tmp/consumer/"
# The docs' example, exactly as printed: the first C++ block of docs/api.md.
awk '/^```cpp$/ { on = 1; next } /^```$/ { if (on) exit } on' "$src/docs/api.md" > "$tmp/consumer/api_example.cpp"
test -s "$tmp/consumer/api_example.cpp"
# A studio's own pipeline links triage::content alone (no GL): a texture's mip chain and its
# perception tables, from the installed headers.
cat > "$tmp/consumer/content_example.cpp" <<'CPP'
#include <cstdio>

#include "triage/content/elevation.h"
#include "triage/content/mip.h"

int main() {
  triage::content::ImageF image(64, 32);
  for (size_t i = 0; i < image.texels.size(); ++i) image.texels[i] = float(i % 7) / 7.0f;
  const auto chain = triage::content::build_mip_chain(image);
  std::printf("content: %zu levels, coarsest %ux%u\n", chain.size(), chain.back().width, chain.back().height);
  return chain.size() == 7 ? 0 : 1;
}
CPP
cat >> "$tmp/consumer/CMakeLists.txt" <<'CMAKE'
add_executable(api-example api_example.cpp)
target_link_libraries(api-example PRIVATE triage::engine)
add_executable(content-example content_example.cpp)
target_link_libraries(content-example PRIVATE triage::content)
CMAKE
# The consumer cooks its own pack as a build step: a scene with an image file of its own.
cp "$src/tests/golden/contact-64.png" "$tmp/consumer/wall.png"
sed 's|"wall_paper": {"procedural": "wallpaper", "size": 256, "seed": 2}|"wall_paper": {"file": "wall.png"}|' \
  "$src/content/scenes/example-room.json" > "$tmp/consumer/room.json"
grep -q '"file": "wall.png"' "$tmp/consumer/room.json"
cat >> "$tmp/consumer/CMakeLists.txt" <<'CMAKE'
triage_add_pack(NAME room_pack SCENE room.json OUTPUT cooked/room.pack CACHE ${CMAKE_BINARY_DIR}/cook-cache
                OPTIONS --radiosity-eps 2e-3 ALL)
CMAKE
echo "== configuring and building the consumer against the installed package"
cmake -S "$tmp/consumer" -B "$tmp/consumer/build" -G Ninja -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_PREFIX_PATH="$tmp/prefix" > "$tmp/configure.log" || { cat "$tmp/configure.log"; exit 1; }
cmake --build "$tmp/consumer/build" > "$tmp/build.log" || { cat "$tmp/build.log"; exit 1; }
echo "== the pack cooked by triage_add_pack, and re-cooked only when an input changes"
test -s "$tmp/consumer/build/cooked/room.pack"
grep -q "Cooking room_pack" "$tmp/build.log"
grep -q "wall.png" "$tmp/consumer/build/cooked/room.pack.d"
cmake --build "$tmp/consumer/build" > "$tmp/build2.log"
if grep -q "Cooking room_pack" "$tmp/build2.log"; then echo "re-cooked with nothing changed" >&2; exit 1; fi
cp "$tmp/consumer/build/cooked/room.pack" "$tmp/first.pack"
touch "$tmp/consumer/wall.png"
cmake --build "$tmp/consumer/build" > "$tmp/build3.log"
grep -q "Cooking room_pack" "$tmp/build3.log" || { echo "not re-cooked after wall.png changed" >&2; cat "$tmp/build3.log"; exit 1; }
# wall.png's bytes did not change: the re-cook read every step back from its cache, same pack.
grep -q "textures: 0 cooked, 3 from the cache" "$tmp/build3.log" || { echo "the re-cook did not use its cache" >&2; cat "$tmp/build3.log"; exit 1; }
grep -q "\[radiosity\] from the cache" "$tmp/build3.log"
cmp "$tmp/first.pack" "$tmp/consumer/build/cooked/room.pack"
"$tmp/prefix/bin/triage-cook" --info "$tmp/consumer/build/cooked/room.pack" | grep -q "wall_paper"
echo "== cooking a pack with the installed triage-cook"
"$tmp/prefix/bin/triage-cook" "$src/content/scenes/example-room.json" -o "$tmp/room.pack" --radiosity-eps 2e-3 \
  > "$tmp/cook.log" 2>&1 || { cat "$tmp/cook.log"; exit 1; }
echo "== running them headless"
"$tmp/consumer/build/triage-game-loop" "$tmp/room.pack" walk --pool-mib 2 --envmap-slots 1 --frames 61 | tee "$tmp/loop.log"
grep -q "done: 61 frames" "$tmp/loop.log"
grep -q " 0 budget violations" "$tmp/loop.log"
"$tmp/consumer/build/api-example" "$tmp/room.pack" | tee "$tmp/api.log"
grep -q "^90 frames; texture pool" "$tmp/api.log"
"$tmp/consumer/build/content-example" | tee "$tmp/content.log"
grep -q "^content: 7 levels, coarsest 1x1" "$tmp/content.log"
echo "consumer project OK"
