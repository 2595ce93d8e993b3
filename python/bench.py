"""Python against the Rust fast path and SciPy on the same data:
10^4 Catmull-Rom tracks (3-D, 16 shared key times) x 10^3 samples.

    python python/bench.py

Prints the best of five for `Batch.grid` called from Python, into one
array (`out=`) and into a new one each call, beside the same work in Rust
alone (`inbetween._time_grid`: `FastBatch::grid_into` into one buffer,
`FastBatch::grid` into a new one), on one thread and on all, and
`scipy.interpolate.CubicHermiteSpline` with the same tangents at the same
times (one call, every track a column).
"""

import os
import platform
import time

import numpy as np
import scipy.interpolate

import inbetween


def best(f, reps=5):
    out = float("inf")
    for _ in range(reps):
        t = time.perf_counter()
        f()
        out = min(out, time.perf_counter() - t)
    return out


def main():
    rng = np.random.default_rng(7)
    n, samples = 10_000, 1_000
    t = np.linspace(0.0, 10.0, 16)
    values = rng.uniform(-5, 5, (n, 16, 3))
    tracks = [inbetween.Track(t, v, "catmull-rom") for v in values]
    x = np.linspace(0.0, 10.0, samples)
    # Catmull-Rom tangents for SciPy: central differences, one-sided ends
    m = np.empty_like(values)
    m[:, 1:-1] = (values[:, 2:] - values[:, :-2]) / (t[2:] - t[:-2])[None, :, None]
    m[:, 0] = (values[:, 1] - values[:, 0]) / (t[1] - t[0])
    m[:, -1] = (values[:, -1] - values[:, -2]) / (t[-1] - t[-2])
    y = np.moveaxis(values, 1, 0).reshape(16, -1)
    dy = np.moveaxis(m, 1, 0).reshape(16, -1)
    spline = scipy.interpolate.CubicHermiteSpline(t, y, dy)
    evals = n * samples
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            cpu = next(l.split(":", 1)[1].strip() for l in f if l.startswith("model name"))
    except (OSError, StopIteration):
        pass
    print(f"cpu: {cpu}, {os.cpu_count()} threads; {n} tracks x {samples} samples")
    check = inbetween.grid(tracks[:3], samples)
    ref = spline(x)[:, :9].reshape(samples, 3, 3)
    err = max(np.abs(check[i, :, :3] - ref[:, i]).max() for i in range(3))
    print(f"inbetween.grid vs scipy on the first 3 tracks: max difference {err:.1e}")
    pack = best(lambda: inbetween.Batch(tracks), reps=3)
    batch = inbetween.Batch(tracks)
    print(f"inbetween.Batch(tracks): packing {pack * 1e3:.1f} ms (once per set of tracks)")
    out = np.empty((n, samples, 4), dtype=np.float32)
    for threads in ("one", "all"):
        for _ in range(2):
            py = best(lambda: batch.grid(samples, threads, out=out))
            rust = inbetween._time_grid(batch, samples, threads, 5)
            print(
                f"threads={threads}, into one array: python Batch.grid(out=) {py * 1e3:.1f} ms ({evals / py:.3e}/s), "
                f"rust FastBatch::grid_into {rust * 1e3:.1f} ms, python/rust {py / rust:.2f}"
            )
            py = best(lambda: batch.grid(samples, threads))
            rust = inbetween._time_grid(batch, samples, threads, 5, fresh=True)
            print(
                f"threads={threads}, a new array each call: python Batch.grid {py * 1e3:.1f} ms, "
                f"rust FastBatch::grid {rust * 1e3:.1f} ms, python/rust {py / rust:.2f}"
            )
    sp = best(lambda: spline(x), reps=3)
    print(f"scipy CubicHermiteSpline (one call, all tracks as columns): {sp * 1e3:.1f} ms ({evals / sp:.3e}/s)")


if __name__ == "__main__":
    main()
