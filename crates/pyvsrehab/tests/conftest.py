"""Shared fixtures and the independent reference formulas (written from the papers, in numpy)."""

import os

import numpy as np
import pytest

os.environ.setdefault("MPLBACKEND", "Agg")

import pyvsrehab as vs  # noqa: E402


def rz(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def rx(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0, 0], [0, c, -s], [0, s, c]])


def ry(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1.0, 0], [-s, 0, c]])


def fk_eq2(theta, l1=1.0, l2=1.0):
    """Nelson eq. 2: T = Rz(θ1) Rx(θ2) Sy(L1) Rz(θ3) Ry(θ4) Sx(L2); returns (P, P1, T)."""
    t1, t2, t3, t4 = theta
    r12 = rz(t1) @ rx(t2)
    elbow = r12 @ np.array([0.0, l1, 0.0])
    r = r12 @ rz(t3) @ ry(t4)
    p = elbow + r @ np.array([l2, 0.0, 0.0])
    T = np.eye(4)
    T[:3, :3] = r
    T[:3, 3] = p
    return p, elbow, T


def fd_jacobian(f, x, h=1e-6):
    x = np.asarray(x, float)
    cols = []
    for i in range(len(x)):
        e = np.zeros_like(x)
        e[i] = h
        cols.append((f(x + e) - f(x - e)) / (2 * h))
    return np.stack(cols, axis=1)


@pytest.fixture
def robot() -> "vs.Robot":
    return vs.Robot(1.0, 1.0)


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(7)
