"""Random and hostile input: only VsRehabError subclasses may come out, never a crash, a
PanicException, a bare TypeError or a wrong result shape."""

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

import pyvsrehab as vs

finite = st.floats(-1e3, 1e3, allow_nan=False)
weird_floats = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([math.nan, math.inf, -math.inf, 0.0, -0.0, 1e308, -1e308, 5e-324]),
)
scalar = st.one_of(weird_floats, st.integers(-10**30, 10**30), st.booleans())


class Weird:
    def __float__(self):
        raise RuntimeError("no float for you")

    def __array__(self, *a, **k):
        raise RuntimeError("no array either")

    def __index__(self):
        raise OverflowError("nope")


hostile = st.one_of(
    scalar,
    st.none(),
    st.text(max_size=5),
    st.binary(max_size=4),
    st.just(object()),
    st.just(Weird()),
    st.just({"a": 1}),
    st.just(1 + 2j),
    st.just(np.array([1 + 1j, 2, 3])),
    st.just(np.array(["a", "b", "c"])),
    st.just(np.array([object(), 1, 2])),
    st.lists(scalar, max_size=6),
    st.lists(st.lists(scalar, min_size=0, max_size=5), max_size=4),
    st.builds(lambda s: np.full(s, np.nan), st.lists(st.integers(0, 4), max_size=3).map(tuple)),
    st.builds(lambda s: np.full(s, np.inf), st.sampled_from([(3,), (4,), (3, 4), (2, 3), (2, 4)])),
    st.builds(lambda a: np.asarray(a, dtype=np.float32), st.lists(finite, min_size=3, max_size=4)),
    st.builds(lambda a: np.asarray(a)[::2], st.lists(finite, min_size=6, max_size=8)),
    # Huge broadcast views (no memory behind them): refused from their shape, before any copy.
    st.sampled_from([
        np.broadcast_to(np.zeros(4), (10**9, 4)),
        np.broadcast_to(np.zeros(3), (10**9, 3)),
        np.broadcast_to(np.zeros((3, 4)), (10**8, 3, 4)),
        np.broadcast_to(0.0, (10**10,)),
        np.broadcast_to(1.0, (10**5, 10**5)),
    ]),
)

ROBOT = vs.Robot()
VSM = vs.BeltIdlerVsm()
SPRING = vs.QuadSpring.linarm_prototype()

CALLS = {
    "Robot": (vs.Robot, 2),
    "fk": (ROBOT.fk, 1),
    "fk_batch": (ROBOT.fk_batch, 1),
    "transform": (ROBOT.transform, 1),
    "elbow": (ROBOT.elbow, 1),
    "jacobian": (ROBOT.jacobian, 2),
    "jacobian_batch": (ROBOT.jacobian_batch, 2),
    "elbow_circle": (ROBOT.elbow_circle, 1),
    "ik": (ROBOT.ik, 3),
    "ik_elbow": (ROBOT.ik_elbow, 3),
    "ik_pinv": (ROBOT.ik_pinv, 2),
    "compliance": (ROBOT.compliance, 3),
    "psi_of": (ROBOT.psi_of, 1),
    "clearance": (ROBOT.clearance, 2),
    "joints_to_inputs": (vs.joints_to_inputs, 1),
    "inputs_to_joints": (vs.inputs_to_joints, 1),
    "line": (vs.line, 3),
    "helix": (vs.helix, 5),
    "shape_isotropy": (vs.shape_isotropy, 3),
    "shape_alignment": (vs.shape_alignment, 4),
    "shape_mode": (vs.shape_mode, 5),
    "shape_path": (lambda *a: vs.shape_path(ROBOT, *a), 6),
    "BeltIdlerVsm": (vs.BeltIdlerVsm, 5),
    "state": (VSM.state, 1),
    "sweep": (VSM.sweep, 1),
    "state_exact": (VSM.state_exact, 1),
    "joint_torque": (VSM.joint_torque, 2),
    "joint_stiffness": (VSM.joint_stiffness, 1),
    "QuadSpring": (vs.QuadSpring, 4),
    "force": (SPRING.force, 2),
    "stiffness": (SPRING.stiffness, 2),
    "stiffness_l": (SPRING.stiffness_l, 2),
    "estimate_force": (SPRING.estimate_force, 2),
    "estimate_error": (SPRING.estimate_error, 2),
    "setpoints": (SPRING.setpoints, 2),
    "equilibrium": (SPRING.equilibrium, 3),
    "preset": (vs.BeltIdlerVsm.preset, 1),
    "arm_with_lowest_elbow": (vs.arm_with_lowest_elbow, 4),
    "fk_jacobian_batch": (ROBOT.fk_jacobian_batch, 2),
    "ik_batch": (ROBOT.ik_batch, 3),
    "shape_isotropy_batch": (vs.shape_isotropy_batch, 4),
    "AntagonisticVsm": (vs.AntagonisticVsm, 5),
    "pair_joint_torque": (vs.AntagonisticVsm().joint_torque, 2),
    "pair_joint_stiffness": (vs.AntagonisticVsm().joint_stiffness, 1),
}

# Valid arguments of the right kinds, to put one hostile value among.
GOOD = {
    "Robot": [1.0, 1.0],
    "fk": [[0.1, 0.2, 0.3, 0.4]],
    "fk_batch": [[[0.1, 0.2, 0.3, 0.4]]],
    "transform": [[0.1, 0.2, 0.3, 0.4]],
    "elbow": [[0.1, 0.2, 0.3, 0.4]],
    "jacobian": [[0.1, 0.2, 0.3, 0.4], "input"],
    "jacobian_batch": [[[0.1, 0.2, 0.3, 0.4]], "joint"],
    "elbow_circle": [[0.3, 0.3, 0.3]],
    "ik": [[0.3, 0.3, 0.3], 0.5, 1],
    "ik_elbow": [[0.3, 0.3, 0.3], ROBOT.elbow(ROBOT.ik([0.3, 0.3, 0.3], 0.4)).tolist(), 0],
    "ik_pinv": [[[0.3, 0.3, 0.3], [0.35, 0.3, 0.3]], [0.1, 0.2, 0.3, 0.4]],
    "compliance": [[0.1, 0.2, 0.3, 0.4], [1, 1, 1, 1], "input"],
    "psi_of": [[0.1, 0.2, 0.3, 0.4]],
    "clearance": [[0.1, 0.2, 0.3, 0.4], [[0, 0, 1], [0, 1, 1]]],
    "joints_to_inputs": [[1, 2, 3, 4]],
    "inputs_to_joints": [[1, 2, 3, 4]],
    "line": [[0, 0, 0], [1, 1, 1], 3],
    "helix": [[0, 0, 0], 0.2, 0.1, 1.0, 5],
    "shape_isotropy": [np.eye(3, 4) + 0.1, 0.01, 10.0],
    "shape_alignment": [np.eye(3, 4) + 0.1, [1, 0, 0], 0.01, 10.0],
    "shape_mode": [np.eye(3, 4) + 0.1, [1, 0, 0], "corrective", 0.01, 10.0],
    "shape_path": [[[0.3, 0.3, 0.3], [0.35, 0.35, 0.35]], "isotropy", "z0", 0.01, 10.0, None],
    "BeltIdlerVsm": [10.0, 4.0, 0.5, 3.0, 1.0],
    "state": [1.0],
    "sweep": [[0.0, 1.0]],
    "state_exact": [1.0],
    "joint_torque": [1.0, 0.01],
    "joint_stiffness": [1.0],
    "QuadSpring": [250.0, 0.0444, 0.0444, 0.1504],
    "force": [0.0, 0.1],
    "stiffness": [0.0, 0.1],
    "stiffness_l": [0.0, 0.1],
    "estimate_force": [0.0, 0.1],
    "estimate_error": [0.0, 0.1],
    "setpoints": [0.4, 500.0],
    "equilibrium": [0.35, 0.45, 1.0],
    "preset": ["fig8"],
    "arm_with_lowest_elbow": [[0.1, 0.8, 0.9], 0.55, 0.5, [0.3, 0.3, 0.3]],
    "fk_jacobian_batch": [[[0.1, 0.2, 0.3, 0.4]], "input"],
    "ik_batch": [[[0.3, 0.3, 0.3]], 0.5, 1],
    "shape_isotropy_batch": [[np.eye(3, 4) + 0.1], 0.01, 10.0, 0.01],
    "AntagonisticVsm": [10.0, 4.0, 0.5, 3.0, 1.0],
    "pair_joint_torque": [1.0, 0.01],
    "pair_joint_stiffness": [1.0],
}


def call_checked(f, args):
    try:
        f(*args)
    except vs.VsRehabError:
        pass
    # anything else (TypeError, PanicException — a BaseException —, SystemError) fails the test


def test_good_arguments_work():
    for name, (f, n) in CALLS.items():
        assert len(GOOD[name]) == n, name
        f(*GOOD[name])


@pytest.mark.parametrize("name", sorted(CALLS))
@settings(max_examples=60, deadline=None, suppress_health_check=list(HealthCheck))
@given(data=st.data())
def test_one_hostile_argument(name, data):
    f, n = CALLS[name]
    args = list(GOOD[name])
    i = data.draw(st.integers(0, n - 1))
    args[i] = data.draw(hostile)
    call_checked(f, args)


@pytest.mark.parametrize("name", sorted(CALLS))
@settings(max_examples=30, deadline=None, suppress_health_check=list(HealthCheck))
@given(data=st.data())
def test_all_hostile_arguments(name, data):
    f, n = CALLS[name]
    call_checked(f, [data.draw(hostile) for _ in range(n)])


@settings(max_examples=200, deadline=None)
@given(th=st.lists(weird_floats, min_size=4, max_size=4))
def test_nonfinite_angles_are_kinematics_errors(th):
    if all(math.isfinite(x) for x in th):
        assert ROBOT.fk(th).shape == (3,)
        return
    with pytest.raises(vs.KinematicsError):
        ROBOT.fk(th)
    with pytest.raises(vs.KinematicsError):
        ROBOT.jacobian_batch([th, [0, 0, 0, 0]])


@settings(max_examples=200, deadline=None)
@given(j=st.lists(st.one_of(finite, weird_floats), min_size=12, max_size=12),
       lo=st.one_of(finite, weird_floats), hi=st.one_of(finite, weird_floats))
def test_shaping_random_jacobians(j, lo, hi):
    J = np.array(j).reshape(3, 4)
    try:
        r = vs.shape_isotropy(J, lo, hi)
    except vs.ShapingError:
        return
    assert r.c.shape == (4,)
    # Huge finite entries (C_g itself overflows f64) still give the scale-free kappa.
    assert r.kappa >= 1.0 - 1e-9 or r.status != "optimal"


def test_error_messages_name_the_shape():
    with pytest.raises(vs.InputError, match=r"\(4,\).*\(3,\)"):
        ROBOT.fk([1, 2, 3])
    with pytest.raises(vs.InputError, match=r"\(N, 4\)"):
        ROBOT.fk_batch([1, 2, 3, 4])
    with pytest.raises(vs.InputError, match=r"\(3, 4\)"):
        vs.shape_isotropy(np.eye(4))
    with pytest.raises(ValueError):
        ROBOT.jacobian([0, 0, 0, 0], space="cartesian")
    with pytest.raises(vs.KinematicsError, match="unreachable"):
        ROBOT.ik([5, 0, 0])
    with pytest.raises(vs.ShapingError):
        vs.shape_mode(np.eye(3, 4), [1, 0, 0], "sideways")
    with pytest.raises(vs.VsmError):
        vs.BeltIdlerVsm(c=-1)
    with pytest.raises(vs.VsmError):
        SPRING.force(0.0, 10.0)
