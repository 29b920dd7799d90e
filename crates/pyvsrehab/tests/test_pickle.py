"""Pickling of the typed results (src/result.rs): exact round trips, NaN and nested values included,
and a clear InputError, never a crash, for bytes that are not a result pickle; the stub's Literal
types against the values the results really hold."""

import ast
import copy
import pickle
from pathlib import Path

import numpy as np
import pytest

import pyvsrehab as vs

ROBOT = vs.Robot()
STUB = Path(__file__).resolve().parents[1] / "python" / "pyvsrehab" / "_pyvsrehab.pyi"


def _results():
    j = ROBOT.jacobian(ROBOT.ik([0.4, 0.2, 0.3], 0.5))
    t = np.array([1.0, 0.0, 0.0])
    pts = vs.line([0.3, 0.3, 0.3], [0.5, 0.4, 0.3], 4)
    vsm, lo, hi = vs.BeltIdlerVsm.preset("fig9")
    with vs.Simulator(realtime=False, patient="free") as sim:
        session = vs.run_exercise(sim, mode="passive", reps=1, t_move=0.5)
    return {
        "IsotropyResult": vs.shape_isotropy(j),
        "IsotropyResult(closed-form)": vs.shape_isotropy(j, 0.5, 0.5),
        # no bracket asked for: bracket_lower/upper NaN
        "AlignmentResult": vs.shape_alignment(j, t),
        "ModeResult": vs.shape_mode(j, t, "resistive"),
        # no arm, no vsm: clearance, dl, carriage_travel NaN
        "PathShape": vs.shape_path(ROBOT, pts, elbow="free"),
        "PathShape(vsm)": vs.shape_path(ROBOT, pts, vsm="fig8"),
        "VsmState": vsm.state(0.5 * (lo + hi)),
        # a nested VsmState in .prbm
        "ExactState": vsm.state_exact(0.5 * (lo + hi)),
        "Session": session,
    }


RESULTS = _results()


def _equal(x, y, what):
    if hasattr(x, "to_dict"):
        assert type(x) is type(y), what
        dx, dy = x.to_dict(), y.to_dict()
        assert list(dx) == list(dy), what
        for k in dx:
            _equal(dx[k], dy[k], f"{what}.{k}")
    elif isinstance(x, np.ndarray):
        assert isinstance(y, np.ndarray) and x.dtype == y.dtype and x.shape == y.shape, what
        # bit for bit: NaN where NaN, the same float everywhere else
        assert x.tobytes() == y.tobytes(), what
    elif isinstance(x, float):
        assert isinstance(y, float), what
        assert (np.isnan(x) and np.isnan(y)) or x == y, what
    else:
        assert type(x) is type(y) and x == y, what


@pytest.mark.parametrize("name", sorted(RESULTS))
def test_round_trip_is_exact(name):
    r = RESULTS[name]
    for proto in range(2, pickle.HIGHEST_PROTOCOL + 1):
        back = pickle.loads(pickle.dumps(r, protocol=proto))
        _equal(r, back, name)
        assert repr(back) == repr(r)
    _equal(r, copy.deepcopy(r), name)


def test_the_round_trips_cover_nan_and_nested_values():
    r = RESULTS
    assert np.isnan(r["AlignmentResult"].bracket_lower) and np.isnan(r["AlignmentResult"].bracket_upper)
    assert np.all(np.isnan(r["PathShape"].clearance)) and np.all(np.isnan(r["PathShape"].dl))
    assert np.all(np.isfinite(r["PathShape(vsm)"].dl))
    prbm = pickle.loads(pickle.dumps(r["ExactState"])).prbm
    assert type(prbm) is vs.VsmState
    _equal(prbm, r["ExactState"].prbm, "prbm")
    assert r["Session"].t.size > 0


@pytest.mark.parametrize("name", sorted(RESULTS))
def test_reduce_is_from_bytes(name):
    r = RESULTS[name]
    f, (data,) = r.__reduce__()
    assert f == type(r)._from_bytes and isinstance(data, bytes)
    assert data[:4] == b"VSRB" and data[4] == 1  # magic, format version


def _data(name):
    return RESULTS[name].__reduce__()[1][0]


@pytest.mark.parametrize(
    "data, match",
    [
        (b"", "magic"),
        (b"garbage bytes", "magic"),
        (b"VSRB", "version"),
        (b"VSRB\x02" + b"\x00" * 8, "version 2"),
        (b"VSRB\x01", "garbled"),
        (b"VSRB\x01\xff\xff\xff", "garbled"),
        (b"VSRB\x01\x82\x6eIsotropyResult\x01", "garbled"),  # the right class, a wrong value
    ],
)
def test_garbled_bytes_are_an_input_error(data, match):
    with pytest.raises(vs.InputError, match=f"cannot unpickle IsotropyResult: .*{match}"):
        vs.IsotropyResult._from_bytes(data)


def test_another_class_truncated_or_extra_bytes_are_an_input_error():
    with pytest.raises(vs.InputError, match="not a IsotropyResult"):
        vs.IsotropyResult._from_bytes(_data("VsmState"))
    good = _data("ExactState")
    with pytest.raises(vs.InputError, match="garbled"):
        vs.ExactState._from_bytes(good[:-3])
    with pytest.raises(vs.InputError, match="trailing"):
        vs.ExactState._from_bytes(good + b"\x00")
    with pytest.raises(vs.InputError, match="expected bytes"):
        vs.ExactState._from_bytes("not bytes")
    with pytest.raises(vs.InputError):
        pickle.loads(pickle.dumps(RESULTS["VsmState"]).replace(b"VSRB", b"VSRX"))


@pytest.mark.parametrize("name", ["AlignmentResult", "ExactState", "Session"])
def test_every_single_byte_corruption_is_an_error_or_a_result(name):
    # Each byte of a real pickle flipped in turn: either a clear InputError or a valid object,
    # never a panic (a pyo3 PanicException is not an InputError and fails the test).
    cls = type(RESULTS[name])
    data = _data(name)
    step = max(1, len(data) // 400)
    for i in range(0, len(data), step):
        bad = bytearray(data)
        bad[i] ^= 0xA5
        try:
            r = cls._from_bytes(bytes(bad))
        except vs.InputError:
            continue
        assert type(r) is cls
        r.to_dict()
        repr(r)


# ---------------------------------------------------------------- Literal types in the stub

NAMED = {"status", "method", "selection", "mode", "end", "kind"}


def _literals(tree):
    out = {}
    for n in tree.body:
        if isinstance(n, ast.Assign) and isinstance(n.value, ast.Subscript):
            if isinstance(n.value.value, ast.Name) and n.value.value.id == "Literal":
                elts = n.value.slice.elts if isinstance(n.value.slice, ast.Tuple) else [n.value.slice]
                out[n.targets[0].id] = {e.value for e in elts}
    return out


def test_every_status_method_selection_is_a_literal_that_holds_the_values():
    if not STUB.exists():
        pytest.skip("the stub is not next to the tests (installed package only)")
    tree = ast.parse(STUB.read_text(encoding="utf-8"))
    literals = _literals(tree)
    classes = {n.name: n for n in tree.body if isinstance(n, ast.ClassDef)}
    seen = 0
    for name, r in RESULTS.items():
        cls = classes[type(r).__name__]
        for f in cls.body:
            if isinstance(f, ast.FunctionDef) and f.name in NAMED:
                ann = f.returns
                assert isinstance(ann, ast.Name) and ann.id in literals, f"{name}.{f.name}: not a Literal"
                assert getattr(r, f.name) in literals[ann.id], f"{name}.{f.name}"
                seen += 1
    assert seen >= 20
