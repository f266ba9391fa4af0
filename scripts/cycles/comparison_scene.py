# comparison_scene.py — builds docs/cycles_comparison.md's scene in Blender and renders it with Cycles.
# Run through scripts/cycles/compare.sh, or directly:
#   blender -b --factory-startup -noaudio --python-exit-code 1 -P comparison_scene.py -- \
#       --hdri FILE.hdr --samples N --seed S --threads T --out OUT.exr [--catcher]
# The scene is scenes/cycles_comparison.json's: 320×240, camera at (0, −6, 2) looking at
# (0, 0, 0.8), Z up, horizontal field of view 40°; sphere r 0.8 at (0, 0, 0.8); 0.9 m cube at
# (−1.8, 0.6, 0.45); torus (0.5, 0.18) at (1.8, 0.4, 0.18); 40 m ground at z = 0; every surface
# Lambert 0.8; the HDRI as Cycles maps it (centre column along +X), no rotation, strength 1.
# To compare like with like with brdfkit: box pixel filter 1 px wide (brdfkit: box filter,
# uniform jitter), no clamping, no denoiser, no adaptive sampling, max 8 bounces of any kind,
# Russian roulette after 3 (Cycles' min_light_bounces/transparent defaults untouched), linear
# float EXR output with the Standard view transform at exposure 0 (the EXR is not view-transformed).
import argparse
import math
import sys
import time

import bpy

argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
ap = argparse.ArgumentParser()
ap.add_argument("--hdri", required=True)
ap.add_argument("--samples", type=int, required=True)
ap.add_argument("--seed", type=int, default=1)
ap.add_argument("--threads", type=int, default=2)
ap.add_argument("--out", required=True)
ap.add_argument("--catcher", action="store_true", help="make the ground a shadow catcher")
ap.add_argument("--sphere-segments", type=int, default=256)
args = ap.parse_args(argv)

bpy.ops.wm.read_factory_settings(use_empty=True)
scene = bpy.context.scene
scene.render.engine = "CYCLES"
cyc = scene.cycles
cyc.device = "CPU"
cyc.samples = args.samples
cyc.use_adaptive_sampling = False
cyc.use_denoising = False
cyc.seed = args.seed
cyc.max_bounces = 8
cyc.diffuse_bounces = 8
cyc.glossy_bounces = 8
cyc.transmission_bounces = 8
cyc.volume_bounces = 0
cyc.transparent_max_bounces = 8
cyc.sample_clamp_direct = 0.0
cyc.sample_clamp_indirect = 0.0
cyc.caustics_reflective = True
cyc.caustics_refractive = True
cyc.blur_glossy = 0.0
cyc.pixel_filter_type = "BOX"
cyc.filter_width = 1.0
scene.render.threads_mode = "FIXED"
scene.render.threads = args.threads
scene.render.resolution_x = 320
scene.render.resolution_y = 240
scene.render.resolution_percentage = 100
scene.render.film_transparent = False
scene.view_settings.view_transform = "Standard"
scene.view_settings.look = "None"
scene.view_settings.exposure = 0.0
scene.view_settings.gamma = 1.0
scene.render.image_settings.file_format = "OPEN_EXR"
scene.render.image_settings.color_depth = "32"
scene.render.image_settings.exr_codec = "ZIP"
scene.render.image_settings.color_mode = "RGB"

# Camera: position, look-at target, Z up, horizontal FOV 40° (sensor fit horizontal).
cam_data = bpy.data.cameras.new("camera")
cam_data.sensor_fit = "HORIZONTAL"
cam_data.angle = math.radians(40.0)
cam_data.clip_start = 0.01
cam_data.clip_end = 1000.0
cam = bpy.data.objects.new("camera", cam_data)
scene.collection.objects.link(cam)
cam.location = (0.0, -6.0, 2.0)
target = bpy.data.objects.new("target", None)
scene.collection.objects.link(target)
target.location = (0.0, 0.0, 0.8)
track = cam.constraints.new(type="TRACK_TO")
track.target = target
track.track_axis = "TRACK_NEGATIVE_Z"
track.up_axis = "UP_Y"
scene.camera = cam

white = bpy.data.materials.new("lambert_0.8")
white.use_nodes = True
nodes = white.node_tree.nodes
nodes.clear()
diffuse = nodes.new("ShaderNodeBsdfDiffuse")
diffuse.inputs["Color"].default_value = (0.8, 0.8, 0.8, 1.0)
diffuse.inputs["Roughness"].default_value = 0.0  # 0 = Lambert (Oren-Nayar otherwise)
out = nodes.new("ShaderNodeOutputMaterial")
white.node_tree.links.new(diffuse.outputs["BSDF"], out.inputs["Surface"])


def add(obj, smooth):
    obj.data.materials.append(white)
    if smooth:
        for p in obj.data.polygons:
            p.use_smooth = True


bpy.ops.mesh.primitive_uv_sphere_add(segments=args.sphere_segments, ring_count=args.sphere_segments // 2,
                                     radius=0.8, location=(0.0, 0.0, 0.8))
add(bpy.context.active_object, True)
bpy.ops.mesh.primitive_cube_add(size=0.9, location=(-1.8, 0.6, 0.45))
add(bpy.context.active_object, False)
bpy.ops.mesh.primitive_torus_add(major_radius=0.5, minor_radius=0.18, major_segments=192, minor_segments=96,
                                 location=(1.8, 0.4, 0.18))
add(bpy.context.active_object, True)
bpy.ops.mesh.primitive_plane_add(size=40.0, location=(0.0, 0.0, 0.0))
ground = bpy.context.active_object
add(ground, False)
if args.catcher:
    ground.is_shadow_catcher = True

world = bpy.data.worlds.new("world")
scene.world = world
world.use_nodes = True
wn = world.node_tree.nodes
wn.clear()
env = wn.new("ShaderNodeTexEnvironment")
env.image = bpy.data.images.load(args.hdri)
env.interpolation = "Closest"  # brdfkit's environment is piecewise constant per pixel
env.projection = "EQUIRECTANGULAR"
bg = wn.new("ShaderNodeBackground")
bg.inputs["Strength"].default_value = 1.0
wout = wn.new("ShaderNodeOutputWorld")
world.node_tree.links.new(env.outputs["Color"], bg.inputs["Color"])
world.node_tree.links.new(bg.outputs["Background"], wout.inputs["Surface"])
world.cycles.sampling_method = "MANUAL"
world.cycles.sample_map_resolution = max(env.image.size[0], 1)  # importance map at the HDRI's resolution

scene.render.filepath = args.out
t0 = time.perf_counter()
bpy.ops.render.render(write_still=True)
seconds = time.perf_counter() - t0
print(f"CYCLES_RESULT samples={args.samples} seed={args.seed} threads={args.threads} seconds={seconds:.3f} out={args.out}")
