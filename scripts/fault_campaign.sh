#!/usr/bin/env bash
# fault_campaign.sh — regenerate the device-fault campaign table in docs/reliability.md (between
# <!-- bench/run:fault-campaign --> and <!-- /bench/run:fault-campaign -->): builds
# bench/fault_campaign_bench.cpp and runs it over every fault kind at rates 0.001, 0.01, 0.05
# (schedules for unplugs and the dark drift) on the 479-position uniform plan.
#   scripts/fault_campaign.sh [--build-dir DIR] [-- ARGS for fault_campaign_bench]
# Exit code 1 if any case lost a row (the table is written anyway).
set -euo pipefail
repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build_dir="$repo/build"
while [ $# -gt 0 ]; do
  case "$1" in
    --build-dir) build_dir="$2"; shift 2 ;;
    --) shift; break ;;
    *) echo "fault_campaign.sh: unknown option '$1'" >&2; exit 2 ;;
  esac
done
if [ ! -f "$build_dir/build.ninja" ]; then
  "$repo/scripts/setup.sh" --build-dir "$build_dir" --no-build   # the packages only
  launcher=()
  command -v ccache >/dev/null && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
  cmake -S "$repo" -B "$build_dir" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo "${launcher[@]}"
fi
cmake --build "$build_dir" -j2 --target fault_campaign_bench
"$build_dir/bench/fault_campaign_bench" --doc="$repo/docs/reliability.md" "$@"
