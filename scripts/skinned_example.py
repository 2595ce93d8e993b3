# Writes examples/skinned.gltf: a four-joint arm under a non-joint armature,
# a skinned strip of 18 vertices, and two animations (wave, reach).
# python3 scripts/skinned_example.py
import json, struct, base64, math
buf = bytearray(); views = []; accs = []
def view(b, target=None):
    while len(buf) % 4: buf.append(0)
    o = len(buf); buf.extend(b); views.append({"buffer": 0, "byteOffset": o, "byteLength": len(b)})
    if target: views[-1]["target"] = target
    return len(views) - 1
def floats(data, ty, minmax=False, target=None):
    n = {"SCALAR": 1, "VEC3": 3, "VEC4": 4, "MAT4": 16}[ty]
    v = view(struct.pack("<%df" % len(data), *data), target)
    a = {"bufferView": v, "componentType": 5126, "count": len(data) // n, "type": ty}
    if minmax:
        f = lambda x: struct.unpack("<f", struct.pack("<f", x))[0]
        a["min"] = [min(f(x) for x in data[c::n]) for c in range(n)]
        a["max"] = [max(f(x) for x in data[c::n]) for c in range(n)]
    accs.append(a); return len(accs) - 1
def ints(data, ct, ty, norm=False):
    fmt = {5121: "B", 5123: "H"}[ct]
    v = view(struct.pack("<%d%s" % (len(data), fmt), *data), 34962)
    a = {"bufferView": v, "componentType": ct, "count": len(data) // 4, "type": ty}
    if norm: a["normalized"] = True
    accs.append(a); return len(accs) - 1
# an arm of four joints along +Y, one unit apart, under a non-joint armature
heights = [0.0, 1.0, 2.0, 3.0]
pos, joints, weights = [], [], []
for i in range(9):           # rings of 2 vertices at y = 0, 0.5, ... 4
    y = 0.5 * i
    for x in (-0.2, 0.2):
        pos += [x, y, 0.0]
        j = min(int(y), 3); k = min(j + 1, 3); w = y - int(y) if j < 3 else 0.0
        joints += [j, k if w > 0 else 0, 0, 0]; weights += [1.0 - w, w, 0.0, 0.0]
tri = []
for i in range(8):
    a, b, c, d = 2 * i, 2 * i + 1, 2 * i + 2, 2 * i + 3
    tri += [a, b, c, b, d, c]
P = floats(pos, "VEC3", True, 34962); J = ints(joints, 5121, "VEC4"); W = floats(weights, "VEC4", False, 34962)
I = len(accs); v = view(struct.pack("<%dH" % len(tri), *tri), 34963); accs.append({"bufferView": v, "componentType": 5123, "count": len(tri), "type": "SCALAR"})
ibm = []
for h in heights:
    ibm += [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, -h, 0, 1]
IBM = floats(ibm, "MAT4")
def zrot(a):
    return [0.0, 0.0, math.sin(a / 2), math.cos(a / 2)]
def xrot(a):
    return [math.sin(a / 2), 0.0, 0.0, math.cos(a / 2)]
t = [0.0, 0.5, 1.0, 1.5, 2.0]
T = floats(t, "SCALAR", True)
wave_elbow = floats(sum((zrot(a) for a in [0.0, 0.6, 1.0, 0.6, 0.0]), []), "VEC4")
wave_wrist = floats(sum((zrot(a) for a in [0.0, -0.5, 0.3, -0.5, 0.0]), []), "VEC4")
t2 = [0.0, 1.0, 2.0]
T2 = floats(t2, "SCALAR", True)
reach_shoulder = floats(sum((xrot(a) for a in [0.0, -1.2, 0.0]), []), "VEC4")
reach_root = floats([0, 0, 0, 0, 0, 0.5, 0, 0, 0], "VEC3")
doc = {
  "asset": {"version": "2.0", "generator": "inbetween example"},
  "scene": 0,
  "scenes": [{"nodes": [0, 5]}],
  "nodes": [
    {"name": "armature", "children": [1], "rotation": [0, 0, 0, 1]},
    {"name": "shoulder", "children": [2]},
    {"name": "elbow", "translation": [0, 1, 0], "children": [3]},
    {"name": "wrist", "translation": [0, 1, 0], "children": [4]},
    {"name": "hand", "translation": [0, 1, 0]},
    {"name": "arm", "mesh": 0, "skin": 0}
  ],
  "skins": [{"name": "arm", "joints": [1, 2, 3, 4], "inverseBindMatrices": IBM, "skeleton": 0}],
  "meshes": [{"name": "arm", "primitives": [{"attributes": {"POSITION": P, "JOINTS_0": J, "WEIGHTS_0": W}, "indices": I}]}],
  "animations": [
    {"name": "wave", "samplers": [{"input": T, "output": wave_elbow}, {"input": T, "output": wave_wrist}],
     "channels": [{"sampler": 0, "target": {"node": 2, "path": "rotation"}}, {"sampler": 1, "target": {"node": 3, "path": "rotation"}}]},
    {"name": "reach", "samplers": [{"input": T2, "output": reach_shoulder}, {"input": T2, "output": reach_root}],
     "channels": [{"sampler": 0, "target": {"node": 1, "path": "rotation"}}, {"sampler": 1, "target": {"node": 0, "path": "translation"}}]}
  ],
  "buffers": [{"byteLength": len(buf), "uri": "data:application/octet-stream;base64," + base64.b64encode(bytes(buf)).decode()}],
  "bufferViews": views, "accessors": accs,
}
import os
json.dump(doc, open(os.path.join(os.path.dirname(__file__), "..", "examples", "skinned.gltf"), "w"), indent=1)
