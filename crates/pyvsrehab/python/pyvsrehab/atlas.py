"""The workspace atlas, locally or on Dask.

For each task point: the elbow angle ψ (a uniform grid of ``psi_count`` values on the elbow circle,
Nelson et al. 2020 eqs 5–10) with the lowest *certified* isotropy optimum κ* (§5, eq 23) among those
clear of the patient's arm, that ψ's compliances c (the practical ε-optimal, most central choice),
clearance and cond(J). The work is Rust (``robot_kin::atlas`` over a rayon pool, GIL released):

* :func:`compute` runs it in this process (all cores by default);
* :func:`distributed` splits the points into chunks of about ``chunk_seconds`` of work each
  (measured on a sample first) and maps them over a ``dask.distributed`` cluster: a
  ``LocalCluster`` by default, or any scheduler address (``tcp://host:8786``) or ``Client``.
  The chunks' results are equal, point for point, to :func:`compute`'s.

Results are a dict of numpy arrays (``status``, ``psi``, ``kappa_star``, ``kappa``, ``c`` (N, 4),
``clearance``, ``cond_j``, ``admissible``, and ``points`` (N, 3)), or an ``xarray.Dataset`` with
``as_xarray=True`` (xarray is optional). ``status`` is ``"ok"``, ``"unreachable"`` or
``"no-admissible-psi"``; the numbers of a point that is not ``"ok"`` are NaN.

Command line: ``python -m pyvsrehab atlas --points N [--scheduler ADDR]``.
"""

from __future__ import annotations

import math
import time
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np

from . import _pyvsrehab as vs
from .plot import MissingDependencyError

KEYS = ("status", "psi", "kappa_star", "kappa", "c", "clearance", "cond_j", "admissible")


def grid(n: int, center: Sequence[float] = (0.45, 0.45, 0.35), half: float = 0.3) -> np.ndarray:
    """About ``n`` task points (the next cube k³ ≥ n, first n kept) on a cube grid of half-width
    ``half`` about ``center`` (robot units of the paper: L1 = L2 = 1)."""
    if int(n) < 1:
        raise vs.InputError(f"grid: n must be >= 1, got {n}")
    if int(n) > vs.MAX_ROWS:
        raise vs.InputError(f"grid: n = {n} is more than the limit of {vs.MAX_ROWS} rows (pyvsrehab.MAX_ROWS)")
    k = max(1, math.ceil(round(n ** (1.0 / 3.0), 9)))
    while k**3 < n:
        k += 1
    ax = np.linspace(-half, half, k)
    g = np.stack(np.meshgrid(ax, ax, ax, indexing="ij"), axis=-1).reshape(-1, 3) + np.asarray(center, float)
    return np.ascontiguousarray(g[: int(n)])


def compute(
    points: Any,
    robot: Optional["vs.Robot"] = None,
    psi_count: int = 72,
    c_min: float = 0.01,
    c_max: float = 10.0,
    epsilon: float = 0.01,
    arm: Any = None,
    clearance: float = 0.05,
    threads: Optional[int] = None,
) -> Dict[str, Any]:
    """The atlas of ``points`` (N, 3) in this process (see the module docs).

    ``threads``: rayon workers (None: all cores). ``arm``: None or a polyline (M, 3), fixed.
    """
    r = vs.workspace_atlas(
        robot if robot is not None else vs.Robot(),
        points,
        psi_count=psi_count,
        c_min=c_min,
        c_max=c_max,
        epsilon=epsilon,
        arm=arm,
        clearance=clearance,
        threads=threads,
    )
    r["points"] = np.asarray(points, dtype=float).reshape(-1, 3)
    return r


def _chunk(args: Tuple[Any, ...]) -> Dict[str, Any]:
    """One Dask task: the atlas of a chunk on one thread (the worker's)."""
    robot, pts, kw = args
    return compute(pts, robot=robot, threads=1, **kw)


def _concat(parts: List[Dict[str, Any]]) -> Dict[str, Any]:
    out: Dict[str, Any] = {}
    for k in KEYS + ("points",):
        if k == "status":
            out[k] = [s for p in parts for s in p[k]]
        else:
            out[k] = np.concatenate([p[k] for p in parts], axis=0)
    return out


def to_xarray(result: Dict[str, Any]) -> Any:
    """The atlas as an ``xarray.Dataset`` (dimension ``point``; ``c`` also over ``actuator``)."""
    try:
        import xarray as xr
    except ImportError as e:
        raise MissingDependencyError("as_xarray=True needs xarray: pip install xarray") from e
    p = result["points"]
    data: Dict[str, Any] = {k: (("point",), np.asarray(result[k])) for k in KEYS if k != "c"}
    data["c"] = (("point", "actuator"), result["c"])
    return xr.Dataset(
        data,
        coords={"x": (("point",), p[:, 0]), "y": (("point",), p[:, 1]), "z": (("point",), p[:, 2])},
        attrs={"what": "pyvsrehab workspace atlas (certified isotropy over psi)"},
    )


def chunk_size(
    points: np.ndarray, robot: "vs.Robot", kw: Dict[str, Any], chunk_seconds: float, sample: int = 16
) -> int:
    """Points per chunk for about ``chunk_seconds`` of one thread's work, from a timed sample."""
    s = points[: min(len(points), sample)]
    t0 = time.perf_counter()
    compute(s, robot=robot, threads=1, **kw)
    per_point = max((time.perf_counter() - t0) / max(len(s), 1), 1e-7)
    return max(1, int(chunk_seconds / per_point))


def distributed(
    points: Any,
    robot: Optional["vs.Robot"] = None,
    scheduler: Union[None, str, Any] = None,
    n_workers: int = 2,
    chunk_seconds: float = 1.0,
    chunk: Optional[int] = None,
    progress: Optional[Callable[[int, int], None]] = None,
    as_xarray: bool = False,
    **kw: Any,
) -> Any:
    """The atlas of ``points`` over Dask (see the module docs).

    Args:
        points: task points (N, 3).
        robot: the Robot (default ``Robot()``); it pickles to the workers.
        scheduler: None (a ``LocalCluster`` of ``n_workers`` single-thread workers, closed after),
            a scheduler address, or a ``dask.distributed.Client``.
        chunk_seconds: the target work per task; ``chunk`` (points per task) overrides it.
        progress: called as ``progress(done, total)`` after each chunk.
        as_xarray: return an ``xarray.Dataset`` instead of a dict.
        **kw: ``psi_count``, ``c_min``, ``c_max``, ``epsilon``, ``arm``, ``clearance``.
    """
    try:
        from dask.distributed import Client, LocalCluster, as_completed
    except ImportError as e:
        raise MissingDependencyError(
            "pyvsrehab.atlas.distributed needs dask.distributed: pip install 'dask[distributed]'"
        ) from e
    robot = robot if robot is not None else vs.Robot()
    pts = np.ascontiguousarray(np.asarray(points, dtype=float))
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise vs.InputError(f"points: expected shape (N, 3), got shape {pts.shape}")
    size = int(chunk) if chunk else chunk_size(pts, robot, kw, chunk_seconds)
    chunks = [pts[i : i + size] for i in range(0, len(pts), size)]
    own_cluster = None
    if scheduler is None:
        own_cluster = LocalCluster(
            n_workers=n_workers, threads_per_worker=1, processes=True, dashboard_address=None
        )
        client = Client(own_cluster)
    elif isinstance(scheduler, str):
        client = Client(scheduler)
    else:
        client = scheduler
    try:
        futures = client.map(_chunk, [(robot, c, kw) for c in chunks], pure=False)
        index = {f.key: i for i, f in enumerate(futures)}
        parts: List[Optional[Dict[str, Any]]] = [None] * len(futures)
        done = 0
        for f in as_completed(futures):
            parts[index[f.key]] = f.result()
            done += 1
            if progress is not None:
                progress(done, len(futures))
    finally:
        if client is not scheduler:
            client.close()
        if own_cluster is not None:
            own_cluster.close()
    out = _concat([p for p in parts if p is not None])
    return to_xarray(out) if as_xarray else out


def progress_bar(done: int, total: int, width: int = 40) -> None:
    """A one-line text progress bar on stderr (the CLI's)."""
    import sys

    filled = int(width * done / max(total, 1))
    sys.stderr.write(f"\ratlas [{'#' * filled}{'.' * (width - filled)}] {done}/{total} chunks")
    if done == total:
        sys.stderr.write("\n")
    sys.stderr.flush()
