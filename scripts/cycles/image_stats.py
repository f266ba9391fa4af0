# image_stats.py — numbers for the Cycles comparison, run inside Blender's Python (it reads EXR):
#   blender -b --factory-startup -noaudio --python-exit-code 1 -P image_stats.py -- REF.exr IMG.exr [IMG.exr ...]
#   ... -P image_stats.py -- --montage OUT.png A.exr B.exr   (A | B | 10 × |A − B|, see montage())
# For each IMG against REF: relative RMSE = RMS over all pixels and channels of (IMG − REF) /
# mean(REF) (the metric of docs/performance.md), the ratio of the image means, and the ratio of
# the means over four regions (sphere, cube, torus, shadowed ground under the sphere) in pixel
# rectangles of the 320×240 comparison view. Prints one JSON object per image.
import json
import sys

import math

import bpy

paths = sys.argv[sys.argv.index("--") + 1:]
montage_out = None
if paths[:1] == ["--montage"]:
    montage_out, paths = paths[1], paths[2:]
if len(paths) < 2:
    sys.exit("usage: ... -- REF.exr IMG.exr [IMG.exr ...]  |  -- --montage OUT.png A.exr B.exr")


def load(path):
    """Linear RGB rows, top row first, as a flat list [r, g, b, r, g, b, ...] and the size."""
    img = bpy.data.images.load(path)
    w, h, ch = img.size[0], img.size[1], img.channels
    px = img.pixels[:]
    bpy.data.images.remove(img)
    rgb = []
    for y in range(h - 1, -1, -1):  # Blender stores the bottom row first
        row = px[y * w * ch:(y + 1) * w * ch]
        for x in range(w):
            rgb.extend(row[x * ch:x * ch + 3])
    return rgb, w, h


def region_mean(rgb, w, rect):
    x0, x1, y0, y1 = rect
    total = 0.0
    for y in range(y0, y1):
        total += sum(rgb[3 * (y * w + x0):3 * (y * w + x1)])
    return total / (3 * (x1 - x0) * (y1 - y0))


# Regions (x0, x1, y0, y1) in the 320×240 view, top row 0; chosen from the rendered image.
REGIONS = {
    "sphere": (140, 180, 80, 130),
    "cube": (10, 45, 120, 165),
    "torus": (245, 290, 140, 160),
    "sphere_shadow": (80, 100, 150, 165),
    "sky": (0, 320, 0, 20),  # background only: the environment seen directly
}


def print_stats():
    ref, w, h = load(paths[0])
    ref_mean = sum(ref) / len(ref)
    for path in paths[1:]:
        img, wi, hi = load(path)
        if (wi, hi) != (w, h):
            print("STATS " + json.dumps({"image": path, "error": f"size {wi}x{hi} differs from the reference {w}x{h}"}))
            continue
        sq = sum((a - b) ** 2 for a, b in zip(img, ref))
        out = {"image": path, "reference": paths[0], "rel_rmse": math.sqrt(sq / len(ref)) / ref_mean,
               "mean_ratio": (sum(img) / len(img)) / ref_mean,
               "channel_mean_ratio": [sum(img[c::3]) / sum(ref[c::3]) for c in range(3)]}
        for name, rect in REGIONS.items():
            out[name + "_ratio"] = region_mean(img, w, rect) / region_mean(ref, w, rect)
        print("STATS " + json.dumps(out))


def srgb(x):
    x = min(max(x, 0.0), 1.0)
    return 12.92 * x if x <= 0.0031308 else 1.055 * x ** (1 / 2.4) - 0.055


def montage(out_png, a_path, b_path, scale=0.5, diff_gain=10.0):
    """A | B | diff_gain × |A − B|, each linear value × scale, clipped to 1, sRGB-encoded."""
    a, w, h = load(a_path)
    b, _, _ = load(b_path)
    img = bpy.data.images.new("montage", 3 * w, h, alpha=False)
    img.colorspace_settings.name = "Non-Color"  # the values below are already display-encoded
    px = [0.0] * (3 * w * h * 4)
    for y in range(h):
        row = h - 1 - y  # Blender's bottom row first
        for x in range(w):
            i = 3 * (y * w + x)
            for panel, rgb in enumerate((a[i:i + 3], b[i:i + 3],
                                         [diff_gain * abs(a[i + c] - b[i + c]) for c in range(3)])):
                o = 4 * (row * 3 * w + panel * w + x)
                px[o:o + 3] = [srgb(scale * v) for v in rgb]
                px[o + 3] = 1.0
    img.pixels[:] = px
    img.filepath_raw = out_png
    img.file_format = "PNG"
    img.save()


if montage_out:
    montage(montage_out, paths[0], paths[1])
    print("STATS " + json.dumps({"montage": montage_out}))
else:
    print_stats()
