"""Blender side of the glTF import check (crates/osteon-cli/tests/blender.rs).

    blender -b --factory-startup --python skinned_positions.py -- IN.glb TIME OUT.txt

Imports IN.glb with Blender's own glTF importer, goes to TIME seconds of its first
animation, and writes the world position of every vertex of the skinned mesh as
Blender evaluates it, one "x y z" line each, back in glTF's axes (Y up).
"""
import sys

import bpy
import numpy

# Debian's Blender 3.4 importer still says numpy.bool, gone since numpy 1.24.
if not hasattr(numpy, "bool"):
    numpy.bool = bool

path, time, out = sys.argv[sys.argv.index("--") + 1:][:3]
bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.import_scene.gltf(filepath=path)
scene = bpy.context.scene
# The importer places keyframes at time * scene fps.
frame = float(time) * scene.render.fps / scene.render.fps_base
scene.frame_set(int(frame), subframe=frame - int(frame))
meshes = [o for o in scene.objects if o.type == "MESH"]
assert len(meshes) == 1, f"{len(meshes)} meshes"
obj = meshes[0]
depsgraph = bpy.context.evaluated_depsgraph_get()
evaluated = obj.evaluated_get(depsgraph)
mesh = evaluated.to_mesh()
with open(out, "w") as f:
    for v in mesh.vertices:
        p = evaluated.matrix_world @ v.co
        # Blender is Z up: glTF's (x, y, z) came in as (x, -z, y).
        f.write(f"{p.x} {p.z} {-p.y}\n")
evaluated.to_mesh_clear()
print("wrote", out)
