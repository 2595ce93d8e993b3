"""inbetween.dask on a local distributed cluster (two worker processes,
localhost only): results equal the one-process calls bit for bit, also
after a worker is killed mid-bake; pickling by keys."""

import os
import pickle
import signal
import time

import numpy as np
import pytest

import inbetween

dask = pytest.importorskip("dask")
distributed = pytest.importorskip("distributed")
zarr = pytest.importorskip("zarr")
import dask.array as da  # noqa: E402

import inbetween.dask as idask  # noqa: E402

INTERPS = ["linear", "hermite", "catmull-rom", "kochanek-bartels", "bezier", "polynomial"]


def tracks(n, seed=3, piecewise=False):
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        k = int(rng.integers(3, 9))
        dim = int(rng.integers(1, 5))
        times = np.cumsum(rng.uniform(0.2, 1.5, k)) - 1.0
        vals = rng.uniform(-5, 5, (k, dim))
        interp = INTERPS[i % (len(INTERPS) - piecewise)]
        kw = {}
        if interp == "kochanek-bartels":
            kw["tcb"] = rng.uniform(-0.5, 0.5, (k, 3))
        if interp in ("hermite", "bezier"):
            kw["tangents"] = rng.uniform(-2, 2, (k, 2, dim))
        out.append(inbetween.Track(times, vals, interp, extrapolation=["clamp", "linear", "cycle"][i % 3], name=f"t{i}", **kw))
    return out


def rotations(n, seed=4):
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        q = rng.normal(size=(5, 4))
        q /= np.linalg.norm(q, axis=1, keepdims=True)
        out.append(inbetween.Rotation(np.arange(5.0), q, ["slerp", "squad", "nlerp"][i % 3], name=f"r{i}"))
    return out


@pytest.fixture(scope="module")
def client():
    cluster = distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None
    )
    c = distributed.Client(cluster)
    yield c
    c.close()
    cluster.close()


def test_tracks_and_rotations_pickle_by_their_keys():
    ts = np.linspace(-3, 12, 2001)
    for t in tracks(24) + rotations(6):
        blob = pickle.dumps(t)
        u = pickle.loads(blob)
        assert u.name == t.name
        if isinstance(t, inbetween.Track):
            assert u.dim == t.dim and u.interpolation == t.interpolation
            a, da_ = t(ts, derivative=True)
            b, db = u(ts, derivative=True)
            assert np.array_equal(a, b) and np.array_equal(da_, db), t.name
            nkeys = len(t.times)
        else:
            assert np.array_equal(t(ts), u(ts)), t.name
            nkeys = 5
        # of the order of the keys: 19 (17) float64 a key and a little
        assert len(blob) < 160 * nkeys + 600, (t.name, len(blob))
    # negative control: another track evaluates otherwise
    a, b = tracks(2)
    assert not np.array_equal(pickle.loads(pickle.dumps(a))(ts), b(ts))
    # a hand-made bad state is refused with a message, not a crash
    with pytest.raises(ValueError, match="numbers a key"):
        inbetween._track_from_state("x", "linear", 0.0, "clamp", np.zeros((2, 5)))


def test_grid_and_bake_on_a_cluster_equal_one_process(client):
    ts = tracks(400, piecewise=True)  # (the grid is cubic segments only)
    samples = 3000  # 1.2e6 samples
    want = inbetween.grid(ts, samples)
    got = idask.grid(ts, samples, track_chunk=37)
    assert got.shape == want.shape and got.dtype == np.float32
    assert got.numblocks[0] == 11
    assert np.array_equal(got.compute(), want)

    chans = tracks(30, seed=9) + rotations(6)
    times = np.linspace(-2.0, 11.0, 40_000)  # 1.44e6 samples
    vals, ders = inbetween.bake(chans, times, derivative=True, device="cpu")
    gv, gd = idask.bake(chans, times, derivative=True, device="cpu", time_chunk=3000, track_chunk=7)
    assert len(gv) == len(chans) and gv[0].numblocks[0] == 14
    gv, gd = dask.compute(gv, gd)
    for k in range(len(chans)):
        assert np.array_equal(gv[k], vals[k]) and np.array_equal(gd[k], ders[k]), chans[k].name
    # times as a dask array, chunked its own way
    dv = idask.bake(chans, da.from_array(times, chunks=7001), device="cpu", track_chunk=10)
    assert dv[3].chunks[0][0] == 7001
    for a, b in zip(dask.compute(dv)[0], vals):
        assert np.array_equal(a, b)
    # negative control: other times give other values
    other = idask.bake(chans[:1], times + 1e-3, device="cpu")[0].compute()
    assert not np.array_equal(other, vals[0])


def test_a_worker_killed_mid_bake_loses_nothing():
    cluster = distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None
    )
    client = distributed.Client(cluster)
    try:
        chans = tracks(64, seed=11)
        times = np.linspace(0.0, 9.0, 60_000)  # 3.84e6 samples in 120 tasks
        want = inbetween.bake(chans, times, device="cpu")
        arrays = idask.bake(chans, times, device="cpu", time_chunk=2000, track_chunk=16)
        with distributed.get_task_stream(client) as stream:
            fut = client.compute(arrays)
            pids = client.run(os.getpid)
            def count(dask_scheduler):
                return len(dask_scheduler.tasks)

            def in_memory(dask_scheduler):
                return sum(t.state == "memory" for t in dask_scheduler.tasks.values())

            # once the graph is in and a fifth of it is done, kill one worker outright
            deadline = time.time() + 60
            while client.run_on_scheduler(count) == 0 and time.time() < deadline:
                time.sleep(0.005)
            total = client.run_on_scheduler(count)
            while client.run_on_scheduler(in_memory) < total // 5 and time.time() < deadline:
                time.sleep(0.005)
            done_at_kill = client.run_on_scheduler(in_memory)
            victim = sorted(pids.values())[0]
            os.kill(victim, signal.SIGKILL)
            got = client.gather(fut)
        for a, b in zip(got, want):
            assert np.array_equal(a, b)
        runs = {}
        for t in stream.data:
            runs[t["key"]] = runs.get(t["key"], 0) + 1
        rerun = sum(n - 1 for n in runs.values())
        print(
            f"killed worker {victim} with {done_at_kill} of {total} tasks done: "
            f"{len(runs)} tasks ran, {rerun} of them again"
        )
        assert done_at_kill < total, "the kill came after the bake"
        assert rerun >= 1, "nothing was recomputed"
    finally:
        client.close()
        cluster.close()


def test_bake_to_zarr_writes_each_channel_with_its_times(tmp_path, client):
    chans = tracks(5, seed=5) + rotations(2)
    chans.append(tracks(1, seed=6)[0])  # a second "t0"
    times = np.linspace(0.0, 4.0, 10_001)
    vals, ders = inbetween.bake(chans, times, derivative=True, device="cpu")
    g = idask.bake_to_zarr(
        tmp_path / "bake.zarr", chans, times, derivative=True, device="cpu", time_chunk=1000, track_chunk=3
    )
    g = zarr.open_group(str(tmp_path / "bake.zarr"), mode="r")
    assert np.array_equal(g["times"][:], times)
    assert g["times"].attrs["count"] == 10_001
    names = [c.name for c in chans]
    names[-1] = "t0#2"
    for k, name in enumerate(names):
        z = g[name]
        assert z.chunks[0] == 1000
        assert z.attrs["channel"] == chans[k].name and z.attrs["times"] == "times"
        assert np.array_equal(z[:], vals[k]), name
        assert np.array_equal(g[f"{name}.d"][:], ders[k]), name


def test_the_module_needs_no_dask_to_import_inbetween():
    import subprocess
    import sys

    code = "import sys; sys.modules['dask'] = None; import inbetween; print(inbetween.Track.__name__)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0 and out.stdout.strip() == "Track", out.stderr
    code = "import sys; sys.modules['dask'] = None; import inbetween.dask"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode != 0 and "dask" in out.stderr


def test_the_guides_dask_example_runs_as_written(tmp_path, monkeypatch):
    root = os.path.join(os.path.dirname(__file__), "..", "..")
    readme = open(os.path.join(root, "docs", "python.md")).read()
    start = readme.index("```python\nimport numpy as np, inbetween, inbetween.dask")
    code = readme[start + len("```python\n") : readme.index("```", start + 10)]
    code = code.replace('"examples/', '"' + os.path.abspath(os.path.join(root, "examples")) + "/")
    monkeypatch.chdir(tmp_path)
    scope = {}
    try:
        exec(compile(code, "docs/python.md", "exec"), scope)
        assert (tmp_path / "walk.zarr").is_dir()
        g = zarr.open_group(str(tmp_path / "walk.zarr"), mode="r")
        assert np.array_equal(g[scope["tracks"][0].name][:], scope["first"])
        assert scope["grid"].shape == (len(scope["tracks"]), 10_000, 4)
        assert scope["motion"]["position"].shape == (240, 421, 3)
    finally:
        if "client" in scope:
            cluster = scope["client"].cluster
            scope["client"].close()
            cluster.close()


def walkers(n, seed=12):
    rng = np.random.default_rng(seed)
    paths = [
        inbetween.Track(np.arange(6.0), rng.uniform(-20, 20, (6, 2 + i % 2)), "catmull-rom", name=f"p{i}")
        for i in range(40)
    ]
    agents = {
        "path": rng.integers(0, 40, n),
        "profile": rng.integers(0, 3, n),
        "start": rng.uniform(-3, 1, n),
        "duration": rng.uniform(2, 8, n),
        "loop": rng.integers(0, 3, n),
        "offset": rng.uniform(-1, 1, n),
    }
    return inbetween.Crowd(paths, ["constant", "ease-sine", "ease:0.2,0.7"], agents, up=[0, 0, 1])


def test_crowds_pickle_by_their_description():
    root = os.path.join(os.path.dirname(__file__), "..", "..")
    for c in [walkers(3000), inbetween.Crowd.from_file(os.path.join(root, "examples", "crowd.json"))]:
        blob = pickle.dumps(c)
        d = pickle.loads(blob)
        assert len(d) == len(c)
        times = np.linspace(-1.0, 12.0, 17)
        a, b = c.frames(times), d.frames(times)
        assert a.dtype == b.dtype
        for f in a.dtype.names:
            assert np.array_equal(a[f], b[f], equal_nan=True), f
        # of the order of the description (7 float64 an agent, the paths'
        # keys), not of the tables (256 intervals a path)
        assert len(blob) < 80 * len(c) + 20_000, len(blob)
    # a part of a crowd is those agents alone
    c = walkers(100)
    part = c._agents(10, 30)
    assert len(part) == 20
    p, h = c.frame(2.5)
    q, k = part.frame(2.5)
    assert np.array_equal(p[10:30], q) and np.array_equal(h[10:30], k)


def test_crowds_on_a_cluster_equal_one_process(client):
    root = os.path.join(os.path.dirname(__file__), "..", "..")
    c = walkers(20_000)
    times = np.arange(60) / 24.0  # 1.2e6 agent-frames
    out = idask.crowd(c, times, agent_chunk=3000, frame_chunk=16, device="cpu")
    assert out["position"].shape == (60, 20_000, 3) and out["position"].numblocks == (4, 7, 1)
    got = dask.compute(out)[0]
    want = c.frames(times)
    for name, fields in [("position", ["position.x", "position.y", "position.z"]), ("heading", ["heading.x", "heading.y", "heading.z"])]:
        w = np.stack([want[f] for f in fields], axis=-1).reshape(60, 20_000, 3)
        assert np.array_equal(got[name], w, equal_nan=True), name
    # particles: life and attributes too
    cf = inbetween.Crowd.from_file(os.path.join(root, "examples", "crowd.json"))
    times = np.linspace(0.0, 12.0, 40)
    out = dask.compute(idask.crowd(cf, times, agent_chunk=100, frame_chunk=7, device="cpu"))[0]
    want = cf.frames(times)
    n = len(cf)
    assert set(out) == {"position", "heading", "size", "color", "alive"}
    assert np.array_equal(out["alive"], want["alive"].reshape(40, n))
    assert np.array_equal(out["size"], want["size"].reshape(40, n), equal_nan=True)
    col = np.stack([want[f"color.{c}"] for c in "xyzw"], axis=-1).reshape(40, n, 4)
    assert np.array_equal(out["color"], col, equal_nan=True)
    # negative control: another time is another frame
    other = idask.crowd(cf, times + 0.01, agent_chunk=100, device="cpu")["position"].compute()
    assert not np.array_equal(other, out["position"], equal_nan=True)
