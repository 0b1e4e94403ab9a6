#!/usr/bin/env bash
# The module layout's include rules (docs/architecture.md), checked on every build (the
# check_layout target) and by `make lint`:
#   engine/core  no GL, EGL or KHR header and nothing of the platform layer (no OS calls)
#   engine/      nothing from content/ or tools/
#   content/     no GL, EGL or KHR header, nothing of the GL platform or the engine's GPU side,
#                nothing from tools/
#   platform/    nothing of the pack format (the pack's formats on GL are engine/gpu's)
#   tools/cook   (triage-cook) the same: no GL, nothing of the evaluation (tools/eval) or the
#                GPU side; it links triage::content alone (docs/cooking.md)
#   one runtime  tools/, examples/ and the Renderer build the frame through gpu::Runtime: they
#                include neither residency.h nor scene_gpu.h and make no ResidencyController,
#                SceneGpu or PredictionCamera of their own (the runtime's parts)
# Prints each violation as FILE:LINE: the include and the rule, and exits 1 if there is one.
#   tools/check-layout.sh [SOURCE_DIR]
set -uo pipefail
root=${1:-$(cd "$(dirname "$0")/.." && pwd)}
cd "$root" || { echo "check-layout: no source tree at $root" >&2; exit 2; }

status=0
# check DIR REGEX RULE: every C/C++ source under DIR whose #include matches REGEX violates RULE.
check() {
  local dir=$1 regex=$2 rule=$3
  [ -d "$dir" ] || return 0
  local hits
  hits=$(grep -rnE --include='*.h' --include='*.hpp' --include='*.cpp' --include='*.cc' --include='*.c' \
           "^[[:space:]]*#[[:space:]]*include[[:space:]]*[<\"]($regex)" "$dir")
  if [ -n "$hits" ]; then
    while IFS= read -r line; do
      echo "check-layout: ${line%%:#*}: $(echo "${line#*:*:}" | sed 's/^[[:space:]]*//'): $rule"
    done <<< "$hits"
    status=1
  fi
}

gl='GL/|GLES/|GLES2/|GLES3/|EGL/|KHR/|epoxy/|glad/'
tools='eval/|cli\.h|\.\./|tools/'
check engine/core "$gl" "the engine core includes no GL or EGL header"
check engine/core 'triage/platform/' "the engine core makes no OS or GL call (time, bytes and threads are injected)"
check engine/core 'triage/gpu/|triage/renderer\.h' "the engine core does not depend on the engine's GPU side"
check engine 'triage/content/' "engine/ includes nothing from content/"
check engine "$tools" "engine/ includes nothing from tools/"
check content "$gl" "content/ includes no GL or EGL header"
check content 'triage/platform/(gl|gl_check|egl_context)\.h|triage/gpu/|triage/renderer\.h' \
  "content/ does not depend on GL or on the engine's GPU side"
check content "$tools" "content/ includes nothing from tools/"
check platform 'triage/pack_(format|reader)\.h' "the platform layer knows GL and the OS, not the pack format"
check tools/cook "$gl" "triage-cook includes no GL or EGL header"
check tools/cook 'eval/|triage/platform/(gl|gl_check|egl_context|shared_gl)\.h|triage/gpu/|triage/renderer\.h' \
  "triage-cook does not depend on GL, the evaluation or the engine's GPU side"

# check_parts PATH...: a ResidencyController, SceneGpu or PredictionCamera made outside the runtime.
check_parts() {
  local hits
  hits=$(grep -rnE --include='*.h' --include='*.cpp' \
           '(^|[^:A-Za-z_])((triage::)?gpu::)?(ResidencyController|SceneGpu|PredictionCamera)[[:space:]]+[A-Za-z_][A-Za-z_0-9]*[[:space:]]*(;|\(|\{)' \
           "$@" 2>/dev/null)
  if [ -n "$hits" ]; then
    while IFS= read -r line; do
      echo "check-layout: ${line%%:*}:$(echo "$line" | cut -d: -f2): $(echo "${line#*:*:}" | sed 's/^[[:space:]]*//'): the frame's parts are the runtime's (gpu::Runtime)"
    done <<< "$hits"
    status=1
  fi
}
parts='triage/gpu/(residency|scene_gpu)\.h'
check tools "$parts" "a program builds the frame through gpu::Runtime (triage/gpu/runtime.h)"
check examples "$parts" "a program builds the frame through gpu::Runtime (triage/gpu/runtime.h)"
parts_in=()
for d in tools examples engine/gpu/src/renderer.cpp; do [ -e "$d" ] && parts_in+=("$d"); done
[ ${#parts_in[@]} -gt 0 ] && check_parts "${parts_in[@]}"

if [ $status -ne 0 ]; then
  echo "check-layout: the layout's rules are in docs/architecture.md" >&2
fi
exit $status
