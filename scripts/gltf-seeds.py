#!/usr/bin/env python3
"""Writes small glTF files (one .gltf with an embedded buffer, one .glb) with
every sampler mode and target path: the glTF fuzzer's seeds, kept as its
regression inputs under tests/data/fuzz/gltf/.

    python3 scripts/gltf-seeds.py tests/data/fuzz/gltf

examples/rig.glb is the seed.glb it writes.
"""
import base64, json, math, struct, sys
from pathlib import Path

def build():
    bin_ = bytearray()
    views, accessors = [], []
    def floats(data, ty):
        comps = {"SCALAR": 1, "VEC3": 3, "VEC4": 4}[ty]
        off = len(bin_)
        bin_.extend(struct.pack(f"<{len(data)}f", *data))
        views.append({"buffer": 0, "byteOffset": off, "byteLength": 4 * len(data)})
        acc = {"bufferView": len(views) - 1, "componentType": 5126,
               "count": len(data) // comps, "type": ty}
        if ty != "VEC4":
            acc["min"] = [min(data[c::comps]) for c in range(comps)]
            acc["max"] = [max(data[c::comps]) for c in range(comps)]
        accessors.append(acc)
        return len(accessors) - 1
    floats([0, 0, 0, 1, 0, 0, 0, 1, 0], "VEC3")  # mesh positions
    # six morph targets (the weights channel animates six weights)
    targets = [floats([0, 0, 0.1 * j, 0.1 * j, 0, 0, 0, 0.1 * j, 0], "VEC3") for j in range(1, 7)]
    times = floats([0.0, 0.5, 2.0, 2.25], "SCALAR")
    def rot(a):
        return [0.0, math.sin(a / 2), 0.0, math.cos(a / 2)]
    lin = floats(sum((rot(a) for a in (0.0, 1.0, 2.5, -1.0)), []), "VEC4")
    cub_r = []
    for a in (0.0, 1.0, 2.5, -1.0):
        cub_r += [0.1, 0.0, -0.1, 0.0] + rot(a) + [0.0, 0.2, 0.0, -0.1]
    cub_r = floats(cub_r, "VEC4")
    cub_t = floats([c for k in range(4) for c in (0.5, 0, 0, k, k * k, 0, 0, 0.5, 0)], "VEC3")
    step_s = floats([1, 1, 1, 2, 2, 2, 1, 2, 3, 0.5, 0.5, 0.5], "VEC3")
    weights = floats([((k * 6 + j) % 5) / 4.0 for k in range(4) for j in range(6)], "SCALAR")
    anims = [{
        "name": "walk",
        "samplers": [
            {"input": times, "output": cub_t, "interpolation": "CUBICSPLINE"},
            {"input": times, "output": cub_r, "interpolation": "CUBICSPLINE"},
            {"input": times, "output": step_s, "interpolation": "STEP"},
            {"input": times, "output": weights, "interpolation": "LINEAR"},
            {"input": times, "output": lin, "interpolation": "LINEAR"},
        ],
        "channels": [
            {"sampler": 0, "target": {"node": 0, "path": "translation"}},
            {"sampler": 1, "target": {"node": 0, "path": "rotation"}},
            {"sampler": 2, "target": {"node": 1, "path": "scale"}},
            {"sampler": 3, "target": {"node": 2, "path": "weights"}},
            {"sampler": 4, "target": {"node": 1, "path": "rotation"}},
        ],
    }]
    def doc(uri):
        buf = {"byteLength": len(bin_)}
        if uri:
            buf["uri"] = uri
        return {
            "asset": {"version": "2.0"},
            "nodes": [{"name": "hip"}, {"name": "arm"}, {"name": "face", "mesh": 0}],
            "meshes": [{"primitives": [{"attributes": {"POSITION": 0},
                                        "targets": [{"POSITION": t} for t in targets]}],
                        "weights": [0] * 6}],
            "buffers": [buf], "bufferViews": views, "accessors": accessors,
            "animations": anims,
        }
    return bytes(bin_), doc

def main(out):
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    bin_, doc = build()
    uri = "data:application/octet-stream;base64," + base64.b64encode(bin_).decode()
    (out / "seed-embedded.gltf").write_text(json.dumps(doc(uri)))
    j = json.dumps(doc(None)).encode()
    j += b" " * (-len(j) % 4)
    b = bin_ + b"\0" * (-len(bin_) % 4)
    total = 12 + 8 + len(j) + 8 + len(b)
    glb = b"glTF" + struct.pack("<II", 2, total) + struct.pack("<I", len(j)) + b"JSON" + j \
        + struct.pack("<I", len(b)) + b"BIN\0" + b
    (out / "seed.glb").write_bytes(glb)

if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "tests/data/fuzz/gltf")
