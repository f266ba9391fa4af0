#!/usr/bin/env bash
# setup.sh — install brdfkit's Debian packages (only when something is missing), then configure
# and build with CMake + Ninja. Safe to run again: a second run installs nothing and rebuilds
# only what changed.
#
#   scripts/setup.sh [--build-dir DIR] [--asan] [--no-build]
#
# The default build is Release (-O3) in build/; --asan builds with AddressSanitizer +
# UndefinedBehaviorSanitizer (no recovery, -O1 -g, no benchmarks) into build-asan/ unless
# --build-dir says otherwise. Both treat warnings as errors (BRDFKIT_WERROR=ON).
set -euo pipefail

repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build_dir=""
sanitize=OFF
do_build=1
while [ $# -gt 0 ]; do
  case "$1" in
    --build-dir) build_dir="$2"; shift 2 ;;
    --asan) sanitize=ON; shift ;;
    --no-build) do_build=0; shift ;;
    *) echo "setup.sh: unknown option '$1'" >&2; exit 2 ;;
  esac
done
if [ -z "$build_dir" ]; then
  if [ "$sanitize" = ON ]; then build_dir="$repo/build-asan"; else build_dir="$repo/build"; fi
fi

# The system dependencies (cmake/dependencies.cmake finds them), plus the build tools.
packages=(
  build-essential cmake ninja-build ccache pkg-config git python3   # python3: bench/run
  libceres-dev libopencv-dev libopenexr-dev libusb-1.0-0-dev libembree-dev
  libgtest-dev libgmock-dev libtbb-dev libeigen3-dev nlohmann-json3-dev libcli11-dev
  libtinyobjloader-dev libsuitesparse-dev libbenchmark-dev
  umockdev libumockdev-dev chromium
  libaravis-dev aravis-tools-cli   # GenICam cameras (docs/camera.md); arv-tool-0.8 to check one
  clang-14 libclang-rt-14-dev   # fuzz/run: libFuzzer with ASan + UBSan
  libopenmpi-dev openmpi-bin     # optional: brdfkit render over MPI ranks (docs/scaling.md)
)

missing=()
for p in "${packages[@]}"; do
  status=$(dpkg-query -W -f='${Status}' "$p" 2>/dev/null || true)
  [ "$status" = "install ok installed" ] || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing ${missing[*]}"
  sudo_cmd=()
  [ "$(id -u)" -eq 0 ] || sudo_cmd=(sudo)
  export DEBIAN_FRONTEND=noninteractive
  "${sudo_cmd[@]}" apt-get update -qq
  "${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

[ "$do_build" -eq 1 ] || exit 0

launcher=()
command -v ccache >/dev/null && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache -DCMAKE_C_COMPILER_LAUNCHER=ccache)
# Always configure (cheap when nothing changed): a build folder made by an older setup.sh, or by
# hand, picks up the settings below instead of keeping its cached build type and flags.
# Warnings are errors here (CI and developers); a plain user's `cmake` build leaves them warnings.
if [ "$sanitize" = ON ]; then
  # The sanitizer tree only has to build and run the tests: no benchmarks; -O1 -g as the
  # sanitizers' documentation advises (readable reports, faster to compile than -O2/-O3).
  config=(-DCMAKE_BUILD_TYPE=RelWithDebInfo "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O1 -g -DNDEBUG"
          "-DCMAKE_C_FLAGS_RELWITHDEBINFO=-O1 -g -DNDEBUG" -DBRDFKIT_BENCH=OFF)
else
  # Release (-O3), as a user builds it, so CI sees the warnings that only -O3 raises.
  config=(-DCMAKE_BUILD_TYPE=Release -DBRDFKIT_BENCH=ON)
fi
cmake -S "$repo" -B "$build_dir" -G Ninja "${config[@]}" -DBRDFKIT_WERROR=ON \
  -DBRDFKIT_SANITIZE="$sanitize" "${launcher[@]}" >/dev/null
cmake --build "$build_dir" -j2
