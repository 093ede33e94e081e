# Imports a GLB in Blender (headless) and writes the evaluated (skinned, animated) vertex positions of the
# first mesh at the given frames, in Blender's Z-up world, as JSON.
# Usage: blender -b --python tools/blender_eval.py -- IN.glb OUT.json FPS FRAME [FRAME …]
import json
import sys

import bpy
import numpy

if not hasattr(numpy, "bool"):
    numpy.bool = bool  # Blender 3.4's glTF add-on still uses the alias that numpy 1.24 removed

argv = sys.argv[sys.argv.index("--") + 1:]
src, out, fps, frames = argv[0], argv[1], int(argv[2]), [int(f) for f in argv[3:]]
bpy.ops.wm.read_factory_settings(use_empty=True)
scene = bpy.context.scene
scene.render.fps = fps
bpy.ops.import_scene.gltf(filepath=src)
obj = [o for o in scene.objects if o.type == "MESH"][0]
result = {"rest": [list(obj.matrix_world @ v.co) for v in obj.data.vertices], "frames": {}}
for f in frames:
    scene.frame_set(f)
    depsgraph = bpy.context.evaluated_depsgraph_get()
    ev = obj.evaluated_get(depsgraph)
    mesh = ev.to_mesh()
    result["frames"][str(f)] = [list(ev.matrix_world @ v.co) for v in mesh.vertices]
    ev.to_mesh_clear()
with open(out, "w") as fh:
    json.dump(result, fh)
