#!/usr/bin/env bash
# compare.sh — the comparison against Blender Cycles 3.4 (Debian `blender`, CPU) on the
# scene of scenes/cycles_comparison.json, rebuilt in Blender by comparison_scene.py.
#   scripts/cycles/compare.sh [OUT_DIR (default build/cycles)] [REF_SPP (default 1024)]
# 1. converged references: Cycles at REF_SPP (seed 1), brdfkit at REF_SPP (seed 7);
# 2. Cycles at 16, 64, 256 spp (seed 2): relative RMSE against its own reference and sampling
#    time (render time minus a 1-sample render's, which is scene sync, BVH and importance map);
# 3. brdfkit's converged image against Cycles' (mean ratios over the image and four regions).
# Prints every number; image_stats.py says what each means. Needs `blender` (apt install blender).
set -euo pipefail
repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
out=${1:-$repo/build/cycles}
ref_spp=${2:-1024}
brdfkit=$repo/build/cli/brdfkit
[ -x "$brdfkit" ] || "$repo/scripts/setup.sh"
command -v blender > /dev/null || { echo "compare.sh: blender not found (apt install blender)" >&2; exit 1; }
hdri=$(cd "$repo/../shared/data/hdri" && pwd)/syferfontein_18d_clear_1k.hdr
mkdir -p "$out"
threads=2
echo "== $(date -u '+%Y-%m-%d %H:%M UTC'), $(nproc) cores, load $(cut -d' ' -f1-3 /proc/loadavg)"

cycles() {  # samples seed name
  blender -b --factory-startup -noaudio --python-exit-code 1 -P "$repo/scripts/cycles/comparison_scene.py" -- \
    --hdri "$hdri" --samples "$1" --seed "$2" --threads "$threads" --out "$out/$3.exr" 2>&1 |
    sed -n 's/^CYCLES_RESULT //p'
}
stats() {
  blender -b --factory-startup -noaudio --python-exit-code 1 -P "$repo/scripts/cycles/image_stats.py" -- "$@" 2>&1 |
    sed -n 's/^STATS //p'
}

echo "== Cycles"
cycles 1 2 cycles_1
for spp in 16 64 256; do cycles "$spp" 2 "cycles_$spp"; done
cycles "$ref_spp" 1 cycles_ref
echo "== brdfkit"
for spp in 16 64 256; do
  "$brdfkit" render "$repo/scenes/cycles_comparison.json" --spp "$spp" --threads "$threads" --out "$out/brdfkit_$spp.exr" --json 2> /dev/null |
    python3 -c 'import json,sys; d=json.load(sys.stdin); s=d.get("stats", d); print("brdfkit spp=%s seconds=%s" % (s.get("spp"), s.get("seconds")))' || true
done
"$brdfkit" render "$repo/scenes/cycles_comparison.json" --spp "$ref_spp" --seed 7 --threads "$threads" --out "$out/brdfkit_ref.exr" 2>&1 | grep "^rendered"
echo "== Cycles against its reference"
stats "$out/cycles_ref.exr" "$out/cycles_16.exr" "$out/cycles_64.exr" "$out/cycles_256.exr"
echo "== brdfkit against its reference"
stats "$out/brdfkit_ref.exr" "$out/brdfkit_16.exr" "$out/brdfkit_64.exr" "$out/brdfkit_256.exr"
echo "== brdfkit's converged image against Cycles'"
stats "$out/cycles_ref.exr" "$out/brdfkit_ref.exr"
