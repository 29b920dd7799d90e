"""Plots for notebooks and scripts: each function draws on the ``ax`` it is given, or on a new
Figure, and returns the Axes it drew on (``ax.figure`` is the Figure).

Nothing here changes matplotlib's global state: no backend is selected, no ``rcParams`` are
touched. A new Figure comes from :func:`new_figure`, which makes it through ``pyplot`` (so it shows
in Jupyter and with ``plt.show()``) only when pyplot is already imported, and otherwise as a plain
``matplotlib.figure.Figure`` that can still be saved (``fig.savefig``) or displayed in a notebook.

matplotlib is an optional dependency: ``pip install "pyvsrehab[figures]"``. Without it every
function raises :class:`MissingDependencyError` saying so.

Units are SI (robot units for the papers' unitless examples); angles in radians.
"""

from __future__ import annotations

import sys
from typing import Any, Optional, Sequence, Tuple

import numpy as np

from . import _pyvsrehab as vs


class MissingDependencyError(vs.VsRehabError, ImportError):
    """An optional dependency (matplotlib for plots, dask for the atlas) is not installed."""


def _require() -> Any:
    try:
        import matplotlib
    except ImportError as e:  # pragma: no cover - exercised in the numpy-only venvs
        raise MissingDependencyError(
            "pyvsrehab.plot needs matplotlib, which is not installed: "
            "pip install 'pyvsrehab[figures]' (or pip install matplotlib)"
        ) from e
    return matplotlib


def new_figure(figsize: Optional[Tuple[float, float]] = None, **kw: Any) -> Any:
    """A new Figure without touching the global backend (see the module docs)."""
    _require()
    if "matplotlib.pyplot" in sys.modules:
        return sys.modules["matplotlib.pyplot"].figure(figsize=figsize, **kw)
    from matplotlib.figure import Figure

    return Figure(figsize=figsize, **kw)


def _axes(ax: Any, projection: Optional[str] = None, figsize: Tuple[float, float] = (6.0, 4.5)) -> Any:
    if ax is not None:
        return ax
    fig = new_figure(figsize=figsize)
    return fig.add_subplot(1, 1, 1, projection=projection) if projection else fig.add_subplot(1, 1, 1)


def _ellipsoid_surface(center: np.ndarray, c_g: np.ndarray, scale: float, n: int = 16) -> tuple:
    """Points of {center + scale · C_g^(1/2) u : |u| = 1}: the compliance ellipsoid of eq 23
    (semi-axes √λ_i along C_g's eigenvectors, Nelson et al. 2020 §5)."""
    w, v = np.linalg.eigh(0.5 * (c_g + c_g.T))
    radii = np.sqrt(np.clip(w, 0.0, None)) * scale
    u, t = np.meshgrid(np.linspace(0, 2 * np.pi, n), np.linspace(0, np.pi, n // 2 + 1))
    sphere = np.stack([np.cos(u) * np.sin(t), np.sin(u) * np.sin(t), np.cos(t)], axis=-1)
    pts = (sphere * radii) @ v.T + center
    return pts[..., 0], pts[..., 1], pts[..., 2]


def ellipsoids(
    robot: "vs.Robot",
    shape: "vs.PathShape",
    ax: Any = None,
    every: int = 1,
    size: float = 0.3,
    color: str = "tab:blue",
    path_color: str = "k",
) -> Any:
    """Compliance ellipsoids C_g = J diag(c) Jᵀ (Nelson eq 23) along a shaped path, in 3-D.

    Args:
        robot: the Robot the path was shaped for.
        shape: a ``PathShape`` (``shape_path``'s result): its ``.theta`` and ``.c`` are used.
        ax: a 3-D Axes (``projection="3d"``) or None for a new Figure.
        every: draw every ``every``-th waypoint's ellipsoid.
        size: the largest ellipsoid's largest semi-axis, as a fraction of the path's extent.
        color: ellipsoid colour; path_color: the end-effector path's colour.

    Returns:
        the Axes.
    """
    ax = _axes(ax, projection="3d", figsize=(6.5, 6.0))
    theta = np.asarray(shape.theta)
    c = np.asarray(shape.c)
    p = robot.fk_batch(theta)
    c_gs = [robot.compliance(theta[i], c[i]) for i in range(len(theta))]
    extent = float(np.ptp(p, axis=0).max()) or 1.0
    biggest = max(float(np.sqrt(np.linalg.eigvalsh(m).max())) for m in c_gs) or 1.0
    scale = size * extent / biggest
    ax.plot(p[:, 0], p[:, 1], p[:, 2], "-", color=path_color, lw=1.5, label="end-effector path")
    for i in range(0, len(theta), max(1, int(every))):
        x, y, z = _ellipsoid_surface(p[i], c_gs[i], scale)
        ax.plot_surface(x, y, z, color=color, alpha=0.25, linewidth=0)
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_zlabel("z")
    ax.set_title(f"compliance ellipsoids C_g (eq 23), scale ×{scale:.3g}", fontsize=9)
    return ax


def vsm_curves(
    vsm: Any,
    dl: Any,
    ax: Any = None,
    quantities: Sequence[str] = ("k", "k_app"),
) -> Any:
    """A belt-idler VSM's curves over the carriage position dl (Nelson et al. 2020, Figs 8–9).

    Args:
        vsm: a ``BeltIdlerVsm`` (its ``sweep``: ``k`` eq 36, ``k_app`` eq 39, ``moment`` eq 37, …)
            or an ``AntagonisticVsm`` (its ``joint_stiffness`` dτ/dΔ; ``quantities`` ignored).
        dl: carriage positions, shape (N,).
        ax: an Axes or None for a new Figure.
        quantities: keys of ``BeltIdlerVsm.sweep`` to draw (each on the same axes).

    Returns:
        the Axes.
    """
    ax = _axes(ax)
    dl = np.asarray(dl, dtype=float)
    if isinstance(vsm, vs.AntagonisticVsm):
        ax.plot(dl, vsm.joint_stiffness(dl), label="joint stiffness dτ/dΔ (pair)")
        ax.set_ylabel("dτ/dΔ")
    else:
        s = vsm.sweep(dl)
        for q in quantities:
            if q not in s:
                raise vs.InputError(f"vsm_curves: unknown quantity {q!r}; known: {sorted(s)}")
            ax.plot(s["dl"], s[q], label=q)
        ok = np.asarray(s["status"]) != "converged" if "status" in s else None
        if ok is not None and ok.any():
            ax.plot(s["dl"][ok], np.zeros(int(ok.sum())), "rx", label="not converged")
    ax.set_xlabel("carriage position dl")
    ax.legend(fontsize=8)
    return ax


def pose(
    robot: "vs.Robot",
    theta: Any,
    ax: Any = None,
    arm: Any = None,
    color: str = "tab:blue",
    label: Optional[str] = "robot",
) -> Any:
    """The robot's links O → elbow P1 → end effector P (eqs 2, 12) for one or more configurations,
    and optionally the patient's arm as a polyline (shoulder, elbow, hand), in 3-D.

    Args:
        robot: the Robot.
        theta: θ, shape (4,) or (N, 4) [rad].
        ax: a 3-D Axes or None for a new Figure.
        arm: None or the arm's points, shape (M, 3) (e.g. ``arm_with_lowest_elbow(...)``).

    Returns:
        the Axes.
    """
    ax = _axes(ax, projection="3d", figsize=(6.0, 6.0))
    th = np.atleast_2d(np.asarray(theta, dtype=float))
    for k, t in enumerate(th):
        e, p = robot.elbow(t), robot.fk(t)
        xs, ys, zs = zip((0.0, 0.0, 0.0), e, p)
        ax.plot(xs, ys, zs, "-o", color=color, ms=3, lw=1.5, alpha=0.8, label=label if k == 0 else None)
    if arm is not None:
        a = np.asarray(arm, dtype=float)
        ax.plot(a[:, 0], a[:, 1], a[:, 2], "-s", color="tab:red", ms=3, lw=2.5, label="arm")
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_zlabel("z")
    if label or arm is not None:
        ax.legend(fontsize=8)
    return ax


def session(s: "vs.Session", axes: Any = None) -> Any:
    """A LINarm session's traces (Malosio et al.): handle and carriage positions with the
    reference, the force estimate f_m, and the rendered and spring stiffness, over time.

    Args:
        s: a ``Session`` (``run_exercise``'s record).
        axes: three Axes (positions, force, stiffness) or None for a new Figure.

    Returns:
        the three Axes (a numpy array of them).
    """
    if axes is None:
        fig = new_figure(figsize=(9.0, 7.0))
        axes = fig.subplots(3, 1, sharex=True)
    if len(axes) != 3:
        raise vs.InputError(f"session: expected 3 axes, got {len(axes)}")
    a0, a1, a2 = axes
    a0.plot(s.t, s.x_m, label="handle x_m")
    a0.plot(s.t, s.x_ref, "--", label="reference")
    a0.plot(s.t, s.x1, ":", label="carriage 1")
    a0.plot(s.t, s.x2, ":", label="carriage 2")
    a0.set_ylabel("position [m]")
    a0.legend(fontsize=7, ncol=4)
    a1.plot(s.t, s.force)
    a1.set_ylabel("force estimate f_m [N]")
    a2.plot(s.t, s.stiffness, label="rendered k_d")
    a2.plot(s.t, s.k_q, "--", label="spring k_q")
    a2.set_ylabel("stiffness [N/m]")
    a2.set_xlabel("time [s]")
    a2.legend(fontsize=7)
    return axes


__all__ = ["MissingDependencyError", "ellipsoids", "new_figure", "pose", "session", "vsm_curves"]
