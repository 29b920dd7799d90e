"""The workspace atlas: Rust over rayon equals its serial run and an independent per-ψ check; the
Dask distribution on a 2-worker LocalCluster equals the local result point for point."""

import subprocess
import sys

import numpy as np
import pytest

import pyvsrehab as vs
from pyvsrehab import atlas

ROBOT = vs.Robot()


def _equal(a, b):
    assert list(a["status"]) == list(b["status"])
    for k in atlas.KEYS:
        if k != "status":
            np.testing.assert_array_equal(np.asarray(a[k]), np.asarray(b[k]), err_msg=k)


def test_atlas_parallel_equals_serial_and_the_grid_minimum():
    pts = np.vstack([atlas.grid(27), [[5.0, 0.0, 0.0]]])
    a = atlas.compute(pts, psi_count=12)
    _equal(a, atlas.compute(pts, psi_count=12, threads=1))
    assert a["status"][-1] == "unreachable" and np.isnan(a["kappa_star"][-1])
    ok = np.asarray(a["status"]) == "ok"
    assert ok[:-1].all()
    # Independent check at a few points: every ψ of the grid, certified κ* from shape_isotropy.
    for i in (0, 13, 26):
        psis = -np.pi + 2 * np.pi * np.arange(12) / 12
        ks = [vs.shape_isotropy(ROBOT.jacobian(ROBOT.ik(pts[i], s)), epsilon=0.0).kappa_star for s in psis]
        assert a["kappa_star"][i] == pytest.approx(min(ks), rel=1e-9)
        assert a["psi"][i] == pytest.approx(psis[int(np.argmin(ks))], abs=1e-12)
        assert a["kappa"][i] <= (1 + 0.01) * a["kappa_star"][i] * (1 + 1e-9)
        th = ROBOT.ik(pts[i], a["psi"][i])
        assert a["cond_j"][i] == pytest.approx(np.linalg.cond(ROBOT.jacobian(th)), rel=1e-9)


def test_atlas_with_an_arm_reports_the_clearance():
    pts = atlas.grid(8)
    arm = vs.arm_with_lowest_elbow([0.1, 0.8, 0.9], 0.55, 0.5, [0.45, 0.45, 0.35])
    a = atlas.compute(pts, psi_count=16, arm=arm, clearance=0.05)
    ok = np.asarray(a["status"]) == "ok"
    assert np.all(a["clearance"][ok] >= 0.05)
    for i in np.flatnonzero(ok)[:3]:
        th = ROBOT.ik(pts[i], a["psi"][i])
        assert a["clearance"][i] == pytest.approx(ROBOT.clearance(th, arm), rel=1e-12)


def test_atlas_bad_input():
    with pytest.raises(vs.ShapingError, match="psi_count"):
        atlas.compute(atlas.grid(2), psi_count=0)
    with pytest.raises(vs.InputError, match="limit"):
        atlas.compute(np.broadcast_to(np.zeros(3), (10**9, 3)))
    with pytest.raises(vs.ShapingError, match="points"):
        atlas.compute([[np.nan, 0, 0]])


def test_atlas_cli_local(tmp_path):
    out = tmp_path / "a.npz"
    r = subprocess.run([sys.executable, "-m", "pyvsrehab", "atlas", "--points", "8", "--psi", "6",
                        "--scheduler", "local", "--out", str(out)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert "8 points x 6 psi" in r.stdout
    assert np.load(out)["kappa_star"].shape == (8,)


def test_atlas_on_a_two_worker_local_cluster():
    pytest.importorskip("dask.distributed")
    pts = atlas.grid(64)
    seen = []
    d = atlas.distributed(pts, n_workers=2, chunk=10, psi_count=8, progress=lambda k, n: seen.append((k, n)))
    _equal(d, atlas.compute(pts, psi_count=8))
    assert seen[-1] == (7, 7)


def test_atlas_as_xarray():
    pytest.importorskip("xarray")
    pytest.importorskip("dask.distributed")
    ds = atlas.distributed(atlas.grid(8), n_workers=2, chunk=4, psi_count=6, as_xarray=True)
    assert ds["c"].dims == ("point", "actuator") and ds.sizes["point"] == 8
