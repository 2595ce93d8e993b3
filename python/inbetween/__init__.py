"""Keyframe interpolation for thousands to millions of curves: NumPy arrays
in and out, CPU and GPU (the Rust engines, in ``inbetween._inbetween``).

``inbetween.dask`` (``pip install "inbetween[dask]"``) spreads bakes over a
Dask cluster; ``import inbetween`` needs none of it.
"""

from ._inbetween import *  # noqa: F401,F403
from ._inbetween import (  # noqa: F401  (not API: pickling, benchmarks)
    __version__,
    _crowd_from_state,
    _rotation_from_state,
    _skeleton_from_bytes,
    _time_grid,
    _track_from_state,
)
