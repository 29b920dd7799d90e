"""The papers' figures, redrawn with matplotlib from the project's own computations.

``python -m pyvsrehab figures [--out DIR]`` writes one PNG per entry of :data:`FIGURES`; each figure's
title says what it reproduces. Nelson et al. 2020 is *A redundant rehabilitation robot with a variable
stiffness mechanism* (Mech. Mach. Theory 150); Malosio et al. is the LINarm paper (quadrangular
spring, force estimate). The paper's examples are unitless (L1 = L2 = 1, the fig8/fig9 VSMs); LINarm
is in SI.
"""

from __future__ import annotations

import os
import time
from typing import Callable, Dict, List, Optional, Sequence, Tuple

import numpy as np

from . import _pyvsrehab as vs
from . import plot

# The paper's line (Fig. 12) and helix (Fig. 17; its parameters are not printed, robot-kin's
# `paper_helix` choice): one turn of radius 0.2 and pitch 0.3 about (0.4, 0.4, 0.3).
LINE_P0 = (0.2, 0.2, 0.2)
LINE_P1 = (0.7, 0.7, 0.7)
HELIX_CENTER = (0.4, 0.4, 0.3)
HELIX_RADIUS, HELIX_PITCH, HELIX_TURNS = 0.2, 0.3, 1.0
# The synthetic human arm of Fig. 16 (robot units), as in `vsrehab demo`.
SHOULDER = (0.1, 0.8, 0.9)
UPPER_ARM, FOREARM = 0.55, 0.5
CONTACT_RADIUS = 0.1
MARGIN = 0.05  # the documented default clearance margin of shape_path


class _Figures:
    """pyplot's ``figure``/``subplots``/``close`` for files, without pyplot: each Figure is a plain
    ``matplotlib.figure.Figure`` (saved through its own Agg canvas), so rendering the figures never
    selects or changes the process's backend (a Jupyter session keeps its inline plots)."""

    @staticmethod
    def figure(figsize=None):  # type: ignore[no-untyped-def]
        from matplotlib.figure import Figure

        return Figure(figsize=figsize)

    @staticmethod
    def subplots(*args, figsize=None, **kw):  # type: ignore[no-untyped-def]
        fig = _Figures.figure(figsize=figsize)
        return fig, fig.subplots(*args, **kw)

    @staticmethod
    def close(fig) -> None:  # type: ignore[no-untyped-def]
        fig.clear()


def _plt():  # type: ignore[no-untyped-def]
    plot._require()
    return _Figures


def _line(n: int = 11) -> np.ndarray:
    return vs.line(LINE_P0, LINE_P1, n)


def _helix(n: int = 41) -> np.ndarray:
    return vs.helix(HELIX_CENTER, HELIX_RADIUS, HELIX_PITCH, HELIX_TURNS, n)


def _helix_tangents(n: int = 41) -> np.ndarray:
    s = np.linspace(0.0, 1.0, n)
    a = 2 * np.pi * HELIX_TURNS * s
    r, h = HELIX_RADIUS, HELIX_PITCH
    t = np.stack([-r * 2 * np.pi * np.sin(a), r * 2 * np.pi * np.cos(a), np.full(n, h)], axis=1)
    return t / np.linalg.norm(t, axis=1, keepdims=True)


def _save(fig, path: str) -> str:  # type: ignore[no-untyped-def]
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    _plt().close(fig)
    return path


def _draw_robot(ax, robot: "vs.Robot", thetas: np.ndarray, color: str, label: str) -> None:  # type: ignore[no-untyped-def]
    plot.pose(robot, thetas, ax=ax, color=color, label=label)


# ---------------------------------------------------------------- Nelson: the VSM (Figs 8, 9)


# The paper's stiffness-change claims (Nelson et al. 2020, §7), judged here by dτ/dΔ.
_CLAIMS = {"fig8": ">10x", "fig9": "about 20x"}


def _vsm_fig(name: str, fig_no: int, path: str) -> str:
    plt = _plt()
    vsm, lo, hi = vs.BeltIdlerVsm.preset(name)
    pair = vs.AntagonisticVsm(vsm.c, vsm.l_b, vsm.phi, vsm.ei, vsm.pulley_radius)
    dl = np.linspace(lo, hi, 121)
    sw = vsm.sweep(dl)
    ok = sw["ok"]
    kj = np.array([vsm.joint_stiffness(d) if good else np.nan for d, good in zip(dl, ok)])
    kp = np.array([pair.joint_stiffness(d) if good else np.nan for d, good in zip(dl, ok)])
    neutral = vsm.neutral_dl
    fig, axs = plt.subplots(2, 2, figsize=(12, 8))
    ax = axs[0, 0]
    ax.plot(dl, sw["k_app"], color="tab:blue", label="K_app = M/α (eq 39)")
    ax.axvline(neutral, color="k", ls=":", label=f"neutral dl = −L_b cos φ = {neutral:.4f} (K_app = 0)")
    ax.set_xlabel("carriage position dl")
    ax.set_ylabel("K_app [N·m]")
    ax.legend(fontsize=8)
    ax.set_title("the paper's proxy K_app = M/α (a moment; 0 at the neutral dl)", fontsize=10)
    ax = axs[0, 1]
    ax.plot(dl, kj, color="tab:orange", label="one idler span (one-sided, preloaded)")
    ax.plot(dl, kp, color="tab:green", ls="--", label="antagonistic pair, both carriages at dl")
    ax.axvline(neutral, color="k", ls=":", label="neutral dl")
    ax.set_xlabel("carriage position dl")
    ax.set_ylabel("dτ/dΔ [N·m/rad]")
    ax.legend(fontsize=8)
    ax.set_title(f"true joint stiffness dτ/dΔ at Δ = 0 (pulley radius r = {vsm.pulley_radius:g}, assumed)", fontsize=10)
    ax = axs[1, 0]
    ax.plot(dl, sw["beam_angle_ratio"])
    ax.axhline(1.0, color="r", ls=":", label="PRBM validity limit")
    ax.axvline(neutral, color="k", ls=":")
    ax.set_xlabel("carriage position dl")
    ax.set_ylabel("|Θ| / Θmax [-]")
    ax.legend(fontsize=8)
    ax.set_title("beam angle ratio")
    ax = axs[1, 1]
    ax.plot(dl, sw["screw_load_ratio"])
    ax.axvline(neutral, color="k", ls=":")
    ax.set_xlabel("carriage position dl")
    ax.set_ylabel("|F_x| / |F| [-]")
    ax.set_title("lead-screw load ratio")
    good = np.flatnonzero(ok)
    end_ratio = sw["k_app"][good[-1]] / sw["k_app"][good[0]] if good.size else np.nan
    ratio = np.nanmax(kj) / np.nanmin(kj)
    fig.suptitle(
        f"Nelson et al. 2020 Fig. {fig_no}: belt-idler-beam VSM over dl "
        f"(c={vsm.c:g}, L_b={vsm.l_b:g}, φ={vsm.phi:.3f}, EI={vsm.ei:g}, r={vsm.pulley_radius:g} assumed)\n"
        f"paper: stiffness change \"{_CLAIMS[name]}\" — dτ/dΔ changes {ratio:.1f}× over dl ∈ [{lo:g}, {hi:g}]; "
        f"K_app's end ratio {end_ratio:.1f} depends only on the ends chosen (K_app = 0 at the neutral dl inside the range)",
        fontsize=9,
    )
    return _save(fig, path)


def nelson_fig08(path: str) -> str:
    """Nelson Fig 8: the fig8 VSM (L_b = 2, φ = π/4) over dl."""
    return _vsm_fig("fig8", 8, path)


def nelson_fig09(path: str) -> str:
    """Nelson Fig 9: the fig9 VSM (L_b = 4, φ = π/6) over dl."""
    return _vsm_fig("fig9", 9, path)


# ---------------------------------------------------------------- Nelson: line tracking (12, 13)


def _tracking_fig(elbow: str, fig_no: int, what: str, path: str, helix: bool = False) -> str:
    plt = _plt()
    robot = vs.Robot(1.0, 1.0)
    pts = _helix() if helix else _line()
    tan = _helix_tangents() if helix else None
    r = vs.shape_path(robot, pts, "isotropy", elbow, tangent=tan)
    fig = plt.figure(figsize=(14, 4.5))
    ax = fig.add_subplot(1, 3, 1, projection="3d")
    ax.plot(pts[:, 0], pts[:, 1], pts[:, 2], "k-", lw=2, label="task path")
    _draw_robot(ax, robot, r.theta[:: max(1, len(pts) // 10)], "tab:blue", "robot (O-P1-P)")
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_zlabel("z")
    ax.legend(fontsize=7)
    ax.set_title("configurations")
    k = np.arange(len(pts))
    ax2 = fig.add_subplot(1, 3, 2)
    for i in range(4):
        ax2.plot(k, r.theta[:, i], "-o", ms=3, label=f"θ{i + 1}")
    ax2.set_xlabel("waypoint")
    ax2.set_ylabel("joint angle [rad]")
    ax2.legend()
    ax2.set_title("joint angles")
    ax3 = fig.add_subplot(1, 3, 3)
    ax3.plot(k, r.cond_j, "-o", ms=3)
    ax3.set_xlabel("waypoint")
    ax3.set_ylabel("cond(J) (input space, eq 19)")
    ax3.set_title("Jacobian condition number")
    fig.suptitle(f"Nelson et al. 2020 Fig. {fig_no}: {what}")
    return _save(fig, path)


def nelson_fig12(path: str) -> str:
    """Nelson Fig 12: the line with the elbow in the plane z = 0."""
    return _tracking_fig("z0", 12, "line (0.2,0.2,0.2)→(0.7,0.7,0.7), elbow in the plane z = 0", path)


def nelson_fig13(path: str) -> str:
    """Nelson Fig 13: the line tracked by the Jacobian pseudoinverse (eq 4)."""
    return _tracking_fig("pinv", 13, "line tracked by the Jacobian pseudoinverse (eq 4)", path)


def nelson_fig17(path: str) -> str:
    """Nelson Fig 17: the helix tracked by the pseudoinverse."""
    return _tracking_fig("pinv", 17, "helix (r=0.2, pitch 0.3, 1 turn) tracked by the pseudoinverse", path, helix=True)


# ---------------------------------------------------------------- Nelson: compliances (14, 15, 18)


def _ellipse_aspect(c_g_eigs: np.ndarray) -> float:
    return float(c_g_eigs[-1] / c_g_eigs[0])


def nelson_fig14(path: str) -> str:
    """Nelson Fig 14: compliances minimising the misalignment along the line (local multistart with grid starts, not certified)."""
    plt = _plt()
    robot = vs.Robot()
    pts = _line()
    r = vs.shape_path(robot, pts, "alignment", "z0")
    k = np.arange(len(pts))
    fig, axs = plt.subplots(1, 2, figsize=(11, 4))
    for i in range(4):
        axs[0].semilogy(k, r.c[:, i], "-o", ms=3, label=f"c{i + 1}")
    axs[0].set_xlabel("waypoint")
    axs[0].set_ylabel("actuator compliance c [rad/(N·m)]")
    axs[0].legend()
    axs[0].set_title("locally optimal compliances (bounds [0.01, 10])")
    axs[1].plot(k, np.degrees(r.misalignment), "-o", ms=3)
    axs[1].set_xlabel("waypoint")
    axs[1].set_ylabel("misalignment [deg]")
    axs[1].set_title("angle between tangent and the nearer compliant axis")
    fig.suptitle("Nelson et al. 2020 Fig. 14: compliances aligning C_g with the line (elbow z = 0) — LOCAL multistart, like fmincon; not certified")
    return _save(fig, path)


def _isotropy_fig(fig_no: int, helix: bool, path: str) -> str:
    plt = _plt()
    robot = vs.Robot()
    pts = _helix() if helix else _line()
    tan = _helix_tangents() if helix else None
    eps = 0.01
    r = vs.shape_path(robot, pts, "isotropy", "pinv" if helix else "z0", tangent=tan, epsilon=eps)
    unit = np.array([np.linalg.eigvalsh(robot.compliance(th, np.ones(4))) for th in r.theta])
    k = np.arange(len(pts))
    fig, axs = plt.subplots(1, 2, figsize=(12, 4.5))
    for i in range(4):
        axs[0].semilogy(k, r.c[:, i], "-o", ms=3, label=f"c{i + 1}")
    axs[0].set_xlabel("waypoint")
    axs[0].set_ylabel("actuator compliance c [rad/(N·m)]")
    axs[0].set_ylim(0.01, 10.0)
    axs[0].legend()
    jump = float(np.max(np.abs(np.diff(np.log10(r.c), axis=0))))
    axs[0].set_title(f"practical c: κ ≤ (1+ε)κ*, ε = {eps:g}, smoothest along the path (max |Δlog10 c| = {jump:.2f})", fontsize=9)
    axs[1].plot(k, r.kappa_star, "-", lw=3, alpha=0.5, label="κ*: certified optimum (SDP + dual bound)")
    axs[1].plot(k, r.kappa, "o", ms=3, label="κ(c) of the practical c")
    axs[1].plot(k, unit[:, -1] / unit[:, 0], "--", label="all c = 1")
    axs[1].set_yscale("log")
    top = float(np.nanmax(unit[:, -1] / unit[:, 0]))
    axs[1].set_ylim(top=top * 1.6)  # room for the legend above the curves
    axs[1].set_xlabel("waypoint")
    axs[1].set_ylabel("aspect ratio λmax/λmin of C_g")
    axs[1].legend()
    axs[1].set_title("compliance ellipsoid aspect ratio")
    what = "helix — this project's (the paper gives no parameters), pseudoinverse elbow" if helix else "paper's line (elbow z = 0)"
    fig.suptitle(f"Nelson et al. 2020 Fig. {fig_no}: compliances maximising isotropy along the {what}", fontsize=10)
    return _save(fig, path)


def nelson_fig15(path: str) -> str:
    """Nelson Fig 15: isotropy-optimal compliances along the line."""
    return _isotropy_fig(15, False, path)


def nelson_fig18(path: str) -> str:
    """Nelson Fig 18: isotropy-optimal compliances along the helix."""
    return _isotropy_fig(18, True, path)


# ---------------------------------------------------------------- Nelson: human arm (16)


def nelson_fig16(path: str) -> str:
    """Nelson Fig 16: the robot beside a (synthetic) human arm along the line."""
    plt = _plt()
    robot = vs.Robot()
    pts = _line()
    out = {}
    for elbow in ("z0", "pinv"):
        out[elbow] = vs.shape_path(robot, pts, "isotropy", elbow).theta
    free = vs.shape_path(robot, pts, "isotropy", "free", arm="synthetic", clearance=MARGIN)
    out["free"] = free.theta
    arms = np.array([vs.arm_with_lowest_elbow(SHOULDER, UPPER_ARM, FOREARM, p) for p in pts])
    fig = plt.figure(figsize=(12, 5))
    ax = fig.add_subplot(1, 2, 1, projection="3d")
    ax.plot(pts[:, 0], pts[:, 1], pts[:, 2], "k-", lw=2, label="hand path")
    _draw_robot(ax, robot, out["z0"][::2], "tab:blue", "robot, elbow z = 0")
    _draw_robot(ax, robot, out["pinv"][::2], "tab:orange", "robot, pseudoinverse")
    _draw_robot(ax, robot, out["free"][::2], "tab:green", f"robot, free ψ kept ≥ {MARGIN} from the arm")
    for j, a in enumerate(arms[::2]):
        ax.plot(a[:, 0], a[:, 1], a[:, 2], "-s", color="tab:red", ms=3, lw=2, label="synthetic arm" if j == 0 else None)
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_zlabel("z")
    ax.legend(fontsize=7)
    ax2 = fig.add_subplot(1, 2, 2)
    for elbow, color in (("z0", "tab:blue"), ("pinv", "tab:orange"), ("free", "tab:green")):
        d = [robot.clearance_beyond_contact(th, arm, CONTACT_RADIUS) for th, arm in zip(out[elbow], arms)]
        label = f"free ψ (margin {MARGIN})" if elbow == "free" else elbow
        ax2.plot(np.arange(len(pts)), [np.nan if x is None else x for x in d], "-o", ms=3, color=color, label=label)
    ax2.axhline(MARGIN, color="r", ls=":", label=f"clearance margin {MARGIN}")
    ax2.set_xlabel("waypoint")
    ax2.set_ylabel(f"clearance robot ↔ arm [robot units] (beyond {CONTACT_RADIUS} of the handle)")
    ax2.legend()
    ax2.set_title("interference check")
    fig.suptitle(
        "Nelson et al. 2020 Fig. 16: robot vs a human arm along the line — SYNTHETIC arm\n"
        f"(shoulder {SHOULDER}, segments {UPPER_ARM}/{FOREARM}, elbow hanging lowest; the paper's Vicon data is unpublished)\n"
        f"a {CONTACT_RADIUS} ball about the handle is ignored; fixed elbows come as close as the curves show",
        fontsize=9,
    )
    return _save(fig, path)


# ---------------------------------------------------------------- Malosio: LINarm springs (5, 7, 8, 15)


def _spring_grid(n: int = 121) -> Tuple["vs.QuadSpring", np.ndarray, np.ndarray, np.ndarray]:
    s = vs.QuadSpring.linarm_prototype()
    lq = np.linspace(0.0, s.l_q_max, n)
    dq = np.linspace(-s.l_t_max, s.l_t_max, n)
    D, L = np.meshgrid(dq, lq)
    valid = (np.abs(L / 2 + D) <= s.l_t_max * (1 - 1e-12)) & (np.abs(L / 2 - D) <= s.l_t_max * (1 - 1e-12))
    return s, D, L, valid


def _on(valid: np.ndarray, f: Callable[[np.ndarray, np.ndarray], np.ndarray], D: np.ndarray, L: np.ndarray) -> np.ndarray:
    out = np.full(D.shape, np.nan)
    out[valid] = f(D[valid], L[valid])
    return out


def malosio_fig05(path: str) -> str:
    """Malosio Fig 5: normalised force f_t* and stiffness k_t* of the triangular spring vs l_t* = l_t/b.

    The paper's normalisation: k_s = 1, l_s0 = b (here b = 1). The triangular spring is half of the
    quadrangular one at zero pretension: with l_q = 0, f_q(d) = f_t(-d) - f_t(d) = -2 f_t(d) and
    k_q,d(d) = 2 k_t(d) (Malosio eqs 5-6), so the curves come from the bound QuadSpring model.
    """
    plt = _plt()
    s = vs.QuadSpring(1.0, 1.0, 1.0, 10.0)
    lt = np.linspace(0.0, 3.0, 301)
    zero = np.zeros_like(lt)
    f_t = -np.asarray(s.force(lt, zero)) / 2.0
    k_t = np.asarray(s.stiffness(lt, zero)) / 2.0
    fig, ax = plt.subplots(1, 1, figsize=(6.5, 4.2))
    ax.plot(lt, f_t, label="f_t* (eq 2)")
    ax.plot(lt, k_t, label="k_t* = df_t*/dl_t* (eq 3)")
    ax.plot(lt[1:], f_t[1:] / lt[1:], "--", label="average stiffness f_t*/l_t* (eq 4)")
    ax.set_xlabel("normalised elongation l_t* = l_t / b")
    ax.set_ylabel("normalised force / stiffness")
    ax.grid(True, alpha=0.3)
    ax.legend()
    fig.suptitle("Malosio et al. Fig. 5: triangular spring, normalised (k_s = 1, l_s0 = b)")
    return _save(fig, path)


def malosio_fig07(path: str) -> str:
    """Malosio Fig 7: map of the spring force over (d_q, l_q)."""
    plt = _plt()
    s, D, L, valid = _spring_grid()
    F = _on(valid, s.force, D, L)
    fig, ax = plt.subplots(figsize=(7, 5))
    cs = ax.contourf(D * 1e3, L * 1e3, F, 30, cmap="RdBu_r")
    fig.colorbar(cs, label="f_q [N]")
    ax.set_xlabel("d_q [mm]")
    ax.set_ylabel("l_q [mm]")
    ax.set_title("Malosio et al. Fig. 7: spring force map f_q(d_q, l_q) (stroke-limited domain)", fontsize=9)
    return _save(fig, path)


def malosio_fig08(path: str) -> str:
    """Malosio Fig 8: map of the spring stiffness over (d_q, l_q)."""
    plt = _plt()
    s, D, L, valid = _spring_grid()
    K = _on(valid, s.stiffness, D, L)
    KL = _on(valid, s.stiffness_l, D, L)
    fig, axs = plt.subplots(1, 2, figsize=(12, 5))
    cs = axs[0].contourf(D * 1e3, L * 1e3, K, 30, cmap="viridis")
    fig.colorbar(cs, ax=axs[0], label="k_q,d [N/m]")
    cs2 = axs[1].contourf(D * 1e3, L * 1e3, KL, 30, cmap="RdBu_r")
    fig.colorbar(cs2, ax=axs[1], label="k_q,l [N/m]")
    for a in axs:
        a.set_xlabel("d_q [mm]")
        a.set_ylabel("l_q [mm]")
    axs[0].set_title("restoring stiffness k_q,d")
    axs[1].set_title("set-point sensitivity k_q,l")
    fig.suptitle("Malosio et al. Fig. 8: stiffness maps of the LINarm quadrangular spring")
    return _save(fig, path)


def malosio_fig15(path: str) -> str:
    """Malosio Fig 15: force and stiffness estimation error from encoder resolution, absolute and relative."""
    plt = _plt()
    s, D, L, valid = _spring_grid()
    e = s.estimate_error(D[valid], L[valid])

    def grid(v: np.ndarray) -> np.ndarray:
        out = np.full(D.shape, np.nan)
        out[valid] = v
        return out

    FB, KB = grid(e["force_bound_exact"]), grid(e["stiffness_bound_exact"])
    F, K = grid(np.abs(e["force"])), grid(np.abs(e["stiffness"]))
    with np.errstate(divide="ignore", invalid="ignore"):
        FR, KR = FB / F, KB / K
    with np.errstate(divide="ignore", invalid="ignore"):
        f1, k1 = grid(e["force_bound"]), grid(e["stiffness_bound"])
        ratio_f = np.nanmax(np.where(f1 > 0, FB / f1, np.nan))
        ratio_k = np.nanmax(np.where(k1 > 0, KB / k1, np.nan))
    fig, axs = plt.subplots(2, 2, figsize=(12, 9))
    panels = [
        (axs[0, 0], FB, "absolute force error E_f,a [N]", None),
        (axs[0, 1], np.log10(FR), "relative force error log10(E_f,a / |f_m|)", None),
        (axs[1, 0], KB, "absolute stiffness error E_k,a [N/m]", None),
        (axs[1, 1], np.log10(KR), "relative stiffness error log10(E_k,a / k_q,d)", None),
    ]
    for ax, Z, label, _ in panels:
        finite = np.where(np.isfinite(Z), Z, np.nan)
        cs = ax.contourf(D * 1e3, L * 1e3, finite, 30, cmap="magma")
        fig.colorbar(cs, ax=ax, label=label)
        ax.set_xlabel("d_q [mm]")
        ax.set_ylabel("l_q [mm]")
    fig.suptitle(
        "Malosio et al. Fig. 15: worst-case estimation error, EXACT over the quantisation cell "
        "(encoders 0.02 mm motor, 0.95 mm handle)\n"
        f"first-order bound underestimates by up to {ratio_f:.2f}× (force), {ratio_k:.2f}× (stiffness); "
        "relative force error unbounded at d_q = 0 (f_m = 0)",
        fontsize=9,
    )
    return _save(fig, path)


# ---------------------------------------------------------------- new figures


def prbm_vs_exact(path: str) -> str:
    """PRBM vs the exact elastica for the fig9 VSM."""
    plt = _plt()
    vsm, lo, hi = vs.BeltIdlerVsm.preset("fig9")
    dl = np.linspace(lo, hi, 41)
    rows = []
    for d in dl:
        try:
            e = vsm.state_exact(d)
            rows.append((d, e.tip_force, e.prbm_tip_force, e.prbm_error, e.prbm_idler_error))
        except vs.VsmError:
            rows.append((d, np.nan, np.nan, np.nan, np.nan))
    a = np.array(rows)
    fig, axs = plt.subplots(1, 2, figsize=(11, 4))
    axs[0].plot(a[:, 0], a[:, 1], label="exact elastica")
    axs[0].plot(a[:, 0], a[:, 2], "--", label="PRBM (Howell)")
    axs[0].set_xlabel("dl")
    axs[0].set_ylabel("belt force on the beam tip")
    axs[0].legend()
    axs[1].semilogy(a[:, 0], a[:, 3], label="tip force (relative)")
    axs[1].semilogy(a[:, 0], a[:, 4], label="idler position (relative)")
    axs[1].set_xlabel("dl")
    axs[1].set_ylabel("PRBM error")
    axs[1].legend()
    fig.suptitle("New: pseudo-rigid-body model vs the exact elastica beam, fig9 VSM (Nelson §6)")
    return _save(fig, path)


def _redundancy_fig(helix: bool, path: str) -> str:
    plt = _plt()
    robot = vs.Robot()
    pts = _helix() if helix else _line(21)
    tan = _helix_tangents() if helix else None
    r = vs.shape_path(robot, pts, "isotropy", "free", tangent=tan, arm="synthetic", clearance=MARGIN)
    k = np.arange(len(pts))
    fig, axs = plt.subplots(1, 3, figsize=(14, 4))
    axs[0].plot(k, r.reference_kappa_star, "-o", ms=3, label="fixed elbow (z = 0), certified κ*")
    axs[0].plot(k, r.kappa_star, "-o", ms=3, label="free ψ (optimised), certified κ*")
    axs[0].set_yscale("log")
    axs[0].set_xlabel("waypoint")
    axs[0].set_ylabel("aspect ratio λmax/λmin")
    axs[0].legend()
    axs[1].plot(k, np.unwrap(r.reference_psi), "-o", ms=3, label="fixed elbow (z = 0)")
    axs[1].plot(k, np.unwrap(r.psi), "-o", ms=3, label="free ψ")
    axs[1].set_xlabel("waypoint")
    axs[1].set_ylabel("elbow angle ψ [rad]")
    axs[1].legend()
    axs[2].plot(k, r.reference_cond_j, "-o", ms=3, label="fixed elbow (z = 0)")
    axs[2].plot(k, r.cond_j, "-o", ms=3, label="free ψ")
    axs[2].set_xlabel("waypoint")
    axs[2].set_ylabel("cond(J)")
    axs[2].legend()
    what = "this project's helix" if helix else "paper's line"
    fig.suptitle(
        f"New: redundancy exploited (free elbow ψ + compliances) vs fixed elbow, isotropy along the {what}; "
        f"total cost {r.total_cost:.3g} vs {r.reference_cost:.3g}\n"
        f"ψ step ≤ 0.25 rad and joint step ≤ 0.35 rad per waypoint (max ψ step {r.max_psi_step:.3f}); "
        f"SYNTHETIC arm kept ≥ {MARGIN} away (min clearance {np.nanmin(r.clearance):.3f}); constraints met: {r.constraints_met}",
        fontsize=9,
    )
    return _save(fig, path)


def redundancy_line(path: str) -> str:
    """Free ψ vs fixed elbow along the line."""
    return _redundancy_fig(False, path)


def redundancy_helix(path: str) -> str:
    """Free ψ vs fixed elbow along the helix."""
    return _redundancy_fig(True, path)


def linarm_exercise(path: str) -> str:
    """A simulated LINarm reaching exercise (lockstep simulator)."""
    plt = _plt()
    with vs.Simulator(realtime=False, patient="reaching") as sim:
        s = vs.run_exercise(sim, kind="reaching", mode="assistive", stiffness=200.0, reps=2)
    fig, axs = plt.subplots(3, 1, figsize=(10, 8), sharex=True)
    plot.session(s, axs)
    fig.suptitle(
        f"New: simulated LINarm exercise (reaching, assistive, 200 N/m, {s.reps} reps; end {s.end}) — "
        "position, force estimate, stiffness",
        fontsize=10,
    )
    return _save(fig, path)


#: name → (function, one line on what it shows). `figures/index.md` lists the same.
FIGURES: Dict[str, Tuple[Callable[[str], str], str]] = {
    "nelson_fig08": (nelson_fig08, "Nelson Fig 8: the fig8 VSM over dl — K_app [N·m] and dτ/dΔ [N·m/rad] on separate axes (one span and the antagonistic pair, r = 1 assumed), the neutral dl, beam angle ratio, screw load; the verdict on dτ/dΔ"),
    "nelson_fig09": (nelson_fig09, "Nelson Fig 9: the fig9 VSM over dl — the same quantities and verdict"),
    "nelson_fig12": (nelson_fig12, "Nelson Fig 12: line tracking with the elbow in z = 0 — poses, joint angles, cond(J)"),
    "nelson_fig13": (nelson_fig13, "Nelson Fig 13: line tracking by the pseudoinverse — poses, joint angles, cond(J)"),
    "nelson_fig14": (nelson_fig14, "Nelson Fig 14: compliances minimising the misalignment along the line (local multistart with grid starts, not certified)"),
    "nelson_fig15": (nelson_fig15, "Nelson Fig 15: practical compliances (κ within 1 % of the certified κ*, smoothest along the path) and aspect ratio along the paper's line"),
    "nelson_fig16": (nelson_fig16, "Nelson Fig 16: robot vs a SYNTHETIC human arm along the line, clearance of z0, pinv and free ψ (kept ≥ 0.05)"),
    "nelson_fig17": (nelson_fig17, "Nelson Fig 17: helix tracking — poses, joint angles, cond(J)"),
    "nelson_fig18": (nelson_fig18, "Nelson Fig 18: practical compliances and aspect ratio along this project's helix (the paper gives no parameters)"),
    "malosio_fig05": (malosio_fig05, "Malosio Fig 5: normalised triangular spring force f_t* and stiffness k_t* vs l_t*"),
    "malosio_fig07": (malosio_fig07, "Malosio Fig 7: spring force map over (d_q, l_q)"),
    "malosio_fig08": (malosio_fig08, "Malosio Fig 8: stiffness maps k_q,d and k_q,l over (d_q, l_q)"),
    "malosio_fig15": (malosio_fig15, "Malosio Fig 15: worst-case force/stiffness estimation error from encoder resolution, exact over the quantisation cell, absolute and relative"),
    "prbm_vs_exact": (prbm_vs_exact, "New: PRBM vs exact elastica beam (tip force and errors), fig9 VSM"),
    "redundancy_line": (redundancy_line, "New: free elbow ψ (rate-limited, clear of the synthetic arm) vs fixed elbow, isotropy along the line"),
    "redundancy_helix": (redundancy_helix, "New: free elbow ψ (rate-limited, clear of the synthetic arm) vs fixed elbow, isotropy along this project's helix"),
    "linarm_exercise": (linarm_exercise, "New: simulated LINarm exercise — position, force estimate, stiffness over time"),
}


def render_all(out: str = "figures", only: Optional[Sequence[str]] = None, verbose: bool = True) -> List[str]:
    """Renders the figures as PNG files.

    Args:
        out: output directory (created if needed).
        only: names from `FIGURES` to draw (default: all).
        verbose: print one line per figure.

    Returns:
        list: the paths written.

    Raises:
        InputError: an unknown figure name.
        VsRehabError: a figure's computation failed (after drawing the others).
    """
    plot._require()  # one clear error without matplotlib, not one per figure
    names = list(FIGURES) if not only else list(only)
    unknown = [n for n in names if n not in FIGURES]
    if unknown:
        raise vs.InputError(f"unknown figures {unknown}; known: {list(FIGURES)}")
    os.makedirs(out, exist_ok=True)
    paths: List[str] = []
    failed: List[str] = []
    for name in names:
        fn, what = FIGURES[name]
        t0 = time.perf_counter()
        path = os.path.join(out, f"{name}.png")
        try:
            fn(path)
        except Exception as e:  # report and go on: one figure must not hide the others
            failed.append(f"{name}: {type(e).__name__}: {e}")
            if verbose:
                print(f"  FAILED {name}: {e}")
            continue
        paths.append(path)
        if verbose:
            print(f"  {path}  ({time.perf_counter() - t0:.1f} s)  {what}")
    if failed:
        raise vs.InternalError("figures failed: " + "; ".join(failed))
    return paths


def index_markdown() -> str:
    """The text of `figures/index.md`."""
    lines = [
        "# Figures",
        "",
        "Made by `python -m pyvsrehab figures --out figures` (PNG, matplotlib Agg) from the project's own",
        "computations; each figure's title says what it reproduces. Nelson et al. 2020 is the redundant",
        "robot with a variable stiffness mechanism (unitless examples, L1 = L2 = 1); Malosio et al. is",
        "LINarm (SI). The PNGs are generated, not committed.",
        "",
    ]
    for name, (_, what) in FIGURES.items():
        lines.append(f"* `{name}.png` — {what}")
    return "\n".join(lines) + "\n"
