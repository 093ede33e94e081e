# Imports a GLB and a BVH of the same take in Blender (headless) and prints the largest distance between
# same-named joints at frames 0, 30, 60, 100 (BVH frame f+1 against glTF frame f), in metres.
# Usage: xvfb-run blender -b --python tools/blender_bvh_check.py -- TAKE.glb TAKE.bvh
import sys, bpy, numpy
import builtins
_open = builtins.open
builtins.open = lambda f, mode="r", *a, **k: _open(f, mode.replace("U", ""), *a, **k)  # Blender 3.4 BVH importer opens with "rU"
if not hasattr(numpy, "bool"): numpy.bool = bool
argv = sys.argv[sys.argv.index("--") + 1:]
glb, bvh = argv[0], argv[1]
bpy.ops.wm.read_factory_settings(use_empty=True)
sc = bpy.context.scene
sc.render.fps = 20
bpy.ops.import_scene.gltf(filepath=glb)
ga = [o for o in sc.objects if o.type == "ARMATURE"][0]
bpy.ops.import_anim.bvh(filepath=bvh, update_scene_fps=False, update_scene_duration=True)
ba = [o for o in sc.objects if o.type == "ARMATURE" and o != ga][0]
worst = 0.0; n = 0
for f in (0, 30, 60, 100):
    sc.frame_set(f)
    # The BVH importer starts at frame 1.
    sc.frame_set(f + 1); bh = {pb.name: (ba.matrix_world @ pb.head).copy() for pb in ba.pose.bones}
    sc.frame_set(f); gh = {pb.name: (ga.matrix_world @ pb.head).copy() for pb in ga.pose.bones}
    for k, v in bh.items():
        if k in gh:
            worst = max(worst, (v - gh[k]).length); n += 1
print("compared", n, "joints, worst", worst)
