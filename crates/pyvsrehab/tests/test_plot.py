"""pyvsrehab.plot: draws on the given Axes (or a new Figure), returns it, never changes the
backend; without matplotlib a clear error names the extra to install."""

import subprocess
import sys

import numpy as np
import pytest

import pyvsrehab as vs


def test_missing_matplotlib_is_a_clear_error():
    code = (
        "import sys; sys.modules['matplotlib'] = None\n"
        "import pyvsrehab as vs, pyvsrehab.plot as p, pyvsrehab.figures as f\n"
        "for call in (lambda: p.vsm_curves(vs.BeltIdlerVsm(), [0.0, 1.0]), lambda: f.render_all('x')):\n"
        "    try:\n"
        "        call()\n"
        "    except p.MissingDependencyError as e:\n"
        "        assert isinstance(e, ImportError) and isinstance(e, vs.VsRehabError)\n"
        "        assert 'pyvsrehab[figures]' in str(e), e\n"
        "    else:\n"
        "        raise SystemExit('no error')\n"
        "print('ok')\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and r.stdout.strip() == "ok", r.stderr


mpl = pytest.importorskip("matplotlib")
import pyvsrehab.plot as plot  # noqa: E402


@pytest.fixture
def backend_unchanged():
    before = (mpl.get_backend(), dict(mpl.rcParams))
    yield
    assert (mpl.get_backend(), dict(mpl.rcParams)) == before


def test_each_plot_draws_on_the_given_axes_or_a_new_figure(backend_unchanged):
    from matplotlib.figure import Figure

    robot = vs.Robot()
    pts = vs.line([0.3, 0.3, 0.3], [0.5, 0.4, 0.3], 5)
    shape = vs.shape_path(robot, pts)
    ax = plot.ellipsoids(robot, shape)
    assert len(ax.collections) == 5 and len(ax.lines) == 1
    fig = Figure()
    ax3 = fig.add_subplot(projection="3d")
    assert plot.ellipsoids(robot, shape, ax=ax3, every=2) is ax3
    assert len(ax3.collections) == 3
    ax = plot.vsm_curves(vs.BeltIdlerVsm(), np.linspace(-1, 3, 9))
    assert [l.get_label() for l in ax.lines][:2] == ["k", "k_app"]
    ax = plot.vsm_curves(vs.AntagonisticVsm(), np.linspace(0, 2, 5))
    np.testing.assert_allclose(ax.lines[0].get_ydata(), vs.AntagonisticVsm().joint_stiffness(np.linspace(0, 2, 5)))
    arm = vs.arm_with_lowest_elbow([0.1, 0.8, 0.9], 0.55, 0.5, pts[2])
    ax = plot.pose(robot, shape.theta, arm=arm)
    assert len(ax.lines) == 6
    with pytest.raises(vs.InputError, match="unknown quantity"):
        plot.vsm_curves(vs.BeltIdlerVsm(), [0.0, 1.0], quantities=["nope"])


def test_session_traces(backend_unchanged):
    with vs.Simulator(realtime=False, patient="reaching") as sim:
        s = vs.run_exercise(sim, kind="reaching", mode="assistive", stiffness=200.0, reps=1)
    axes = plot.session(s)
    assert len(axes) == 3
    np.testing.assert_array_equal(axes[0].lines[0].get_ydata(), s.x_m)
