#!/usr/bin/env bash
# make demo: cook the built-in content, render it headless, and run the comparisons of the
# texture policies on the gallery and of the environment maps on the chess room, with their
# reports. Output in build/demo/.
set -euo pipefail
build=${1:-build}
out="$build/demo"
mkdir -p "$out"
start=$(date +%s)
echo "== cooking the built-in textures (512 and 1024 texels) =="
"$build/bin/triage-cook" builtin:textures --size 512 -o "$out/textures-512.pack"
"$build/bin/triage-cook" builtin:textures --size 1024 -o "$out/textures-1024.pack"
"$build/bin/triage-cook" --info "$out/textures-1024.pack"
echo "== rendering headless =="
"$build/bin/triage-run" --pack "$out/textures-1024.pack" --out "$out" --width 1280 --height 960 --image contact.png
echo "== cooking the built-in cornell scene (hierarchical radiosity, ~40 000 elements) =="
"$build/bin/triage-cook" builtin:cornell -o "$out/cornell.pack" --elements 10000 --criterion perceptual
"$build/bin/triage-cook" --mesh-stats "$out/cornell.pack"
echo "== rendering the radiosity mesh headless =="
"$build/bin/triage-run" --pack "$out/cornell.pack" --out "$out/cornell" --width 800 --height 600
echo "== the perceptual and photometric meshes at 2 000, 5 000 and 10 000 elements against the full solution =="
"$build/bin/triage-run" --pack "$out/cornell.pack" --mesh-compare 2000,5000,10000 --width 512 --height 384 \
  --out "$out/cornell-criteria"
echo "== cooking the built-in gallery (4 rooms, 49 textures, radiosity) =="
"$build/bin/triage-cook" builtin:gallery -o "$out/gallery.pack"
w=${TRIAGE_DEMO_WIDTH:-640} h=${TRIAGE_DEMO_HEIGHT:-480} fps=${TRIAGE_DEMO_FPS:-10}
echo "== comparing the texture policies along the gallery walk, pool: a quarter of its texture memory =="
"$build/bin/triage-run" --compare --pack "$out/gallery.pack" --path walk --width "$w" --height "$h" --fps "$fps" \
  --out "$out/compare"
echo "== the same with a 4 MiB pool, where the views' visible levels overflow it =="
"$build/bin/triage-run" --compare --pack "$out/gallery.pack" --path walk --width "$w" --height "$h" --fps "$fps" \
  --texture-pool-mib 4 --out "$out/compare-4mib"
echo "== cooking the built-in chess room (35 glossy objects) =="
"$build/bin/triage-cook" builtin:chess -o "$out/chess.pack"
echo "== environment maps along the chess orbit: 8 slots for 35 glossy objects, refresh held to 40 ms a frame =="
"$build/bin/triage-run" --compare --pack "$out/chess.pack" --path orbit --width "$w" --height "$h" --fps 5 \
  --target-ms 40 --out "$out/compare-chess"
echo "demo output: $out/contact.png (textures), $out/cornell/mesh.png (radiosity),"
echo "             $out/cornell-criteria/report.html (the mesh's two collapse orders measured),"
echo "             $out/compare/report.html and $out/compare-4mib/report.html (the texture comparisons),"
echo "             $out/compare-chess/report.html (environment maps, Figure 16)"
echo "demo took $(( $(date +%s) - start )) s"
