#!/usr/bin/env python3
"""Writes the corpus of broken files that tests/it/broken.rs feeds to every reader. Run from this folder."""
import base64, json, struct

def b64(data):
    return "data:application/octet-stream;base64," + base64.b64encode(data).decode()

def tri_gltf(positions=None, indices=(0, 1, 2), extra=None, buffer_len=None, view_len=None, count=3):
    positions = positions or [(0, 0, 0), (1, 0, 0), (0, 1, 0)]
    pos = b"".join(struct.pack("<3f", *p) for p in positions)
    idx = b"".join(struct.pack("<H", i) for i in indices) + (b"\0\0" if len(indices) % 2 else b"")
    data = pos + idx
    g = {
        "asset": {"version": "2.0"},
        "scene": 0, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]}],
        "buffers": [{"byteLength": buffer_len if buffer_len is not None else len(data), "uri": b64(data)}],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": view_len if view_len is not None else len(pos)},
            {"buffer": 0, "byteOffset": len(pos), "byteLength": len(indices) * 2},
        ],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": count, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]},
            {"bufferView": 1, "componentType": 5123, "count": len(indices), "type": "SCALAR"},
        ],
    }
    if extra:
        extra(g)
    return g

def write_json(name, g):
    with open(name, "w") as f:
        json.dump(g, f)

def glb(g, bin_chunk):
    js = json.dumps(g).encode()
    js += b" " * (-len(js) % 4)
    out = struct.pack("<4sII", b"glTF", 2, 0) + struct.pack("<I4s", len(js), b"JSON") + js
    if bin_chunk is not None:
        bin_chunk += b"\0" * (-len(bin_chunk) % 4)
        out += struct.pack("<I4s", len(bin_chunk), b"BIN\0") + bin_chunk
    return out[:8] + struct.pack("<I", len(out)) + out[12:]

# A valid GLB to cut and corrupt.
good = tri_gltf()
data = base64.b64decode(good["buffers"][0]["uri"].split(",")[1])
del good["buffers"][0]["uri"]
valid = glb(good, data)
open("truncated.glb", "wb").write(valid[: len(valid) - 20])
open("wrong_magic.glb", "wb").write(b"gLTF" + valid[4:])
open("empty.glb", "wb").write(b"")
open("header_only.glb", "wb").write(valid[:12])
open("missing_bin_chunk.glb", "wb").write(glb(good, None))
open("random_bytes.glb", "wb").write(bytes((i * 131 + 7) % 256 for i in range(512)))

write_json("index_out_of_range.gltf", tri_gltf(indices=(0, 1, 7)))
write_json("nan_positions.gltf", tri_gltf(positions=[(0, 0, 0), (float("nan"), 0, 0), (0, 1, 0)]))
open("bad_json.gltf", "w").write('{"asset": {"version": "2.0"}, "meshes": [')
write_json("buffer_too_short.gltf", tri_gltf(buffer_len=400))
write_json("accessor_past_view.gltf", tri_gltf(count=30))
def external(g): g["buffers"][0]["uri"] = "does_not_exist.bin"
write_json("external_missing.gltf", tri_gltf(extra=external))
def no_position(g): g["meshes"][0]["primitives"][0]["attributes"] = {}
write_json("no_position.gltf", tri_gltf(extra=no_position))
def draco(g):
    g["extensionsUsed"] = ["KHR_draco_mesh_compression"]
    g["extensionsRequired"] = ["KHR_draco_mesh_compression"]
write_json("draco_required.gltf", tri_gltf(extra=draco))
def no_mesh(g):
    g["nodes"] = [{}]
write_json("no_mesh.gltf", tri_gltf(extra=no_mesh))
def cycle(g):
    g["nodes"] = [{"mesh": 0, "children": [1]}, {"children": [0]}]
write_json("node_cycle.gltf", tri_gltf(extra=cycle))

# Skinned triangle whose JOINTS_0 names joint 5 of a 1-joint skin.
def skinned(joint_value, times=(0.0, 1.0)):
    pos = b"".join(struct.pack("<3f", *p) for p in [(0, 0, 0), (1, 0, 0), (0, 1, 0)])
    idx = struct.pack("<3H", 0, 1, 2) + b"\0\0"
    joints = struct.pack("<12B", joint_value, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0)
    weights = struct.pack("<12f", 1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0)
    tbytes = struct.pack("<2f", *times)
    rot = struct.pack("<8f", 0, 0, 0, 1, 0, 0, 0, 1)
    parts = [pos, idx, joints, weights, tbytes, rot]
    views, off = [], 0
    for p in parts:
        views.append({"buffer": 0, "byteOffset": off, "byteLength": len(p)})
        off += len(p)
    data = b"".join(parts)
    return {
        "asset": {"version": "2.0"},
        "scene": 0, "scenes": [{"nodes": [0, 1]}],
        "nodes": [{"mesh": 0, "skin": 0}, {"name": "bone"}],
        "skins": [{"joints": [1]}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "JOINTS_0": 2, "WEIGHTS_0": 3}, "indices": 1}]}],
        "animations": [{"name": "a", "samplers": [{"input": 4, "output": 5}], "channels": [{"sampler": 0, "target": {"node": 1, "path": "rotation"}}]}],
        "buffers": [{"byteLength": len(data), "uri": b64(data)}],
        "bufferViews": views,
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]},
            {"bufferView": 1, "componentType": 5123, "count": 3, "type": "SCALAR"},
            {"bufferView": 2, "componentType": 5121, "count": 3, "type": "VEC4"},
            {"bufferView": 3, "componentType": 5126, "count": 3, "type": "VEC4"},
            {"bufferView": 4, "componentType": 5126, "count": 2, "type": "SCALAR", "min": [min(times)], "max": [max(times)]},
            {"bufferView": 5, "componentType": 5126, "count": 2, "type": "VEC4"},
        ],
    }
write_json("joint_out_of_range.gltf", skinned(5))
write_json("animation_times_decreasing.gltf", skinned(0, times=(1.0, 0.0)))
# Found by fuzzing: keys at -146,432 s asked for 40 hours of frames (two minutes to bake).
write_json("animation_times_negative.gltf", skinned(0, times=(-146432.0, 0.0)))
write_json("animation_times_too_long.gltf", skinned(0, times=(0.0, 1.0e9)))

open("empty.obj", "w").write("")
open("comments_only.obj", "w").write("# nothing here\no thing\n")
open("index_out_of_range.obj", "w").write("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n")
open("nan_positions.obj", "w").write("v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n")
open("garbage.obj", "wb").write(bytes((i * 37 + 11) % 256 for i in range(300)))
open("bad_number.obj", "w").write("v 0 0 0\nv 1 zero 0\nv 0 1 0\nf 1 2 3\n")

HEAD = """HIERARCHY
ROOT hips
{
  OFFSET 0 90 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT leg
  {
    OFFSET 0 -45 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    End Site
    {
      OFFSET 0 -45 0
    }
  }
}
"""
open("missing_channels.bvh", "w").write(HEAD + "MOTION\nFrames: 2\nFrame Time: 0.033333\n0 90 0 0 0 0 0 0 0\n0 90 0 0 0\n")
open("missing_frames.bvh", "w").write(HEAD + "MOTION\nFrames: 10\nFrame Time: 0.033333\n0 90 0 0 0 0 0 0 0\n")
open("no_motion.bvh", "w").write(HEAD)
open("bad_channel.bvh", "w").write(HEAD.replace("Zrotation Xrotation Yrotation\n    End", "Zrotation Xrotation Wrotation\n    End") + "MOTION\nFrames: 1\nFrame Time: 0.1\n0 0 0 0 0 0 0 0 0\n")
open("unclosed.bvh", "w").write(HEAD[: HEAD.rfind("}")] + "MOTION\nFrames: 1\nFrame Time: 0.1\n0 0 0 0 0 0 0 0 0\n")
open("zero_frame_time.bvh", "w").write(HEAD + "MOTION\nFrames: 1\nFrame Time: 0\n0 0 0 0 0 0 0 0 0\n")
open("not_a_number.bvh", "w").write(HEAD + "MOTION\nFrames: 1\nFrame Time: 0.1\n0 0 0 0 x 0 0 0 0\n")
open("four_channels.bvh", "w").write(HEAD.replace("CHANNELS 3 Zrotation Xrotation Yrotation", "CHANNELS 4 Zrotation Xrotation Yrotation Xposition") + "MOTION\nFrames: 1\nFrame Time: 0.1\n0 0 0 0 0 0 0 0 0 0\n")
open("empty.bvh", "w").write("")
