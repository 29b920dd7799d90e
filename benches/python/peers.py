"""Peer benchmark of pyvsrehab: batch FK + Jacobian against Pinocchio called per
configuration, and isotropy shaping along the paper's line against scipy SLSQP (the fmincon
analogue) and cvxpy + Clarabel, on the same inputs; prints the time ratios and the objectives.

The peers are installed only for this script, in the project's venv:

    .venv/bin/pip install pin scipy cvxpy clarabel
    .venv/bin/python benches/python/peers.py [--n 10000] [--repeat 5]

Targets: ≥ 10× Pinocchio per configuration, ≥ 50× cvxpy and scipy per waypoint, at an
objective (aspect ratio κ = λmax/λmin of C_g) at least as good; and the plain Pinocchio loop
(framesForwardKinematics + computeFrameJacobian, LOCAL_WORLD_ALIGNED, on a tip frame) at N = 20 000 and
200 000, batch FK + J ≥ 20× (≤ 50 ns per configuration); shape_isotropy_batch ≤ 9 µs per waypoint and
≥ 500× cvxpy + Clarabel re-solving one parametrised problem.

Results log (best of 5; 2-core shared VM, CPython 3.11.7, numpy 2.4, pin 3.x, scipy, cvxpy+Clarabel):
* 2026-12-16 17:44 UTC, issue 12, machine otherwise idle (load ≈ 1) but its CPU ≈ 3.4× slower than
  on 12-12 (`fk_jacobian_input/call` 115–121 ns against 35.4 ns then, same code; 485 instructions per
  call by callgrind, so the instruction count did not change the way the time did). Batch calls now split
  their rows over both cores (`robot_kin::batch`, `threads=None`); best of 7:
  N = 20 000: fk_jacobian_batch(out=) **70.8 ns/config** (133.6 on one thread) vs the plain Pinocchio
  loop 10.1 µs → **142×**; N = 200 000: 83.0 ns (134.7) vs 9.57 µs → **115×** (≥ 20×: met).
  Line isotropy: shape_isotropy_batch (ε = 0) **17.0 µs/waypoint** (25.0 on one thread) vs cvxpy +
  Clarabel 9.24 ms → **544×** (≥ 500×: met), scipy 1323×; at the default ε = 0.01 87.0 µs/waypoint
  (148.6 an hour before, when the second stage grew τ × 20 per outer step instead of × 100).
  Not shown: ≤ 50 ns/config and ≤ 9 µs/waypoint in wall time — on this host today the Rust kernel itself
  runs at 64–73 ns/config on both cores (`cargo bench --bench kinematics -- batch_fk`).
* 2026-12-16 14:45–14:57 UTC, issue 12, after fk_batch became FK-only and contiguous inputs one
  buffer copy; load average 2–3.5 (a fresh-clone build on the other core), so absolute figures are
  ~4× a quiet machine's: **the Rust batch bench run in the same minutes** (`cargo bench --bench
  kinematics -- batch`) gave 162 ns/config, the Python fk_jacobian_batch(out=) 150–160 ns/config at
  N = 200 000 — the binding adds no measurable cost over the Rust kernel (quiet: 42 ns/config in Rust).
  Ratios, which load scales for both sides alike: plain Pinocchio loop 20.5 µs → 128× at N = 20 000,
  14.9 µs → 53× at 200 000 (≥ 20×: met); shape_isotropy_batch (epsilon = 0) 36.4 µs/waypoint vs
  cvxpy + Clarabel 23.9 ms → 656× (≥ 500×: met in this run; 430× in a run at load 2); scipy 1361×.
  Not shown: ≤ 50 ns and ≤ 9 µs absolute (they need a quiet machine); epsilon = 0.01 (the practical
  second stage) costs 428 µs/waypoint here, ~12× the certified solve.
* 2026-12-16, issue 12 (abi3 wheel, scipy-openblas32), **load average ~10 on the 2 cores** (four
  engineers' builds): the figures are upper bounds, not the machine's speed. N = 20 000:
  fk_jacobian_batch(out=) 397 ns/config (best of 10 in a quieter moment: 67 ns) vs the plain Pinocchio
  loop (pin 4.1.0) 45.8 µs → 115×; N = 200 000: 486 ns vs 33.3 µs → 69×; results agree to 9e-16.
  Line isotropy, 11 waypoints (epsilon = 0.01 in that run, i.e. with the practical second stage):
  shape_isotropy_batch 769 µs/waypoint, cvxpy parametrised + Clarabel 14.5 ms (19×), scipy 47.7 ms;
  a single certified solve (epsilon = 0) measured 12.3 µs and the practical stage 157 µs under the same
  load. The ≤ 50 ns, ≤ 9 µs and ≥ 500× targets were not shown on this loaded machine.
* 2026-12-12, pyvsrehab 0.1.0: FK + joint Jacobian, N = 10000: 0.21 µs/config (batch) vs Pinocchio
  9.4 µs/config (per-configuration Python loop) → 44×; results agree to 9e-16.
  Isotropy along the paper's line, 11 waypoints: 15.7 µs/waypoint (one Python call each, certified
  SDP) vs scipy SLSQP 6.8 ms (430×) and cvxpy + Clarabel 12.4 ms (793×); mean κ 2.553 for all three,
  the peers' worst κ excess over ours +6.6e-4 (scipy) and +4e-9 (cvxpy): ours at least as good.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from typing import Callable, Dict, List, Tuple

import numpy as np

import pyvsrehab as vs

L1 = L2 = 1.0
C_MIN, C_MAX = 0.01, 10.0


def best_time(f: Callable[[], object], repeat: int) -> float:
    best = math.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        f()
        best = min(best, time.perf_counter() - t0)
    return best


# ------------------------------------------------------------------ kinematics vs Pinocchio


def pinocchio_model():  # type: ignore[no-untyped-def]
    import pinocchio as pin

    model = pin.Model()
    eye = pin.SE3.Identity()
    j1 = model.addJoint(0, pin.JointModelRZ(), eye, "theta1")
    j2 = model.addJoint(j1, pin.JointModelRX(), eye, "theta2")
    j3 = model.addJoint(j2, pin.JointModelRZ(), pin.SE3(np.eye(3), np.array([0.0, L1, 0.0])), "theta3")
    j4 = model.addJoint(j3, pin.JointModelRY(), eye, "theta4")
    # The end effector as a frame at Sx(L2) on the last joint: the plain per-configuration loop is
    # framesForwardKinematics + computeFrameJacobian(LOCAL_WORLD_ALIGNED) on it.
    tip = model.addFrame(pin.Frame("tip", j4, 0, pin.SE3(np.eye(3), np.array([L2, 0.0, 0.0])), pin.FrameType.OP_FRAME))
    return pin, model, model.createData(), tip


def bench_kinematics(n: int, repeat: int) -> Dict[str, float]:
    rng = np.random.default_rng(1)
    thetas = rng.uniform(-np.pi, np.pi, (n, 4))
    robot = vs.Robot(L1, L2)
    P_out, J_out = np.empty((n, 3)), np.empty((n, 3, 4))

    def ours() -> Tuple[np.ndarray, np.ndarray]:
        return robot.fk_jacobian_batch(thetas, space="joint", out=(P_out, J_out))

    t_ours = best_time(ours, repeat)
    t_one = best_time(lambda: robot.fk_jacobian_batch(thetas, space="joint", out=(P_out, J_out), threads=1), repeat)
    t_alloc = best_time(lambda: robot.fk_jacobian_batch(thetas, space="joint"), repeat)
    t_two = best_time(lambda: (robot.fk_batch(thetas), robot.jacobian_batch(thetas, space="joint")), repeat)
    P, J = (a.copy() for a in ours())
    out = {
        "n": float(n),
        "ours_per_config_ns": t_ours / n * 1e9,
        "ours_threads1_per_config_ns": t_one / n * 1e9,
        "ours_alloc_per_config_ns": t_alloc / n * 1e9,
        "ours_fk_plus_jac_batch_ns": t_two / n * 1e9,
    }
    try:
        pin, model, data, tip = pinocchio_model()
    except ImportError:
        print("pinocchio not installed (pip install pin): skipped")
        return out
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

    def theirs() -> Tuple[np.ndarray, np.ndarray]:
        Ps = np.empty((n, 3))
        Js = np.empty((n, 3, 4))
        for k in range(n):
            q = thetas[k]
            pin.framesForwardKinematics(model, data, q)
            Ps[k] = data.oMf[tip].translation
            Js[k] = pin.computeFrameJacobian(model, data, q, tip, lwa)[:3]
        return Ps, Js

    t_pin = best_time(theirs, max(1, repeat // 2))
    Pp, Jp = theirs()
    out.update(
        pin_per_config_ns=t_pin / n * 1e9,
        ratio=t_pin / t_ours,
        max_fk_diff=float(np.max(np.abs(P - Pp))),
        max_jac_diff=float(np.max(np.abs(J - Jp))),
    )
    return out


# ------------------------------------------------------------------ isotropy vs scipy and cvxpy


def kappa(Jm: np.ndarray, c: np.ndarray) -> float:
    ev = np.linalg.eigvalsh(Jm @ np.diag(c) @ Jm.T)
    return float(ev[-1] / ev[0]) if ev[0] > 0 else math.inf


def line_jacobians() -> List[np.ndarray]:
    robot = vs.Robot(L1, L2)
    pts = vs.line([0.2, 0.2, 0.2], [0.7, 0.7, 0.7], 11)
    ths = vs.shape_path(robot, pts, "isotropy", "z0").theta
    return [robot.jacobian(t) for t in ths]


def scipy_isotropy(Jm: np.ndarray) -> np.ndarray:
    from scipy.optimize import minimize

    # optimise log c (the fmincon set-up of the paper: a smooth local method on the bounded box)
    f = lambda u: math.log(kappa(Jm, np.exp(u)))  # noqa: E731
    res = minimize(f, np.zeros(4), method="SLSQP", bounds=[(math.log(C_MIN), math.log(C_MAX))] * 4)
    return np.exp(res.x)


class CvxpyIsotropy:
    """The isotropy SDP as one parametrised cvxpy problem (the four rank-one terms J_i J_iᵀ are
    parameters), built once and re-solved with Clarabel per waypoint: the fair peer setup."""

    def __init__(self) -> None:
        import cvxpy as cp

        self.cp = cp
        self.x = cp.Variable(4)
        self.s = cp.Variable(nonneg=True)
        t = cp.Variable()
        self.R = [cp.Parameter((3, 3), PSD=True) for _ in range(4)]
        A = sum(self.x[i] * self.R[i] for i in range(4))
        eye = np.eye(3)
        cons = [A >> eye, t * eye - A >> 0, self.x >= C_MIN * self.s, self.x <= C_MAX * self.s]
        self.problem = cp.Problem(cp.Minimize(t), cons)

    def __call__(self, Jm: np.ndarray) -> np.ndarray:
        for i in range(4):
            self.R[i].value = np.outer(Jm[:, i], Jm[:, i])
        self.problem.solve(solver=self.cp.CLARABEL)
        c = np.asarray(self.x.value) / float(self.s.value)
        return np.clip(c * (C_MAX / c.max()), C_MIN, C_MAX)


def cvxpy_isotropy(Jm: np.ndarray) -> np.ndarray:
    global _CVX
    if _CVX is None:
        _CVX = CvxpyIsotropy()
    return _CVX(Jm)


_CVX = None


def bench_isotropy(repeat: int) -> Dict[str, float]:
    Js = line_jacobians()
    n = len(Js)
    Jstack = np.stack(Js)
    t_one = best_time(lambda: [vs.shape_isotropy(J, C_MIN, C_MAX, epsilon=0.0) for J in Js], repeat)
    big = np.ascontiguousarray(np.tile(Jstack, (200, 1, 1)))  # 2200 waypoints in one call
    # epsilon=0: the certified optimum only (what the peers compute); the default epsilon adds the
    # practical second stage (the smoothest c within 1 % of kappa*), a barrier method.
    t_ours = best_time(lambda: vs.shape_isotropy_batch(big, C_MIN, C_MAX, epsilon=0.0), repeat) / 200
    t_ours1 = best_time(lambda: vs.shape_isotropy_batch(big, C_MIN, C_MAX, epsilon=0.0, threads=1), repeat) / 200
    t_prac = best_time(lambda: vs.shape_isotropy_batch(big, C_MIN, C_MAX), max(1, repeat // 2)) / 200
    k_ours = list(vs.shape_isotropy_batch(Jstack, C_MIN, C_MAX, epsilon=0.0)["kappa"])
    out: Dict[str, float] = {
        "waypoints": n,
        "ours_batch_per_waypoint_us": t_ours / n * 1e6,
        "ours_batch_threads1_per_waypoint_us": t_ours1 / n * 1e6,
        "ours_batch_practical_eps001_per_waypoint_us": t_prac / n * 1e6,
        "ours_single_call_per_waypoint_us": t_one / n * 1e6,
        "ours_mean_kappa": float(np.mean(k_ours)),
    }
    for name, fn in (("scipy", scipy_isotropy), ("cvxpy", cvxpy_isotropy)):
        try:
            t = best_time(lambda: [fn(J) for J in Js], max(1, repeat // 2))
            ks = [kappa(J, fn(J)) for J in Js]
        except ImportError as e:
            print(f"{name} not installed ({e}): skipped")
            continue
        out[f"{name}_per_waypoint_us"] = t / n * 1e6
        out[f"{name}_ratio"] = t / t_ours
        out[f"{name}_mean_kappa"] = float(np.mean(ks))
        out[f"{name}_worst_kappa_excess"] = float(max(kp / ko - 1 for kp, ko in zip(ks, k_ours)))
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--n", type=int, nargs="+", default=[20000, 200000], help="configurations for the kinematics batch")
    ap.add_argument("--repeat", type=int, default=5)
    a = ap.parse_args()
    print(f"pyvsrehab {vs.__version__}, python {sys.version.split()[0]}, numpy {np.__version__}")
    for n in a.n:
        k = bench_kinematics(n, a.repeat)
        print(f"FK + Jacobian (joint space) per configuration, N = {n}:")
        for key, v in k.items():
            print(f"  {key:28s} {v:.4g}")
    s = bench_isotropy(a.repeat)
    print("isotropy shaping along the paper's line (11 waypoints), per waypoint:")
    for key, v in s.items():
        print(f"  {key:28s} {v:.4g}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
