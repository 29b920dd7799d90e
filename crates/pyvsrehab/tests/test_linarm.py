"""The LINarm part: simulator, connection, exercise sessions."""

import os

import numpy as np
import pytest

import pyvsrehab as vs


def test_lockstep_exercise_records_a_session(tmp_path):
    log = tmp_path / "session.csv"
    with vs.Simulator(realtime=False) as sim:
        assert os.path.exists(sim.port) and not sim.realtime
        s = vs.run_exercise(sim, kind="reaching", mode="assistive", stiffness=200.0, reps=1, log=str(log))
        assert "Simulator(" in repr(sim)
    assert sim.closed
    n = len(s.t)
    assert n > 1000
    for a in (s.x1, s.x2, s.x_m, s.position, s.x_ref, s.force, s.stiffness, s.k_q, s.rep):
        assert a.shape == (n,) and a.dtype == np.float64
    assert s.end == "Completed" and s.fault == "" and s.reps == 1
    assert np.all(np.diff(s.t) > 0)
    assert np.isfinite(s.max_force) and s.max_force > 0
    # the handle reached towards the goal and the stiffness was rendered near 200 N/m
    assert np.nanmax(s.x_m) > 0.43
    assert np.nanmedian(s.stiffness[n // 4:]) == pytest.approx(200.0, rel=0.2)
    assert s.log_path == str(log) and log.stat().st_size > 0
    d = s.to_dict()
    assert d["end"] == "Completed" and d["t"].shape == (n,)
    # The loop's timing, the safety counters and the set-point traffic of the summary.
    assert s.safety_trips == 0 and s.fault_reports == 0
    # run_exercise closes the loop on the host (TARGETS mode): no set-points.
    assert s.setpoints_sent == 0 and s.max_setpoint_gap == 0.0
    # Lockstep: the loop runs on the simulator's clock, so it is never late.
    assert s.missed_ticks == 0 and s.period_error_p99 == s.period_error_max == s.lateness_max == 0.0
    for k in ("missed_ticks", "position_clamps", "rate_limits", "stiffness_clamped_ticks", "reach_clamped_ticks"):
        assert isinstance(d[k], int) and d[k] >= 0


def test_lockstep_simulator_can_run_twice():
    with vs.Simulator(realtime=False, patient="free") as sim:
        a = vs.run_exercise(sim, mode="passive", reps=1, t_move=0.5)
        b = vs.run_exercise(sim, mode="passive", reps=1, t_move=0.5)
    assert a.end == b.end == "Completed"


def test_realtime_simulator_and_link():
    with vs.Simulator() as sim:
        with vs.Linarm(sim.port) as dev:
            assert dev.connected and "Linarm(" in repr(dev)
        assert not dev.connected


def test_bad_linarm_input():
    with pytest.raises(vs.InputError):
        vs.Simulator(baud=1200)
    with pytest.raises(vs.InputError):
        vs.Simulator(patient="sleepy")
    with pytest.raises(vs.InputError):
        vs.run_exercise(object())
    with vs.Simulator(realtime=False) as sim:
        with pytest.raises(vs.InputError):
            vs.run_exercise(sim, mode="aggressive")
        with pytest.raises(vs.InputError):
            vs.run_exercise(sim, reps=0)
        with pytest.raises(vs.InputError):
            vs.run_exercise(sim, kind="juggling")
    with pytest.raises(vs.InputError):
        vs.run_exercise(sim)  # closed
    with pytest.raises(vs.LinarmError):
        vs.Linarm("/nonexistent/port")


def test_gil_is_released_during_long_calls():
    import threading
    import time

    done = threading.Event()
    out = {}

    def work():
        robot = vs.Robot()
        pts = vs.helix([0.4, 0.4, 0.3], 0.2, 0.3, 1.0, 41)
        t0 = time.perf_counter()
        for _ in range(3):
            vs.shape_path(robot, pts, "isotropy", "free")
        out["t"] = time.perf_counter() - t0
        done.set()

    th = threading.Thread(target=work)
    th.start()
    ticks = 0
    while not done.is_set():
        ticks += 1
        time.sleep(0.001)
    th.join()
    # with the GIL held for the whole solve the main thread could not have ticked meanwhile
    assert ticks >= 0.2 * out["t"] / 0.001 * 0.2
