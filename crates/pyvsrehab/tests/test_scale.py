"""Research-scale use: size caps before allocation, no silent NaN, pickling of every result,
batch calls equal to the per-row calls, and shape_path with a mechanism object."""

import multiprocessing
import pickle

import numpy as np
import pytest

import pyvsrehab as vs
from conftest import fk_eq2

ROBOT = vs.Robot()
HUGE4 = np.broadcast_to(np.zeros(4), (10**9, 4))


# ---------------------------------------------------------------- caps before allocation


@pytest.mark.parametrize(
    "call",
    [
        lambda: ROBOT.fk_batch(HUGE4),
        lambda: ROBOT.jacobian_batch(HUGE4),
        lambda: ROBOT.fk_jacobian_batch(HUGE4),
        lambda: ROBOT.ik_batch(np.broadcast_to(np.full(3, 0.3), (10**9, 3))),
        lambda: vs.shape_isotropy_batch(np.broadcast_to(np.eye(3, 4), (10**8, 3, 4))),
        lambda: vs.BeltIdlerVsm().sweep(np.broadcast_to(1.0, (10**9,))),
        lambda: vs.BeltIdlerVsm().joint_stiffness(np.broadcast_to(1.0, (10**9,))),
        lambda: vs.QuadSpring.linarm_prototype().force(np.broadcast_to(0.0, (10**5, 1)), np.broadcast_to(0.1, (1, 10**5))),
        lambda: ROBOT.clearance([0.1, 0.2, 0.3, 0.4], np.broadcast_to(np.zeros(3), (10**9, 3))),
        lambda: vs.line([0, 0, 0], [1, 1, 1], 10**9),
        lambda: vs.helix([0, 0, 0], 0.2, 0.1, 1.0, 10**12),
    ],
)
def test_huge_inputs_are_input_errors_naming_the_size(call):
    with pytest.raises(vs.InputError, match=r"limit of \d+ (elements|rows)"):
        call()


def test_limits_are_exported():
    assert vs.MAX_ELEMENTS == 50_000_000
    assert vs.MAX_ROWS == 10_000_000


# ---------------------------------------------------------------- no silent NaN


@pytest.mark.parametrize(
    "call",
    [
        lambda: vs.shape_isotropy(ROBOT.jacobian(ROBOT.ik([0.4, 0.4, 0.4])), 1e-300, 1e-300),
        lambda: vs.helix([0, 0, 0], 1e308, 1e308, 5, 5),
        lambda: vs.joints_to_inputs([np.nan] * 4),
        lambda: vs.inputs_to_joints([np.inf, 0, 0, 0]),
        lambda: vs.BeltIdlerVsm(pulley_radius=1e308).joint_stiffness(1.0),
        lambda: vs.QuadSpring(1e308, 0.0444, 0.0444, 0.1504).force(0.0, 0.1),
        lambda: vs.Robot(1e308, 1e308).fk([0.0, 0.0, 0.0, 0.0]),
        lambda: vs.Robot(1e308, 1e308).fk_jacobian_batch([[0.1, 0.2, 0.3, 0.4]]),
    ],
)
def test_edge_of_range_gives_an_error_or_a_finite_value(call):
    try:
        out = call()
    except vs.VsRehabError:
        return
    vals = out.c if hasattr(out, "c") else out
    for v in vals if isinstance(vals, tuple) else [vals]:
        assert np.all(np.isfinite(np.asarray(v, dtype=float))), out


# ---------------------------------------------------------------- pickling


def _results():
    j = ROBOT.jacobian(ROBOT.ik([0.4, 0.4, 0.4], 0.3))
    pts = vs.line([0.3, 0.3, 0.3], [0.5, 0.4, 0.3], 4)
    vsm = vs.BeltIdlerVsm()
    return {
        "IsotropyResult": vs.shape_isotropy(j),
        "AlignmentResult": vs.shape_alignment(j, [1.0, 0.0, 0.0]),
        "ModeResult": vs.shape_mode(j, [1.0, 0.0, 0.0], "corrective"),
        "PathShape": vs.shape_path(ROBOT, pts),
        "VsmState": vsm.state(1.0),
        "ExactState": vsm.state_exact(1.0),
    }


def _same(a, b):
    assert type(a) is type(b)
    da, db = a.to_dict(), b.to_dict()
    assert da.keys() == db.keys()
    for k in da:
        x, y = da[k], db[k]
        if hasattr(x, "to_dict"):
            _same(x, y)
        elif isinstance(x, np.ndarray):
            np.testing.assert_array_equal(x, y)
        elif isinstance(x, float) and np.isnan(x):
            assert np.isnan(y)
        else:
            assert x == y, k


@pytest.mark.parametrize("name", sorted(_results()))
def test_results_pickle_round_trip(name):
    r = _results()[name]
    assert type(r).__name__ == name
    back = pickle.loads(pickle.dumps(r))
    _same(r, back)
    assert repr(back) == repr(r)


@pytest.mark.parametrize(
    "obj",
    [vs.Robot(0.7, 0.9), vs.BeltIdlerVsm(), vs.AntagonisticVsm(), vs.QuadSpring.linarm_prototype()],
)
def test_models_pickle_round_trip(obj):
    assert pickle.loads(pickle.dumps(obj)) == obj


def _kappa_of(point):
    return vs.shape_isotropy(ROBOT.jacobian(ROBOT.ik(point))).kappa


def _isotropy_of(point):
    return vs.shape_isotropy(ROBOT.jacobian(ROBOT.ik(point)))


def test_multiprocessing_pool_ships_results():
    pts = [[0.4, 0.4, 0.4], [0.3, 0.5, 0.2], [0.6, 0.2, 0.3]]
    ctx = multiprocessing.get_context("spawn")
    with ctx.Pool(2) as pool:
        results = pool.map(_isotropy_of, pts)
    for p, r in zip(pts, results):
        assert isinstance(r, vs.IsotropyResult)
        assert r.kappa == pytest.approx(_kappa_of(p), rel=1e-12)


# ---------------------------------------------------------------- batch calls


def test_fk_jacobian_batch_matches_the_single_calls_and_eq2(rng):
    th = rng.uniform(-3, 3, size=(257, 4))
    p, J = ROBOT.fk_jacobian_batch(th)
    assert p.shape == (257, 3) and J.shape == (257, 3, 4)
    np.testing.assert_array_equal(p, ROBOT.fk_batch(th))
    np.testing.assert_array_equal(J, ROBOT.jacobian_batch(th))
    for i in range(0, 257, 37):
        np.testing.assert_allclose(p[i], fk_eq2(th[i])[0], atol=1e-12)
        np.testing.assert_allclose(J[i], ROBOT.jacobian(th[i]), atol=0)
    _, Jq = ROBOT.fk_jacobian_batch(th, space="joint")
    np.testing.assert_array_equal(Jq, ROBOT.jacobian_batch(th, space="joint"))


def test_fk_jacobian_batch_out_fills_in_place(rng):
    th = rng.uniform(-3, 3, size=(50, 4))
    p, J = np.empty((50, 3)), np.empty((50, 3, 4))
    rp, rJ = ROBOT.fk_jacobian_batch(th, out=(p, J))
    assert rp is p and rJ is J
    np.testing.assert_array_equal(p, ROBOT.fk_batch(th))
    with pytest.raises(vs.InputError, match=r"\(50, 3\)"):
        ROBOT.fk_jacobian_batch(th, out=(np.empty((49, 3)), J))
    with pytest.raises(vs.InputError, match="float64"):
        ROBOT.fk_jacobian_batch(th, out=(np.empty((50, 3), dtype=np.float32), J))
    with pytest.raises(vs.InputError, match="C-contiguous"):
        ROBOT.fk_jacobian_batch(th, out=(np.empty((3, 50)).T, J))
    with pytest.raises(vs.InputError):
        ROBOT.fk_jacobian_batch(th, out=p)
    ro = np.empty((50, 3))
    ro.flags.writeable = False
    with pytest.raises(vs.InputError):
        ROBOT.fk_jacobian_batch(th, out=(ro, J))


def test_fk_jacobian_batch_names_the_bad_row():
    th = np.zeros((5, 4))
    th[3, 1] = np.nan
    with pytest.raises(vs.KinematicsError, match="row 3"):
        ROBOT.fk_jacobian_batch(th)


def test_batch_results_do_not_depend_on_the_thread_count(rng):
    # Large enough to be split into chunks on every worker count (rows are split from 1024 up).
    th = rng.uniform(-3, 3, size=(9000, 4))
    p1, J1 = ROBOT.fk_jacobian_batch(th, threads=1)
    for threads in (2, 3, None):
        p, J = ROBOT.fk_jacobian_batch(th, threads=threads)
        np.testing.assert_array_equal(p, p1)
        np.testing.assert_array_equal(J, J1)
        np.testing.assert_array_equal(ROBOT.fk_batch(th, threads=threads), p1)
        np.testing.assert_array_equal(ROBOT.jacobian_batch(th, threads=threads), J1)
    pts = p1[:4000]
    np.testing.assert_array_equal(ROBOT.ik_batch(pts, 0.2, 1, threads=1), ROBOT.ik_batch(pts, 0.2, 1, threads=2))
    b1 = vs.shape_isotropy_batch(J1[:40], threads=1)
    b2 = vs.shape_isotropy_batch(J1[:40], threads=2)
    np.testing.assert_array_equal(b1["c"], b2["c"])
    np.testing.assert_array_equal(b1["kappa"], b2["kappa"])
    bad = th.copy()
    bad[[8500, 6100]] = np.nan
    for threads in (1, 2):
        with pytest.raises(vs.KinematicsError, match="row 6100"):
            ROBOT.fk_jacobian_batch(bad, threads=threads)
    for call in (
        lambda: ROBOT.fk_batch(th, threads=0),
        lambda: ROBOT.jacobian_batch(th, threads=0),
        lambda: ROBOT.fk_jacobian_batch(th, threads=0),
        lambda: ROBOT.ik_batch(pts, threads=0),
        lambda: vs.shape_isotropy_batch(J1[:3], threads=0),
    ):
        with pytest.raises(vs.InputError, match="threads"):
            call()
    with pytest.raises(vs.InputError):
        ROBOT.fk_batch(th, threads=-1)


def test_ik_batch_matches_ik_and_round_trips(rng):
    pts = vs.helix([0.4, 0.4, 0.3], 0.2, 0.3, 1.0, 40)
    psi = rng.uniform(-1, 1, size=40)
    th = ROBOT.ik_batch(pts, psi, 2)
    for i in range(40):
        np.testing.assert_array_equal(th[i], ROBOT.ik(pts[i], psi[i], 2))
    np.testing.assert_allclose(ROBOT.fk_batch(th), pts, atol=1e-12)
    th0 = ROBOT.ik_batch(pts)
    np.testing.assert_array_equal(th0[5], ROBOT.ik(pts[5]))
    bad = pts.copy()
    bad[7] = [5.0, 0.0, 0.0]
    with pytest.raises(vs.KinematicsError, match="row 7"):
        ROBOT.ik_batch(bad)
    with pytest.raises(vs.InputError, match=r"\(\) or \(40,\)"):
        ROBOT.ik_batch(pts, np.zeros(3))


def test_shape_isotropy_batch_matches_the_single_calls():
    pts = vs.line([0.3, 0.3, 0.3], [0.6, 0.5, 0.4], 12)
    J = ROBOT.jacobian_batch(ROBOT.ik_batch(pts, 0.4))
    b = vs.shape_isotropy_batch(J, 0.01, 10.0)
    assert b["c"].shape == (12, 4) and b["certified"].dtype == np.bool_
    for i in range(12):
        r = vs.shape_isotropy(J[i], 0.01, 10.0)
        np.testing.assert_allclose(b["c"][i], r.c, rtol=1e-12)
        assert b["kappa"][i] == pytest.approx(r.kappa, rel=1e-12)
        assert b["kappa_star"][i] == pytest.approx(r.kappa_star, rel=1e-12)
        assert b["certified"][i] == r.certified and b["status"][i] == r.status
    bad = J.copy()
    bad[4] = 0.0
    with pytest.raises(vs.ShapingError, match="row 4"):
        vs.shape_isotropy_batch(bad)


@pytest.mark.parametrize("vsm", [vs.BeltIdlerVsm(), vs.AntagonisticVsm()])
def test_vectorised_joint_stiffness_and_torque(vsm):
    dl = np.linspace(0.0, 2.0, 7)
    k = vsm.joint_stiffness(dl)
    assert k.shape == (7,)
    np.testing.assert_array_equal(k, [vsm.joint_stiffness(x) for x in dl])
    assert isinstance(vsm.joint_stiffness(1.0), float)
    delta = np.array([[-0.01], [0.0], [0.01]])
    tau = vsm.joint_torque(dl, delta)
    assert tau.shape == (3, 7)
    assert tau[1, 3] == pytest.approx(vsm.joint_torque(dl[3], 0.0), abs=1e-15)
    assert tau[2, 5] == vsm.joint_torque(dl[5], 0.01)


# ---------------------------------------------------------------- shape_path(vsm=<mechanism>)


def test_shape_path_accepts_a_mechanism_object():
    pts = vs.line([0.3, 0.3, 0.3], [0.5, 0.4, 0.3], 5)
    by_name = vs.shape_path(ROBOT, pts, vsm="fig8")
    span, dl_min, dl_max = vs.BeltIdlerVsm.preset("fig8")
    for obj in (span, vs.AntagonisticVsm(span.c, span.l_b, span.phi, span.ei, span.pulley_radius)):
        r = vs.shape_path(ROBOT, pts, vsm=obj)
        np.testing.assert_array_equal(r.dl, by_name.dl)
        np.testing.assert_array_equal(r.c, by_name.c)
    r = vs.shape_path(ROBOT, pts, vsm=span, carriage=(dl_min, dl_max))
    np.testing.assert_array_equal(r.c, by_name.c)
    other = vs.BeltIdlerVsm(c=10.0, l_b=4.0, phi=0.6, ei=3.0)
    with pytest.raises(vs.InputError, match="carriage"):
        vs.shape_path(ROBOT, pts, vsm=other)
    r = vs.shape_path(ROBOT, pts, vsm=other, carriage=(0.0, 3.0))
    assert np.all(np.isfinite(r.dl))
    with pytest.raises(vs.InputError, match="BeltIdlerVsm"):
        vs.shape_path(ROBOT, pts, vsm=3.0)


def test_session_record_pickles():
    with vs.Simulator(realtime=False, patient="reaching") as sim:
        s = vs.run_exercise(sim, kind="reaching", mode="assistive", stiffness=200.0, reps=1)
    back = pickle.loads(pickle.dumps(s))
    _same(s, back)
    assert back.t.shape == s.t.shape and back.end == s.end
