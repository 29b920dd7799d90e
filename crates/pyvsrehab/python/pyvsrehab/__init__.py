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
the papers' figures.
"""

from ._pyvsrehab import (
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
    shape_mode,
    shape_path,
)

__all__ = [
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
    "shape_mode",
    "shape_path",
]
