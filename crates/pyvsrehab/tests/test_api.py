"""Every public name (crates/pyvsrehab/README.md) exists and agrees with independent computations."""

import ast
import inspect
import math
import pickle
from pathlib import Path

import numpy as np
import pytest

import pyvsrehab as vs
from conftest import fd_jacobian, fk_eq2

API_NAMES = [
    "Robot", "joints_to_inputs", "inputs_to_joints", "line", "helix",
    "shape_isotropy", "shape_alignment", "shape_mode", "shape_path",
    "BeltIdlerVsm", "AntagonisticVsm", "QuadSpring", "Simulator", "Linarm", "run_exercise", "VsRehabError",
]
ROBOT_METHODS = ["fk", "fk_batch", "transform", "elbow", "jacobian", "jacobian_batch", "elbow_circle",
                 "ik", "ik_elbow", "ik_pinv", "compliance"]
VSM_METHODS = ["state", "sweep", "state_exact", "joint_torque", "joint_stiffness"]
SPRING_METHODS = ["force", "stiffness", "stiffness_l", "setpoints", "estimate_force", "linarm_prototype"]
STATE_KEYS = ["theta", "n", "gamma", "k_theta", "k", "moment", "alpha", "k_app", "phi_f", "idler",
              "tip_force", "beam_angle_ratio", "screw_load_ratio", "iterations", "status"]


def test_every_public_name_exists():
    for n in API_NAMES:
        assert hasattr(vs, n), n
    for n in ROBOT_METHODS:
        assert callable(getattr(vs.Robot, n)), n
    for n in VSM_METHODS:
        assert callable(getattr(vs.BeltIdlerVsm, n)), n
    for n in SPRING_METHODS:
        assert callable(getattr(vs.QuadSpring, n)), n
    for n in ["InputError", "KinematicsError", "ShapingError", "VsmError", "LinarmError", "InternalError"]:
        cls = getattr(vs, n)
        assert issubclass(cls, vs.VsRehabError)
    for n in ["InputError", "KinematicsError", "ShapingError", "VsmError"]:
        assert issubclass(getattr(vs, n), ValueError)


def test_docstrings_and_reprs(robot):
    for f in [vs.shape_isotropy, vs.shape_path, vs.line, vs.helix, vs.run_exercise, vs.Robot.fk, vs.BeltIdlerVsm.state]:
        assert f.__doc__ and "Args:" in f.__doc__ and "Returns:" in f.__doc__ and "Raises:" in f.__doc__
    assert repr(robot) == "Robot(l1=1.0, l2=1.0)"
    assert repr(vs.BeltIdlerVsm()).startswith("BeltIdlerVsm(c=10.0")
    assert repr(vs.QuadSpring.linarm_prototype()).startswith("QuadSpring(k_s=250.0")
    j = robot.jacobian(robot.ik([0.3, 0.4, 0.2]))
    assert repr(vs.shape_isotropy(j)).startswith("IsotropyResult(c=[")


@pytest.mark.parametrize("obj", [vs.Robot(0.7, 1.3), vs.BeltIdlerVsm(9.0, 3.0, 0.7, 2.0, 0.5),
                                 vs.QuadSpring(300.0, 0.04, 0.045, 0.16), vs.QuadSpring.linarm_prototype()])
def test_parameter_objects_pickle(obj):
    back = pickle.loads(pickle.dumps(obj))
    assert type(back) is type(obj) and back == obj and repr(back) == repr(obj)


def test_fk_transform_elbow_match_eq2(robot, rng):
    r = vs.Robot(0.8, 1.1)
    for _ in range(50):
        th = rng.uniform(-np.pi, np.pi, 4)
        p, e, T = fk_eq2(th, 0.8, 1.1)
        np.testing.assert_allclose(r.fk(th), p, atol=1e-12)
        np.testing.assert_allclose(r.elbow(th), e, atol=1e-12)
        np.testing.assert_allclose(r.transform(th), T, atol=1e-12)
        # eq 12
        np.testing.assert_allclose(e, 0.8 * np.array([-np.sin(th[0]) * np.cos(th[1]), np.cos(th[0]) * np.cos(th[1]), np.sin(th[1])]), atol=1e-12)


def test_batches_equal_single_calls(robot, rng):
    ths = rng.uniform(-3, 3, (64, 4))
    P = robot.fk_batch(ths)
    J = robot.jacobian_batch(ths)
    Jj = robot.jacobian_batch(ths, space="joint")
    assert P.shape == (64, 3) and J.shape == (64, 3, 4) and P.dtype == np.float64
    for k in range(64):
        np.testing.assert_array_equal(P[k], robot.fk(ths[k]))
        np.testing.assert_array_equal(J[k], robot.jacobian(ths[k]))
        np.testing.assert_array_equal(Jj[k], robot.jacobian(ths[k], "joint"))
    assert robot.fk_batch(np.zeros((0, 4))).shape == (0, 3)
    # lists work as arrays
    np.testing.assert_array_equal(robot.fk_batch(ths.tolist()), P)


def test_jacobians_match_finite_differences(robot, rng):
    for _ in range(20):
        th = rng.uniform(-2, 2, 4)
        Jj = fd_jacobian(lambda t: fk_eq2(t)[0], th)
        np.testing.assert_allclose(robot.jacobian(th, space="joint"), Jj, atol=1e-7)
        phi = vs.joints_to_inputs(th)
        Ji = fd_jacobian(lambda f: fk_eq2(vs.inputs_to_joints(f))[0], phi)
        np.testing.assert_allclose(robot.jacobian(th), Ji, atol=1e-7)


def test_differential_maps_eq17(rng):
    th = rng.normal(size=4)
    phi = vs.joints_to_inputs(th)
    np.testing.assert_allclose(phi, [th[0] + th[1], th[1] - th[0], th[2] + th[3], th[3] - th[2]])
    np.testing.assert_allclose(vs.inputs_to_joints(phi), th, atol=1e-15)


def test_elbow_circle_and_ik(robot, rng):
    r = vs.Robot(1.0, 0.8)
    for _ in range(30):
        p = rng.normal(size=3)
        p *= rng.uniform(0.4, 1.7) / np.linalg.norm(p)
        c, rad, axis = r.elbow_circle(p)
        d = np.linalg.norm(p)
        a = (1.0 - 0.64 + d * d) / (2 * d)
        np.testing.assert_allclose(axis, p / d, atol=1e-12)
        np.testing.assert_allclose(c, a * p / d, atol=1e-12)
        assert math.isclose(rad, math.sqrt(1.0 - a * a), abs_tol=1e-12)
        zs = []
        for psi in np.linspace(-np.pi, np.pi, 13):
            for branch in range(4):
                th = r.ik(p, psi, branch)
                np.testing.assert_allclose(fk_eq2(th, 1.0, 0.8)[0], p, atol=1e-9)
                e = r.elbow(th)
                assert abs(np.linalg.norm(e) - 1.0) < 1e-9 and abs(np.linalg.norm(p - e) - 0.8) < 1e-9
            zs.append(r.elbow(r.ik(p, psi))[2])
        # psi = 0 puts the elbow highest on the circle
        assert r.elbow(r.ik(p, 0.0))[2] >= max(zs) - 1e-9
        e0 = r.elbow(r.ik(p, 0.7))
        np.testing.assert_allclose(r.fk(r.ik_elbow(p, e0)), p, atol=1e-9)
        np.testing.assert_allclose(r.elbow(r.ik_elbow(p, e0)), e0, atol=1e-9)


def test_ik_pinv_tracks_the_line(robot):
    pts = vs.line([0.2, 0.2, 0.2], [0.7, 0.7, 0.7], 11)
    th0 = robot.ik(pts[0], 0.3)
    ths = robot.ik_pinv(pts, th0)
    assert ths.shape == (11, 4)
    np.testing.assert_allclose(robot.fk_batch(ths), pts, atol=1e-10)


def test_compliance_eq23(robot, rng):
    th = rng.uniform(-1, 1, 4)
    c = rng.uniform(0.01, 10, 4)
    for space in ("input", "joint"):
        J = robot.jacobian(th, space)
        np.testing.assert_allclose(robot.compliance(th, c, space), J @ np.diag(c) @ J.T, rtol=1e-12, atol=1e-14)


def test_paths():
    L = vs.line([0, 0, 0], [1, 2, 3], 5)
    np.testing.assert_allclose(L, np.linspace([0, 0, 0], [1, 2, 3], 5))
    H = vs.helix([0.4, 0.4, 0.3], 0.2, 0.3, 1.5, 31)
    s = np.linspace(0, 1, 31)
    a = 2 * np.pi * 1.5 * s
    np.testing.assert_allclose(H, np.stack([0.4 + 0.2 * np.cos(a), 0.4 + 0.2 * np.sin(a), 0.3 + 0.3 * 1.5 * s], 1), atol=1e-12)


def _kappa(J, c):
    ev = np.linalg.eigvalsh(J @ np.diag(c) @ J.T)
    return ev[-1] / ev[0]


def test_shape_isotropy_is_optimal_and_consistent(robot, rng):
    for _ in range(10):
        J = robot.jacobian(robot.ik(rng.uniform(0.2, 0.6, 3), rng.uniform(-3, 3)))
        r = vs.shape_isotropy(J, 0.01, 10.0)
        assert r.c.shape == (4,) and np.all(r.c >= 0.01 * (1 - 1e-9)) and np.all(r.c <= 10.0 * (1 + 1e-9))
        assert math.isclose(r.kappa, _kappa(J, r.c), rel_tol=1e-6)
        assert r.certified and r.gap <= 1e-7 and r.status == "optimal"
        for c in rng.uniform(0.01, 10, (50, 4)):
            assert r.kappa <= _kappa(J, c) * (1 + 1e-9)
        d = r.to_dict()
        assert set(["c", "kappa", "certified", "gap", "status"]) <= set(d)


def _misalignment(J, c, t):
    w, V = np.linalg.eigh(J @ np.diag(c) @ J.T)
    t = t / np.linalg.norm(t)
    return math.acos(min(1.0, max(abs(V[:, 1] @ t), abs(V[:, 2] @ t))))


def test_shape_alignment_and_modes(robot):
    t = np.array([1.0, 1.0, 1.0])
    J = robot.jacobian(robot.ik([0.3, 0.3, 0.3], 0.2))
    r = vs.shape_alignment(J, t)
    assert math.isclose(r.misalignment, _misalignment(J, r.c, t), abs_tol=1e-9)
    assert r.misalignment <= _misalignment(J, np.ones(4), t) + 1e-9
    assert isinstance(r.certified, bool) and isinstance(r.status, str)
    for mode in ["assistive", "resistive", "corrective", "passive"]:
        m = vs.shape_mode(J, t, mode)
        assert m.c.shape == (4,) and np.isfinite(m.ratio) and isinstance(m.certified, bool)
        assert m.mode == mode
    np.testing.assert_allclose(vs.shape_mode(J, t, "passive").c, 10.0)


@pytest.mark.parametrize("elbow", ["z0", "pinv", "free"])
def test_shape_path(robot, elbow):
    pts = vs.line([0.2, 0.2, 0.2], [0.7, 0.7, 0.7], 11)
    r = vs.shape_path(robot, pts, "isotropy", elbow)
    assert r.theta.shape == (11, 4) and r.c.shape == (11, 4)
    for a in (r.psi, r.kappa, r.misalignment, r.cond_j):
        assert a.shape == (11,)
    np.testing.assert_allclose(robot.fk_batch(r.theta), pts, atol=1e-9)
    for k in range(11):
        J = robot.jacobian(r.theta[k])
        assert math.isclose(r.kappa[k], _kappa(J, r.c[k]), rel_tol=1e-6)
        assert math.isclose(r.cond_j[k], np.linalg.cond(J), rel_tol=1e-6)
        q = robot.psi_of(r.theta[k])
        assert abs(math.cos(r.psi[k]) - math.cos(q)) < 1e-6 and abs(math.sin(r.psi[k]) - math.sin(q)) < 1e-6
    if elbow == "z0":
        assert np.all(np.abs(np.array([robot.elbow(t)[2] for t in r.theta])) < 1e-9)
    if elbow == "free":
        assert r.total_cost <= r.reference_cost + 1e-9


def test_belt_idler_state_equations():
    vsm, lo, hi = vs.BeltIdlerVsm.preset("fig9")
    a_e, b_e = vsm.ellipse
    assert math.isclose(b_e, vsm.l_b * math.sin(vsm.phi)) and math.isclose(a_e, math.hypot(vsm.c, b_e))
    dl = np.linspace(lo, hi, 15)
    sw = vsm.sweep(dl)
    for key in STATE_KEYS:
        assert key in sw
    for i, d in enumerate(dl):
        s = vsm.state(d)
        assert s.status == "converged"
        x, y = s.idler
        assert abs(x * x / a_e ** 2 + y * y / b_e ** 2 - 1) < 1e-9  # eq 29
        assert math.isclose(s.moment, s.k * s.theta, rel_tol=1e-12, abs_tol=1e-15)  # eq 37
        assert math.isclose(s.alpha, math.sin(s.phi_f - s.theta - vsm.phi), abs_tol=1e-12)  # eq 38
        if abs(s.alpha) > 1e-9:
            assert math.isclose(s.k_app, s.moment / s.alpha, rel_tol=1e-9, abs_tol=1e-12)  # eq 39
        assert math.isclose(sw["k_app"][i], s.k_app, rel_tol=1e-12, abs_tol=1e-15)
        for key in STATE_KEYS:
            assert hasattr(s, key)


def test_belt_idler_joint_stiffness_is_the_torque_derivative():
    vsm = vs.BeltIdlerVsm()
    for d in [-2.0, 0.0, 2.0, 4.0]:
        h = 1e-5
        fd = (vsm.joint_torque(d, h) - vsm.joint_torque(d, -h)) / (2 * h)
        assert math.isclose(vsm.joint_stiffness(d), fd, rel_tol=1e-4)


def test_state_exact_close_to_prbm():
    vsm, lo, hi = vs.BeltIdlerVsm.preset("fig9")
    e = vsm.state_exact(0.5 * (lo + hi))
    assert e.prbm_error < 0.1 and e.status == "converged"
    assert math.isclose(e.prbm_tip_force, vsm.state(0.5 * (lo + hi)).tip_force, rel_tol=1e-12)
    assert isinstance(e.prbm, vs.VsmState) and e.prbm.k_app == vsm.state(0.5 * (lo + hi)).k_app
    assert isinstance(e.to_dict()["prbm"], vs.VsmState)


def test_quad_spring_eqs_5_6():
    s = vs.QuadSpring.linarm_prototype()
    k_s, l0, b = s.k_s, s.l_s0, s.b

    def ft(lt):
        ls = np.hypot(lt, b)
        return 2 * k_s * (ls - l0) * lt / ls

    for d, l in [(0.0, 0.1), (0.01, 0.12), (-0.02, 0.15), (0.005, 0.0)]:
        assert math.isclose(s.force(d, l), ft(l / 2 - d) - ft(l / 2 + d), rel_tol=1e-12, abs_tol=1e-12)
        h = 1e-7
        assert math.isclose(s.stiffness(d, l), -(s.force(d + h, l) - s.force(d - h, l)) / (2 * h), rel_tol=1e-5)
        if l > 1e-3:
            assert math.isclose(s.stiffness_l(d, l), (s.force(d, l + h) - s.force(d, l - h)) / (2 * h), rel_tol=1e-5, abs_tol=1e-6)
        assert s.estimate_force(d, l) == -s.force(d, l)
    # broadcasting
    d = np.linspace(-0.01, 0.01, 7)
    out = s.force(d, 0.1)
    assert out.shape == (7,) and math.isclose(out[3], s.force(0.0, 0.1), abs_tol=1e-15)
    assert s.force(d[:, None], np.array([0.1, 0.12])).shape == (7, 2)
    # set-points give the requested stiffness at d_q = 0
    kmin, kmax = s.stiffness_range
    for k in np.linspace(kmin + 1, kmax - 1, 5):
        x1, x2 = s.setpoints(0.4, k)
        assert math.isclose(0.5 * (x1 + x2), 0.4) and math.isclose(s.stiffness(0.0, x2 - x1), k, rel_tol=1e-9)
    e = s.estimate_error(0.0, 0.1)
    assert e["force_bound"] > 0 and e["stiffness_bound"] >= 0


def test_method_is_a_name_not_rust_debug_text(robot):
    # The stub's _Method literal: kebab-case names, like the statuses and selections.
    names = {"fast-barrier", "clarabel", "local-multistart", "closed-form"}
    J = robot.jacobian(robot.ik([0.4, 0.2, 0.3], 0.5))
    t = np.array([1.0, 0.0, 0.0])
    assert vs.shape_isotropy(J, 0.01, 10.0).method == "fast-barrier"
    assert vs.shape_mode(J, t, "passive").method == "closed-form"
    assert vs.shape_mode(J, t, "assistive").method in names
    assert vs.shape_alignment(J, t).method in names


RESULT_CLASSES = ["IsotropyResult", "AlignmentResult", "ModeResult", "PathShape", "VsmState", "ExactState",
                  "Session"]
STUB = Path(__file__).resolve().parents[1] / "python" / "pyvsrehab" / "_pyvsrehab.pyi"


def _properties(cls):
    """The public properties of a compiled result class (pyo3 getters are getset descriptors)."""
    return {n: v for n, v in inspect.getmembers(cls)
            if not n.startswith("_") and (inspect.isgetsetdescriptor(v) or isinstance(v, property))}


def _result_instances():
    robot = vs.Robot()
    j = robot.jacobian(robot.ik([0.4, 0.2, 0.3], 0.5))
    t = np.array([1.0, 0.0, 0.0])
    vsm, lo, hi = vs.BeltIdlerVsm.preset("fig9")
    with vs.Simulator(realtime=False, patient="free") as sim:
        session = vs.run_exercise(sim, mode="passive", reps=1, t_move=0.5)
    return {
        "IsotropyResult": vs.shape_isotropy(j),
        "AlignmentResult": vs.shape_alignment(j, t),
        "ModeResult": vs.shape_mode(j, t, "assistive"),
        "PathShape": vs.shape_path(robot, vs.line([0.3, 0.4, 0.2], [0.4, 0.3, 0.3], 5)),
        "VsmState": vsm.state(0.5 * (lo + hi)),
        "ExactState": vsm.state_exact(0.5 * (lo + hi)),
        "Session": session,
    }


def test_every_result_property_has_a_docstring():
    instances = _result_instances()
    assert sorted(instances) == sorted(RESULT_CLASSES)
    for name in RESULT_CLASSES:
        cls = getattr(vs, name)
        props = _properties(cls)
        obj = instances[name]
        assert type(obj) is cls
        # every value of a real result is a documented property, and every property is a value
        assert set(obj.to_dict()) == set(props), name
        for attr, desc in props.items():
            doc = desc.__doc__
            assert isinstance(doc, str) and doc.strip(), f"{name}.{attr} has no docstring"
            assert doc == doc.strip() and "\n" not in doc, f"{name}.{attr}: one line"
            getattr(obj, attr)  # readable on a real instance


def test_stub_property_docstrings_match_the_module():
    if not STUB.exists():
        pytest.skip("the stub is not next to the tests (installed package only)")
    tree = ast.parse(STUB.read_text(encoding="utf-8"))
    classes = {n.name: n for n in tree.body if isinstance(n, ast.ClassDef)}
    for name in RESULT_CLASSES:
        stub_docs = {
            f.name: ast.get_docstring(f)
            for f in classes[name].body
            if isinstance(f, ast.FunctionDef) and any(isinstance(d, ast.Name) and d.id == "property"
                                                      for d in f.decorator_list)
        }
        runtime = {n: d.__doc__ for n, d in _properties(getattr(vs, name)).items()}
        assert set(stub_docs) == set(runtime), name
        for attr, doc in runtime.items():
            assert stub_docs[attr] == doc, f"{name}.{attr}: the stub's docstring differs from the module's"
