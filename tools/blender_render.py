# Imports a GLB in Blender (headless) and renders one frame with Workbench, the armature drawn in front of
# the mesh, from the front-left, and prints the armature's bones (name <- parent).
# Usage: xvfb-run blender -b --python tools/blender_render.py -- IN.glb OUT.png FRAME [ACTION]
import math
import sys

import bpy
import numpy
from mathutils import Vector

if not hasattr(numpy, "bool"):
    numpy.bool = bool  # Blender 3.4's glTF add-on still uses the alias that numpy 1.24 removed

argv = sys.argv[sys.argv.index("--") + 1:]
src, out, frame = argv[0], argv[1], int(argv[2])
action = argv[3] if len(argv) > 3 else None
bpy.ops.wm.read_factory_settings(use_empty=True)
scene = bpy.context.scene
bpy.ops.import_scene.gltf(filepath=src)
arms = [o for o in scene.objects if o.type == "ARMATURE"]
meshes = [o for o in scene.objects if o.type == "MESH"]
for arm in arms:
    arm.show_in_front = True
    arm.data.display_type = "OCTAHEDRAL"
    for b in arm.data.bones:
        print("bone", b.name, "<-", b.parent.name if b.parent else "-")
    if action and arm.animation_data:
        arm.animation_data.action = bpy.data.actions[action]
print("actions", [a.name for a in bpy.data.actions])
scene.frame_set(frame)
bpy.context.view_layer.update()

# Frame the evaluated mesh.
lo = Vector((1e9, 1e9, 1e9))
hi = Vector((-1e9, -1e9, -1e9))
deps = bpy.context.evaluated_depsgraph_get()
for m in meshes:
    ev = m.evaluated_get(deps)
    for v in ev.to_mesh().vertices:
        p = ev.matrix_world @ v.co
        lo = Vector(map(min, lo, p))
        hi = Vector(map(max, hi, p))
    ev.to_mesh_clear()
# Bones as thin solid octahedra (renders do not draw armature overlays), the mesh in X-ray so they show.
extent = max(max(m.dimensions) * max(m.matrix_world.to_scale()) for m in meshes) if meshes else 1.0
bone_mat = bpy.data.materials.new("bone")
bone_mat.diffuse_color = (1.0, 0.55, 0.05, 1.0)
for arm in arms:
    for pb in arm.pose.bones:
        h = arm.matrix_world @ pb.head
        t = arm.matrix_world @ pb.tail
        axis = t - h
        length = axis.length
        if length < 1e-6:
            continue
        d = axis.normalized()
        side = d.cross(Vector((0, 0, 1)))
        if side.length < 1e-3:
            side = d.cross(Vector((1, 0, 0)))
        width = min(length * 0.12, extent * 0.012)
        side = side.normalized() * width
        up = d.cross(side).normalized() * width
        mid = h + axis * 0.2
        verts = [h, mid + side, mid + up, mid - side, mid - up, t]
        faces = [(0, 1, 2), (0, 2, 3), (0, 3, 4), (0, 4, 1), (5, 2, 1), (5, 3, 2), (5, 4, 3), (5, 1, 4)]
        me = bpy.data.meshes.new("bone_" + pb.name)
        me.from_pydata([tuple(v) for v in verts], [], faces)
        me.materials.append(bone_mat)
        ob = bpy.data.objects.new("bone_" + pb.name, me)
        ob.show_in_front = True
        scene.collection.objects.link(ob)
scene.display.shading.show_xray = True
scene.display.shading.xray_alpha = 0.6
world = bpy.data.worlds.new("w")
world.color = (0.8, 0.8, 0.82)
scene.world = world
scene.display.shading.background_type = "WORLD"
centre = (lo + hi) / 2
size = max((hi - lo).length, 1e-3)
cam_data = bpy.data.cameras.new("cam")
cam = bpy.data.objects.new("cam", cam_data)
scene.collection.objects.link(cam)
direction = Vector((-0.6, -1.0, 0.45)).normalized()
cam.location = centre + direction * size * 1.15
cam.rotation_euler = (centre - cam.location).to_track_quat("-Z", "Y").to_euler()
cam_data.lens = 40
scene.camera = cam
scene.render.engine = "BLENDER_WORKBENCH"
scene.display.shading.light = "STUDIO"
scene.display.shading.color_type = "MATERIAL"
scene.render.resolution_x = 900
scene.render.resolution_y = 900
scene.render.filepath = out
bpy.ops.render.render(write_still=True)
print("rendered", out, "centre", tuple(round(c, 3) for c in centre), "size", round(size, 3), math.pi > 3)
