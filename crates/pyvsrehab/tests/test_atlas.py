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


def test_atlas_sized_from_its_timed_head_keeps_the_head_and_equals_the_serial_result():
    pytest.importorskip("dask.distributed")
    pts = atlas.grid(27)
    # No `chunk`: the head is computed and timed here (kept, not recomputed), the rest on Dask.
    size, head, n = atlas._timed_head(pts, vs.Robot(), {"psi_count": 6}, chunk_seconds=1e-6)
    assert n == 1 and len(head) == 1 and size >= 1
    seen = []
    d = atlas.distributed(pts, n_workers=2, chunk_seconds=0.02, psi_count=6,
                          progress=lambda k, n: seen.append((k, n)))
    _equal(d, atlas.compute(pts, psi_count=6))
    # All in the head (a tiny N): no cluster work at all, still the serial result.
    _equal(atlas.distributed(pts[:3], n_workers=2, chunk_seconds=100.0, psi_count=6),
           atlas.compute(pts[:3], psi_count=6))


def test_atlas_as_xarray():
    pytest.importorskip("xarray")
    pytest.importorskip("dask.distributed")
    ds = atlas.distributed(atlas.grid(8), n_workers=2, chunk=4, psi_count=6, as_xarray=True)
    assert ds["c"].dims == ("point", "actuator") and ds.sizes["point"] == 8


# ---- tangents and modes ---------------------------------------------------------------------------


def _has_xarray():
    try:
        import xarray  # noqa: F401
    except ImportError:
        return False
    return True


TANGENTS = np.array([[1.0, 0.0, 0.0], [0.3, -0.5, 0.8], [0.0, 0.0, -2.0]])


def _equal_modes(a, b):
    for k in atlas.MODE_KEYS + ("points",):
        np.testing.assert_array_equal(np.asarray(a[k]), np.asarray(b[k]), err_msg=k)
    np.testing.assert_array_equal(a["tangents"], b["tangents"])


def test_mode_atlas_matches_shape_mode_over_the_grid_and_is_sign_invariant():
    pts = np.vstack([atlas.grid(8), [[5.0, 0.0, 0.0]]])
    a = atlas.compute(pts, psi_count=8, tangents=TANGENTS, mode="assistive")
    assert a["status"].shape == (9, 3) and a["c"].shape == (9, 3, 4)
    assert (a["status"][-1] == "unreachable").all() and np.isnan(a["ratio_star"][-1]).all()
    _equal_modes(a, atlas.compute(pts, psi_count=8, tangents=-TANGENTS, mode="assistive", threads=1))
    np.testing.assert_allclose(np.linalg.norm(a["tangents"], axis=1), 1.0, rtol=1e-15)
    psis = -np.pi + 2 * np.pi * np.arange(8) / 8
    for i, k in [(0, 0), (3, 1), (7, 2)]:
        assert a["status"][i, k] == "ok"
        # Independently: shape_mode's practical solve at ε = 0 (the first stage) at every ψ.
        rs = []
        for s in psis:
            r = vs.shape_mode(ROBOT.jacobian(ROBOT.ik(pts[i], s)), TANGENTS[k], "assistive", epsilon=0.0)
            ok = r.certified and r.status in ("optimal", "reduced-accuracy", "relaxed")
            rs.append(r.ratio_star if ok else np.inf)
        assert a["ratio_star"][i, k] == pytest.approx(min(rs), rel=1e-6)
        assert a["ratio"][i, k] <= a["ratio_star"][i, k] * (1 + 0.01) * (1 + 1e-6)
        th = ROBOT.ik(pts[i], a["psi"][i, k])
        assert a["cond_j"][i, k] == pytest.approx(np.linalg.cond(ROBOT.jacobian(th)), rel=1e-9)
    # Without tangents: the isotropy atlas, unchanged.
    assert "kappa_star" in atlas.compute(pts, psi_count=8) and "ratio_star" not in atlas.compute(pts, psi_count=8)


def test_mode_atlas_bad_input():
    pts = atlas.grid(2)
    with pytest.raises(vs.ShapingError, match="mode"):
        atlas.compute(pts, tangents=TANGENTS, mode="sideways")
    with pytest.raises(vs.ShapingError):
        atlas.compute(pts, tangents=[[0.0, 0.0, 0.0]])
    with pytest.raises(vs.ShapingError):
        atlas.compute(pts, tangents=np.zeros((0, 3)))
    with pytest.raises(vs.InputError):
        atlas.compute(pts, tangents=[1.0, 0.0])
    with pytest.raises(vs.InputError, match="limit"):
        atlas.vs.workspace_atlas_modes(ROBOT, np.zeros((5000, 3)), np.ones((5000, 3)))
    with pytest.raises(vs.InputError):
        atlas.hemisphere(0)
    h = atlas.hemisphere(50)
    assert h.shape == (50, 3) and (h[:, 2] >= 0).all()
    np.testing.assert_allclose(np.linalg.norm(h, axis=1), 1.0)


def test_mode_atlas_on_a_two_worker_local_cluster():
    pytest.importorskip("dask.distributed")
    pts = atlas.grid(12)
    d = atlas.distributed(pts, n_workers=2, chunk=5, psi_count=6, tangents=4, mode="corrective")
    _equal_modes(d, atlas.compute(pts, psi_count=6, tangents=4, mode="corrective"))
    if _has_xarray():
        ds = atlas.to_xarray(d)
        assert ds["c"].dims == ("point", "tangent", "actuator") and ds.sizes["tangent"] == 4


# ---- the VSM design sweep -------------------------------------------------------------------------


def _equal_designs(a, b):
    for k in atlas.DESIGN_KEYS:
        np.testing.assert_array_equal(np.asarray(a[k]), np.asarray(b[k]), err_msg=k)


def test_design_sweep_matches_the_models_own_calls():
    r = vs.design_sweep(l_b=[2.0, 3.0], phi=[np.pi / 4, 0.6], ei=[3.0, 7.0], pulley_radius=[1.0, 0.5],
                        dl_range=[[-1.0, 5.0], [-2.0, 3.0]], dl_samples=5)
    assert len(r["l_b"]) == 32
    _equal_designs(r, atlas.design_sweep(designs=atlas.design_grid([2.0, 3.0], [np.pi / 4, 0.6], [3.0, 7.0],
                                                                   [1.0, 0.5], [[-1.0, 5.0], [-2.0, 3.0]]),
                                         dl_samples=5, threads=1))
    # C order: the windows fastest; row 0 is (2, π/4, 3, 1, [-1, 5]).
    assert (r["l_b"][0], r["ei"][0], r["dl_min"][0], r["dl_min"][1]) == (2.0, 3.0, -1.0, -2.0)
    # Independently, for row 0: the PRBM joint stiffness over the window from BeltIdlerVsm.
    vsm = vs.BeltIdlerVsm(10.0, 2.0, np.pi / 4, 3.0, 1.0)
    ks, loads = [], []
    for dl in np.linspace(-1.0, 5.0, 5):
        try:
            s = vsm.state(dl)
        except vs.VsmError:
            continue
        if s.prbm_valid and s.status == "converged":
            ks.append(vsm.joint_stiffness(dl))
            loads.append(abs(s.tip_force * np.cos(s.phi_f)))
    assert r["valid_samples"][0] == len(ks) >= 2
    assert r["joint_k_min"][0] == pytest.approx(min(ks), rel=1e-12)
    assert r["joint_k_max"][0] == pytest.approx(max(ks), rel=1e-12)
    assert r["max_screw_load"][0] == pytest.approx(max(loads), rel=1e-9)
    ok = r["exact_samples"] > 0
    assert ok.any() and (r["prbm_force_error"][ok] > 0).all() and (r["prbm_stiffness_error"][ok] > 0).all()
    fast = vs.design_sweep(l_b=[2.0], phi=[np.pi / 4], dl_range=[-1.0, 5.0], dl_samples=5, prbm_error=False)
    assert np.isnan(fast["prbm_force_error"]).all() and fast["joint_k_max"][0] == r["joint_k_max"][0]


def test_design_sweep_bad_input():
    with pytest.raises(vs.VsmError, match="row 1"):
        vs.design_sweep(l_b=[2.0, -1.0], phi=[0.7])
    with pytest.raises(vs.VsmError):
        vs.design_sweep(l_b=[2.0], phi=[0.7], dl_range=[[5.0, 1.0]])
    with pytest.raises(vs.VsmError):
        vs.design_sweep(l_b=[2.0], phi=[0.7], dl_samples=1)
    with pytest.raises(vs.VsmError):
        vs.design_sweep(l_b=[2.0], phi=[0.7], c=np.nan)
    with pytest.raises(vs.InputError):
        vs.design_sweep(l_b=[2.0], phi=[0.7], threads=0)
    with pytest.raises(vs.InputError):
        vs.design_sweep(l_b=[], phi=[0.7])
    with pytest.raises(vs.InputError, match="limit"):
        vs.design_sweep(l_b=np.ones(10**4), phi=np.ones(10**4))
    with pytest.raises(vs.InputError, match="limit"):
        atlas.vs.vsm_design_sweep(np.broadcast_to(np.ones(6), (10**9, 6)))
    with pytest.raises(vs.InputError):
        atlas.vs.vsm_design_sweep(np.ones((3, 5)))
    with pytest.raises(vs.InputError):
        atlas.vs.vsm_design_sweep(np.ones((3, 6)), dl_samples=-1)


def test_design_sweep_on_a_two_worker_local_cluster():
    pytest.importorskip("dask.distributed")
    kw = dict(l_b=[1.5, 2.0, 3.0], phi=[0.5, np.pi / 4], ei=[3.0], pulley_radius=[1.0, 0.8],
              dl_range=[[-1.0, 5.0]])
    seen = []
    d = atlas.design_sweep_distributed(**kw, n_workers=2, chunk=5, dl_samples=5,
                                       progress=lambda k, n: seen.append((k, n)))
    _equal_designs(d, vs.design_sweep(**kw, dl_samples=5))
    assert seen[-1] == (3, 3)
    if _has_xarray():
        ds = atlas.design_to_xarray(d)
        assert dict(ds.sizes) == {"l_b": 3, "phi": 2, "ei": 1, "pulley_radius": 2, "window": 1}
        assert "prbm_stiffness_error" in ds


def test_design_dataset_is_5d_for_a_grid_and_flat_otherwise():
    xr = pytest.importorskip("xarray")
    kw = dict(l_b=[1.5, 2.0, 3.0], phi=[0.5, 0.9], ei=[3.0, 4.0], pulley_radius=[1.0],
              dl_range=[[-1.0, 5.0], [0.0, 3.0]])
    d = vs.design_sweep(**kw, dl_samples=4, prbm_error=False)
    ds = atlas.design_to_xarray(d)
    assert isinstance(ds, xr.Dataset)
    assert dict(ds.sizes) == {"l_b": 3, "phi": 2, "ei": 2, "pulley_radius": 1, "window": 2}
    np.testing.assert_array_equal(ds.dl_min, [-1.0, 0.0])  # the windows in the grid's order
    # Every row lands at its own parameters' cell.
    for i in range(len(d["l_b"])):
        cell = ds.sel(l_b=d["l_b"][i], phi=d["phi"][i], ei=d["ei"][i], pulley_radius=d["pulley_radius"][i])
        w = int(np.flatnonzero((ds.dl_min.values == d["dl_min"][i]) & (ds.dl_max.values == d["dl_max"][i]))[0])
        assert float(cell.joint_k_max[w]) == d["joint_k_max"][i]
        assert int(cell.valid_samples[w]) == d["valid_samples"][i]
    # Shuffled rows of the same grid give the same cube.
    perm = np.random.default_rng(3).permutation(len(d["l_b"]))
    shuffled = {k: np.asarray(v)[perm] for k, v in d.items()}
    xr.testing.assert_identical(atlas.design_to_xarray(shuffled).sortby("dl_min"), ds.sortby("dl_min"))
    # Rows that are not a full grid stay one-dimensional.
    part = {k: np.asarray(v)[:5] for k, v in d.items()}
    flat = atlas.design_to_xarray(part)
    assert dict(flat.sizes) == {"design": 5}
    np.testing.assert_array_equal(flat.l_b, d["l_b"][:5])


def test_design_sweep_cli_local(tmp_path):
    out = tmp_path / "d.npz"
    r = subprocess.run([sys.executable, "-m", "pyvsrehab", "design-sweep", "--l-b", "2", "3", "--phi", "0.7",
                        "--dl-range", "-1", "5", "--dl-samples", "4", "--scheduler", "local", "--out", str(out)],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert "2 designs x 4 carriage positions" in r.stdout
    assert np.load(out)["joint_k_max"].shape == (2,)


def test_atlas_cli_tangents_local():
    r = subprocess.run([sys.executable, "-m", "pyvsrehab", "atlas", "--points", "4", "--psi", "4",
                        "--tangents", "2", "--mode", "resistive", "--scheduler", "local"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert "4 points x 2 tangents x 4 psi (resistive)" in r.stdout


def test_new_stub_docstrings_match_the_module():
    import ast
    import inspect
    from pathlib import Path

    stub = Path(vs.__file__).with_name("_pyvsrehab.pyi")
    tree = ast.parse(stub.read_text(encoding="utf-8"))
    funcs = {f.name: ast.get_docstring(f) for f in tree.body if isinstance(f, ast.FunctionDef)}
    for name in ("workspace_atlas_modes", "vsm_design_sweep"):
        assert funcs.get(name) == inspect.cleandoc(getattr(vs._pyvsrehab, name).__doc__), name
