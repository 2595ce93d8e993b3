"""Bakes beyond one machine: ``inbetween.grid`` and ``inbetween.bake`` as
Dask arrays, computed by the Rust engines in chunks of tracks × times on
whatever Dask runs on (threads, processes, a ``distributed`` cluster of
many machines), and written to Zarr.

Needs the ``dask`` extra (``pip install "inbetween[dask]"``: ``dask[array]``,
``distributed``, ``zarr``); ``import inbetween`` works without it.

The tracks enter the task graph once, as one key (``dask.delayed(tracks,
pure=True)``): a distributed worker receives them once, as their pickled
keys (``Track`` and ``Rotation`` pickle by their keys, not by their
compiled segments), and keeps them in memory while its tasks need them.
Each task then runs one call of the engine on its chunk (``threads="one"``
by default, as Dask runs a task per core), releasing the GIL; results equal
the one-process call's bit for bit on the CPU, whatever the chunking (each
track and each time is computed alone).
"""

from __future__ import annotations

import numbers
import operator
import os

import dask
import dask.array as da
import numpy as np
from dask.base import tokenize
from dask.highlevelgraph import HighLevelGraph

import inbetween

__all__ = ["grid", "bake", "bake_to_zarr", "crowd"]

# per worker process: sub-crowds already built, by (crowd token, agents, device)
_SUBS = {}


def _chunk(name, value):
    """``value`` as a chunk size: a whole number of at least 1 (not a
    bool, NaN or a fraction), or the ValueError naming ``name``."""
    ok = isinstance(value, numbers.Integral) and not isinstance(value, bool)
    if not ok and isinstance(value, numbers.Real) and not isinstance(value, bool):
        ok = float(value).is_integer()
    if not ok or int(value) < 1:
        raise ValueError(f"{name} {value!r}: expected a whole number of at least 1")
    return int(value)


def _real(name, a):
    """``a`` checked to hold real numbers, as ``inbetween.bake`` takes them:
    complex (its imaginary part would be dropped), bool, datetime and
    object arrays are a TypeError naming ``name``."""
    if a.dtype.kind not in "fiu":
        raise TypeError(f"{name}: expected real numbers (a float or integer array), got dtype {a.dtype}")
    return a


def _ranges(n, chunk):
    return [(a, min(n, a + chunk)) for a in range(0, n, chunk)]


def _grid_block(tracks, a, b, samples, threads):
    return inbetween.grid(tracks[a:b], samples, threads=threads)


def grid(tracks, samples, track_chunk=1024, threads="one"):
    """``inbetween.grid(tracks, samples)`` as a Dask array of shape
    ``(len(tracks), samples, 4)``, float32, in chunks of ``track_chunk``
    tracks (each chunk ``track_chunk × samples × 16`` bytes).

    ``threads``: the engine's threads in a task (``"one"``: Dask runs a task
    per core; ``"all"`` for a worker with one thread and many cores).
    Raises ``ValueError`` for a ``samples`` below 1 or an empty list.
    """
    tracks = list(tracks)
    if not tracks:
        raise ValueError("tracks: at least one Track")
    samples = _chunk("samples", samples)
    track_chunk = _chunk("track_chunk", track_chunk)
    shared = dask.delayed(tracks, pure=True, traverse=False)
    block = dask.delayed(_grid_block, pure=True)
    parts = [
        da.from_delayed(
            block(shared, a, b, samples, threads),
            shape=(b - a, samples, 4),
            dtype=np.float32,
        )
        for a, b in _ranges(len(tracks), track_chunk)
    ]
    return da.concatenate(parts, axis=0)


def _bake_block(tracks, a, b, times, derivative, device):
    out = inbetween.bake(tracks[a:b], np.asarray(times, dtype=np.float64), derivative, device)
    return out


def _components(t, derivative):
    if isinstance(t, inbetween.Rotation):
        return 3 if derivative else 4
    if isinstance(t, inbetween.Track):
        return t.dim
    raise ValueError("tracks: expected inbetween.Track and inbetween.Rotation objects")


def bake(tracks, times, derivative=False, device="auto", time_chunk=65536, track_chunk=64):
    """``inbetween.bake(tracks, times, derivative, device)`` as Dask arrays:
    a list with one float32 array ``(len(times), dim)`` per channel in the
    order given (rotations ``(…, 4)``); with ``derivative=True``,
    ``(values, derivatives)`` (angular velocity ``(…, 3)`` for rotations).

    ``times``: a NumPy array (cut into chunks of ``time_chunk``) or a 1-D
    Dask array (its own chunks; their sizes must be known). A task bakes
    ``track_chunk`` channels at one chunk of times (packing them is part
    of each task: about 0.1 ms for 64 channels, against 290 ms for their
    65,536 times on a 2-core machine). ``device``: ``"auto"`` (the
    default: a worker's GPU when it has a hardware one, else its CPU), ``"cpu"`` (the
    f64 reference rounded to f32, the same on every worker: the one to
    compare bit for bit), ``"gpu"``.
    Raises ``ValueError`` for an empty list, an object that is not a
    channel, or times that are not 1-D.
    """
    tracks = list(tracks)
    if not tracks:
        raise ValueError("tracks: at least one Track or Rotation")
    time_chunk = _chunk("time_chunk", time_chunk)
    track_chunk = _chunk("track_chunk", track_chunk)
    dims = [_components(t, False) for t in tracks]
    ddims = [_components(t, True) for t in tracks]
    if isinstance(times, da.Array):
        if times.ndim != 1 or any(np.isnan(c) for c in times.chunks[0]):
            raise ValueError("times: a 1-D Dask array with known chunk sizes")
        _real("times", times)
        lengths = [int(c) for c in times.chunks[0]]
        time_parts = list(times.astype(np.float64).to_delayed())
    else:
        times = _real("times", np.asarray(times)).astype(np.float64)
        if times.ndim != 1:
            raise ValueError(f"times: shape {times.shape}, expected one dimension")
        rs = _ranges(len(times), time_chunk) or [(0, 0)]
        lengths = [b - a for a, b in rs]
        time_parts = [times[a:b] for a, b in rs]
    shared = dask.delayed(tracks, pure=True, traverse=False)
    block = dask.delayed(_bake_block, pure=True)
    chunks = _ranges(len(tracks), track_chunk)
    # blocks[j][c]: time chunk j, track chunk c (one task each)
    blocks = [[block(shared, a, b, tp, derivative, device) for a, b in chunks] for tp in time_parts]
    flat = [blk for row in blocks for blk in row]

    def channel(k, which, dim):
        c, a = next((c, a) for c, (a, b) in enumerate(chunks) if a <= k < b)
        name = "inbetween-bake-" + tokenize(blocks[0][c].key, len(blocks), k, which)
        layer = {(name, j, 0): (_pick, blocks[j][c].key, which, k - a) for j in range(len(blocks))}
        graph = HighLevelGraph.from_collections(name, layer, dependencies=flat)
        return da.Array(graph, name, chunks=(tuple(lengths), (dim,)), dtype=np.float32)

    if derivative:
        return (
            [channel(k, 0, dims[k]) for k in range(len(tracks))],
            [channel(k, 1, ddims[k]) for k in range(len(tracks))],
        )
    return [channel(k, None, dims[k]) for k in range(len(tracks))]


def _pick(out, which, k):
    return out[k] if which is None else out[which][k]


def _fields(names):
    """The outputs of a crowd's ``frames`` fields: (name, [fields])."""
    out = []
    for f in names[3:]:
        base = f.split(".")[0]
        if out and out[-1][0] == base:
            out[-1][1].append(f)
        else:
            out.append((base, [f]))
    return out


def _crowd_block(crowd, token, a, b, times, device):
    key = (token, a, b, device)
    sub = _SUBS.get(key)
    if sub is None:
        sub = crowd._agents(a, b, device)
        _SUBS.clear()  # one sub-crowd a process at a time: bounded memory
        _SUBS[key] = sub
    times = np.asarray(times, dtype=np.float64)
    rec = sub.frames(times)
    f, n = len(times), b - a
    out = {}
    for name, fields in _fields(rec.dtype.names):
        cols = np.stack([rec[c] for c in fields], axis=-1).reshape(f, n, len(fields))
        out[name] = cols if name in ("position", "heading") or len(fields) > 1 else cols[:, :, 0]
    return out


def crowd(crowd, times, agent_chunk=65536, frame_chunk=64, device="auto"):
    """Every agent of ``crowd`` (an ``inbetween.Crowd``) at every time, as
    Dask arrays in chunks of ``frame_chunk`` frames × ``agent_chunk``
    agents: a dict with ``"position"`` and ``"heading"`` ``(frames, agents,
    dim)`` float32, and for a crowd with particles each attribute
    ``(frames, agents[, components])`` and ``"alive"`` ``(frames, agents)``
    (1 or 0; a dead particle's values are NaN), the same numbers as
    ``crowd.frames(times)`` holds, bit for bit on the CPU.

    The crowd enters the graph once (it pickles by its description); a
    worker builds each chunk's agents as a crowd of their own once and
    reuses it for every chunk of frames (a per-process cache). ``device``:
    ``"auto"`` (a worker's GPU when it has a hardware one), ``"cpu"`` (the f32 mirror,
    the one to compare bit for bit), ``"gpu"``.
    """
    times = _real("times", np.asarray(times)).astype(np.float64)
    if times.ndim != 1:
        raise ValueError(f"times: shape {times.shape}, expected one dimension")
    agent_chunk = _chunk("agent_chunk", agent_chunk)
    frame_chunk = _chunk("frame_chunk", frame_chunk)
    n = len(crowd)
    names = crowd.frames(np.zeros(0)).dtype.names
    fields = _fields(names)
    token = tokenize(crowd)
    shared = dask.delayed(crowd, pure=True, traverse=False)
    block = dask.delayed(_crowd_block, pure=True)
    frs = _ranges(len(times), frame_chunk) or [(0, 0)]
    ags = _ranges(n, agent_chunk) or [(0, 0)]
    blocks = [[block(shared, token, a, b, times[f0:f1], device) for a, b in ags] for f0, f1 in frs]
    flat = [blk for row in blocks for blk in row]
    out = {}
    for name, cols in fields:
        vec = name in ("position", "heading") or len(cols) > 1
        aname = "inbetween-crowd-" + tokenize(token, name, frs, ags, device)
        layer = {}
        for i in range(len(frs)):
            for j in range(len(ags)):
                k = (aname, i, j, 0) if vec else (aname, i, j)
                layer[k] = (operator.getitem, blocks[i][j].key, name)
        graph = HighLevelGraph.from_collections(aname, layer, dependencies=flat)
        chunks = (tuple(b - a for a, b in frs), tuple(b - a for a, b in ags))
        if vec:
            chunks = chunks + ((len(cols),),)
        out[name] = da.Array(graph, aname, chunks=chunks, dtype=np.float32)
    return out


def bake_to_zarr(path, tracks, times, derivative=False, device="auto", time_chunk=65536, track_chunk=64):
    """Bakes ``tracks`` at ``times`` (as :func:`bake`) straight into a Zarr
    group at ``path``: one array per channel, named by the channel (a
    repeated name gets ``#2``, ``#3`` …), chunked as the bake's time chunks,
    its attributes ``{"channel", "components", "times": "times"}``; with
    ``derivative``, ``<name>.d`` beside it; and the times as the array
    ``times``, whose attributes hold the first, last and count. Each chunk
    is written by the task that computed it (nothing gathers on the client).
    Returns the group.

    Nothing that was there is removed or replaced: ``path`` is a new
    store, an empty folder, or a Zarr group that has none of the arrays
    to be written; an empty path, a file, a folder that is not a Zarr
    group and a name the bake would write twice (a channel named
    ``times``, ``a`` beside ``a.d`` with derivatives) are a ValueError
    raised before anything is written.
    """
    import zarr

    tracks = list(tracks)
    time_chunk = _chunk("time_chunk", time_chunk)
    names = _zarr_names(tracks, derivative)
    group = _new_arrays_at(zarr, path, ["times"] + [n for pair in names for n in pair if n])
    times_np = times.compute() if isinstance(times, da.Array) else np.asarray(times, dtype=np.float64)
    if isinstance(times, da.Array):
        chunk = int(times.chunks[0][0]) if times.chunks[0] else 1
    else:
        chunk = max(1, min(time_chunk, len(times_np) or 1))
    baked = bake(tracks, times, derivative, device, time_chunk=chunk, track_chunk=track_chunk)
    values, derivs = baked if derivative else (baked, [None] * len(tracks))
    if group is None:
        group = zarr.open_group(os.fspath(path), mode="w-")
    tz = group.create_array("times", shape=times_np.shape, dtype=np.float64, chunks=(chunk,))
    tz[:] = times_np
    tz.attrs.update(
        {"count": int(len(times_np)), "first": float(times_np[0]) if len(times_np) else None,
         "last": float(times_np[-1]) if len(times_np) else None}
    )
    stores = []
    for t, v, d, (name, dname) in zip(tracks, values, derivs, names):
        for arr, label in [(v, name), (d, dname)]:
            if arr is None:
                continue
            z = group.create_array(label, shape=arr.shape, dtype=np.float32, chunks=(chunk, arr.shape[1]))
            z.attrs.update({"channel": t.name, "components": int(arr.shape[1]), "times": "times"})
            stores.append(da.store(arr.rechunk((chunk, arr.shape[1])), z, lock=False, compute=False))
    dask.compute(*stores)
    return group


def _zarr_names(tracks, derivative):
    """Each channel's array name (a repeated name gets ``#2``, ``#3`` …)
    and, with ``derivative``, its derivative's (``<name>.d``; else None)."""
    seen = {}
    out = []
    for t in tracks:
        if not isinstance(t, (inbetween.Track, inbetween.Rotation)):
            raise ValueError("tracks: expected inbetween.Track and inbetween.Rotation objects")
        name = t.name
        seen[name] = seen.get(name, 0) + 1
        if seen[name] > 1:
            name = f"{name}#{seen[name]}"
        out.append((name, f"{name}.d" if derivative else None))
    return out


def _new_arrays_at(zarr, path, names):
    """The group at ``path`` to add the arrays ``names`` to (None: a new
    store, made once the bake is set up), or the ValueError that says why
    nothing may be written there."""
    where = os.fspath(path) if not isinstance(path, str) else path
    if not str(where).strip():
        raise ValueError("path: empty (it would be the current folder); name the Zarr store to write")
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise ValueError(f"the array name {twice[0]!r} would be written twice (a channel's name, or its '.d' derivative, is another's); rename a channel")
    if not os.path.exists(where):
        return None
    if not os.path.isdir(where):
        raise ValueError(f"{where}: a file, not a Zarr store; nothing was written")
    if not os.listdir(where):
        return None
    try:
        group = zarr.open_group(where, mode="r+")
    except Exception as e:
        raise ValueError(f"{where}: a folder that is not a Zarr group ({type(e).__name__}); nothing in it was touched") from None
    there = [n for n in names if _has(group, n)]
    if there:
        raise ValueError(f"{where}: the group holds {there[0]!r} already; nothing was written (write to a new store or remove it yourself)")
    return group


def _has(group, name):
    try:
        group[name]
        return True
    except KeyError:
        return False
