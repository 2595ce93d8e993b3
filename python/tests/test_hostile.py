"""Hostile input on the Python package (round 4): nothing that was there is
deleted, every call is safe from many threads, crafted state and odd
arrays raise a Python exception naming the argument (never a
PanicException), and no silent NaN comes back."""

import os
import pickle
import threading
import time
import warnings

import numpy as np
import pytest

import inbetween

ROOT = os.path.join(os.path.dirname(__file__), "..", "..")
CROWD = os.path.abspath(os.path.join(ROOT, "examples", "crowd.json"))


def line():
    return inbetween.Track([0.0, 1.0, 2.0], np.array([[0.0, 0.0], [1.0, 2.0], [3.0, 1.0]]), "catmull-rom")


def named(name, dim=1):
    v = np.arange(3 * dim, dtype=float).reshape(3, dim)
    return inbetween.Track([0.0, 1.0, 2.0], v, "linear", name=name)


class TestZarrKeepsWhatWasThere:
    """`bake_to_zarr` deleted the working folder's files for the path "",
    emptied folders that were not Zarr stores and groups' other arrays, and
    wiped a group before failing on a name it would write twice."""

    @pytest.fixture(autouse=True)
    def _imports(self):
        self.zarr = pytest.importorskip("zarr")
        self.idask = pytest.importorskip("inbetween.dask")

    def test_no_path_deletes_anything(self, tmp_path, monkeypatch):
        monkeypatch.chdir(tmp_path)
        (tmp_path / "keep.txt").write_text("mine")
        (tmp_path / "folder").mkdir()
        (tmp_path / "folder" / "data.bin").write_bytes(b"12345")
        times = np.linspace(0, 2, 50)
        for path in ["", ".", str(tmp_path), "folder", "keep.txt"]:
            with pytest.raises(ValueError, match="nothing|empty"):
                self.idask.bake_to_zarr(path, [line()], times, device="cpu")
        assert (tmp_path / "keep.txt").read_text() == "mine"
        assert (tmp_path / "folder" / "data.bin").read_bytes() == b"12345"
        assert sorted(os.listdir(tmp_path)) == ["folder", "keep.txt"]

    def test_an_existing_group_keeps_its_arrays(self, tmp_path):
        store = str(tmp_path / "s.zarr")
        g = self.zarr.open_group(store, mode="w")
        other = g.create_array("other", shape=(3,), dtype=np.float64)
        other[:] = [1.0, 2.0, 3.0]
        times = np.linspace(0, 2, 50)
        out = self.idask.bake_to_zarr(store, [named("walk", 2)], times, device="cpu")
        assert sorted(out.keys()) == ["other", "times", "walk"]
        assert list(self.zarr.open_group(store, mode="r")["other"][:]) == [1.0, 2.0, 3.0]
        # the same arrays again would replace them: refused, nothing touched
        before = self.zarr.open_group(store, mode="r")["walk"][:]
        with pytest.raises(ValueError, match="already"):
            self.idask.bake_to_zarr(store, [named("walk", 2)], times + 1, device="cpu")
        after = self.zarr.open_group(store, mode="r")
        assert np.array_equal(after["walk"][:], before) and list(after["other"][:]) == [1.0, 2.0, 3.0]

    def test_names_written_twice_are_refused_before_writing(self, tmp_path):
        times = np.linspace(0, 2, 50)
        for tracks, derivative in [([named("times")], False), ([named("a"), named("a.d")], True)]:
            store = tmp_path / f"s{len(tracks)}.zarr"
            with pytest.raises(ValueError, match="twice"):
                self.idask.bake_to_zarr(str(store), tracks, times, derivative=derivative, device="cpu")
            assert not store.exists()
        # an empty folder and a new path are fine (negative control)
        (tmp_path / "empty").mkdir()
        g = self.idask.bake_to_zarr(str(tmp_path / "empty"), [named("a"), named("b")], times, True, device="cpu")
        assert sorted(g.keys()) == ["a", "a.d", "b", "b.d", "times"]


class TestThreads:
    def test_a_crowd_from_eight_threads(self):
        crowd = inbetween.Crowd.from_file(CROWD)
        times = np.arange(6) / 24
        want = crowd.frames(times)
        errors, results = [], []

        def work():
            for _ in range(20):
                try:
                    results.append(crowd.frames(times))
                except Exception as e:  # the borrow check failed 140 of 160
                    errors.append(e)

        threads = [threading.Thread(target=work) for _ in range(8)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        assert not errors, errors[:3]
        assert len(results) == 160
        assert all(r.tobytes() == want.tobytes() for r in results)

    def test_the_dask_crowd_under_the_threaded_scheduler(self):
        dask = pytest.importorskip("dask")
        idask = pytest.importorskip("inbetween.dask")
        crowd = inbetween.Crowd.from_file(CROWD)
        times = np.arange(96) / 24
        motion = idask.crowd(crowd, times, agent_chunk=100, frame_chunk=16, device="cpu")
        with dask.config.set(scheduler="threads"):
            pos = motion["position"].compute()
        rows = crowd.frames(times)
        want = np.stack([rows["position.x"], rows["position.y"], rows["position.z"]], -1)
        assert np.array_equal(pos.reshape(-1, 3), want, equal_nan=True)


def test_bake_without_a_device_is_auto():
    gpu = None
    try:
        gpu = inbetween.Gpu()
    except inbetween.GpuError:
        pytest.skip("no GPU adapter: auto is the CPU without a word")
    if not gpu.is_cpu_adapter:
        pytest.skip("a hardware adapter: auto takes it")
    times = np.linspace(0, 2, 1000)
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        (got,) = inbetween.bake([line()], times)
    assert any("CPU-type adapter" in str(x.message) for x in w), [str(x.message) for x in w]
    (cpu,) = inbetween.bake([line()], times, device="cpu")
    (on_gpu,) = inbetween.bake([line()], times, device="gpu")
    assert np.array_equal(got, cpu)
    assert not np.array_equal(on_gpu, cpu)  # (the negative control: lavapipe's f32 differs)


def crowd_state():
    c = inbetween.Crowd.from_file(CROWD)
    f, args = c.__reduce__()
    return f, list(args)


@pytest.mark.parametrize(
    "change",
    [
        "table",
        "table-kind",
        "table-rule",
        "loop",
        "group-out-of-range",
        "no-groups",
        "five-components",
        "group-tracks",
    ],
)
def test_crafted_crowd_state_raises_value_error(change):
    f, args = crowd_state()
    paths, profiles, agents, options, attributes, groups, names = args
    agents = np.array(agents)
    particle = int(np.flatnonzero(agents[:, 6] >= 0)[0])
    if change == "table":
        options = (options[0], (0, 2**64 - 1, 0.0, 0, 0), options[2])
    elif change == "table-kind":
        options = (options[0], (7, 64, 0.0, 0, 0), options[2])
    elif change == "table-rule":
        options = (options[0], (1, 0, 1e-6, 0, 4096), options[2])
    elif change == "loop":
        agents[0, 4] = 7
    elif change == "group-out-of-range":
        agents[particle, 6] = len(groups)
    elif change == "no-groups":
        groups = []
    elif change == "five-components":
        attributes = [(attributes[0][0], 5)] + list(attributes[1:])
    elif change == "group-tracks":
        groups = [g[:-1] for g in groups]
    with pytest.raises(ValueError):
        f(paths, profiles, agents, options, attributes, groups, names)
    # the state as written rebuilds (negative control)
    f2, good = crowd_state()
    assert len(f2(*good)) == 421


def test_global_polynomials_are_exact_at_keys_and_never_nan():
    for n in [800, 1500]:
        t = np.arange(float(n))
        y = np.sin(t / 37.0)
        tr = inbetween.Track(t, y, "lagrange")
        at_keys = tr(t[::97])
        assert np.array_equal(at_keys[:, 0], y[::97]), n
        assert tr(float(n - 1))[0] == y[-1]
        # between keys the polynomial is past f64: an error, not NaN
        try:
            v = tr(np.array([n - 1.5, 0.5]))
            assert np.isfinite(v).all()
        except ValueError as e:
            assert "not finite" in str(e) and "barycentric" in str(e)


def test_lengths_past_f64_raise():
    pts = np.zeros((3, 4, 2))
    pts[:, 1:, 0] = 1.0
    ok = inbetween.cubic_lengths(pts)
    assert np.isfinite(ok).all()
    for bad in [np.nan, 1e200, np.inf]:
        p = pts.copy()
        p[1, 2, 1] = bad
        with pytest.raises(ValueError, match="points"):
            inbetween.cubic_lengths(p)
    big = inbetween.Track([0.0, 1.0], np.array([[0.0], [1e300]]), "linear")
    near = inbetween.Track([0.0, 1.0, 2.0], np.array([[0.0, 1e300], [1e300, 0.0], [0.0, -1e300]]), "catmull-rom")
    for tr in [big, near]:
        try:
            length = inbetween.arc_length(tr)
            assert np.isfinite(length) and length > 0
        except ValueError as e:
            assert "not finite" in str(e)


def test_masked_arrays_are_refused_not_unmasked():
    times = np.ma.masked_array([0.0, 0.5, 1.0], mask=[False, True, False])
    with pytest.raises(TypeError, match="masked"):
        line()(times)
    with pytest.raises(TypeError, match="masked"):
        inbetween.bake([line()], times, device="cpu")
    # nothing masked: an ordinary array (negative control)
    clear = np.ma.masked_array([0.0, 0.5, 1.0], mask=[False, False, False])
    assert np.array_equal(line()(clear), line()(np.array([0.0, 0.5, 1.0])))


def test_dask_takes_real_times_and_whole_chunks():
    idask = pytest.importorskip("inbetween.dask")
    times = np.linspace(0, 2, 100)
    for t in [times.astype(complex), times > 1, np.array(["2026-12-18"], dtype="datetime64[D]")]:
        with pytest.raises(TypeError, match="times"):
            idask.bake([line()], t, device="cpu")
    for chunk in [0, -1, True, 2.5, float("nan")]:
        with pytest.raises(ValueError, match="time_chunk"):
            idask.bake([line()], times, time_chunk=chunk)
        with pytest.raises(ValueError, match="track_chunk"):
            idask.grid([line()], 10, track_chunk=chunk)
    crowd = inbetween.Crowd.from_file(CROWD)
    with pytest.raises(ValueError, match="frame_chunk"):
        idask.crowd(crowd, times, frame_chunk=0)
    t0 = time.perf_counter()
    idask.bake([line()], times, time_chunk=64.0, device="cpu")  # a whole float is fine
    assert time.perf_counter() - t0 < 30


def test_crowd_frames_check_before_working():
    crowd = inbetween.Crowd.from_file(CROWD)
    t0 = time.perf_counter()
    with pytest.raises(MemoryError):
        crowd.frames(np.zeros(10**7))
    assert time.perf_counter() - t0 < 5.0
    times = np.linspace(0, 1, 1000)
    times[999] = np.nan
    with pytest.raises(ValueError, match=r"times\[999\]"):
        crowd.frames(times)


def test_messages_name_the_argument():
    with pytest.raises(ValueError, match="times: 2 dimensions"):
        line()(np.zeros((2, 2)))
    with pytest.raises(ValueError, match="times: 2 dimensions"):
        inbetween.bake([line()], np.zeros((2, 2)), device="cpu")
    batch = inbetween.Batch([line()])
    with pytest.raises(ValueError, match="out: .*float64"):
        batch.grid(8, out=np.zeros((1, 8, 4)))
    assert batch.grid(8, out=np.zeros((1, 8, 4), dtype=np.float32)).shape == (1, 8, 4)
    with pytest.raises(ValueError, match="quaternions"):
        inbetween.Rotation([0.0, 1.0], np.zeros(8), "slerp")


def test_pickles_still_round_trip():
    tr = line()
    assert np.array_equal(pickle.loads(pickle.dumps(tr))(np.linspace(0, 2, 7)), tr(np.linspace(0, 2, 7)))


def test_a_gpu_table_past_its_limit_names_table():
    try:
        gpu = inbetween.Gpu()
    except inbetween.GpuError:
        pytest.skip("no GPU adapter")
    with pytest.raises(ValueError, match="table 10000000: the GPU"):
        inbetween.sample(line(), 5, table=10**7, device=gpu)
    assert inbetween.sample(line(), 5, table=1024, device=gpu).shape == (5, 2)


def test_negative_counts_name_their_argument():
    with pytest.raises(TypeError, match=r"(?s)whole number.*'samples'|'samples'.*whole number"):
        inbetween.grid([line()], -1)
    with pytest.raises(TypeError, match=r"(?s)whole number.*'samples'|'samples'.*whole number"):
        inbetween.Batch([line()]).grid(-5)
    with pytest.raises(TypeError, match=r"(?s)whole number.*'frames'|'frames'.*whole number"):
        inbetween.sample(line(), -3)
    with pytest.raises(TypeError, match=r"(?s)whole number.*'table'|'table'.*whole number"):
        inbetween.sample(line(), 3, table=True)
    assert inbetween.sample(line(), 3, table=64).shape == (3, 2)
