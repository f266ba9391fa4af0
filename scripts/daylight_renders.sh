#!/usr/bin/env bash
# daylight_renders.sh — the renders and numbers of docs/daylight.md ("Renders: HDRI only,
# extraction, correction"): a pearl-colorshift sphere standing on a plane and the car-like body
# on a plane, (a) lit by the HDRI only, (b) with sun extraction, (c) with extraction and the
# model correction, under syferfontein_18d_clear_1k.hdr and under a generated CIE clear sky
# whose sun was clipped to E_sun : E_sky = 1:5 (the unclipped sky's render is the truth).
#   scripts/daylight_renders.sh [OUT_DIR (default docs/images)] [daylight_bench options ...]
# e.g. `scripts/daylight_renders.sh /tmp/d --cases=clip-sphere --reference-spp=128`; the options
# are listed at the top of bench/daylight_bench.cpp. The defaults (320×180, references at 256
# spp, noise study at 1–32 spp, one thread; docs/daylight.md used --threads=2) take about 6
# CPU minutes (2026-12-13, loaded 2-core VM); the montages go to
# OUT_DIR/daylight_render_CASE.png, the tables to stdout.
set -euo pipefail
repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
out=${1:-$repo/docs/images}
[ $# -gt 0 ] && shift
build=${BRDFKIT_BUILD_DIR:-$repo/build}
[ -d "$build" ] || "$repo/scripts/setup.sh"
cmake --build "$build" --target daylight_bench > /dev/null
mkdir -p "$out"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
echo "load before: $(uptime)"
"$build/bench/daylight_bench" --scenes-dir="$repo/scenes" --out-dir="$work" --png-dir="$out" "$@"
echo "load after: $(uptime)"
