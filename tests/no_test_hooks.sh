#!/usr/bin/env bash
# A build without the tests (TRIAGE_BUILD_TESTS=OFF: a game's) has none of their fault hooks:
# configures one beside BUILD_DIR, builds the platform libraries, and checks that they hold
# no TRIAGE_FAIL_WRITE_AFTER, TRIAGE_GL_NO_ASTC or TRIAGE_GL_NO_COPY_IMAGE, while BUILD_DIR's
# (with the tests) do.
#   tests/no_test_hooks.sh BUILD_DIR SOURCE_DIR
set -euo pipefail
build=$1
src=$2
tmp=$(mktemp -d /tmp/triage-nohooks-XXXXXX)
trap 'rm -rf "$tmp"' EXIT
echo "== configure without the tests: $tmp"
cmake -S "$src" -B "$tmp" -G Ninja -DCMAKE_BUILD_TYPE=Release -DTRIAGE_BUILD_TESTS=OFF \
  -DTRIAGE_BUILD_BENCHMARKS=OFF > "$tmp/configure.log"
cmake --build "$tmp" --target triage_platform triage_platform_gl > "$tmp/build.log"
status=0
for lib in libtriage_platform.a:TRIAGE_FAIL_WRITE_AFTER libtriage_platform_gl.a:TRIAGE_GL_NO_ASTC libtriage_platform_gl.a:TRIAGE_GL_NO_COPY_IMAGE; do
  file=${lib%%:*} hook=${lib#*:}
  with=$(find "$build" -name "$file" -not -path "$tmp/*" | head -1)
  without=$(find "$tmp" -name "$file" | head -1)
  [ -n "$with" ] && [ -n "$without" ] || { echo "no $file in $build or $tmp"; exit 1; }
  if ! grep -q "$hook" "$with"; then echo "FAIL: $with (with the tests) lacks $hook"; status=1; fi
  if grep -q "$hook" "$without"; then echo "FAIL: $without (without the tests) holds $hook"; status=1; fi
  echo "$file: $hook with the tests, none without"
done
exit $status
