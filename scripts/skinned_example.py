# Writes examples/skinned.gltf: a four-joint arm under a non-joint armature,
# a skinned strip of 18 vertices, and two animations (wave, reach).
# python3 scripts/skinned_example.py
import json, math, os, sys
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from gltf_buffer import Buffer
gb = Buffer()
floats, ints = gb.floats, gb.ints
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
I = gb.indices(tri)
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
  "buffers": gb.buffers(),
  "bufferViews": gb.views, "accessors": gb.accessors,
}
json.dump(doc, open(os.path.join(os.path.dirname(__file__), "..", "examples", "skinned.gltf"), "w"), indent=1)
