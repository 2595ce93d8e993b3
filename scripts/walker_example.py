# Writes examples/walker.gltf: a small rigged walker for crowds (issue:
# characters in the crowd). Nodes: "walker" (armature, not a joint) with
# the joints "hips" (and its child "head") and the two feet "foot_l",
# "foot_r" (children of the armature: their keys are where the feet are).
# Two clips with root motion along +Z (the character faces +Z, +Y up):
#   walk: 1.0 s a cycle, stride 1.3 m; left foot on the ground for phases
#         [0, 0.6], right foot for [0.5, 1.1] (i.e. [0.5, 1] and [0, 0.1]);
#   run:  0.75 s a cycle, stride 2.4 m; left [0, 0.35], right [0.5, 0.85].
# Every channel is LINEAR with keys at the same times, so a planted foot
# stands exactly still in the clip while the hips move on at an even
# speed: the feet test (tests/characters.rs) knows these intervals.
# python3 scripts/walker_example.py
import json, math, os, sys
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from gltf_buffer import Buffer
gb = Buffer()
floats, ints = gb.floats, gb.ints

HIPS, HEAD, FOOT_L, FOOT_R = 0, 1, 2, 3          # joint indices
rest = {HIPS: (0.0, 0.9, 0.0), HEAD: (0.0, 0.55, 0.0), FOOT_L: (0.12, 0.05, 0.0), FOOT_R: (-0.12, 0.05, 0.0)}
bind = {HIPS: (0.0, 0.9, 0.0), HEAD: (0.0, 1.45, 0.0), FOOT_L: (0.12, 0.05, 0.0), FOOT_R: (-0.12, 0.05, 0.0)}

pos, joints, weights, tri = [], [], [], []
def box(lo, hi, top_joint, bottom_joint=None, bottom_y=None):
    # 8 corners; with bottom_joint, corners at y < bottom_y follow it
    base = len(pos) // 3
    for k in range(8):
        x = hi[0] if k & 1 else lo[0]; y = hi[1] if k & 2 else lo[1]; z = hi[2] if k & 4 else lo[2]
        pos.extend([x, y, z])
        j = bottom_joint if bottom_joint is not None and y < bottom_y else top_joint
        joints.extend([j, 0, 0, 0]); weights.extend([1.0, 0.0, 0.0, 0.0])
    for a, b, c, d in [(0, 2, 3, 1), (4, 5, 7, 6), (0, 1, 5, 4), (2, 6, 7, 3), (0, 4, 6, 2), (1, 3, 7, 5)]:
        tri.extend([base + a, base + b, base + c, base + a, base + c, base + d])
box((-0.17, 0.8, -0.1), (0.17, 1.35, 0.1), HIPS)                 # body
box((-0.11, 1.37, -0.1), (0.11, 1.6, 0.12), HEAD)                # head
for s, foot in ((1, FOOT_L), (-1, FOOT_R)):
    x0, x1 = sorted((s * 0.07, s * 0.16))
    box((x0, 0.08, -0.05), (x1, 0.85, 0.05), HIPS, foot, 0.5)     # leg: hips above, foot below
    box((x0 - 0.01, 0.0, -0.07), (x1 + 0.01, 0.1, 0.2), foot)    # foot
P = floats(pos, "VEC3", True, 34962)
J = ints(joints, 5121, "VEC4")
W = floats(weights, "VEC4", False, 34962)
I = gb.indices(tri)
ibm = []
for j in (HIPS, HEAD, FOOT_L, FOOT_R):
    x, y, z = bind[j]; ibm += [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, -x, -y, -z, 1]
IBM = floats(ibm, "MAT4")

def clip(name, period, stride, left, right, lift):
    # phases: 24 even steps and every contact edge, so LINEAR keys hold the
    # planted feet exactly
    edges = {left[0], left[1] % 1.0, right[0], right[1] % 1.0}
    ph = sorted(set([i / 24 for i in range(25)]) | {e for e in edges})
    def foot_at(p, contact, x):
        a, b = contact; L = b - a
        land = (0.3 if a == 0.0 else 0.8) * stride     # the step planted at phase a of cycle 0
        # which step holds the foot at phase p: the last touch-down at or before p
        k = math.floor(p - a + 1e-12)                 # touch-downs since phase a of cycle 0
        q = p - (a + k)
        if q <= L + 1e-12:
            return [x, 0.05, land + k * stride]
        s = (q - L) / (1.0 - L)
        return [x, 0.05 + lift * math.sin(math.pi * s), land + k * stride + stride * s]
    t = [p * period for p in ph]
    T = floats(t, "SCALAR", True)
    hips = sum(([0.02 * math.sin(2 * math.pi * p), 0.9 + 0.03 * math.cos(4 * math.pi * p), stride * p] for p in ph), [])
    head = sum(([0.0, 0.0, math.sin(0.04 * math.sin(2 * math.pi * p) / 2), math.cos(0.04 * math.sin(2 * math.pi * p) / 2)] for p in ph), [])
    fl = sum((foot_at(p, left, 0.12) for p in ph), [])
    fr = sum((foot_at(p, right, -0.12) for p in ph), [])
    out = []
    for node, path, data, ty in ((1, "translation", hips, "VEC3"), (2, "rotation", head, "VEC4"), (3, "translation", fl, "VEC3"), (4, "translation", fr, "VEC3")):
        out.append((node, path, floats(data, ty)))
    return {"name": name,
            "channels": [{"sampler": i, "target": {"node": n, "path": p}} for i, (n, p, _) in enumerate(out)],
            "samplers": [{"input": T, "output": o, "interpolation": "LINEAR"} for (_, _, o) in out]}
walk = clip("walk", 1.0, 1.3, (0.0, 0.6), (0.5, 1.1), 0.12)
run = clip("run", 0.75, 2.4, (0.0, 0.35), (0.5, 0.85), 0.2)
doc = {
  "asset": {"version": "2.0", "generator": "inbetween scripts/walker_example.py"},
  "scene": 0,
  "scenes": [{"nodes": [0, 5]}],
  "nodes": [
    {"name": "walker", "children": [1, 3, 4]},
    {"name": "hips", "translation": list(rest[HIPS]), "children": [2]},
    {"name": "head", "translation": list(rest[HEAD])},
    {"name": "foot_l", "translation": list(rest[FOOT_L])},
    {"name": "foot_r", "translation": list(rest[FOOT_R])},
    {"name": "body", "mesh": 0, "skin": 0},
  ],
  "skins": [{"name": "walker", "joints": [1, 2, 3, 4], "inverseBindMatrices": IBM, "skeleton": 0}],
  "meshes": [{"name": "walker", "primitives": [{"attributes": {"POSITION": P, "JOINTS_0": J, "WEIGHTS_0": W}, "indices": I, "material": 0}]}],
  "materials": [{"name": "cloth", "pbrMetallicRoughness": {"baseColorFactor": [0.25, 0.55, 0.95, 1.0], "metallicFactor": 0.0}}],
  "animations": [walk, run],
  "accessors": gb.accessors,
  "bufferViews": gb.views,
  "buffers": gb.buffers(),
}
json.dump(doc, open(os.path.join(os.path.dirname(__file__), "..", "examples", "walker.gltf"), "w"), indent=1)
