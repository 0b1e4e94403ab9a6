#!/usr/bin/env bash
# make lint: the layout's include rules (tools/check-layout.sh), then clang-tidy (checks in
# .clang-tidy) over every source of the project.
set -euo pipefail
build=${1:-build}
bash "$(dirname "$0")/check-layout.sh"
mapfile -t files < <(git ls-files 'engine/*.cpp' 'platform/*.cpp' 'content/*.cpp' 'tools/*.cpp' 'examples/*.cpp')
echo "clang-tidy over ${#files[@]} files"
status=0
for f in "${files[@]}"; do
  clang-tidy -p "$build" --quiet "$f" 2>/dev/null || status=1
done
exit $status
