"""Bakes for Blender play in Blender within their --max-error.

Every example keyframe file is baked with ``inbetween bake --target
blender``, imported with Blender's stock glTF importer (``bpy``, factory
settings) and played at random times with ``scene.frame_set(frame,
subframe)``; what Blender shows (object locations, quaternions, shape-key
values, the importer's Y-up to Z-up conversion undone) is compared with
``inbetween eval FILE.json`` at the same times. Negative control: the
generic (CUBICSPLINE) bake of the same files plays far off, because the
importer drops the tangents.

Needs ``bpy`` (Blender as a Python module, CPython 3.11, a 370 MB wheel):
skipped with a notice where it is missing. Run it with
``python -m venv target/bpyvenv && target/bpyvenv/bin/pip install
"bpy==4.5.*" pytest && target/bpyvenv/bin/python -m pytest
python/tests/test_blender.py`` after ``cargo build --release``.
"""

import csv
import glob
import io
import os
import re
import subprocess

import numpy as np
import pytest

if os.environ.get("INBETWEEN_REQUIRE_BPY") == "1":
    import bpy  # CI: its absence is a failure
else:
    bpy = pytest.importorskip("bpy", reason="bpy (Blender as a module) is not installed: the Blender playback test is skipped")

EXE = os.path.join("target", "release", "inbetween")
MAX_ERROR = 1e-4


def bake(src, out, target):
    r = subprocess.run([EXE, "bake", src, "-o", out, "--target", target], capture_output=True, text=True, check=True)
    # "channel -> node/path: ..." per channel
    lines = [re.match(r"(\S+) -> (.+)/(translation|rotation|scale|weights): ", x) for x in r.stdout.splitlines()]
    return [(m[1], m[2], m[3]) for m in lines if m], r.stdout + r.stderr


def reference(src, times):
    at = ",".join(repr(float(t)) for t in times)
    r = subprocess.run([EXE, "eval", src, "--at", at, "--device", "cpu"], capture_output=True, text=True, check=True)
    rows = list(csv.reader(io.StringIO(r.stdout)))
    head, data = rows[0], np.array([[float(x) for x in row] for row in rows[1:]])
    return {h: data[:, k] for k, h in enumerate(head)}


def play(glb, channels, times):
    """What Blender shows at each time, per channel, in glTF's axes."""
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.import_scene.gltf(filepath=glb)
    scene = bpy.context.scene
    fps = scene.render.fps / scene.render.fps_base
    out = {c: [] for c, _, _ in channels}
    # each channel's own key range (past it glTF holds the end values, as
    # the bake's report says where the source extrapolates)
    ranges = {}
    for c, node, path in channels:
        o = bpy.data.objects[node]
        owner = o.data.shape_keys if path == "weights" else o
        lo, hi = owner.animation_data.action.frame_range
        ranges[c] = (lo / fps, hi / fps)
    for t in times:
        frame = t * fps
        scene.frame_set(int(np.floor(frame)), subframe=float(frame - np.floor(frame)))
        for c, node, path in channels:
            o = bpy.data.objects[node]
            if path == "translation":
                x, y, z = o.location
                out[c].append([x, z, -y])
            elif path == "scale":
                x, y, z = o.scale
                out[c].append([x, z, y])
            elif path == "rotation":
                w, x, y, z = o.rotation_quaternion
                out[c].append([x, z, -y, w])
            else:
                keys = o.data.shape_keys.key_blocks
                out[c].append([k.value for k in list(keys)[1:]])
    return {c: np.array(v) for c, v in out.items()}, ranges


def errors(src, glb, channels, rng):
    # the file's time range: the eval of its key range
    r = subprocess.run([EXE, "eval", src, "--samples", "2", "--device", "cpu"], capture_output=True, text=True, check=True)
    t0, t1 = (float(row.split(",")[0]) for row in r.stdout.splitlines()[1:3])
    times = np.sort(rng.uniform(t0, t1, 200))
    want = reference(src, times)
    got, ranges = play(glb, channels, times)
    worst = {}
    for c, _, path in channels:
        lo, hi = ranges[c]
        inside = (times >= lo - 1e-6) & (times <= hi + 1e-6)
        g = got[c][inside]
        want_c = {h: v[inside] for h, v in want.items()}
        if path == "rotation":
            w = np.stack([want_c[f"{c}.{a}"] for a in "xyzw"], axis=1)
            g = g / np.linalg.norm(g, axis=1)[:, None]
            # the angle of conj(g) w as 2 atan2(|v|, |w|) (an arccos of the
            # dot product cannot tell f32 quaternions 1e-3 rad apart)
            gv, gw, wv, ww = g[:, :3], g[:, 3], w[:, :3], w[:, 3]
            dv = gw[:, None] * wv - ww[:, None] * gv - np.cross(gv, wv)
            dw = gw * ww + np.sum(gv * wv, axis=1)
            worst[c] = float(np.max(2 * np.arctan2(np.linalg.norm(dv, axis=1), np.abs(dw))))
        else:
            cols = [h for h in want_c if h == c or re.fullmatch(re.escape(c) + r"\.[xyzw]", h)]
            w = np.stack([want_c[h] for h in cols], axis=1)
            if path in ("translation", "scale") and w.shape[1] == 2:
                w = np.concatenate([w, np.zeros((len(w), 1)) if path == "translation" else np.ones((len(w), 1))], axis=1)
            if path == "weights":
                # (Blender clamps shape-key values to their slider range)
                clipped = float(np.max(np.linalg.norm(g - np.clip(w, 0.0, 1.0), axis=1)))
                worst[c + " clamped"] = clipped
            worst[c] = float(np.max(np.linalg.norm(g - w, axis=1)))
    return worst


def examples():
    files = sorted(glob.glob("examples/*.json"))
    return [f for f in files if not f.endswith(("crowd.json", "characters.json"))]


def test_blender_plays_blender_bakes_within_their_max_error(tmp_path):
    assert os.path.exists(EXE), "the command is built by cargo build --release"
    rng = np.random.default_rng(2026)
    generic_worst = 0.0
    checked = 0
    for src in examples():
        name = os.path.basename(src)[:-5]
        glb = str(tmp_path / f"{name}.glb")
        channels, report = bake(src, glb, "blender")
        # weights past [0, 1] are clamped by Blender: the report says so
        clamped = {c for c, _, p in channels if p == "weights" and re.search(rf"^{re.escape(c)} -> .*outside \[0, 1\]", report, re.M)}
        worst = errors(src, glb, channels, rng)
        for c, _, path in channels:
            print(f"{name}: {c}: {worst[c]:.2e}" + (f", {worst[c + ' clamped']:.2e} from the source clamped to [0, 1]" if path == "weights" else ""))
            if c in clamped:
                # what Blender plays is the source clamped, as the report
                # warns, and the source does leave [0, 1]
                assert worst[c + " clamped"] <= MAX_ERROR, f"{name}: {c}"
                assert worst[c] > 0.1, f"{name}: {c}"
            else:
                assert worst[c] <= MAX_ERROR, f"{name}: {c} plays {worst[c]:e} off in Blender"
            checked += 1
        channels, _ = bake(src, str(tmp_path / f"{name}-generic.glb"), "generic")
        generic = errors(src, str(tmp_path / f"{name}-generic.glb"), channels, rng)
        print(f"{name} generic: " + ", ".join(f"{c} {e:.2e}" for c, e in generic.items() if not c.endswith(" clamped")))
        generic_worst = max([generic_worst, *generic.values()])
    assert checked >= 10, checked
    # negative control: CUBICSPLINE keys, whose tangents the importer drops
    assert generic_worst > 100 * MAX_ERROR, generic_worst
