"""Practical certified compliances, interference-aware free ψ, and the antagonistic VSM joint
(issue: "shaping a real robot can follow, the VSM joint as built")."""

import inspect
import sys
import math
import pickle

import numpy as np
import pytest

import pyvsrehab as vs


def _line_jacobians():
    robot = vs.Robot()
    pts = vs.line([0.2, 0.2, 0.2], [0.7, 0.7, 0.7], 11)
    shape = vs.shape_path(robot, pts, "isotropy", "z0")
    return robot, pts, [robot.jacobian(t) for t in shape.theta]


def test_signatures_of_the_new_names():
    p = inspect.signature(vs.shape_isotropy).parameters
    assert p["epsilon"].default == 0.01 and p["previous"].default is None
    p = inspect.signature(vs.shape_path).parameters
    assert p["epsilon"].default == 0.01 and p["arm"].default is None
    assert p["clearance"].default == 0.05 and "psi_rate" in p
    # The keyword names, on every Python (the abi3 wheel on 3.9 has no class __text_signature__
    # for inspect, so the signature itself is checked from 3.10 on).
    pair = vs.AntagonisticVsm(c=10.0, l_b=4.0, phi=0.5, ei=3.0, pulley_radius=1.0)
    assert pair.span.phi == 0.5
    if sys.version_info >= (3, 10):
        p = inspect.signature(vs.AntagonisticVsm).parameters
        assert list(p)[:5] == ["c", "l_b", "phi", "ei", "pulley_radius"]


def test_practical_isotropy_stays_within_epsilon_of_the_certified_optimum():
    _, _, js = _line_jacobians()
    prev = None
    for j in js:
        r = vs.shape_isotropy(j, 0.01, 10.0, epsilon=0.01, previous=prev)
        any_opt = vs.shape_isotropy(j, 0.01, 10.0, epsilon=0.0)
        assert r.certified and r.epsilon == 0.01
        assert r.kappa <= 1.01 * r.kappa_star * (1 + 1e-12)
        assert abs(r.kappa_star - any_opt.kappa) <= 1e-6 * any_opt.kappa
        assert r.selection == ("most-central" if prev is None else "nearest-previous")
        # κ recomputed independently from C_g = J diag(c) Jᵀ.
        ev = np.linalg.eigvalsh(j @ np.diag(r.c) @ j.T)
        assert abs(ev[-1] / ev[0] - r.kappa) <= 1e-9 * r.kappa
        prev = r.c
    with pytest.raises(vs.ShapingError):
        vs.shape_isotropy(js[0], epsilon=-1.0)
    with pytest.raises(vs.VsRehabError):
        vs.shape_isotropy(js[0], previous=[1.0, 2.0])


def test_path_is_smooth_and_clear_of_the_synthetic_arm():
    robot, pts, _ = _line_jacobians()
    s = vs.shape_path(robot, pts, "isotropy", "free", arm="synthetic", clearance=0.05, psi_rate=0.25)
    assert s.constraints_met
    assert np.all(s.clearance >= 0.05)
    assert s.max_psi_step <= 0.25 + 1e-12
    steps = np.abs(np.diff(np.unwrap(s.psi)))
    assert np.all(steps <= 0.25 + 1e-9)
    assert np.max(np.abs(np.diff(np.log10(s.c), axis=0))) <= 0.5
    assert np.all(s.kappa <= 1.01 * s.kappa_star * (1 + 1e-12))
    # Without an arm and a VSM the new arrays are NaN.
    z = vs.shape_path(robot, pts)
    assert np.all(np.isnan(z.clearance)) and np.all(np.isnan(z.carriage_travel))
    # A measured arm: one polyline per waypoint.
    arms = np.array([vs.arm_with_lowest_elbow((0.1, 0.8, 0.9), 0.55, 0.5, p) for p in pts])
    m = vs.shape_path(robot, pts, "isotropy", "z0", arm=arms)
    assert np.all(np.isfinite(m.clearance))
    with pytest.raises(vs.VsRehabError):
        vs.shape_path(robot, pts, arm="octopus")
    with pytest.raises(vs.ShapingError):
        vs.shape_path(robot, pts, psi_rate=0.0)


def test_vsm_path_reports_both_carriages_and_their_travel():
    robot, pts, _ = _line_jacobians()
    s = vs.shape_path(robot, pts, "isotropy", "z0", vsm="fig9")
    assert s.dl.shape == (11, 4) and np.all(np.isfinite(s.dl))
    pair = vs.AntagonisticVsm(*vs.BeltIdlerVsm.preset("fig9")[0].__getnewargs__())
    for c, dl in zip(s.c, s.dl):
        for ci, di in zip(c, dl):
            assert abs(pair.joint_stiffness(di) - 1.0 / ci) <= 1e-6 / ci
    assert s.carriage_travel[0] == 0.0
    assert np.allclose(s.carriage_travel[1:], np.max(np.abs(np.diff(s.dl, axis=0)), axis=1))
    with pytest.raises(vs.VsRehabError):
        vs.shape_path(robot, pts, vsm="fig10")


def test_antagonistic_torque_is_odd_and_its_stiffness_the_sum():
    base, lo, hi = vs.BeltIdlerVsm.preset("fig8")
    pair = vs.AntagonisticVsm(base.c, base.l_b, base.phi, base.ei, pulley_radius=0.5)
    one = vs.BeltIdlerVsm(base.c, base.l_b, base.phi, base.ei, 0.5)
    for dl in np.linspace(lo, hi, 7):
        assert abs(pair.joint_torque(dl, 0.0)) <= 1e-9
        for d in (1e-3, 0.05, 0.15):
            assert abs(pair.joint_torque(dl, d) + pair.joint_torque(dl, -d)) <= 1e-9
        # The one-sided span: τ(0) = T₀r ≠ 0 away from the neutral position.
        assert one.joint_torque(dl, 0.0) > 0.0 or abs(dl - one.neutral_dl) < 1e-12
        k = pair.joint_stiffness(dl)
        assert abs(k - 2.0 * one.joint_stiffness(dl)) <= 1e-9 * k
        h = 1e-6
        fd = (pair.joint_torque(dl, h) - pair.joint_torque(dl, -h)) / (2 * h)
        assert abs(fd - k) <= 1e-4 * (1 + k)
    assert pair.pulley_radius == 0.5 and pair.span == one
    assert "pulley_radius=0.5" in repr(pair)
    assert pickle.loads(pickle.dumps(pair)) == pair
    k = pair.joint_stiffness(3.0)
    dl = pair.dl_for_joint_stiffness(k, lo, hi)
    assert math.isclose(pair.joint_stiffness(dl), k, rel_tol=1e-8)
    with pytest.raises(vs.VsmError):
        vs.AntagonisticVsm(pulley_radius=-1.0)
    with pytest.raises(vs.VsmError):
        pair.joint_torque(float("nan"), 0.0)


def test_exact_estimation_error_bound_covers_a_dense_scan_of_the_cell():
    s = vs.QuadSpring.linarm_prototype()
    em, eh = 0.02e-3, 0.95e-3
    for d_q, l_q in [(0.0, 0.01), (0.0, 0.2), (0.03, 0.15), (-0.03, 0.2)]:
        e = s.estimate_error(d_q, l_q)
        f0 = float(e["force"])
        k0 = float(e["stiffness"])
        a, u, v = np.meshgrid(np.linspace(-eh, eh, 9), np.linspace(-em, em, 5), np.linspace(-em, em, 5))
        # The true positions anywhere in the cell: x1 = x̂1 + u, x2 = x̂2 + v, xm = x̂m + a.
        x1, x2, xm = -l_q / 2 + u, l_q / 2 + v, d_q + a
        dq, lq = xm - (x1 + x2) / 2, x2 - x1
        f = -np.asarray(s.force(dq.ravel(), lq.ravel()))
        k = np.asarray(s.stiffness(dq.ravel(), lq.ravel()))
        assert float(e["force_bound_exact"]) >= np.max(np.abs(f - f0)) * (1 - 1e-9)
        assert float(e["stiffness_bound_exact"]) >= np.max(np.abs(k - k0)) * (1 - 1e-9)


def test_modes_and_alignment_have_the_practical_second_stage():
    robot, _pts, js = _line_jacobians()
    t = np.ones(3) / np.sqrt(3.0)
    p = inspect.signature(vs.shape_mode).parameters
    assert p["epsilon"].default == 0.01 and p["previous"].default is None
    prev = None
    for j in js:
        r = vs.shape_mode(j, t, "assistive", 0.01, 10.0, previous=prev)
        first = vs.shape_mode(j, t, "assistive", 0.01, 10.0, epsilon=0.0)
        assert first.selection == "any-optimal" and first.epsilon == 0.0
        assert r.ratio_star == pytest.approx(first.ratio, rel=1e-12)
        if r.selection in ("nearest-previous", "most-central"):
            # Never outside the ε-set of the certified optimum (assistive minimises the ratio).
            assert r.ratio <= (1.0 + r.epsilon) * r.ratio_star * (1.0 + 1e-6)
        assert np.all((r.c >= 0.01) & (r.c <= 10.0))
        prev = r.c
    assert pickle.loads(pickle.dumps(r)).selection == r.selection
    with pytest.raises(vs.ShapingError):
        vs.shape_mode(js[0], t, "assistive", epsilon=-1.0)

    # Alignment: a Jacobian whose tangent x is always a principal axis (diagonal C_g): certified 0,
    # and the practical choice is the most central exactly aligned c.
    j = np.array([[1.0, 0.0, 0.0, 0.3], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0]])
    a = vs.shape_alignment(j, [1.0, 0.0, 0.0])
    assert a.certified and a.misalignment < 1e-6 and a.selection == "most-central"
    raw = vs.shape_alignment(j, [1.0, 0.0, 0.0], practical=False)
    assert raw.selection == "any-optimal"
    assert math.isnan(a.bracket_lower) and not a.bracket_complete
    # Not certified 0 (the paper's line, waypoint 0): a certified bracket when asked for.
    b = vs.shape_alignment(js[0], t, bracket_tolerance=math.radians(0.5))
    assert not b.certified
    assert 0.0 <= b.bracket_lower <= b.bracket_upper == pytest.approx(b.misalignment)
    assert b.lower_bound >= b.bracket_lower
    with pytest.raises(vs.ShapingError):
        vs.shape_alignment(js[0], t, bracket_tolerance=0.0)
