#!/usr/bin/env bash
# Regenerates the golden images in tests/golden/ with the current build (review the
# pictures before committing them: they are what the golden-image test holds us to).
set -euo pipefail
build=${1:-build}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
"$build/bin/triage-cook" content/scenes/example-room.json -o "$tmp/room.pack" --radiosity-eps 2e-3 2>/dev/null
for t in 0 4 8; do
  "$build/bin/triage-run" --pack "$tmp/room.pack" --path walk --time $t --width 160 --height 120 \
    --out "$tmp" --image "room-t$t.png" >/dev/null
  cp "$tmp/room-t$t.png" "tests/golden/room-t$t.png"
done
"$build/bin/triage-cook" content/scenes/spheres.json -o "$tmp/spheres.pack" 2>/dev/null
"$build/bin/triage-run" --pack "$tmp/spheres.pack" --path view --time 0 --width 160 --height 120 \
  --out "$tmp" --image spheres.png >/dev/null
cp "$tmp/spheres.png" tests/golden/spheres.png
"$build/bin/triage-cook" builtin:textures --size 64 -o "$tmp/tex.pack" 2>/dev/null
"$build/bin/triage-run" --pack "$tmp/tex.pack" --width 256 --height 192 --out "$tmp" --image contact-64.png >/dev/null
cp "$tmp/contact-64.png" tests/golden/contact-64.png
echo "updated: $(ls tests/golden)"
