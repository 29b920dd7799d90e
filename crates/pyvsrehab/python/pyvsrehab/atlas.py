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

**Tangents and modes.** κ does not depend on the path tangent, the rehabilitation modes do: with
``tangents=`` (an array (T, 3), or a count T of directions spread over the upper hemisphere,
:func:`hemisphere`; τ and −τ are the same direction) and ``mode=`` (``"assistive"``,
``"resistive"``, ``"corrective"``, ``"passive"``), the atlas is per point × tangent: the ψ with the
best *certified* mode ratio (§5; ``ratio_star``), its c (N, T, 4), clearance, cond(J), ``status``
(N, T) and the mode solve's status ``solve`` (``"relaxed"`` when τ could not be kept a principal
axis). Without tangents the per-point isotropy atlas above is unchanged.

**VSM design sweep.** :func:`design_sweep` (also ``pyvsrehab.design_sweep``) evaluates Nelson's
belt–idler–beam VSM (§6–7) over the grid L_b × φ × EI × r × carriage windows [dl_min, dl_max]
(``vsm_core::DesignSpace``, Rust over rayon): per design the joint stiffness range dτ/dΔ
(``joint_k_min``, ``joint_k_max``), K_app (eq 39), the worst lead-screw load (``max_screw_load``
[N], ``max_screw_load_ratio``) and the PRBM's error against the exact elastica at the same carriage
positions (``prbm_stiffness_error``, ``prbm_force_error``: max relative errors of dτ/dΔ and of the
tip force over the valid positions). :func:`design_sweep_distributed` runs the same rows on Dask
with the atlas's chunking, scheduler and xarray conventions (dimension ``design``).

Command line: ``python -m pyvsrehab atlas --points N [--tangents T --mode M] [--scheduler ADDR]``
and ``python -m pyvsrehab design-sweep [--l-b ...] [--phi ...] [--scheduler ADDR]``.
"""

from __future__ import annotations

import math
import time
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np

from . import _pyvsrehab as vs
from .plot import MissingDependencyError

KEYS = ("status", "psi", "kappa_star", "kappa", "c", "clearance", "cond_j", "admissible")
MODE_KEYS = ("status", "solve", "psi", "ratio_star", "ratio", "deflection", "c", "clearance", "cond_j", "admissible")
DESIGN_KEYS = (
    "l_b", "phi", "ei", "pulley_radius", "dl_min", "dl_max", "valid_samples", "exact_samples",
    "joint_k_min", "joint_k_max", "k_app_min", "k_app_max", "max_screw_load", "max_screw_load_ratio",
    "max_beam_angle_ratio", "prbm_stiffness_error", "prbm_force_error",
)


def hemisphere(n: int) -> np.ndarray:
    """``n`` unit tangents spread evenly over the upper hemisphere z ≥ 0 (a Fibonacci spiral; τ and
    −τ are the same path direction, so a hemisphere covers every direction), shape (n, 3)."""
    n = int(n)
    if not 1 <= n <= 10_000:
        raise vs.InputError(f"hemisphere: n must be in 1..=10000, got {n}")
    k = np.arange(n) + 0.5
    z = 1.0 - k / n  # uniform in (0, 1]: equal areas on the hemisphere
    r = np.sqrt(np.maximum(0.0, 1.0 - z * z))
    a = np.pi * (3.0 - np.sqrt(5.0)) * k
    return np.ascontiguousarray(np.stack([r * np.cos(a), r * np.sin(a), z], axis=1))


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
    tangents: Any = None,
    mode: str = "assistive",
) -> Dict[str, Any]:
    """The atlas of ``points`` (N, 3) in this process (see the module docs).

    ``threads``: rayon workers (None: all cores). ``arm``: None or a polyline (M, 3), fixed.
    ``tangents``: None (the isotropy atlas), an array (T, 3) or a count (:func:`hemisphere`); then
    the mode atlas of ``mode`` per point × tangent.
    """
    robot = robot if robot is not None else vs.Robot()
    kw: Dict[str, Any] = dict(psi_count=psi_count, c_min=c_min, c_max=c_max, epsilon=epsilon, arm=arm,
                              clearance=clearance, threads=threads)
    if tangents is not None:
        t = hemisphere(int(tangents)) if isinstance(tangents, (int, np.integer)) else tangents
        r = vs.workspace_atlas_modes(robot, points, t, mode=mode, **kw)
        n_t = r["tangents"].shape[0]
        for k in ("status", "solve"):
            r[k] = np.asarray(r[k], dtype=str).reshape(-1, n_t)
    else:
        r = vs.workspace_atlas(robot, points, **kw)
    r["points"] = np.asarray(points, dtype=float).reshape(-1, 3)
    return r


def _chunk(args: Tuple[Any, ...]) -> Dict[str, Any]:
    """One Dask task: the atlas of a chunk on one thread (the worker's)."""
    robot, pts, kw = args
    return compute(pts, robot=robot, threads=1, **kw)


def _concat(parts: List[Dict[str, Any]]) -> Dict[str, Any]:
    out: Dict[str, Any] = {}
    if parts and "ratio_star" in parts[0]:
        for k in MODE_KEYS + ("points",):
            out[k] = np.concatenate([p[k] for p in parts], axis=0)
        out["tangents"] = parts[0]["tangents"]
        return out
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
    coords: Dict[str, Any] = {"x": (("point",), p[:, 0]), "y": (("point",), p[:, 1]), "z": (("point",), p[:, 2])}
    if "ratio_star" in result:
        dims = ("point", "tangent")
        modes: Dict[str, Any] = {k: (dims, np.asarray(result[k])) for k in MODE_KEYS if k != "c"}
        modes["c"] = (dims + ("actuator",), result["c"])
        t = result["tangents"]
        coords.update({f"t{a}": (("tangent",), t[:, i]) for i, a in enumerate("xyz")})
        return xr.Dataset(modes, coords=coords, attrs={"what": "pyvsrehab mode atlas (certified mode ratio over psi)"})
    data: Dict[str, Any] = {k: (("point",), np.asarray(result[k])) for k in KEYS if k != "c"}
    data["c"] = (("point", "actuator"), result["c"])
    return xr.Dataset(
        data,
        coords=coords,
        attrs={"what": "pyvsrehab workspace atlas (certified isotropy over psi)"},
    )


def chunk_size(
    points: np.ndarray, robot: "vs.Robot", kw: Dict[str, Any], chunk_seconds: float, sample: int = 16
) -> int:
    """Points per chunk for about ``chunk_seconds`` of one thread's work, from a timed sample."""
    return _timed_head(points, robot, kw, chunk_seconds, sample)[0]


def _timed_head(
    points: np.ndarray, robot: "vs.Robot", kw: Dict[str, Any], chunk_seconds: float, sample: int = 16
) -> Tuple[int, List[Dict[str, Any]], int]:
    """(points per chunk, the head's results, the head's length): the atlas of a head of ``points``
    computed here on one thread, growing from one point and doubling until it holds ``sample``
    points or has taken a tenth of ``chunk_seconds``, timed. The head's results are kept (a point
    costs the same wherever it runs), so a costly atlas (many tangents) is not computed twice."""
    n, elapsed, step = 0, 0.0, 1
    parts: List[Dict[str, Any]] = []
    limit = min(len(points), sample)
    while n < limit and elapsed < 0.1 * chunk_seconds:
        head = points[n : min(n + step, limit)]
        t0 = time.perf_counter()
        parts.append(compute(head, robot=robot, threads=1, **kw))
        elapsed += time.perf_counter() - t0
        n += len(head)
        step *= 2
    per_point = max(elapsed / max(n, 1), 1e-7)
    return max(1, int(chunk_seconds / per_point)), parts, n


def _client(scheduler: Union[None, str, Any], n_workers: int) -> Tuple[Any, Any, Any]:
    """(client, own cluster or None, the as_completed function) for ``scheduler``."""
    try:
        from dask.distributed import Client, LocalCluster, as_completed
    except ImportError as e:
        raise MissingDependencyError(
            "pyvsrehab.atlas on Dask needs dask.distributed: pip install 'dask[distributed]'"
        ) from e
    if scheduler is None:
        own = LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True, dashboard_address=None)
        return Client(own), own, as_completed
    if isinstance(scheduler, str):
        return Client(scheduler), None, as_completed
    return scheduler, None, as_completed


def _map_chunks(
    func: Callable[[Any], Dict[str, Any]],
    tasks: List[Any],
    scheduler: Union[None, str, Any],
    n_workers: int,
    progress: Optional[Callable[[int, int], None]],
) -> List[Dict[str, Any]]:
    """``func`` over ``tasks`` on Dask, the results in the order of ``tasks``."""
    client, own_cluster, as_completed = _client(scheduler, n_workers)
    try:
        futures = client.map(func, tasks, pure=False)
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
    return [p for p in parts if p is not None]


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
        **kw: ``psi_count``, ``c_min``, ``c_max``, ``epsilon``, ``arm``, ``clearance``, ``tangents``,
            ``mode``.
    """
    _client_available()
    robot = robot if robot is not None else vs.Robot()
    pts = np.ascontiguousarray(np.asarray(points, dtype=float))
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise vs.InputError(f"points: expected shape (N, 3), got shape {pts.shape}")
    if isinstance(kw.get("tangents"), (int, np.integer)):
        kw["tangents"] = hemisphere(int(kw["tangents"]))
    head: List[Dict[str, Any]] = []
    if chunk:
        size, n = int(chunk), 0
    else:
        size, head, n = _timed_head(pts, robot, kw, chunk_seconds)
    rest = pts[n:]
    chunks = [rest[i : i + size] for i in range(0, len(rest), size)]
    parts = _map_chunks(_chunk, [(robot, c, kw) for c in chunks], scheduler, n_workers, progress) if chunks else []
    out = _concat(head + parts)
    return to_xarray(out) if as_xarray else out


def _client_available() -> None:
    try:
        import dask.distributed  # noqa: F401
    except ImportError as e:
        raise MissingDependencyError(
            "pyvsrehab.atlas on Dask needs dask.distributed: pip install 'dask[distributed]'"
        ) from e


def design_grid(
    l_b: Any, phi: Any, ei: Any = (3.0,), pulley_radius: Any = (1.0,), dl_range: Any = ((-5.0, 7.0),)
) -> np.ndarray:
    """The design rows (N, 6) = (l_b, phi, ei, pulley_radius, dl_min, dl_max) of the grid
    L_b × φ × EI × r × windows in C order (the windows fastest); N is capped by ``MAX_ROWS`` before
    anything is allocated. Units: m, rad, N·m², m, m, m."""
    axes = [np.asarray(a, dtype=float).reshape(-1) for a in (l_b, phi, ei, pulley_radius)]
    win = np.asarray(dl_range, dtype=float)
    if win.ndim == 1 and win.shape[0] == 2:
        win = win.reshape(1, 2)
    if win.ndim != 2 or win.shape[1] != 2:
        raise vs.InputError(f"dl_range: expected shape (K, 2) or (2,), got shape {win.shape}")
    sizes = [len(a) for a in axes] + [win.shape[0]]
    total = 1
    for s in sizes:
        total *= s
    if total == 0:
        raise vs.InputError(f"design_grid: every axis needs at least one value, got sizes {sizes}")
    if total > vs.MAX_ROWS:
        raise vs.InputError(
            f"design_grid: {total} designs is more than the limit of {vs.MAX_ROWS} rows (pyvsrehab.MAX_ROWS)"
        )
    idx = np.indices(sizes).reshape(5, -1)
    cols = [axes[i][idx[i]] for i in range(4)] + [win[idx[4], 0], win[idx[4], 1]]
    return np.ascontiguousarray(np.stack(cols, axis=1))


def _design_rows(designs: Any) -> np.ndarray:
    d = np.ascontiguousarray(np.asarray(designs, dtype=float))
    if d.ndim != 2 or d.shape[1] != 6:
        raise vs.InputError(f"designs: expected shape (N, 6), got shape {d.shape}")
    return d


def design_sweep(
    l_b: Any = (1.0, 2.0, 3.0, 4.0, 5.0),
    phi: Any = (0.1, 0.4, 0.8, 1.2, 1.5),
    ei: Any = (3.0,),
    pulley_radius: Any = (1.0,),
    dl_range: Any = ((-5.0, 7.0),),
    c: float = 10.0,
    dl_samples: int = 13,
    prbm_error: bool = True,
    threads: Optional[int] = None,
    designs: Any = None,
    as_xarray: bool = False,
) -> Any:
    """The VSM design sweep in this process (see the module docs): every design of the grid
    ``l_b`` × ``phi`` × ``ei`` × ``pulley_radius`` × ``dl_range`` (windows (K, 2); C order,
    :func:`design_grid`), or the explicit rows ``designs`` (N, 6) when given. ``c``: pulley half
    spacing [m]; ``dl_samples`` carriage positions per window; ``prbm_error``: also solve the exact
    elastica. Returns a dict of (N,) arrays (``DESIGN_KEYS``) or an ``xarray.Dataset``."""
    rows = _design_rows(designs) if designs is not None else design_grid(l_b, phi, ei, pulley_radius, dl_range)
    r = vs.vsm_design_sweep(rows, c=c, dl_samples=dl_samples, prbm_error=prbm_error, threads=threads)
    return design_to_xarray(r) if as_xarray else r


def _design_chunk(args: Tuple[Any, ...]) -> Dict[str, Any]:
    """One Dask task: the design sweep of a chunk of rows on one thread (the worker's)."""
    rows, kw = args
    return design_sweep(designs=rows, threads=1, **kw)


def _grid_axes(result: Dict[str, Any]) -> Optional[Tuple[List[np.ndarray], np.ndarray, List[np.ndarray]]]:
    """When the designs are a full grid L_b × φ × EI × r × windows, each combination once (what
    :func:`design_grid` makes, in any row order): (the four axes' sorted values, the windows
    (K, 2) in first-seen order, each row's index on the five axes); otherwise None."""
    cols = [np.asarray(result[k], dtype=float) for k in DESIGN_KEYS[:4]]
    win = np.stack([np.asarray(result["dl_min"], dtype=float), np.asarray(result["dl_max"], dtype=float)], axis=1)
    n = len(cols[0])
    if n == 0:
        return None
    axes, index = [], []
    for c in cols:
        values, inv = np.unique(c, return_inverse=True)
        axes.append(values)
        index.append(inv.reshape(-1))
    _, first, winv = np.unique(win, axis=0, return_index=True, return_inverse=True)
    # Windows in the order they first appear (a grid's order), not sorted.
    order = np.argsort(first)
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    index.append(rank[winv.reshape(-1)])
    windows = win[np.sort(first)]
    sizes = [len(a) for a in axes] + [len(windows)]
    if int(np.prod(sizes)) != n:
        return None
    flat = np.ravel_multi_index(tuple(index), sizes)
    if len(np.unique(flat)) != n:
        return None
    return axes, windows, index


def design_to_xarray(result: Dict[str, Any]) -> Any:
    """The design sweep as an ``xarray.Dataset``. A full grid (what :func:`design_sweep` makes
    from its axes) is 5-D: dimensions ``l_b``, ``phi``, ``ei``, ``pulley_radius`` (their values as
    coordinates) and ``window`` (coordinates ``dl_min``, ``dl_max``), so ``ds.sel(l_b=2.0)`` and
    ``ds.joint_k_max.max("phi")`` work. Explicit rows that are not a full grid keep one dimension
    ``design`` with the six parameters as coordinates."""
    try:
        import xarray as xr
    except ImportError as e:
        raise MissingDependencyError("as_xarray=True needs xarray: pip install xarray") from e
    attrs = {"what": "pyvsrehab VSM design sweep (PRBM vs exact elastica)"}
    grid = _grid_axes(result)
    if grid is None:
        params = DESIGN_KEYS[:6]
        return xr.Dataset(
            {k: (("design",), np.asarray(result[k])) for k in DESIGN_KEYS[6:]},
            coords={k: (("design",), np.asarray(result[k])) for k in params},
            attrs=attrs,
        )
    axes, windows, index = grid
    dims = ("l_b", "phi", "ei", "pulley_radius", "window")
    shape = tuple(len(a) for a in axes) + (len(windows),)
    data = {}
    for k in DESIGN_KEYS[6:]:
        v = np.asarray(result[k])
        cube = np.empty(shape, dtype=v.dtype)
        cube[tuple(index)] = v
        data[k] = (dims, cube)
    coords: Dict[str, Any] = {k: ((k,), a) for k, a in zip(dims[:4], axes)}
    coords["dl_min"] = (("window",), windows[:, 0])
    coords["dl_max"] = (("window",), windows[:, 1])
    return xr.Dataset(data, coords=coords, attrs=attrs)


def design_sweep_distributed(
    l_b: Any = (1.0, 2.0, 3.0, 4.0, 5.0),
    phi: Any = (0.1, 0.4, 0.8, 1.2, 1.5),
    ei: Any = (3.0,),
    pulley_radius: Any = (1.0,),
    dl_range: Any = ((-5.0, 7.0),),
    designs: Any = None,
    scheduler: Union[None, str, Any] = None,
    n_workers: int = 2,
    chunk_seconds: float = 1.0,
    chunk: Optional[int] = None,
    progress: Optional[Callable[[int, int], None]] = None,
    as_xarray: bool = False,
    **kw: Any,
) -> Any:
    """:func:`design_sweep` over Dask, chunked like :func:`distributed` (``chunk`` rows per task, or
    about ``chunk_seconds`` of one thread's work measured on a sample); the result equals
    :func:`design_sweep`'s, design for design. ``**kw``: ``c``, ``dl_samples``, ``prbm_error``."""
    _client_available()
    rows = _design_rows(designs) if designs is not None else design_grid(l_b, phi, ei, pulley_radius, dl_range)
    # The timed sample (or, with ``chunk``, the first row) is checked here, before any cluster
    # starts; a bad row further on is refused by its worker (the same VsmError, raised here).
    if chunk:
        design_sweep(designs=rows[:1], threads=1, **kw)
        size = int(chunk)
    else:
        s = rows[: min(len(rows), 8)]
        t0 = time.perf_counter()
        design_sweep(designs=s, threads=1, **kw)
        per = max((time.perf_counter() - t0) / max(len(s), 1), 1e-7)
        size = max(1, int(chunk_seconds / per))
    chunks = [rows[i : i + size] for i in range(0, len(rows), size)]
    parts = _map_chunks(_design_chunk, [(c, kw) for c in chunks], scheduler, n_workers, progress)
    out = {k: np.concatenate([p[k] for p in parts]) for k in DESIGN_KEYS}
    return design_to_xarray(out) if as_xarray else out


def progress_bar(done: int, total: int, width: int = 40, label: str = "atlas") -> None:
    """A one-line text progress bar on stderr (the CLI's)."""
    import sys

    filled = int(width * done / max(total, 1))
    sys.stderr.write(f"\r{label} [{'#' * filled}{'.' * (width - filled)}] {done}/{total} chunks")
    if done == total:
        sys.stderr.write("\n")
    sys.stderr.flush()
