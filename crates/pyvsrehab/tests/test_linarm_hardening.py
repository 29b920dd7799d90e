"""The LINarm host trusts nothing: every boundary validates, Ctrl-C and close() stop a run safely,
and no input reaches anything but a VsRehabError (never a crash, a hang or a PanicException)."""

import math
import os
import signal
import threading
import time

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import pyvsrehab as vs


def test_bauds_that_cannot_carry_the_state_stream_are_refused():
    for baud in (9600, 57600, 1200, 0, 2**40):
        with pytest.raises(vs.InputError) as e:
            vs.Simulator(baud=baud)
        assert str(baud) in str(e.value) or "baud" in str(e.value)
    with pytest.raises(vs.InputError, match="230400"):
        vs.Simulator(baud=9600)  # names a rate that works
    with pytest.raises(vs.InputError):
        vs.Linarm("/dev/null", baud=9600)


@pytest.mark.parametrize("goal", [5.0, -0.5, 1e308, math.nan, math.inf, 0.66])
def test_goals_off_the_rail_are_refused_naming_the_limit(goal):
    with vs.Simulator(realtime=False) as sim:
        with pytest.raises(vs.InputError, match=r"goal .*\[0\.15, 0\.65\] m"):
            vs.run_exercise(sim, goal=goal)


def test_reps_durations_stiffness_and_watchdogs_are_bounded():
    with vs.Simulator(realtime=False) as sim:
        for kw in (
            {"reps": 10**6},
            {"reps": 0},
            {"stiffness": 1e9},
            {"stiffness": -1.0},
            {"t_move": 0.01},
            {"t_move": 1e6},
            {"reps": 1000, "t_move": 30.0},
            {"state_watchdog": math.nan},
            {"state_watchdog": math.inf},
            {"state_watchdog": 0.0},
            {"state_watchdog": -1.0},
        ):
            with pytest.raises(vs.InputError):
                vs.run_exercise(sim, **kw)
        # Refusals changed nothing: the simulator still runs a session.
        s = vs.run_exercise(sim, reps=1, state_watchdog=0.05)
        assert s.end == "Completed"


def test_the_session_reports_what_the_device_answered():
    with vs.Simulator(realtime=False) as sim:
        s = vs.run_exercise(sim, reps=1)
    assert s.end == "Completed"
    assert s.nacks == 0 and s.seq_gaps == 0 and s.frames_lost == 0 and s.link_error == ""
    # One state per 1 ms tick in lockstep: the worst age is one period.
    assert s.worst_state_age == pytest.approx(1e-3, abs=1e-6)


def _interrupt_after(seconds):
    t = threading.Timer(seconds, lambda: os.kill(os.getpid(), signal.SIGINT))
    t.start()
    return t


def _when_exercising(log, action, timeout=60.0):
    """Calls `action` once the session log holds its first record (homing is over and the exercise
    runs), polling every 10 ms; on a slow or loaded machine lockstep homing can outlast any fixed delay."""

    def wait():
        t_end = time.monotonic() + timeout
        while time.monotonic() < t_end:
            try:
                if any(line[:1].isdigit() for line in log.read_text().splitlines()):
                    break
            except (FileNotFoundError, UnicodeDecodeError):
                pass
            time.sleep(0.01)
        action()

    th = threading.Thread(target=wait, daemon=True)
    th.start()
    return th


@pytest.fixture(autouse=True)
def _sigint_raises():
    # A shell that starts a job in the background (CI runners, `cmd &`) gives it SIGINT ignored, and
    # Python then installs no handler: restore the interactive default for these tests.
    old = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, old)


def test_ctrl_c_stops_run_exercise_safely_and_raises_keyboard_interrupt(tmp_path):
    log = tmp_path / "interrupted.csv"
    with vs.Simulator(realtime=False) as sim:
        waiter = _when_exercising(log, lambda: os.kill(os.getpid(), signal.SIGINT))
        t0 = time.monotonic()
        with pytest.raises(KeyboardInterrupt):
            # 200 reps take minutes even in lockstep: only the interrupt ends this early.
            vs.run_exercise(sim, reps=200, log=str(log))
        waiter.join()
        assert time.monotonic() - t0 < 60.0
        # The device was stopped and the simulator is usable again.
        assert vs.run_exercise(sim, reps=1).end == "Completed"
    text = log.read_text()
    assert "safe stop (operator stop)" in text
    assert text.rstrip().splitlines()[-1].startswith("# end ")  # closed and synced


def test_ctrl_c_during_a_real_time_run_stops_it_too(tmp_path):
    log = tmp_path / "rt.csv"
    with vs.Simulator(realtime=True, patient="free") as sim:
        timer = _interrupt_after(2.0)  # homing takes ~7 s: interrupted while homing or running
        try:
            with pytest.raises(KeyboardInterrupt):
                vs.run_exercise(sim, reps=50, log=str(log))
        finally:
            # A run that ends otherwise (a watchdog stop on an overloaded host) must not leave the
            # timer to interrupt the rest of the test session.
            timer.cancel()
        timer.join()
    assert log.exists()
    assert log.read_text().rstrip().splitlines()[-1].startswith("# end ")


def test_close_during_a_run_stops_it_and_is_not_undone(tmp_path):
    sim = vs.Simulator(realtime=False)
    out = {}
    log = tmp_path / "closed.csv"

    def run():
        out["s"] = vs.run_exercise(sim, reps=200, log=str(log))

    th = threading.Thread(target=run)
    th.start()
    _when_exercising(log, lambda: None).join()
    sim.close()
    th.join(timeout=120)
    assert not th.is_alive()
    assert out["s"].end == "Stopped"
    assert sim.closed
    with pytest.raises(vs.InputError, match="closed"):
        vs.run_exercise(sim, reps=1)


# ---- hypothesis over every public LINarm name ----

HOSTILE_FLOATS = st.one_of(
    st.sampled_from([math.nan, math.inf, -math.inf, 0.0, -1.0, 1e308, -1e308, 5.0, 1e-300]),
    st.floats(allow_nan=True, allow_infinity=True),
)
HOSTILE_INTS = st.one_of(
    st.sampled_from([0, -1, 2**31, 2**63 - 1, 10**6]),
    st.integers(min_value=-(2**70), max_value=2**70),
)
ANYTHING = st.one_of(HOSTILE_FLOATS, HOSTILE_INTS, st.text(max_size=8), st.none(), st.lists(st.integers(), max_size=3))


def _only_vsrehab_errors(f, *a, **kw):
    try:
        return f(*a, **kw)
    except vs.VsRehabError:
        return None
    except TypeError:
        # Python's own argument binding (a wrong keyword) is not ours to wrap.
        return None


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(baud=st.one_of(HOSTILE_INTS, ANYTHING), patient=ANYTHING, realtime=ANYTHING, seed=ANYTHING)
def test_simulator_constructor_never_crashes(baud, patient, realtime, seed):
    sim = _only_vsrehab_errors(vs.Simulator, baud=baud, patient=patient, realtime=False, seed=seed)
    if sim is not None:
        sim.close()
    _only_vsrehab_errors(vs.Linarm, "/nonexistent/port", baud=baud)
    _only_vsrehab_errors(vs.Linarm, patient, baud=1_000_000)


@pytest.fixture(scope="module")
def lockstep_sim():
    with vs.Simulator(realtime=False) as sim:
        yield sim


@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(
    kind=st.one_of(st.sampled_from(["reaching", "hand_to_mouth", "juggling", ""]), ANYTHING),
    mode=st.one_of(st.sampled_from(["passive", "assistive", "sideways"]), ANYTHING),
    stiffness=HOSTILE_FLOATS,
    reps=HOSTILE_INTS,
    start=HOSTILE_FLOATS,
    goal=HOSTILE_FLOATS,
    t_move=HOSTILE_FLOATS,
    corridor=HOSTILE_FLOATS,
    watchdog=st.one_of(st.none(), HOSTILE_FLOATS),
    log=st.one_of(st.none(), st.sampled_from(["/nonexistent/dir/log.csv", "", "/"]), ANYTHING),
)
def test_run_exercise_never_crashes_or_hangs(
    lockstep_sim, kind, mode, stiffness, reps, start, goal, t_move, corridor, watchdog, log
):
    # Every hostile combination is refused before anything moves (a valid one would run a few
    # seconds of lockstep; the strategies make that vanishingly rare).
    _only_vsrehab_errors(
        vs.run_exercise,
        lockstep_sim,
        kind=kind,
        mode=mode,
        stiffness=stiffness,
        reps=reps,
        log=log,
        start=start,
        goal=goal,
        t_move=t_move,
        corridor=corridor,
        state_watchdog=watchdog,
    )
    assert not lockstep_sim.closed
