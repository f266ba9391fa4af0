#!/usr/bin/env bash
# test.sh — install what is missing, build, and run the whole test suite through CTest.
#   scripts/test.sh           Release build in build/
#   scripts/test.sh --asan    AddressSanitizer + UndefinedBehaviorSanitizer build in build-asan/
# Extra arguments after -- go to ctest (e.g. scripts/test.sh -- -L unit).
set -euo pipefail
repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
setup_args=()
build_dir="$repo/build"
while [ $# -gt 0 ]; do
  case "$1" in
    --asan) setup_args+=(--asan); build_dir="$repo/build-asan"; shift ;;
    --) shift; break ;;
    *) echo "test.sh: unknown option '$1'" >&2; exit 2 ;;
  esac
done
"$repo/scripts/setup.sh" "${setup_args[@]}" --build-dir "$build_dir"
if [ "${setup_args[*]:-}" = "--asan" ]; then
  # Leak checks stay on; UBSan stops at the first report (-fno-sanitize-recover=all at build time).
  export ASAN_OPTIONS="detect_leaks=1:abort_on_error=1:strict_string_checks=1"
  export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
fi
cd "$build_dir"
ctest --output-on-failure -j2 --timeout 1500 "$@"
