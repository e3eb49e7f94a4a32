# Imports a glb into an empty Blender scene and writes, for each mesh object, its evaluated
# vertices (shape keys and object animation applied) in world space at animation frames,
# converted back to glTF's axes (+y up), as JSON: {"frames": {K: {object: [[x, y, z], ...]}}}.
#
#     blender -b --factory-startup --python tests/gltf/blender_evaluate.py -- face.glb FPS OUT.json K...
import json
import sys

import bpy

args = sys.argv[sys.argv.index("--") + 1:]
path, fps, out, frames = args[0], int(args[1]), args[2], [int(k) for k in args[3:]]

bpy.ops.wm.read_factory_settings(use_empty=True)
# The importer puts a key at time t on frame t * fps: at our rate, keyframe K is frame K.
bpy.context.scene.render.fps = fps
bpy.context.scene.render.fps_base = 1.0
# SMOOTH shading: the importer's default (guessing flat faces from the normals) uses
# `np.bool`, which Debian's numpy 1.24 no longer has (Blender 3.4). Shading moves no vertex.
bpy.ops.import_scene.gltf(filepath=path, import_shading="SMOOTH")

# Blender 3.4's importer widens a shape key's range by the first keyframe's weight only
# (`coords[1:2]` in io_import_scene_gltf2's animation_weight.py), so a FAP that goes negative
# later is clamped at 0. Shape keys may range over ±10: give every one all of it.
for key in bpy.data.shape_keys:
    for block in key.key_blocks:
        block.slider_min, block.slider_max = -10.0, 10.0

result = {"frames": {}, "objects": sorted(o.name for o in bpy.data.objects if o.type == "MESH")}
for k in frames:
    bpy.context.scene.frame_set(k)
    depsgraph = bpy.context.evaluated_depsgraph_get()
    meshes = {}
    for obj in bpy.data.objects:
        if obj.type != "MESH":
            continue
        evaluated = obj.evaluated_get(depsgraph)
        mesh = evaluated.to_mesh()
        world = evaluated.matrix_world
        # Blender is +z up: glTF's (x, y, z) is Blender's (x, -z, y).
        points = [world @ v.co for v in mesh.vertices]
        meshes[obj.name] = [[p.x, p.z, -p.y] for p in points]
        evaluated.to_mesh_clear()
    result["frames"][str(k)] = meshes

with open(out, "w") as f:
    json.dump(result, f)
