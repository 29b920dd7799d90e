"""pyvsrehab — variable-stiffness rehabilitation robotics from Python.

A thin layer over the Rust crates of vsrehab:

* the redundant 4-DOF double-differential robot of Nelson, Nouaille & Poisson (2020): forward and
  inverse kinematics, Jacobians, compliance, paths (`Robot`, `line`, `helix`, ...);
* stiffness shaping of its variable-stiffness actuators (`shape_isotropy`, `shape_alignment`,
  `shape_mode`, `shape_path`);
* the variable-stiffness mechanisms: Nelson's belt-idler-beam VSM (`BeltIdlerVsm`) and LINarm's
  quadrangular spring (Malosio et al.) (`QuadSpring`);
* the LINarm device: a simulator on a pseudo-terminal, a serial connection, and exercise sessions
  (`Simulator`, `Linarm`, `run_exercise`).

Arrays are float64 numpy arrays, SI units, angles in radians. Every error is a subclass of
`VsRehabError`; bad input also derives from `ValueError`. `python -m pyvsrehab figures` redraws
the papers' figures; ``pyvsrehab.plot`` draws on a given matplotlib ``ax`` (``pip install
pyvsrehab[figures]``).

Every result, ``Robot`` and the mechanisms pickle (``multiprocessing``, Dask). Array arguments are
capped before anything is allocated: at most ``MAX_ELEMENTS`` values per array and ``MAX_ROWS`` rows
per batch (an ``InputError`` names the size); a result that would hold NaN or infinity is an error
or carries a status, never a silent NaN.

BLAS threads: the wheel bundles its own OpenBLAS (``libscipy_openblas``, for the solver's 3 × 3
cones) and runs it on one thread: it is loaded with ``OPENBLAS_NUM_THREADS=1`` and set to one thread
at import, so it starts no thread pool of its own; numpy's BLAS keeps its own setting. Both show in
``threadpoolctl.threadpool_info()``.
"""

import os as _os

import numpy as _np  # noqa: F401  (numpy's BLAS initialises first, with the user's settings)

_saved = _os.environ.get("OPENBLAS_NUM_THREADS")
_os.environ["OPENBLAS_NUM_THREADS"] = "1"
try:
    from . import _pyvsrehab  # noqa: F401  (loads libscipy_openblas single-threaded)
finally:
    if _saved is None:
        del _os.environ["OPENBLAS_NUM_THREADS"]
    else:
        _os.environ["OPENBLAS_NUM_THREADS"] = _saved

from ._pyvsrehab import (
    MAX_ELEMENTS,
    MAX_ROWS,
    AlignmentResult,
    AntagonisticVsm,
    BeltIdlerVsm,
    ExactState,
    InputError,
    InternalError,
    IsotropyResult,
    KinematicsError,
    Linarm,
    LinarmError,
    ModeResult,
    PathShape,
    QuadSpring,
    Robot,
    Session,
    ShapingError,
    Simulator,
    VsmError,
    VsmState,
    VsRehabError,
    __version__,
    arm_with_lowest_elbow,
    helix,
    inputs_to_joints,
    joints_to_inputs,
    line,
    run_exercise,
    shape_alignment,
    shape_isotropy,
    shape_isotropy_batch,
    shape_mode,
    shape_path,
)
from .atlas import design_sweep  # noqa: E402  (Python over the Rust design sweep)

__all__ = [
    "MAX_ELEMENTS",
    "MAX_ROWS",
    "AlignmentResult",
    "AntagonisticVsm",
    "BeltIdlerVsm",
    "ExactState",
    "InputError",
    "InternalError",
    "IsotropyResult",
    "KinematicsError",
    "Linarm",
    "LinarmError",
    "ModeResult",
    "PathShape",
    "QuadSpring",
    "Robot",
    "Session",
    "ShapingError",
    "Simulator",
    "VsmError",
    "VsmState",
    "VsRehabError",
    "__version__",
    "arm_with_lowest_elbow",
    "helix",
    "inputs_to_joints",
    "joints_to_inputs",
    "line",
    "run_exercise",
    "shape_alignment",
    "shape_isotropy",
    "shape_isotropy_batch",
    "shape_mode",
    "shape_path",
    "design_sweep",
]
