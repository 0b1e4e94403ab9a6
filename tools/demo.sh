#!/usr/bin/env bash
# make demo: cook the built-in content and render it headless. Output in build/demo/.
set -euo pipefail
build=${1:-build}
out="$build/demo"
mkdir -p "$out"
echo "== cooking the built-in textures (512 and 1024 texels) =="
"$build/bin/triage-cook" builtin:textures --size 512 -o "$out/textures-512.pack"
"$build/bin/triage-cook" builtin:textures --size 1024 -o "$out/textures-1024.pack"
"$build/bin/triage-cook" --info "$out/textures-1024.pack"
echo "== rendering headless =="
"$build/bin/triage-run" --pack "$out/textures-1024.pack" --out "$out" --width 1280 --height 960
echo "demo output: $out/contact.png, $out/summary.json"
