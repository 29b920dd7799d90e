"""The figures render headless; each file exists and is a non-empty PNG."""

import os
import subprocess
import sys

import pytest

pytest.importorskip("matplotlib")

import pyvsrehab.figures as figs  # noqa: E402

PNG = b"\x89PNG\r\n\x1a\n"


def test_all_figures_render(tmp_path):
    paths = figs.render_all(str(tmp_path), verbose=False)
    assert len(paths) == len(figs.FIGURES) >= 17
    for name in figs.FIGURES:
        p = tmp_path / f"{name}.png"
        assert p.exists() and p.stat().st_size > 10_000, name
        assert p.read_bytes()[:8] == PNG, name


def test_cli_and_index(tmp_path):
    env = dict(os.environ, MPLBACKEND="Agg")
    out = tmp_path / "f"
    r = subprocess.run([sys.executable, "-m", "pyvsrehab", "figures", "--out", str(out), "--only", "malosio_fig05", "--quiet"],
                       capture_output=True, text=True, env=env, timeout=300)
    assert r.returncode == 0, r.stderr
    assert (out / "malosio_fig05.png").read_bytes()[:8] == PNG
    idx = os.path.join(os.path.dirname(__file__), "..", "..", "..", "figures", "index.md")
    if os.path.exists(idx):
        text = open(idx, encoding="utf-8").read()
        for name in figs.FIGURES:
            assert f"{name}.png" in text, name
