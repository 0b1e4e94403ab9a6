#!/usr/bin/env bash
# Installs the Debian packages Triage builds and tests with, if any is missing.
# As root it runs apt-get; otherwise it prints the exact command and fails.
set -euo pipefail

PACKAGES=(
  cmake ninja-build g++ clang libclang-rt-14-dev pkg-config make
  libglm-dev libstb-dev nlohmann-json3-dev libzstd-dev libxxhash-dev libtinyobjloader-dev
  libegl-dev libgles-dev libegl-mesa0 libgl1-mesa-dri
  libgtest-dev libgmock-dev libbenchmark-dev libastcenc-dev libembree-dev
  libsdl2-dev xvfb xauth xdotool libjxl-dev
  clang-tidy clang-format
)
# Wanted but not required: the report test opens report.html in headless Chromium and skips,
# saying why, where it cannot be installed.
OPTIONAL=(chromium)

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done
optional_missing=()
for p in "${OPTIONAL[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    optional_missing+=("$p")
  fi
done
install_optional() {
  [ ${#optional_missing[@]} -eq 0 ] && return 0
  if [ "$(id -u)" -ne 0 ]; then
    echo "note: optional Debian packages not installed: ${optional_missing[*]} (the report test will skip)" >&2
    return 0
  fi
  echo "installing optional Debian packages: ${optional_missing[*]}"
  apt-get install -y -qq --no-install-recommends "${optional_missing[@]}" ||
    echo "note: could not install ${optional_missing[*]}; the report test will skip" >&2
}
if [ ${#missing[@]} -eq 0 ]; then
  [ ${#optional_missing[@]} -eq 0 ] && exit 0
  export DEBIAN_FRONTEND=noninteractive
  if [ "$(id -u)" -eq 0 ]; then apt-get update -qq || true; fi
  install_optional
  exit 0
fi

if [ "$(id -u)" -ne 0 ]; then
  echo "error: missing Debian packages: ${missing[*]}" >&2
  echo "install them with:" >&2
  echo "  sudo apt-get update && sudo apt-get install -y --no-install-recommends ${missing[*]}" >&2
  exit 1
fi
echo "installing missing Debian packages: ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
apt-get update -qq
apt-get install -y -qq --no-install-recommends "${missing[@]}"
install_optional
