#!/usr/bin/env bash
# make sponza: cook the Dabrovic Sponza atrium (content/scenes/sponza.json, the model read from
# ../shared/content/dabrovic-sponza/ or $TRIAGE_CONTENT_DIR) and compare the texture policies
# along its `atrium` path with the pool at a quarter and at an eighth of its texture memory.
# Output in build/sponza/; docs/results.md shows what it gave.
set -euo pipefail
build=${1:-build}
out="$build/sponza"
content=${TRIAGE_CONTENT_DIR:-$(cd "$(dirname "$0")/.." && pwd)/../shared/content}
if [ ! -f "$content/dabrovic-sponza/sponza_lod.obj" ]; then
  echo "make sponza: no Sponza at $content/dabrovic-sponza (set TRIAGE_CONTENT_DIR)" >&2
  exit 1
fi
mkdir -p "$out"
start=$(date +%s)
w=${TRIAGE_SPONZA_WIDTH:-640} h=${TRIAGE_SPONZA_HEIGHT:-480} fps=${TRIAGE_SPONZA_FPS:-5}
echo "== cooking the Sponza atrium (12 852 triangles; sun, sky and the interior bounce) =="
"$build/bin/triage-cook" content/scenes/sponza.json -o "$out/sponza.pack" --content-dir "$content"
"$build/bin/triage-cook" --info "$out/sponza.pack"
for share in 0.25 0.125; do
  name=$([ "$share" = 0.25 ] && echo quarter || echo eighth)
  echo "== comparing the texture policies along the atrium path, pool: $share of the texture memory =="
  "$build/bin/triage-run" --compare --pack "$out/sponza.pack" --path atrium --width "$w" --height "$h" \
    --fps "$fps" --pool-fraction "$share" --out "$out/compare-$name"
done
echo "sponza output: $out/compare-quarter/report.html, $out/compare-eighth/report.html"
echo "sponza took $(( $(date +%s) - start )) s"
