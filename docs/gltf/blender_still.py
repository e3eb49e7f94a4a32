# Renders a still of an `xface export` glb in Blender (Cycles on the CPU, no GPU needed), the
# picture in docs/gltf/blender.png:
#
#     blender -b --factory-startup --python docs/gltf/blender_still.py -- joy.glb 35 blender.png
import math
import sys

import bpy
from mathutils import Vector

args = sys.argv[sys.argv.index("--") + 1:]
path, frame, out = args[0], int(args[1]), args[2]

bpy.ops.wm.read_factory_settings(use_empty=True)
scene = bpy.context.scene
scene.render.fps = 25
bpy.ops.import_scene.gltf(filepath=path, import_shading="SMOOTH")
# Blender 3.4 sets each shape key's range from its first keyframe only (see the README).
for key in bpy.data.shape_keys:
    for block in key.key_blocks:
        block.slider_min, block.slider_max = -10.0, 10.0
scene.frame_set(frame)

skin = bpy.data.objects["skin"]
corners = [skin.matrix_world @ Vector(c) for c in skin.bound_box]
centre = sum(corners, Vector()) / 8
size = max((c - centre).length for c in corners)

camera = bpy.data.cameras.new("camera")
camera.lens = 85
camera.clip_start, camera.clip_end = size / 100, size * 100
eye = bpy.data.objects.new("camera", camera)
scene.collection.objects.link(eye)
eye.location = centre + Vector((0, -size * 4.2, size * 0.25))
eye.rotation_euler = (math.radians(86), 0, 0)
scene.camera = eye

for name, direction, strength in [("key", (1, -2, 1.5), 3.2), ("fill", (-1.5, -1.5, 0.5), 1.2)]:
    light = bpy.data.lights.new(name, "SUN")
    light.energy = strength
    sun = bpy.data.objects.new(name, light)
    scene.collection.objects.link(sun)
    sun.location = centre + Vector(direction) * size * 2
    sun.rotation_euler = (centre - sun.location).to_track_quat("-Z", "Y").to_euler()

world = bpy.data.worlds.new("world")
world.color = (0.02, 0.02, 0.025)
scene.world = world
scene.render.engine = "CYCLES"
scene.cycles.device = "CPU"
scene.cycles.samples = 32
scene.cycles.use_denoising = False  # Debian's Blender is built without OpenImageDenoise
scene.render.resolution_x = scene.render.resolution_y = 480
scene.render.filepath = out
bpy.ops.render.render(write_still=True)
