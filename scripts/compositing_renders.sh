#!/usr/bin/env bash
# compositing_renders.sh — the renders of docs/compositing.md: the car-like body in a layered
# paint on the shadow catcher under syferfontein_18d_clear_1k.hdr with sun extraction and
# correction (composite and shadow factor), then the same in front of a backplate.
#   scripts/compositing_renders.sh [OUT_DIR (default docs/images)] [SPP (default: the scene's)]
# No photographed backplate exists in ../shared/data, so the backplate is made from the HDRI
# itself (the HDRI rendered through the render camera at 2720×1530, 4.2 MP): it is no sharper
# than the HDRI, but it exercises the same path (alignment, scale, compositing) a real one does.
set -euo pipefail
repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
out=${1:-$repo/docs/images}
spp=${2:-}
brdfkit=$repo/build/cli/brdfkit
[ -x "$brdfkit" ] || "$repo/scripts/setup.sh"
mkdir -p "$out"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
hdri=$(cd "$repo/../shared/data/hdri" && pwd)/syferfontein_18d_clear_1k.hdr
spp_arg=()
[ -n "$spp" ] && spp_arg=(--spp "$spp")

cat > "$work/plate_scene.json" <<JSON
{"camera": {"position": [-1.0, -9.0, 1.6], "target": [-1.2, 0.6, 0.55], "hfov_deg": 45, "resolution": [2720, 1530]},
 "environment": {"hdri": "$hdri"}, "render": {"spp": 2, "seed": 5}}
JSON
"$brdfkit" render "$work/plate_scene.json" --out "$work/plate.exr"

scene=$repo/scenes/car_on_catcher.json
"$brdfkit" render "$scene" "${spp_arg[@]}" --out "$work/composite.exr" --png "$out/catcher_composite.png" \
  --shadow-out "$work/shadow.exr" --json > "$work/composite.json"
"$brdfkit" render "$scene" "${spp_arg[@]}" --out "$work/composite2.exr" --shadow-out "$out/catcher_shadow.png" > /dev/null
python3 - "$scene" "$work" <<'PY'
import json, sys
scene = json.load(open(sys.argv[1]))
scene["environment"]["hdri"] = __import__("os").path.normpath(__import__("os").path.join(__import__("os").path.dirname(sys.argv[1]), scene["environment"]["hdri"]))
scene["backplate"] = {"file": sys.argv[2] + "/plate.exr", "hfov_deg": 45, "align": True}
json.dump(scene, open(sys.argv[2] + "/backplate_scene.json", "w"), indent=1)
PY
"$brdfkit" render "$work/backplate_scene.json" "${spp_arg[@]}" --out "$work/backplate.exr" \
  --png "$out/catcher_backplate.png" --json > "$work/backplate.json"
python3 - "$work/composite.json" "$work/backplate.json" <<'PY'
import json, sys
for name, f in zip(("composite", "with backplate"), sys.argv[1:]):
    j = json.load(open(f))
    c = j["catcher"]
    print(f"{name}: {j['spp']} spp in {j['seconds']:.1f} s; E_sky {c['sky_horizontal_irradiance']:.4g}, "
          f"E_sun {c['sun_horizontal_irradiance']:.4g} (horizontal, scene units); sky-only fraction "
          f"{c['sky_only_fraction']:.4f}; umbra: {c['umbra_pixels']} px, median shadow factor "
          f"{c['umbra_median_shadow_factor']:.4f} ({c['umbra_median_shadow_factor'] / c['sky_only_fraction']:.3f} of the sky-only fraction)")
PY
echo "wrote $out/catcher_composite.png, $out/catcher_shadow.png, $out/catcher_backplate.png"
