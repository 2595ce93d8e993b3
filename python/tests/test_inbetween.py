"""The Python package against SciPy where SciPy has the interpolant, against
formulas written out here where it does not, GPU against CPU, errors, and
the cost of a big bake."""

import json
import os
import pickle
import re
import resource

import numpy as np
import pytest
import scipy.integrate
import scipy.interpolate
from scipy.spatial.transform import Rotation as SciRot
from scipy.spatial.transform import Slerp

import inbetween

RNG = np.random.default_rng(2026)
REQUIRE_GPU = os.environ.get("INBETWEEN_REQUIRE_GPU") == "1"


def keys(n=9, dim=3, uneven=True):
    t = np.cumsum(RNG.uniform(0.3, 2.0, n)) if uneven else np.arange(n, dtype=float)
    return t - t[0], RNG.uniform(-5, 5, (n, dim))


def queries(t, m=2000):
    return np.sort(np.concatenate([RNG.uniform(t[0], t[-1], m), t]))


def hermite(t, v, m_in, m_out, x):
    """The cubic Hermite spline with per-key incoming and outgoing tangents
    (per unit time), evaluated here."""
    i = np.clip(np.searchsorted(t, x, side="right") - 1, 0, len(t) - 2)
    dt = (t[i + 1] - t[i])[:, None]
    u = ((x - t[i]) / (t[i + 1] - t[i]))[:, None]
    h00, h10 = 2 * u**3 - 3 * u**2 + 1, u**3 - 2 * u**2 + u
    h01, h11 = -2 * u**3 + 3 * u**2, u**3 - u**2
    return h00 * v[i] + h10 * dt * m_out[i] + h01 * v[i + 1] + h11 * dt * m_in[i + 1]


def test_hermite_matches_scipy_cubic_hermite_spline():
    t, v = keys()
    m = RNG.uniform(-3, 3, v.shape)
    x = queries(t)
    ours = inbetween.Track(t, v, "hermite", tangents=m)(x)
    ref = scipy.interpolate.CubicHermiteSpline(t, v, m)(x)
    assert np.abs(ours - ref).max() < 1e-12 * np.abs(v).max()
    # negative control: other tangents give another curve
    other = inbetween.Track(t, v, "hermite", tangents=-m)(x)
    assert np.abs(other - ref).max() > 1e-2


def catmull_rom_tangents(t, v):
    m = np.empty_like(v)
    m[1:-1] = (v[2:] - v[:-2]) / (t[2:] - t[:-2])[:, None]
    m[0] = (v[1] - v[0]) / (t[1] - t[0])
    m[-1] = (v[-1] - v[-2]) / (t[-1] - t[-2])
    return m


@pytest.mark.parametrize("uneven", [False, True])
def test_catmull_rom_is_a_scipy_hermite_spline_with_its_tangents(uneven):
    t, v = keys(uneven=uneven)
    x = queries(t)
    ref = scipy.interpolate.CubicHermiteSpline(t, v, catmull_rom_tangents(t, v))(x)
    ours = inbetween.Track(t, v, "catmull-rom")(x)
    assert np.abs(ours - ref).max() < 1e-12 * np.abs(v).max()


@pytest.mark.parametrize("kind", ["polynomial", "lagrange", "barycentric"])
def test_global_polynomials_match_scipy_barycentric(kind):
    t = np.linspace(0, 4, 7) + RNG.uniform(-0.1, 0.1, 7)
    v = RNG.uniform(-2, 2, (7, 2))
    x = queries(t, 500)
    ref = scipy.interpolate.BarycentricInterpolator(t, v)(x)
    ours = inbetween.Track(t, v, kind)(x)
    assert np.abs(ours - ref).max() < 1e-9 * np.abs(ref).max()


def test_linear_and_step_match_numpy():
    t, v = keys(dim=1)
    x = queries(t)
    assert np.allclose(inbetween.Track(t, v[:, 0], "linear")(x)[:, 0], np.interp(x, t, v[:, 0]), atol=1e-13)
    idx = np.clip(np.searchsorted(t, x, side="right") - 1, 0, len(t) - 1)
    # (a step segment is the cubic with equal ends: exact to an ulp)
    assert np.abs(inbetween.Track(t, v, "step")(x)[:, 0] - v[idx, 0]).max() < 1e-14 * np.abs(v).max()


def kb_tangents(t, v, tcb):
    """The lecture's combined Kochanek-Bartels formula, with the
    non-uniform adjustment and reflected end neighbours of DESIGN.md."""
    n = len(t)
    vp = np.vstack([2 * v[0] - v[1], v, 2 * v[-1] - v[-2]])
    d = np.diff(t)
    dp = np.concatenate([[d[0]], d, [d[-1]]])
    m_in, m_out = np.empty_like(v), np.empty_like(v)
    for i in range(n):
        T, C, B = tcb[i]
        a, b = vp[i + 1] - vp[i], vp[i + 2] - vp[i + 1]
        left = (1 - T) * (1 - C) * (1 + B) / 2 * a + (1 - T) * (1 + C) * (1 - B) / 2 * b
        right = (1 - T) * (1 + C) * (1 + B) / 2 * a + (1 - T) * (1 - C) * (1 - B) / 2 * b
        s = 2 / (dp[i] + dp[i + 1])
        m_in[i], m_out[i] = left * s, right * s
    return m_in, m_out


def test_kochanek_bartels_follows_the_lecture_formula():
    t, v = keys()
    tcb = RNG.uniform(-0.8, 0.8, (len(t), 3))
    x = queries(t)
    m_in, m_out = kb_tangents(t, v, tcb)
    ref = hermite(t, v, m_in, m_out, x)
    ours = inbetween.Track(t, v, "kochanek-bartels", tcb=tcb)(x)
    assert np.abs(ours - ref).max() < 1e-12 * np.abs(v).max()
    # KB(0, 0, 0) is Catmull-Rom, KB(T = c) is cardinal(c)
    zero = inbetween.Track(t, v, "kochanek-bartels")(x)
    assert np.abs(zero - inbetween.Track(t, v, "catmull-rom")(x)).max() < 1e-12
    c = np.tile([[0.4, 0, 0]], (len(t), 1))
    card = inbetween.Track(t, v, "cardinal", tension=0.4)(x)
    assert np.abs(inbetween.Track(t, v, "kochanek-bartels", tcb=c)(x) - card).max() < 1e-12
    # negative control: the formula with continuity and bias swapped
    swapped = hermite(t, v, *kb_tangents(t, v, tcb[:, [0, 2, 1]]), x)
    assert np.abs(ours - swapped).max() > 1e-3


def test_slerp_rotations_match_scipy():
    t = np.array([0.0, 0.7, 1.5, 3.0])
    q = SciRot.random(4, random_state=3).as_quat()
    # consecutive keys in one hemisphere (scipy's Slerp takes them as given)
    for i in range(1, 4):
        if np.dot(q[i], q[i - 1]) < 0:
            q[i] = -q[i]
    x = queries(t, 500)
    ours = inbetween.Rotation(t, q, "slerp")(x)
    ref = Slerp(t, SciRot.from_quat(q))(x).as_quat()
    angle = 2 * np.arccos(np.clip(np.abs(np.sum(ours * ref, axis=1)), 0, 1))
    assert angle.max() < 1e-7
    # the angular velocity: the rotation vector of the key chord over its duration
    _, w = inbetween.Rotation(t, q, "slerp")(np.array([0.3]), derivative=True)
    chord = (SciRot.from_quat(q[1]) * SciRot.from_quat(q[0]).inv()).as_rotvec() / 0.7
    assert np.abs(w[0] - chord).max() < 1e-9


def test_arc_length_matches_scipy_quad():
    t, v = keys(n=6, dim=2)
    tr = inbetween.Track(t, v, "catmull-rom")
    m = catmull_rom_tangents(t, v)
    spline = scipy.interpolate.CubicHermiteSpline(t, v, m)
    d = spline.derivative()
    ref = sum(
        scipy.integrate.quad(lambda x: np.linalg.norm(d(x)), a, b, epsabs=1e-13, epsrel=1e-13, limit=200)[0]
        for a, b in zip(t[:-1], t[1:])
    )
    assert abs(inbetween.arc_length(tr, 1e-10) - ref) < 1e-8
    # a chord sum is shorter: the quadrature is not a polyline
    assert np.sum(np.linalg.norm(np.diff(v, axis=0), axis=1)) < ref - 1e-3


def test_cubic_lengths_match_scipy_quad():
    rng = np.random.default_rng(23)
    pts = rng.uniform(-10, 10, size=(200, 4, 2))
    pts[:20, :, 1] = 0.0  # some on a line
    tall = rng.uniform(-10, 10, size=(20, 4, 3))

    def length(p):
        def speed(u):
            d = 3 * ((1 - u) ** 2 * (p[1] - p[0]) + 2 * u * (1 - u) * (p[2] - p[1]) + u * u * (p[3] - p[2]))
            return np.linalg.norm(d)

        # break at the zeros of each component's velocity (a curve on a
        # line has a kink in its speed there, which quad alone misjudges)
        breaks = set()
        for k in range(p.shape[1]):
            a = p[:, k]
            c = [3 * (a[3] - 3 * a[2] + 3 * a[1] - a[0]), 6 * (a[2] - 2 * a[1] + a[0]), 3 * (a[1] - a[0])]
            breaks |= {r.real for r in np.roots(c) if abs(r.imag) < 1e-12 and 0 < r.real < 1}
        return scipy.integrate.quad(speed, 0, 1, epsabs=1e-13, epsrel=1e-13, limit=500, points=sorted(breaks) or None)[0]

    for acc in (1e-6, 1e-9):
        got = inbetween.cubic_lengths(pts, acc)
        assert got.shape == (200,) and got.dtype == np.float64
        want = np.array([length(p) for p in pts])
        assert np.abs(got - want).max() <= acc
        got3 = inbetween.cubic_lengths(tall, acc)
        assert np.abs(got3 - np.array([length(p) for p in tall])).max() <= acc
    # negative control: a coarse accuracy is coarser somewhere
    assert np.abs(inbetween.cubic_lengths(pts, 1e-1) - want).max() > 1e-9
    # chords are shorter
    assert (np.linalg.norm(pts[:, 3] - pts[:, 0], axis=1) <= got + 1e-12).all()
    for bad, what in [(np.zeros((3, 3, 2)), "shape"), (np.zeros((3, 4, 5)), "shape"), (np.zeros(4), "shape")]:
        with pytest.raises(ValueError, match=what):
            inbetween.cubic_lengths(bad)
    with pytest.raises(ValueError, match="accuracy"):
        inbetween.cubic_lengths(pts, 0.0)
    assert inbetween.cubic_lengths(np.zeros((0, 4, 2))).shape == (0,)
    nan = pts[:2].copy()
    nan[1, 2, 0] = np.nan
    # a NaN point has no length: refused, naming it (it came back as NaN)
    with pytest.raises(ValueError, match="points: number 12 is NaN"):
        inbetween.cubic_lengths(nan)


def test_constant_speed_sampling_moves_at_constant_speed():
    t, v = keys(n=6, dim=2)
    tr = inbetween.Track(t, v, "catmull-rom")
    p = inbetween.sample(tr, 400, "constant", table=2048, newton=2)
    steps = np.linalg.norm(np.diff(p, axis=0), axis=1)
    # equal arc steps: their chords agree except across the sharpest turns
    # (where a chord cuts the corner)
    near = np.abs(steps / np.median(steps) - 1) < 1e-3
    assert near.mean() > 0.9, near.mean()
    timed = np.linalg.norm(np.diff(tr(np.linspace(t[0], t[-1], 400)), axis=0), axis=1)
    assert timed.std() / timed.mean() > 0.05


def gpu_or_skip():
    try:
        return inbetween.Gpu()
    except inbetween.GpuError:
        if REQUIRE_GPU:
            raise
        pytest.skip("no GPU adapter")


def test_gpu_bakes_what_the_cpu_bakes():
    gpu = gpu_or_skip()
    assert gpu.name
    tracks = [inbetween.Track(*keys(dim=d), "catmull-rom") for d in (1, 2, 3, 4)]
    tracks.append(inbetween.Rotation([0, 1, 2], SciRot.random(3, random_state=5).as_quat(), "slerp"))
    x = RNG.uniform(0, 10, 5000)
    g = inbetween.bake(tracks, x, device=gpu)
    c = inbetween.bake(tracks, x, device="cpu")
    assert [a.shape for a in g] == [(5000, 1), (5000, 2), (5000, 3), (5000, 4), (5000, 4)]
    assert all(a.dtype == np.float32 for a in g)
    for tr, a, b in zip(tracks, g, c):
        ref = tr(np.clip(x, *tr.range))
        extent = np.abs(ref).max()
        assert np.abs(a - ref).max() < 2e-6 * extent + 1e-6
        assert np.abs(b - ref).max() < 2e-6 * extent + 1e-6
    # negative control: the tracks are told apart
    assert np.abs(g[2][:, :1] - g[0]).max() > 1e-2
    # sampling on the GPU against the CPU
    tr = tracks[2]
    pg = inbetween.sample(tr, 300, "ease:0.2,0.8", device=gpu, newton=2)
    pc = inbetween.sample(tr, 300, "ease:0.2,0.8", newton=2)
    assert np.abs(pg - pc).max() < 1e-4 * np.abs(pc).max()


def test_crowds_on_cpu_and_gpu():
    paths = [inbetween.Track(*keys(n=5, dim=2), "catmull-rom") for _ in range(3)]
    n = 2000
    agents = {
        "path": RNG.integers(0, 3, n),
        "profile": RNG.integers(0, 2, n),
        "start": RNG.uniform(-2, 0, n),
        "duration": RNG.uniform(2, 5, n),
        "loop": RNG.integers(0, 3, n),
    }
    cpu = inbetween.Crowd(paths, ["constant", "ease-sine"], agents, device="cpu")
    pos, head = cpu.frame(1.25)
    assert pos.shape == (n, 2) and head.shape == (n, 2) and len(cpu) == n
    assert np.allclose(np.linalg.norm(head, axis=1), 1, atol=1e-4)
    # a structured array works as well as a dict
    st = np.zeros(n, dtype=[("path", "i4"), ("profile", "i4"), ("start", "f8"), ("duration", "f8"), ("loop", "i4")])
    for k, col in agents.items():
        st[k] = col
    assert np.array_equal(inbetween.Crowd(paths, ["constant", "ease-sine"], st, device="cpu").frame(1.25)[0], pos)
    gpu = gpu_or_skip()
    g = inbetween.Crowd(paths, ["constant", "ease-sine"], agents, device=gpu)
    for time in (0.5, 1.25, 3.0):
        gp, _ = g.frame(time)
        cp, _ = cpu.frame(time)
        assert np.abs(gp - cp).max() < 1e-3


def test_crowd_tables_chosen_per_path_and_kept_by_pickle():
    import pickle

    line = inbetween.Track([0.0, 1.0], [[0.0, 0.0], [10.0, 0.0]], "linear")
    # a path that nearly stops between keys 1 and 2
    bend = inbetween.Track([0.0, 1.0, 1.2, 3.0], [[0, 0], [1, 0], [1.1, 0.05], [0, 2]], "catmull-rom")
    n = 200
    agents = {"path": np.arange(n) % 2, "profile": np.zeros(n, dtype=int),
              "start": np.linspace(-1, 0, n), "duration": np.full(n, 2.0)}
    auto = inbetween.Crowd([line, bend], ["constant"], agents, device="cpu", table="auto")
    k = auto.table_intervals
    assert k[0] == 8 and k[1] >= k[0] and all(e <= 0.5e-6 for e in auto.table_errors)
    tight = inbetween.Crowd([line, bend], ["constant"], agents, device="cpu", table="auto", table_tolerance=1e-9)
    assert tight.table_intervals[1] > k[1]
    fixed = inbetween.Crowd([line, bend], ["constant"], agents, device="cpu", table=64, newton=2)
    assert fixed.table_intervals == [64, 64] and fixed.table_errors == []
    # every table lands on the exact point: auto and a fine fixed table agree
    fine = inbetween.Crowd([line, bend], ["constant"], agents, device="cpu", table=4096, newton=3)
    for t in (0.3, 0.9):
        assert np.abs(auto.frame(t)[0] - fine.frame(t)[0]).max() < 2e-6 * 10
    # pickling keeps the rule, so the counts come back the same
    back = pickle.loads(pickle.dumps(tight))
    assert back.table_intervals == tight.table_intervals
    assert np.array_equal(back.frame(0.5)[0], tight.frame(0.5)[0])
    for bad, kw in (("automatic", {}), (-1, {}), (64, {"table_tolerance": 1e-6}), ("auto", {"table_tolerance": 0.0})):
        with pytest.raises((ValueError, OverflowError, TypeError)):
            inbetween.Crowd([line], ["constant"], {"path": [0], "profile": [0], "start": [0.0], "duration": [1.0]},
                            table=bad, **kw)


def test_sample_table_auto_is_the_count_table_intervals_picks():
    from scipy.integrate import quad
    from scipy.optimize import brentq

    bend = inbetween.Track([0.0, 1.0, 1.2, 3.0], [[0, 0], [1, 0], [1.1, 0.05], [0, 2]], "catmull-rom")
    k, err, capped = inbetween.table_intervals(bend)
    assert k in (8, 16, 32, 64, 128, 256, 512, 1024, 2048, 4096) and err <= 0.5e-6 and not capped
    assert inbetween.table_intervals(bend, tolerance=1e-9)[0] > k
    assert inbetween.table_intervals(bend, cap=8)[2] is (k > 8)
    auto = inbetween.sample(bend, 41, table="auto")
    assert np.array_equal(auto, inbetween.sample(bend, 41, table=k))
    # against scipy: the exact constant-speed points
    def speed(t):
        # (a central difference inside the track: its keys bound each quad)
        a, b = max(t - 1e-6, 0.0), min(t + 1e-6, 3.0)
        return np.linalg.norm((np.asarray(bend(b)) - np.asarray(bend(a))) / (b - a))
    knots = [0.0, 1.0, 1.2, 3.0]
    pieces = [quad(speed, a, b, epsabs=1e-12, limit=200)[0] for a, b in zip(knots, knots[1:])]
    total = sum(pieces)
    def s_of(t):
        acc = 0.0
        for (a, b), p in zip(zip(knots, knots[1:]), pieces):
            if t >= b:
                acc += p
            else:
                return acc + quad(speed, a, t, epsabs=1e-12, limit=200)[0]
        return acc
    exact = [np.asarray(bend(brentq(lambda x: s_of(x) - f / 40 * total, 0.0, 3.0, xtol=1e-13))) for f in range(41)]
    def worst(got):
        return max(np.abs(got[f] - exact[f]).max() / total for f in range(41))
    assert worst(auto) < 1e-6, worst(auto)
    # negative control: a small table without Newton steps is far off
    assert worst(inbetween.sample(bend, 41, table=8, newton=0)) > 1e-4
    for bad in (True, "automatic", 2.5):
        with pytest.raises(TypeError, match="'table'"):
            inbetween.sample(bend, 3, table=bad)


def test_crowd_offsets_put_agents_on_their_lanes_left_of_the_path():
    ks = [keys(n=5, dim=d) for d in (2, 3)]
    paths = [inbetween.Track(t, v, "catmull-rom") for t, v in ks]
    n = 500
    agents = {
        "path": np.arange(n) % 2,
        "profile": np.zeros(n, dtype=int),
        "start": RNG.uniform(-2, 0, n),
        "duration": RNG.uniform(2, 5, n),
        "offset": RNG.uniform(0.5, 2.0, n),
    }
    plain = dict(agents, offset=np.zeros(n))
    dense = [np.asarray(p(np.linspace(t[0], t[-1], 200_001))) for p, (t, _) in zip(paths, ks)]
    for up, u in (((0.0, 1.0, 0.0), np.array([0, 1, 0])), ((0.0, 0.0, 3.0), np.array([0, 0, 1]))):
        c = inbetween.Crowd(paths, ["constant"], agents, device="cpu", up=up)
        moved, head = c.frame(1.0)
        still, _ = inbetween.Crowd(paths, ["constant"], plain, device="cpu").frame(1.0)
        # each agent's lane point, moved back by its offset, is on its path
        narrowest = np.abs(np.asarray(c.lane_narrowest))
        assert np.all(narrowest <= agents["offset"] + 1e-12)
        # each agent is on its lane: as far from its path as its offset, or
        # (where its lane narrows at a tight turn) no further and no nearer
        # than its narrowest
        checked = 0
        for i in range(0, n, 25):
            pts = dense[agents["path"][i]]
            near = np.min(np.linalg.norm(pts - moved[i, : pts.shape[1]].astype(float), axis=1))
            assert narrowest[i] - 2e-3 <= near <= agents["offset"][i] + 2e-3, (i, near)
            if narrowest[i] == agents["offset"][i]:
                assert abs(near - agents["offset"][i]) < 2e-3, (i, near)
            checked += 1
        assert checked > 10
        # negative control: the lanes are not the path's pace moved sideways
        d = (moved - still).astype(float)
        assert np.abs(np.linalg.norm(d, axis=1) - agents["offset"]).max() > 1e-2
    with pytest.raises(ValueError, match="offset"):
        inbetween.Crowd([inbetween.Track([0.0, 1.0], [0.0, 1.0], "linear")], ["constant"],
                        {"path": [0], "profile": [0], "start": [0.0], "duration": [1.0], "offset": [1.0]})


def test_crowd_files_load_with_their_agents_and_errors_say_where(tmp_path):
    c = inbetween.Crowd.from_file("examples/crowd.json", device="cpu")
    assert len(c) == 421
    pos, head = c.frame(2.0)
    assert pos.shape == (421, 3)
    assert np.allclose(np.linalg.norm(head, axis=1), 1, atol=1e-4)
    # the same seeded agents every time; the GPU puts them alike
    assert np.array_equal(inbetween.Crowd.from_file("examples/crowd.json", device="cpu").frame(2.0)[0], pos)
    gpu = gpu_or_skip()
    g, _ = inbetween.Crowd.from_file("examples/crowd.json", device=gpu).frame(2.0)
    assert np.abs(g - pos).max() < 1e-3
    bad = tmp_path / "bad.json"
    bad.write_text('{"version": 1, "paths": {},\n "agents": [{"path": "road", "duration": 1}]}')
    with pytest.raises(ValueError, match=r"bad.json:2:\d+: agent 0: no path 'road'"):
        inbetween.Crowd.from_file(str(bad))


def test_the_crowd_schema_takes_the_example_and_what_the_reader_refuses_it_refuses(tmp_path):
    import json

    import jsonschema

    schema = json.load(open("schemas/crowd.schema.json"))
    jsonschema.Draft202012Validator.check_schema(schema)
    example = json.load(open("examples/crowd.json"))
    jsonschema.validate(example, schema)
    for change in (
        lambda d: d["agents"][0].update(pace=1),
        lambda d: d["emitters"][1].pop("duration"),
        lambda d: d["emitters"][0].update(rate=3),
        lambda d: d.update(version=2),
        lambda d: d.update(table="automatic"),
        lambda d: d.update(table={"tolerance": 0}),
        lambda d: d.update(table={"cap": 2**20}),
    ):
        bad = json.loads(json.dumps(example))
        change(bad)
        with pytest.raises(jsonschema.ValidationError):
            jsonschema.validate(bad, schema)
        f = tmp_path / "bad.json"
        f.write_text(json.dumps(bad))
        with pytest.raises(ValueError):
            inbetween.Crowd.from_file(str(f), allow_outside_folder=True)
    # and what both take: tables chosen per path
    import shutil

    shutil.copytree("examples", tmp_path / "examples")
    for table in ("auto", {"tolerance": 1e-7, "min": 4, "cap": 512}):
        good = json.loads(json.dumps(example))
        good["table"] = table
        jsonschema.validate(good, schema)
        f = tmp_path / "examples" / "good.json"
        f.write_text(json.dumps(good))
        c = inbetween.Crowd.from_file(str(f), allow_outside_folder=True)
        assert len(set(c.table_intervals)) > 1 and max(c.table_intervals) <= 4096


def test_errors_are_python_exceptions_with_their_places():
    with pytest.raises(ValueError, match="key 2"):
        inbetween.Track([0, 1, 1], [0, 1, 2], "linear")
    with pytest.raises(ValueError, match="interpolation 'cubic' is not known"):
        inbetween.Track([0, 1], [0, 1], "cubic")
    with pytest.raises(ValueError, match="shape"):
        inbetween.Track([0, 1, 2], np.zeros((2, 3)))
    with pytest.raises(ValueError, match="not unit length|length"):
        inbetween.Rotation([0, 1], [[0, 0, 0, 1], [0, 0, 0, 2]])
    assert inbetween.Rotation([0, 1], [[0, 0, 0, 1], [0, 0, 0, 2]], normalize=True)(1.0)[3] == 1.0
    with pytest.raises(OSError):
        inbetween.load_json("/nonexistent/file.json")
    with pytest.raises(ValueError, match="device"):
        inbetween.bake([inbetween.Track([0, 1], [0, 1], "linear")], [0.5], device="tpu")
    assert issubclass(inbetween.GpuError, RuntimeError)
    # sizes past memory are exceptions, not a crash
    tr = inbetween.Track([0, 1], [[0, 0], [1, 1]], "linear")
    with pytest.raises((MemoryError, ValueError)):
        inbetween.grid([tr] * 1000, 10**12)
    with pytest.raises(ValueError, match="at most 10\\^9"):
        inbetween.sample(tr, 10**10)
    with pytest.raises(ValueError, match="finite|NaN"):
        inbetween.Track([0, 1], [0, float("nan")], "linear")
    # a non-finite query time is refused on either kind of channel
    for ch in (tr, inbetween.Rotation([0, 1], [[0, 0, 0, 1], [0, 0, 1, 0]])):
        with pytest.raises(ValueError, match="time 1 is NaN"):
            ch([0.5, float("nan")])
    with pytest.raises(ValueError, match="agents: no 'duration' field"):
        inbetween.Crowd([tr], ["constant"], {"path": [0], "profile": [0], "start": [0.0]})


def test_inputs_of_any_float_dtype_and_order():
    t, v = keys(dim=3)
    ref = inbetween.Track(t, v, "catmull-rom")(t)
    for arr in (v.astype(np.float32), np.asfortranarray(v), v[::1].copy(order="F"), v.astype(np.float16).astype(np.float64)):
        out = inbetween.Track(t.astype(np.float32), arr, "catmull-rom")(t.astype(np.float32))
        assert out.dtype == np.float64
        assert np.abs(out - ref).max() < 5e-3 * np.abs(v).max()
    # a list works, and a scalar time gives a vector
    assert inbetween.Track([0, 1], [[0, 0], [2, 4]], "linear")(0.5).tolist() == [1.0, 2.0]


def test_files_load_as_tracks():
    here = os.path.dirname(__file__)
    walk = inbetween.load_json(os.path.join(here, "..", "..", "examples", "walk.json"))
    assert walk["position"].dim == 3 and walk["roughness"].dim == 1
    rig = inbetween.load_gltf(os.path.join(here, "..", "..", "examples", "rig.glb"), animation="walk")
    assert isinstance(rig["hip/rotation"], inbetween.Rotation)
    assert sum(w.dim for w in rig["face/weights"]) == 6


def test_gltf_notices_are_warnings_and_strict_refuses(tmp_path):
    import json
    import struct

    # a two-key LINEAR translation whose first key is at t = -1
    data = struct.pack("<2f", -1.0, 1.0) + struct.pack("<6f", 0, 0, 0, 1, 2, 3)
    import base64

    doc = {
        "asset": {"version": "2.0"},
        "nodes": [{"name": "n"}],
        "buffers": [{"byteLength": len(data), "uri": "data:application/octet-stream;base64," + base64.b64encode(data).decode()}],
        "bufferViews": [{"buffer": 0, "byteLength": 8}, {"buffer": 0, "byteOffset": 8, "byteLength": 24}],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 2, "type": "SCALAR", "min": [-1.0], "max": [1.0]},
            {"bufferView": 1, "componentType": 5126, "count": 2, "type": "VEC3"},
        ],
        "animations": [{"samplers": [{"input": 0, "output": 1}], "channels": [{"sampler": 0, "target": {"node": 0, "path": "translation"}}]}],
    }
    p = tmp_path / "neg.gltf"
    p.write_text(json.dumps(doc))
    with pytest.warns(UserWarning, match="first key time is -1"):
        ch = inbetween.load_gltf(str(p))
    assert np.allclose(ch["n/translation"](0.0), [0.5, 1.0, 1.5])
    with pytest.raises(ValueError, match="strict"):
        inbetween.load_gltf(str(p), strict=True)


def peak_rss_bytes():
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024


def test_a_ten_million_sample_bake_copies_its_output_at_most_once():
    tr = inbetween.Track(*keys(n=16, dim=3), "catmull-rom")
    times = np.linspace(*tr.range, 10_000_000)
    out_bytes = 10_000_000 * 3 * 4
    before = peak_rss_bytes()
    (a,) = inbetween.bake([tr], times, device="cpu")
    grew = peak_rss_bytes() - before
    assert a.shape == (10_000_000, 3) and a.flags["C_CONTIGUOUS"]
    # the result, one more output's worth at most, and the chunk buffers
    assert grew < 2 * out_bytes + 64 * 2**20, f"peak grew by {grew / 2**20:.0f} MiB"


def test_grid_is_the_fast_path_with_little_overhead():
    t = np.linspace(0, 10, 16)
    tracks = [inbetween.Track(t, RNG.uniform(-5, 5, (16, 3)), "catmull-rom") for _ in range(200)]
    g = inbetween.grid(tracks, 100)
    assert g.shape == (200, 100, 4) and g.dtype == np.float32
    x = np.linspace(0, 10, 100)
    for i in (0, 57, 199):
        ref = tracks[i](x)
        assert np.abs(g[i, :, :3] - ref).max() < 2e-6 * np.abs(ref).max() + 1e-6
        assert np.all(g[i, :, 3] == 0)


def test_a_batch_writes_into_the_array_it_is_given():
    t = np.linspace(0, 2, 5)
    tracks = [inbetween.Track(t, RNG.uniform(-1, 1, (5, 2)), "catmull-rom") for _ in range(7)]
    b = inbetween.Batch(tracks)
    out = np.full((7, 33, 4), np.nan, dtype=np.float32)
    got = b.grid(33, out=out)
    assert got is out and not np.isnan(out).any()
    assert np.array_equal(out, inbetween.grid(tracks, 33))
    with pytest.raises(ValueError, match="out: shape"):
        b.grid(32, out=out)
    with pytest.raises(ValueError, match="out: shape"):
        b.grid(33, out=np.zeros((7, 4, 33), dtype=np.float32).transpose(0, 2, 1))


def test_out_arrays_and_crowds_refuse_or_work_instead_of_panicking():
    import threading

    t = np.linspace(0, 2, 5)
    tracks = [inbetween.Track(t, RNG.uniform(-1, 1, (5, 2)), "catmull-rom") for _ in range(3)]
    b = inbetween.Batch(tracks)
    # a read-only out= was a PanicException (a BaseException)
    ro = np.zeros((3, 9, 4), dtype=np.float32)
    ro.flags.writeable = False
    with pytest.raises(ValueError, match="out: not writable"):
        b.grid(9, out=ro)
    # loop modes other than 0, 1, 2 were taken as "once" (7, -1, NaN) or "loop" (1.9)
    paths = [inbetween.Track(*keys(n=5, dim=2), "catmull-rom")]
    for bad in (7, -1, np.nan, 1.9):
        agents = {"path": [0], "profile": [0], "start": [0.0], "duration": [1.0], "loop": [bad]}
        with pytest.raises(ValueError, match="loop"):
            inbetween.Crowd(paths, ["constant"], agents, device="cpu")
    # a crowd made here is used from another thread ("unsendable" panicked)
    agents = {"path": [0, 0], "profile": [0, 0], "start": [0.0, 0.5], "duration": [2.0, 2.0], "loop": [1, 2]}
    c = inbetween.Crowd(paths, ["constant"], agents, device="cpu")
    here = c.frame(0.75)[0]
    got = {}
    th = threading.Thread(target=lambda: got.setdefault("pos", c.frame(0.75)[0]))
    th.start()
    th.join()
    assert np.array_equal(got["pos"], here)
    assert not np.array_equal(c.frame(1.5)[0], here)


MEMORY_CASES = {
    # under an address-space limit a Track call on 1.5e8 times aborted the
    # interpreter (SIGABRT) instead of raising MemoryError
    "call": "tr(np.zeros(150_000_000), derivative=True)",
    # a GPU bake of 2e8 times of two tracks built all 4e8 queries at once
    "bake": "inbetween.bake([tr, tr], np.zeros(200_000_000), device=dev)",
    # a track of 3e7 keys: its keys and segments
    "track": "n = 30_000_000\ninbetween.Track(np.arange(n, dtype=float), np.zeros((n, 3)), 'catmull-rom')",
}


@pytest.mark.parametrize("case", sorted(MEMORY_CASES))
def test_what_does_not_fit_raises_memory_error(case):
    import subprocess
    import sys

    body = MEMORY_CASES[case].replace("\n", "\n    ")
    # (the GPU, where there is one, opened before the limit)
    code = (
        "import resource, numpy as np, inbetween\n"
        "tr = inbetween.Track([0.0, 1.0, 2.0], [[0, 0], [1, 1], [2, 0]], 'catmull-rom')\n"
        "try:\n"
        "    dev = inbetween.Gpu()\n"
        "except inbetween.GpuError:\n"
        "    dev = 'cpu'\n"
        "resource.setrlimit(resource.RLIMIT_AS, (3 << 30, 3 << 30))\n"
        "try:\n"
        f"    {body}\n"
        "    print('fitted')\n"
        "except MemoryError as e:\n"
        "    print('MemoryError', e)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert out.stdout.startswith("MemoryError"), out.stdout + out.stderr


def test_arguments_of_the_wrong_kind_are_refused():
    t = np.linspace(0, 2, 5)
    tr = inbetween.Track(t, RNG.uniform(-1, 1, (5, 2)), "catmull-rom")
    # complex times lost their imaginary part, datetime64 became days, None NaN
    for bad in (t + 1j, np.array(["2026-12-17"] * 5, dtype="datetime64[D]"), [None] * 5):
        with pytest.raises(TypeError, match="real numbers"):
            inbetween.Track(bad, RNG.uniform(-1, 1, (5, 2)), "catmull-rom")
    with pytest.raises(TypeError, match="real numbers"):
        tr(np.array([0.5 + 0.5j]))
    # arc_length ends: NaN and inf gave nan, start > end gave 0.0
    for start, end in ((np.nan, 1.0), (-np.inf, 1.0), (1.5, 0.5)):
        with pytest.raises(ValueError, match="start"):
            inbetween.arc_length(tr, start=start, end=end)
    assert inbetween.arc_length(tr, start=0.5, end=1.5) > 0
    # tangents are for cubic-spline rotations only (a slerp ignored them)
    q = np.tile([0.0, 0.0, 0.0, 1.0], (3, 1))
    with pytest.raises(ValueError, match="tangents"):
        inbetween.Rotation([0.0, 1.0, 2.0], q, "slerp", tangents=np.zeros((3, 2, 4)))
    inbetween.Rotation([0.0, 1.0, 2.0], q, "cubic-spline", tangents=np.zeros((3, 2, 4)))


def python_blocks(name):
    """The ```python blocks of README.md or a chapter of docs/, in order."""
    root = os.path.join(os.path.dirname(__file__), "..", "..")
    text = open(os.path.join(root, name)).read()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    examples = os.path.abspath(os.path.join(root, "examples"))
    return [b.replace('"examples/', '"' + examples + "/") for b in blocks]


def test_the_readme_example_runs_as_written(tmp_path, monkeypatch):
    (code,) = python_blocks("README.md")
    monkeypatch.chdir(tmp_path)
    scope = {}
    exec(compile(code, "README.md", "exec"), scope)
    assert scope["positions"].shape == (100, 2) and len(scope["even"]) == 25


def test_the_guides_example_runs_as_written(tmp_path, monkeypatch):
    code = python_blocks("docs/python.md")[0]
    assert code.startswith("import inbetween")
    pytest.importorskip("matplotlib")
    monkeypatch.chdir(tmp_path)
    exec(compile(code, "docs/python.md", "exec"), {})
    assert (tmp_path / "path.png").stat().st_size > 10_000


def test_crowd_usd_is_a_valid_point_instancer_with_the_baked_motion(tmp_path):
    import subprocess

    from pxr import Gf, Usd, UsdGeom, UsdValidation

    exe = os.path.join("target", "release", "inbetween")
    assert os.path.exists(exe), "the command is built by cargo test --release"
    usda, npy = tmp_path / "crowd.usda", tmp_path / "crowd.npy"
    common = ["crowd", "examples/crowd.json", "--frames", "30", "--fps", "30", "--device", "cpu"]
    subprocess.run([exe, *common, "-o", str(usda)], check=True, capture_output=True)
    subprocess.run([exe, *common, "--format", "npy", "-o", str(npy)], check=True, capture_output=True)
    table = np.load(npy)
    stage = Usd.Stage.Open(str(usda))
    validators = UsdValidation.ValidationRegistry().GetOrLoadAllValidators()
    errors = UsdValidation.ValidationContext(validators).Validate(stage)
    assert errors == [], [(e.GetName(), e.GetMessage()) for e in errors]
    # negative control: the validator sees a layer without its units
    bad = tmp_path / "bad.usda"
    bad.write_text(usda.read_text().replace("    metersPerUnit = 1\n", ""))
    assert UsdValidation.ValidationContext(validators).Validate(Usd.Stage.Open(str(bad)))
    assert stage.GetTimeCodesPerSecond() == 30 and stage.GetEndTimeCode() == 29
    inst = UsdGeom.PointInstancer(stage.GetPrimAtPath("/Crowd/Agents"))
    n = len(inst.GetIdsAttr().Get())
    assert n == 421 and len(table) == 30 * n
    color = UsdGeom.PrimvarsAPI(inst.GetPrim()).GetPrimvar("color")
    assert color.GetInterpolation() == "vertex"
    for code in (0, 13, 29):
        rows = table[table["frame"] == code]
        alive = rows["alive"] == 1
        pos = np.array(inst.GetPositionsAttr().Get(code))
        want = np.stack([rows["position.x"], rows["position.y"], rows["position.z"]], axis=1)
        assert np.abs(pos[alive] - want[alive]).max() <= 1e-6 * np.abs(want[alive]).max()
        assert sorted(inst.GetInvisibleIdsAttr().Get(code)) == list(np.nonzero(~alive)[0])
        # each cone's axis (+X) turned to the heading (half-precision quaternions)
        head = np.stack([rows["heading.x"], rows["heading.y"], rows["heading.z"]], axis=1)
        quats = inst.GetOrientationsAttr().Get(code)
        for i in np.nonzero(alive)[0][::7]:
            qh = quats[int(i)]
            q = Gf.Quatd(float(qh.GetReal()), Gf.Vec3d(qh.GetImaginary()))
            x = Gf.Rotation(q).TransformDir(Gf.Vec3d(1, 0, 0))
            assert np.abs(np.array(x) - head[i]).max() < 5e-3, (i, x, head[i])
        sizes = np.array(inst.GetScalesAttr().Get(code))[:, 0]
        assert np.allclose(sizes[alive & ~np.isnan(rows["size"])], rows["size"][alive & ~np.isnan(rows["size"])], atol=1e-6)
        colors = np.array(color.Get(code))
        live = alive & ~np.isnan(rows["color.x"])
        assert live.sum() > 0 or code == 0
        assert np.allclose(colors[live, 0], rows["color.x"][live], atol=1e-6)


def test_crowd_frames_are_the_npy_table_of_the_command(tmp_path):
    import subprocess

    exe = os.path.join("target", "release", "inbetween")
    npy = tmp_path / "c.npy"
    subprocess.run([exe, "crowd", "examples/crowd.json", "--at", "0,0.5,3", "--device", "cpu",
                    "--format", "npy", "-o", str(npy)], check=True, capture_output=True)
    want = np.load(npy)
    got = inbetween.Crowd.from_file("examples/crowd.json", device="cpu").frames([0, 0.5, 3])
    assert got.dtype == want.dtype and got.shape == want.shape
    for name in want.dtype.names:
        assert np.array_equal(got[name], want[name], equal_nan=True), name
    # negative control: another time is another table
    other = inbetween.Crowd.from_file("examples/crowd.json", device="cpu").frames([0, 0.5, 3.1])
    assert not np.array_equal(other["position.x"], want["position.x"], equal_nan=True)
    # a crowd made in Python has no particles: no alive field
    plain = inbetween.Crowd([inbetween.Track([0.0, 1.0], [[0.0, 0.0], [1.0, 0.0]], "linear")], ["constant"],
                            {"path": [0], "profile": [0], "start": [0.0], "duration": [1.0]})
    assert plain.frames([0.5]).dtype.names == ("frame", "t", "agent", "position.x", "position.y", "heading.x", "heading.y")


def test_particles_made_in_python_live_their_duration_with_their_attributes():
    lane = inbetween.Track([0.0, 1.0], [[0.0, 0.0], [10.0, 0.0]], "linear")
    size = inbetween.Track([0.0, 1.0], [2.0, 6.0], "linear")
    n = 50
    agents = {
        "path": np.zeros(n, dtype=int),
        "profile": np.zeros(n, dtype=int),
        "start": RNG.uniform(0, 2, n),
        "duration": RNG.uniform(0.5, 1.5, n),
        "particle": np.where(np.arange(n) % 2 == 0, 0, -1),
    }
    c = inbetween.Crowd([lane], ["constant"], agents, device="cpu", particles=[{"size": size}])
    t = 1.3
    table = c.frames([t])
    age = (t - agents["start"]) / agents["duration"]
    particle = agents["particle"] == 0
    alive = ~particle | ((age >= 0) & (age < 1))
    assert np.array_equal(table["alive"] == 1, alive)
    live = particle & alive
    assert np.allclose(table["size"][live], 2 + 4 * age[live], atol=1e-5)
    assert np.isnan(table["size"][~live]).all()
    assert np.isnan(table["position.x"][~alive]).all()
    # negative control: the age in seconds gives other sizes
    assert not np.allclose(table["size"][live], 2 + 4 * (t - agents["start"][live]), atol=1e-3)
    with pytest.raises(ValueError, match="particle 3"):
        inbetween.Crowd([lane], ["constant"], dict(agents, particle=np.full(n, 3)), particles=[{"size": size}])
    with pytest.raises(ValueError, match="loop must be 0"):
        inbetween.Crowd([lane], ["constant"], dict(agents, loop=np.ones(n)), particles=[{"size": size}])


def test_auto_takes_the_cpu_on_a_software_adapter():
    try:
        gpu = inbetween.Gpu()
    except Exception:
        pytest.skip("no GPU adapter")
    t, v = keys(n=6, dim=3)
    tr = inbetween.Track(t, v, "catmull-rom")
    times = np.linspace(t[0], t[-1], 1001)
    cpu = inbetween.bake([tr], times, device="cpu")[0]
    on_gpu = inbetween.bake([tr], times, device="gpu")[0]
    assert not np.array_equal(cpu, on_gpu)  # the GPU's f32 differs
    if gpu.is_cpu_adapter:
        with pytest.warns(UserWarning, match="CPU-type adapter"):
            auto = inbetween.bake([tr], times, device="auto")[0]
        assert np.array_equal(auto, cpu)
    else:
        assert np.array_equal(inbetween.bake([tr], times, device="auto")[0], on_gpu)


def test_bake_gltf_for_blender_writes_linear_keys_within_the_bound(tmp_path):
    out = tmp_path / "turn.glb"
    rep = inbetween.bake_gltf("examples/turn.json", str(out), target="blender")
    assert out.stat().st_size > 1000
    assert {r["sampler"] for r in rep} == {"LINEAR"}
    assert all(r["measured_error"] <= 1e-4 for r in rep)
    generic = inbetween.bake_gltf("examples/turn.json", str(tmp_path / "g.gltf"))
    assert "CUBICSPLINE" in {r["sampler"] for r in generic}
    # LINEAR keys need more of them than CUBICSPLINE ones
    assert sum(r["keys"] for r in rep) > 2 * sum(r["keys"] for r in generic)
    # read back: the positions' keys as written, against the source
    back = inbetween.load_gltf(str(out))
    src = inbetween.load_json("examples/turn.json")
    t = np.linspace(0, 2.5, 101)
    assert np.abs(back["position/translation"](t) - src["position"](t)).max() <= 1e-4
    notes = inbetween.bake_gltf("examples/polynomial.json", str(tmp_path / "p.glb"), target="blender")
    assert "outside [0, 1]" in notes[0]["note"]
    with pytest.raises(ValueError, match="target"):
        inbetween.bake_gltf("examples/turn.json", str(out), target="maya")
    with pytest.raises(ValueError, match="glb"):
        inbetween.bake_gltf("examples/turn.json", str(tmp_path / "x.obj"))


def _gltf_skin_reference(path, animation, times):
    """World and skinning matrices of the file's skin 0 at `times`, from the
    glTF JSON itself: accessors read with NumPy, LINEAR rotations by SciPy's
    Slerp, translations by np.interp, T·R·S composed root first."""
    import base64

    doc = json.load(open(path))
    buf = base64.b64decode(doc["buffers"][0]["uri"].split(",", 1)[1])

    def acc(i):
        a = doc["accessors"][i]
        v = doc["bufferViews"][a["bufferView"]]
        n = {"SCALAR": 1, "VEC3": 3, "VEC4": 4, "MAT4": 16}[a["type"]]
        off = v.get("byteOffset", 0) + a.get("byteOffset", 0)
        return np.frombuffer(buf, np.float32, a["count"] * n, off).astype(np.float64).reshape(a["count"], n)

    nodes = doc["nodes"]
    parent = {c: i for i, n in enumerate(nodes) for c in n.get("children", [])}
    anim = next(a for a in doc["animations"] if a["name"] == animation)
    skin = doc["skins"][0]
    ibm = acc(skin["inverseBindMatrices"]).reshape(-1, 4, 4).transpose(0, 2, 1)
    out_world, out_skin = [], []
    for t in times:
        trs = {i: [np.array(n.get("translation", [0, 0, 0]), float), np.array(n.get("rotation", [0, 0, 0, 1]), float),
                   np.array(n.get("scale", [1, 1, 1]), float)] for i, n in enumerate(nodes)}
        for ch in anim["channels"]:
            s = anim["samplers"][ch["sampler"]]
            assert s.get("interpolation", "LINEAR") == "LINEAR"
            ts, vs = acc(s["input"])[:, 0], acc(s["output"])
            node, p = ch["target"]["node"], ch["target"]["path"]
            tc = min(max(t, ts[0]), ts[-1])
            if p == "rotation":
                trs[node][1] = Slerp(ts, SciRot.from_quat(vs))(tc).as_quat()
            else:
                trs[node][0 if p == "translation" else 2] = np.array([np.interp(tc, ts, vs[:, k]) for k in range(3)])

        def local(i):
            m = np.eye(4)
            m[:3, :3] = SciRot.from_quat(trs[i][1]).as_matrix() * trs[i][2]
            m[:3, 3] = trs[i][0]
            return m

        def world(i):
            return world(parent[i]) @ local(i) if i in parent else local(i)

        w = [world(j) for j in skin["joints"]]
        out_world.append([m[:3] for m in w])
        out_skin.append([(m @ ibm[k])[:3] for k, m in enumerate(w)])
    return np.array(out_world), np.array(out_skin)


def test_skeleton_joint_matrices_match_the_gltf_composed_with_scipy():
    sk = inbetween.Skeleton.from_gltf("examples/skinned.gltf")
    assert sk.clips == ["wave", "reach"] and sk.joints == ["shoulder", "elbow", "wrist", "hand"]
    assert len(sk) == 4
    times = np.linspace(0.0, 2.0, 41)
    for clip in ["wave", "reach"]:
        world, skin = _gltf_skin_reference("examples/skinned.gltf", clip, times)
        ref = sk.joint_matrices(clip, times, device="reference")
        assert ref.shape == (41, 4, 3, 4) and ref.dtype == np.float64
        assert np.abs(ref - skin).max() < 1e-12
        assert np.abs(sk.joint_matrices(clip, times, space="world", device="reference") - world).max() < 1e-12
        f32 = sk.joint_matrices(clip, times, device="cpu")
        assert f32.dtype == np.float32 and np.abs(f32 - skin).max() < 1e-6
        # negative control: another clip's matrices are not these
        other = "reach" if clip == "wave" else "wave"
        assert np.abs(sk.joint_matrices(other, times, device="reference") - skin).max() > 1e-2
    # blends: weight 0 and 1 are the clips
    a = sk.joint_matrices("wave", times, wrap="loop", blend=("reach", times + 0.5, 0.0))
    assert np.array_equal(a, sk.joint_matrices("wave", times, wrap="loop"))
    b = sk.joint_matrices("wave", times, wrap="loop", blend=("reach", times + 0.5, 1.0))
    assert np.array_equal(b, sk.joint_matrices("reach", times + 0.5, wrap="loop"))
    # pickling by the file's bytes
    again = pickle.loads(pickle.dumps(sk))
    assert np.array_equal(again.joint_matrices("wave", times), sk.joint_matrices("wave", times))
    with pytest.raises(ValueError, match="no clip 'run'"):
        sk.joint_matrices("run", times)
    with pytest.raises(ValueError, match="space 'local'"):
        sk.joint_matrices("wave", times, space="local")


def test_skeleton_on_the_gpu_matches_the_reference():
    try:
        gpu = inbetween.Gpu()
    except Exception as e:  # noqa: BLE001
        if os.environ.get("INBETWEEN_REQUIRE_GPU"):
            raise
        pytest.skip(f"no GPU: {e}")
    sk = inbetween.Skeleton.from_gltf("examples/skinned.gltf")
    times = np.linspace(-1.0, 5.0, 200)
    ref = sk.joint_matrices("wave", times, wrap="loop", device="reference")
    got = sk.joint_matrices("wave", times, wrap="loop", device=gpu)
    assert got.dtype == np.float32 and np.abs(got - ref).max() < 1e-5


def test_crowd_characters_frames_and_palettes():
    c = inbetween.Crowd.from_file("examples/characters.json", device="cpu")
    assert c.characters == ["walker"]
    f = c.frames([0.0, 1.5, 4.25])
    n = len(c)
    for name in ("character", "clip", "phase", "blend"):
        assert name in f.dtype.names
    # the same table as `inbetween crowd FILE --format npy`
    walkers = ~np.isnan(f["phase"])
    assert walkers.sum() == 3 * (n - 1)
    assert ((f["phase"][walkers] >= 0) & (f["phase"][walkers] <= 1)).all()
    pals = c.palettes(1.5)
    agents, m = pals["walker"]
    assert m.shape == (n - 1, 4, 3, 4) and m.dtype == np.float32
    ref_agents, ref = c.palettes(1.5, reference=True)["walker"]
    assert np.array_equal(agents, ref_agents) and ref.dtype == np.float64
    # each joint's bind position (the inverse of its inverse bind matrix,
    # read from the file with the JSON and struct modules) through the
    # matrices: f32 and the f64 reference agree within 1e-5 of the height
    import base64
    import json
    import struct

    doc = json.load(open("examples/walker.gltf"))
    buf = base64.b64decode(doc["buffers"][0]["uri"].split(",", 1)[1])
    acc = doc["accessors"][doc["skins"][0]["inverseBindMatrices"]]
    view = doc["bufferViews"][acc["bufferView"]]
    ibm = np.array(struct.unpack_from("<64f", buf, view["byteOffset"])).reshape(4, 4, 4).transpose(0, 2, 1)
    bind = np.array([np.linalg.inv(b)[:3, 3] for b in ibm])
    pts = lambda mats: np.einsum("ajrc,jc->ajr", mats[..., :3].astype(float), bind) + mats[..., 3]
    assert np.abs(pts(m) - pts(ref)).max() < 1e-5 * 1.6
    # negative control: another time's reference
    later = c.palettes(1.6, reference=True)["walker"][1]
    assert np.abs(pts(later) - pts(ref)).max() > 1e-3
    gpu = gpu_or_skip()
    g = inbetween.Crowd.from_file("examples/characters.json", device=gpu)
    gm = g.palettes(1.5)["walker"][1]
    assert np.abs(pts(gm) - pts(ref)).max() < 1e-5 * 1.6
    gf = g.frames([1.5])
    d = np.abs(gf["phase"][walkers[n:2 * n]] - f["phase"][n:2 * n][walkers[n:2 * n]])
    assert np.minimum(d, 1 - d).max() < 2e-5
    with pytest.raises(ValueError, match="does not pickle"):
        import pickle

        pickle.dumps(c)
