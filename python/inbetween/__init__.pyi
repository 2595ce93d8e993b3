"""Keyframe interpolation for thousands to millions of curves: NumPy arrays
in and out, on the CPU (f64 reference, f32 fast path) and the GPU."""

import os
from typing import Literal, Sequence, Union, overload
import numpy as np
import numpy.typing as npt

__version__: str

ArrayLike = npt.ArrayLike
Device = Union[Literal["auto", "cpu", "gpu"], "Gpu"]
ProfileSpec = Union[str, Sequence[tuple[float, float]]]

class GpuError(RuntimeError):
    """The GPU failed, or none is there when one was asked for."""

class Gpu:
    """A GPU context, created once and shared (``device=gpu``)."""
    def __init__(self) -> None: ...
    @property
    def name(self) -> str: ...
    @property
    def backend(self) -> str: ...
    @property
    def is_cpu_adapter(self) -> bool: ...

class Track:
    """A value channel of 1 to 4 components through keys."""
    def __init__(
        self,
        times: ArrayLike,
        values: ArrayLike,
        interpolation: str = "kochanek-bartels",
        tcb: ArrayLike | None = None,
        tangents: ArrayLike | None = None,
        extrapolation: str = "clamp",
        tension: float | None = None,
        name: str = "track",
    ) -> None: ...
    @overload
    def __call__(self, t: ArrayLike, derivative: Literal[False] = False) -> npt.NDArray[np.float64]: ...
    @overload
    def __call__(
        self, t: ArrayLike, derivative: Literal[True]
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]: ...
    @property
    def name(self) -> str: ...
    @property
    def dim(self) -> int: ...
    @property
    def interpolation(self) -> str: ...
    @property
    def range(self) -> tuple[float, float]: ...
    @property
    def times(self) -> npt.NDArray[np.float64]: ...

class Rotation:
    """A rotation channel of unit quaternions [x, y, z, w]."""
    def __init__(
        self,
        times: ArrayLike,
        quaternions: ArrayLike,
        interpolation: str = "slerp",
        tangents: ArrayLike | None = None,
        normalize: bool = False,
        name: str = "rotation",
    ) -> None: ...
    def __call__(self, t: ArrayLike, derivative: bool = False) -> npt.NDArray[np.float64] | tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]: ...
    @property
    def name(self) -> str: ...
    @property
    def range(self) -> tuple[float, float]: ...

class Crowd:
    """Agents moving along paths at velocity profiles."""
    def __init__(
        self,
        paths: Sequence[Track],
        profiles: Sequence[ProfileSpec],
        agents: object,
        device: Device | None = None,
        up: tuple[float, float, float] | None = None,
        particles: Sequence[dict[str, Track]] | None = None,
        table: int | Literal["auto"] | None = None,
        newton: int | None = None,
        table_tolerance: float | None = None,
    ) -> None: ...
    @staticmethod
    def from_file(path: str, device: Device | None = None, allow_outside_folder: bool = False) -> Crowd: ...
    @property
    def table_intervals(self) -> list[int]: ...
    @property
    def table_errors(self) -> list[float]: ...
    @property
    def lane_narrowest(self) -> list[float]: ...
    def frame(self, time: float) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.float32]]: ...
    def frames(self, times: ArrayLike) -> npt.NDArray[np.void]: ...
    @property
    def characters(self) -> list[str]: ...
    def palettes(
        self, time: float, reference: bool = False
    ) -> dict[str, tuple[npt.NDArray[np.int64], npt.NDArray[np.floating]]]: ...
    def __len__(self) -> int: ...

class Skeleton:
    """A glTF skin: its joints, the nodes above them, and the file's
    animations as clips."""
    @staticmethod
    def from_gltf(path: str | os.PathLike[str], skin: str | int | None = None) -> Skeleton: ...
    @property
    def clips(self) -> list[str]: ...
    @property
    def joints(self) -> list[str]: ...
    def joint_matrices(
        self,
        clip: str | int,
        times: npt.ArrayLike,
        space: Literal["skin", "world"] = "skin",
        wrap: Literal["clamp", "loop"] = "clamp",
        blend: tuple[str | int, npt.ArrayLike, float] | None = None,
        device: str | Gpu | None = None,
    ) -> npt.NDArray[np.float32] | npt.NDArray[np.float64]: ...
    def __len__(self) -> int: ...

class Batch:
    """Tracks packed once for the CPU fast path (f32)."""
    def __init__(self, tracks: Sequence[Track]) -> None: ...
    def grid(
        self,
        samples: int,
        threads: Literal["all", "one"] = "all",
        out: npt.NDArray[np.float32] | None = None,
    ) -> npt.NDArray[np.float32]: ...
    def __len__(self) -> int: ...

def bake(
    tracks: Sequence[Track | Rotation],
    times: ArrayLike,
    derivative: bool = False,
    device: Device | None = None,
) -> list[npt.NDArray[np.float32]] | tuple[list[npt.NDArray[np.float32]], list[npt.NDArray[np.float32]]]: ...
def grid(tracks: Sequence[Track], samples: int, threads: Literal["all", "one"] = "all") -> npt.NDArray[np.float32]: ...
def arc_length(track: Track, accuracy: float = 1e-9, start: float | None = None, end: float | None = None) -> float: ...
def cubic_lengths(points: ArrayLike, accuracy: float = 1e-9) -> npt.NDArray[np.float64]: ...
def sample(
    track: Track,
    frames: int,
    profile: ProfileSpec | None = None,
    table: int | Literal["auto"] = 1024,
    newton: int = 1,
    derivative: bool = False,
    device: Device | None = None,
    table_tolerance: float = 1e-6,
) -> npt.NDArray[np.floating] | tuple[npt.NDArray[np.floating], npt.NDArray[np.floating]]: ...
def table_intervals(track: Track, newton: int = 1, tolerance: float = 1e-6, cap: int = 4096) -> tuple[int, float, bool]: ...
def load_json(path: str) -> dict[str, Track | Rotation]: ...
def load_gltf(path: str, animation: str | None = None, normalize: bool = False, strict: bool = False) -> dict[str, Track | Rotation | list[Track]]: ...
def bake_gltf(
    path: str,
    output: str,
    max_error: float = 1e-4,
    rate: float | None = None,
    profile: str | ArrayLike | None = None,
    name: str = "animation",
    target: Literal["generic", "blender"] = "generic",
) -> list[dict[str, object]]: ...
