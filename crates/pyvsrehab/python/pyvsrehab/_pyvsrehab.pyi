"""Type stubs of the compiled module (kept honest by ``python -m mypy.stubtest pyvsrehab``)."""

import os
from typing import Any, Dict, List, Literal, Optional, Tuple, Union, final

from typing_extensions import Self

import numpy as np
import numpy.typing as npt

_F = npt.NDArray[np.float64]
_ArrayLike = npt.ArrayLike
_Real = Union[float, int, np.floating[Any], np.integer[Any]]
_Path = Union[str, "os.PathLike[str]"]
_B = npt.NDArray[np.bool_]
# The solver statuses (Display of robot_kin::shaping::Status and vsm_core::_SolveStatus).
_ShapingStatus = Literal[
    "optimal", "reduced-accuracy", "infeasible", "unbounded", "not-converged", "numerical-error", "relaxed"
]
_SolveStatus = Literal["converged", "max-iterations", "numerical-failure"]
_Method = Literal["fast-barrier", "clarabel", "local-multistart", "closed-form"]
_Selection = Literal["any-optimal", "nearest-previous", "most-central", "smoothest", "fell-back"]
_Mode = Literal["passive", "assistive", "resistive", "corrective"]
_ExerciseKind = Literal["reaching", "hand_to_mouth"]
_SessionEnd = Literal["Completed", "TimeLimit", "Stopped", "Faulted"]

__version__: str
MAX_ELEMENTS: int
MAX_ROWS: int

class VsRehabError(Exception): ...
class InputError(VsRehabError, ValueError): ...
class KinematicsError(VsRehabError, ValueError): ...
class ShapingError(VsRehabError, ValueError): ...
class VsmError(VsRehabError, ValueError): ...
class LinarmError(VsRehabError, RuntimeError): ...
class InternalError(VsRehabError, RuntimeError): ...

@final
class Robot:
    def __new__(cls, l1: _Real = 1.0, l2: _Real = 1.0) -> Self: ...
    @property
    def l1(self) -> float: ...
    @property
    def l2(self) -> float: ...
    @property
    def reach(self) -> Tuple[float, float]: ...
    def __getnewargs__(self) -> Tuple[float, float]: ...
    def __eq__(self, other: object, /) -> bool: ...
    def __hash__(self) -> int: ...
    def fk(self, theta: _ArrayLike) -> _F: ...
    def fk_batch(self, thetas: _ArrayLike, threads: Optional[int] = None) -> _F: ...
    def transform(self, theta: _ArrayLike) -> _F: ...
    def elbow(self, theta: _ArrayLike) -> _F: ...
    def jacobian(self, theta: _ArrayLike, space: str = "input") -> _F: ...
    def jacobian_batch(
        self, thetas: _ArrayLike, space: str = "input", threads: Optional[int] = None
    ) -> _F: ...
    def fk_jacobian_batch(
        self,
        thetas: _ArrayLike,
        space: str = "input",
        out: Optional[Tuple[_F, _F]] = None,
        threads: Optional[int] = None,
    ) -> Tuple[_F, _F]: ...
    def ik_batch(
        self,
        points: _ArrayLike,
        psi: _ArrayLike = 0.0,
        branch: int = 0,
        threads: Optional[int] = None,
    ) -> _F: ...
    def elbow_circle(self, p: _ArrayLike) -> Tuple[_F, float, _F]: ...
    def ik(self, p: _ArrayLike, psi: _Real = 0.0, branch: int = 0) -> _F: ...
    def ik_elbow(self, p: _ArrayLike, elbow: _ArrayLike, branch: int = 0) -> _F: ...
    def ik_pinv(self, points: _ArrayLike, theta0: _ArrayLike) -> _F: ...
    def compliance(self, theta: _ArrayLike, c: _ArrayLike, space: str = "input") -> _F: ...
    def psi_of(self, theta: _ArrayLike) -> float: ...
    def clearance(self, theta: _ArrayLike, arm: _ArrayLike) -> float: ...
    def clearance_beyond_contact(
        self, theta: _ArrayLike, arm: _ArrayLike, contact_radius: _Real
    ) -> Optional[float]: ...

def joints_to_inputs(theta: _ArrayLike) -> _F: ...
def inputs_to_joints(phi: _ArrayLike) -> _F: ...
def arm_with_lowest_elbow(
    shoulder: _ArrayLike, upper_arm: _Real, forearm: _Real, hand: _ArrayLike
) -> _F: ...
def line(p0: _ArrayLike, p1: _ArrayLike, n: int) -> _F: ...
def helix(center: _ArrayLike, radius: _Real, pitch: _Real, turns: _Real, n: int) -> _F: ...

@final
class IsotropyResult:
    @property
    def c(self) -> _F:
        """Actuator compliances c, shape (4,), each in [c_min, c_max] [rad/(N·m)]."""
    @property
    def kappa(self) -> float:
        """Aspect ratio κ = λmax/λmin of C_g at `c` (1 is a sphere); dimensionless."""
    @property
    def certified(self) -> bool:
        """True when the first stage is certified (convex solve, relative duality gap ≤ 1e-7) and, with ε > 0, κ(c) ≤ (1 + ε)·`bound`."""
    @property
    def gap(self) -> float:
        """Relative duality gap |`κ*` − bound| / max(|bound|, 1e-12) of the first stage; NaN without a certificate."""
    @property
    def status(self) -> _ShapingStatus:
        """Solver status: "optimal", "reduced-accuracy", "infeasible", "unbounded", "not-converged", "numerical-error" or "relaxed" ("reduced-accuracy" also when the second stage did not converge)."""
    @property
    def bound(self) -> float:
        """Proven lower bound β on the optimal κ (from a dual feasible point); NaN without a certificate."""
    @property
    def method(self) -> _Method:
        """Solver of the first stage: "fast-barrier", "clarabel", or "closed-form" (c_min = c_max, c fixed)."""
    @property
    def iterations(self) -> int:
        """Iterations taken: Newton or interior-point steps of the first stage plus the second stage's Newton steps."""
    @property
    def eigenvalues(self) -> _F:
        """Eigenvalues λ1 ≤ λ2 ≤ λ3 of C_g = J diag(c) Jᵀ at `c`, ascending, shape (3,) [m/N]."""
    @property
    def axes(self) -> _F:
        """Unit principal axes of C_g at `c`, shape (3, 3): column k belongs to eigenvalue k (0 = stiffest, 2 = most compliant)."""
    @property
    def c_g(self) -> _F:
        """Cartesian compliance matrix C_g = J diag(c) Jᵀ at `c` (its symmetric part), shape (3, 3) [m/N]."""
    @property
    def kappa_star(self) -> float:
        """`κ*`, the first stage's certified optimal aspect ratio; dimensionless."""
    @property
    def epsilon(self) -> float:
        """Tolerance ε of the second stage (`c` has κ(c) ≤ (1 + ε)·`bound`); 0 when `c` is the first stage's own optimum."""
    @property
    def selection(self) -> _Selection:
        """How `c` was chosen: "any-optimal" (the first stage's own c, ε = 0), "nearest-previous" (nearest `previous` in log c), "most-central" or "fell-back" (second stage could not run)."""
    def __reduce__(self) -> Tuple[Any, Tuple[bytes]]: ...
    @classmethod
    def _from_bytes(cls, data: bytes) -> Self: ...
    def to_dict(self) -> Dict[str, Any]: ...

@final
class AlignmentResult:
    @property
    def c(self) -> _F:
        """Actuator compliances c, shape (4,) [rad/(N·m)]: the answer (local or principal-axis) with the smaller misalignment, or the practical choice."""
    @property
    def misalignment(self) -> float:
        """Alignment objective at `c` (Nelson Fig 14): angle between the tangent and the nearer of the two most compliant axes of C_g, in [0, π/2] [rad]."""
    @property
    def certified(self) -> bool:
        """True when `misalignment` is proven globally optimal (`c` is the convex principal-axis answer, certified at 0)."""
    @property
    def status(self) -> _ShapingStatus:
        """Status of the answer `c` came from: "optimal", "reduced-accuracy", "infeasible", "unbounded", "not-converged", "numerical-error" or "relaxed"."""
    @property
    def lower_bound(self) -> float:
        """Proven lower bound on the alignment objective over the box [rad] (0 when certified; raised to `bracket_lower` when a bracket was computed)."""
    @property
    def method(self) -> _Method:
        """Which answer `c` came from: "clarabel" (convex principal-axis problem) or "local-multistart" (local Nelder–Mead)."""
    @property
    def eigenvalues(self) -> _F:
        """Eigenvalues λ1 ≤ λ2 ≤ λ3 of C_g = J diag(c) Jᵀ at `c`, ascending, shape (3,) [m/N]."""
    @property
    def axes(self) -> _F:
        """Unit principal axes of C_g at `c`, shape (3, 3): column k belongs to eigenvalue k (0 = stiffest, 2 = most compliant)."""
    @property
    def local_c(self) -> _F:
        """Compliances of the local multistart answer, shape (4,) [rad/(N·m)]."""
    @property
    def local_misalignment(self) -> float:
        """Alignment objective at `local_c` [rad]."""
    @property
    def principal_axis_c(self) -> _F:
        """Compliances of the convex answer (tangent made the most compliant principal axis), shape (4,) [rad/(N·m)]; NaN when infeasible."""
    @property
    def principal_axis_misalignment(self) -> float:
        """Alignment objective at `principal_axis_c` [rad]; NaN when infeasible."""
    @property
    def principal_axis_ratio(self) -> float:
        """Optimal λ_τ/λmax(N) of the convex answer (0 when the tangent cannot be made an eigenvector in the box); dimensionless."""
    @property
    def selection(self) -> _Selection:
        """How `c` was chosen: "any-optimal" (the solver's own point), "nearest-previous", "most-central" (among the exactly aligned c) or "fell-back"."""
    @property
    def bracket_lower(self) -> float:
        """Proven lower end of the certified bracket on the optimal misalignment [rad]; NaN without `bracket_tolerance` or when certified 0."""
    @property
    def bracket_upper(self) -> float:
        """Upper end of the bracket: the best misalignment the bracket search reached [rad]; NaN when there is no bracket."""
    @property
    def bracket_complete(self) -> bool:
        """True when the bracket search reached its tolerance; False when it stopped at its solve budget, or without a bracket."""
    def __reduce__(self) -> Tuple[Any, Tuple[bytes]]: ...
    @classmethod
    def _from_bytes(cls, data: bytes) -> Self: ...
    def to_dict(self) -> Dict[str, Any]: ...

@final
class ModeResult:
    @property
    def mode(self) -> _Mode:
        """The mode solved: "assistive", "resistive", "corrective" or "passive"."""
    @property
    def c(self) -> _F:
        """Actuator compliances c, shape (4,), each in [c_min, c_max] [rad/(N·m)]."""
    @property
    def ratio(self) -> float:
        """Tangent to normal compliance at `c`: λ_τ/λmin(N) for assistive/resistive, λ_τ/λmax(N) for corrective/passive (λ_τ = τᵀC_gτ, N: C_g across τ); dimensionless."""
    @property
    def certified(self) -> bool:
        """True when the first stage's convex solve is certified (relative duality gap ≤ 1e-7; exact for passive)."""
    @property
    def gap(self) -> float:
        """Relative duality gap of the first stage's certificate; NaN when it found no solution."""
    @property
    def status(self) -> _ShapingStatus:
        """Solver status: "optimal", "reduced-accuracy", "infeasible", "unbounded", "not-converged", "numerical-error" or "relaxed" ("relaxed": the tangent could not be kept a principal axis)."""
    @property
    def deflection(self) -> float:
        """Angle between the tangent τ and C_g τ at `c` (0 when τ is a principal axis) [rad]."""
    @property
    def method(self) -> _Method:
        """Solver: "clarabel", or "closed-form" (passive: every compliance at c_max)."""
    @property
    def eigenvalues(self) -> _F:
        """Eigenvalues λ1 ≤ λ2 ≤ λ3 of C_g = J diag(c) Jᵀ at `c`, ascending, shape (3,) [m/N]."""
    @property
    def axes(self) -> _F:
        """Unit principal axes of C_g at `c`, shape (3, 3): column k belongs to eigenvalue k (0 = stiffest, 2 = most compliant)."""
    @property
    def ratio_star(self) -> float:
        """The first stage's certified optimal ratio (equal to `ratio` when `c` is its own point); dimensionless."""
    @property
    def epsilon(self) -> float:
        """Tolerance ε of the second stage: `ratio` ≤ (1 + ε)·bound (assistive, resistive) or ≥ bound/(1 + ε) (corrective); 0 when `c` is the first stage's own point."""
    @property
    def selection(self) -> _Selection:
        """How `c` was chosen: "any-optimal" (the first stage's own c), "nearest-previous", "most-central" or "fell-back" (second stage could not run)."""
    def __reduce__(self) -> Tuple[Any, Tuple[bytes]]: ...
    @classmethod
    def _from_bytes(cls, data: bytes) -> Self: ...
    def to_dict(self) -> Dict[str, Any]: ...

@final
class PathShape:
    @property
    def theta(self) -> _F:
        """Joint angles θ at each waypoint, shape (N, 4) [rad]."""
    @property
    def psi(self) -> _F:
        """Elbow angle ψ on the elbow circle at each waypoint, shape (N,) [rad]."""
    @property
    def c(self) -> _F:
        """Actuator compliances at each waypoint, shape (N, 4) [rad/(N·m)]."""
    @property
    def kappa(self) -> _F:
        """Aspect ratio κ = λmax/λmin of C_g(c) at each waypoint, shape (N,); dimensionless."""
    @property
    def misalignment(self) -> _F:
        """Alignment objective (Nelson Fig 14) at each waypoint's c, shape (N,) [rad]."""
    @property
    def cond_j(self) -> _F:
        """Condition number of the actuator-input Jacobian J at each waypoint, shape (N,)."""
    @property
    def ratio(self) -> _F:
        """Mode ratio (tangent to normal compliance) at each waypoint, shape (N,); NaN unless the objective is a mode."""
    @property
    def cost(self) -> _F:
        """Node cost f(ψ) at each waypoint, shape (N,): ln `κ*` (isotropy), the misalignment in rad (alignment), ±ln of the optimal ratio (modes), −ln λmin (passive)."""
    @property
    def certified(self) -> bool:
        """True when every waypoint's shaping is certified."""
    @property
    def status(self) -> _ShapingStatus:
        """The first waypoint status other than "optimal", else "optimal" (the values of `IsotropyResult.status`)."""
    @property
    def total_cost(self) -> float:
        """Total cost of the path: the node costs `cost` plus the smoothness terms in ψ and ln c."""
    @property
    def reference_theta(self) -> _F:
        """Joint angles θ of the fixed z = 0 elbow reference, shape (N, 4) [rad]."""
    @property
    def reference_psi(self) -> _F:
        """Elbow angle ψ of the reference at each waypoint, shape (N,) [rad]."""
    @property
    def reference_c(self) -> _F:
        """Actuator compliances of the reference, shape (N, 4) [rad/(N·m)]."""
    @property
    def reference_kappa(self) -> _F:
        """Aspect ratio κ of the reference at each waypoint, shape (N,)."""
    @property
    def reference_misalignment(self) -> _F:
        """Alignment objective of the reference at each waypoint, shape (N,) [rad]."""
    @property
    def reference_cond_j(self) -> _F:
        """Condition number of J for the reference at each waypoint, shape (N,)."""
    @property
    def reference_cost(self) -> float:
        """Total cost of the reference path (as `total_cost`)."""
    @property
    def kappa_star(self) -> _F:
        """Certified optimal `κ*` at each waypoint's θ, shape (N,); NaN unless the objective is isotropy."""
    @property
    def clearance(self) -> _F:
        """Robot–arm clearance beyond the contact ball at each waypoint, shape (N,) [m]; NaN without an arm, +inf when nothing is left to compare."""
    @property
    def reference_kappa_star(self) -> _F:
        """`κ*` of the reference at each waypoint, shape (N,); NaN unless isotropy."""
    @property
    def reference_clearance(self) -> _F:
        """Robot–arm clearance of the reference at each waypoint, shape (N,) [m]; NaN without an arm."""
    @property
    def constraints_met(self) -> bool:
        """True when the path meets the ψ-rate, joint-rate and clearance constraints; False when none did and the fixed-elbow path was kept, or it breaks them."""
    @property
    def max_psi_step(self) -> float:
        """Largest |wrap(ψ_k − ψ_(k−1))| between neighbouring waypoints [rad]."""
    @property
    def dl(self) -> _F:
        """Carriage position of each joint's antagonistic VSM pair at each waypoint (both carriages of joint i at dl_i), shape (N, 4) [m]; NaN without `vsm`."""
    @property
    def carriage_travel(self) -> _F:
        """Largest |dl_i,k − dl_i,(k−1)| over the four joints from the previous waypoint, shape (N,) (0 at the first) [m]; NaN without `vsm`."""
    def __reduce__(self) -> Tuple[Any, Tuple[bytes]]: ...
    @classmethod
    def _from_bytes(cls, data: bytes) -> Self: ...
    def to_dict(self) -> Dict[str, Any]: ...

def shape_isotropy(
    jacobian: _ArrayLike,
    c_min: _Real = 0.01,
    c_max: _Real = 10.0,
    epsilon: _Real = 0.01,
    previous: Optional[_ArrayLike] = None,
) -> IsotropyResult: ...
def shape_alignment(
    jacobian: _ArrayLike,
    tangent: _ArrayLike,
    c_min: _Real = 0.01,
    c_max: _Real = 10.0,
    previous: Optional[_ArrayLike] = None,
    practical: bool = True,
    bracket_tolerance: Optional[_Real] = None,
) -> AlignmentResult: ...
def shape_mode(
    jacobian: _ArrayLike,
    tangent: _ArrayLike,
    mode: str,
    c_min: _Real = 0.01,
    c_max: _Real = 10.0,
    epsilon: _Real = 0.01,
    previous: Optional[_ArrayLike] = None,
) -> ModeResult: ...
def shape_path(
    robot: Robot,
    points: _ArrayLike,
    objective: str = "isotropy",
    elbow: str = "z0",
    c_min: _Real = 0.01,
    c_max: _Real = 10.0,
    tangent: Optional[_ArrayLike] = None,
    epsilon: _Real = 0.01,
    arm: Optional[Union[str, _ArrayLike]] = None,
    clearance: _Real = 0.05,
    psi_rate: _Real = 0.25,
    joint_rate: _Real = 0.35,
    vsm: Optional[Union[str, BeltIdlerVsm, AntagonisticVsm]] = None,
    carriage: Optional[Tuple[_Real, _Real]] = None,
) -> PathShape: ...
def workspace_atlas(
    robot: Robot,
    points: _ArrayLike,
    psi_count: int = 72,
    c_min: _Real = 0.01,
    c_max: _Real = 10.0,
    epsilon: _Real = 0.01,
    branch: int = 0,
    arm: Optional[_ArrayLike] = None,
    clearance: _Real = 0.05,
    threads: Optional[int] = None,
) -> Dict[str, Any]: ...
def shape_isotropy_batch(
    jacobians: _ArrayLike,
    c_min: _Real = 0.01,
    c_max: _Real = 10.0,
    epsilon: _Real = 0.01,
    threads: Optional[int] = None,
) -> Dict[str, Any]: ...

@final
class VsmState:
    @property
    def dl(self) -> float:
        """Carriage position dl [m]."""
    @property
    def theta(self) -> float:
        """PRB angle Θ (eqs 30–31), negative when the beam is pushed down [rad]."""
    @property
    def n(self) -> float:
        """Howell's load ratio n (n > 0: compression; eq 35); dimensionless."""
    @property
    def gamma(self) -> float:
        """Characteristic radius factor γ(n) at the fixed point; dimensionless."""
    @property
    def k_theta(self) -> float:
        """Stiffness coefficient K_Θ(n); dimensionless."""
    @property
    def k(self) -> float:
        """PRB torsion spring K = γ K_Θ EI / L_b (eq 36) [N·m/rad]."""
    @property
    def moment(self) -> float:
        """Beam base moment M = K Θ (eq 37) [N·m]."""
    @property
    def alpha(self) -> float:
        """Transmission ratio α = sin(φ_F − Θ − φ) (eq 38); dimensionless."""
    @property
    def k_app(self) -> float:
        """Apparent stiffness K_app = M/α (eq 39) [N·m]."""
    @property
    def phi_f(self) -> float:
        """Direction φ_F of the belt force on the idler (eq 34) [rad]."""
    @property
    def idler(self) -> _F:
        """Idler centre P = (x, y) (eqs 28–31), shape (2,) [m]."""
    @property
    def tip_force(self) -> float:
        """Magnitude of the belt force on the beam tip, |F| = M/(γ L_b α) [N]."""
    @property
    def belt_tension(self) -> float:
        """Belt tension T = |F| / (2 cos(half the angle between the belt segments)) [N]."""
    @property
    def beam_angle_ratio(self) -> float:
        """Beam angle ratio |Θ|/Θmax(n) (Nelson Figs 8–9; ≤ 1 inside the PRBM's validity); dimensionless."""
    @property
    def screw_load_ratio(self) -> float:
        """Lead-screw load ratio |F_x|/|F| (Nelson Figs 8–9); dimensionless."""
    @property
    def prbm_valid(self) -> bool:
        """True when n is inside the PRBM fits' range (−5, 10] and |Θ| ≤ Θmax(n)."""
    @property
    def iterations(self) -> int:
        """Fixed-point iterations of γ ↔ n."""
    @property
    def status(self) -> _SolveStatus:
        """How the γ ↔ n fixed point ended (tolerance |Δγ| < 1e-12): "converged", "max-iterations" or "numerical-failure"."""
    def __reduce__(self) -> Tuple[Any, Tuple[bytes]]: ...
    @classmethod
    def _from_bytes(cls, data: bytes) -> Self: ...
    def to_dict(self) -> Dict[str, Any]: ...

@final
class ExactState:
    @property
    def dl(self) -> float:
        """Carriage position dl [m]."""
    @property
    def theta0(self) -> float:
        """Tip slope change θ₀ of the elastica, counter-clockwise positive [rad]."""
    @property
    def n(self) -> float:
        """Howell's load ratio n of the belt force; dimensionless."""
    @property
    def phi_f(self) -> float:
        """Direction φ_F of the belt force [rad]."""
    @property
    def idler(self) -> _F:
        """Idler centre P = (x, y) on the belt ellipse, shape (2,) [m]."""
    @property
    def tip_force(self) -> float:
        """Magnitude of the belt force on the beam tip [N]."""
    @property
    def moment(self) -> float:
        """Clamp moment of the beam, counter-clockwise positive [N·m]."""
    @property
    def belt_tension(self) -> float:
        """Belt tension [N]."""
    @property
    def screw_load_ratio(self) -> float:
        """Lead-screw load ratio |F_x|/|F|; dimensionless."""
    @property
    def prbm_error(self) -> float:
        """Relative tip-force error of the PRBM, |F_PRBM − F_exact| / F_exact (0 where both vanish)."""
    @property
    def prbm_idler_error(self) -> float:
        """Relative idler error of the PRBM, |P_PRBM − P_exact| / |P_exact − undeflected tip| (0 where both vanish)."""
    @property
    def prbm_tip_force(self) -> float:
        """The PRBM's tip force at the same dl (`prbm.tip_force`) [N]."""
    @property
    def prbm_idler(self) -> _F:
        """The PRBM's idler centre at the same dl (`prbm.idler`), shape (2,) [m]."""
    @property
    def prbm_moment(self) -> float:
        """The PRBM's beam base moment at the same dl (`prbm.moment`) [N·m]."""
    @property
    def prbm(self) -> VsmState:
        """The whole PRBM `VsmState` at the same dl (the exact solve's starting point)."""
    @property
    def iterations(self) -> int:
        """Fixed-point iterations on the force direction φ_F."""
    @property
    def status(self) -> _SolveStatus:
        """How the φ_F fixed point ended (tolerance |Δφ_F| < 1e-12): "converged", "max-iterations" or "numerical-failure"."""
    def __reduce__(self) -> Tuple[Any, Tuple[bytes]]: ...
    @classmethod
    def _from_bytes(cls, data: bytes) -> Self: ...
    def to_dict(self) -> Dict[str, Any]: ...

@final
class BeltIdlerVsm:
    def __new__(cls,
        c: _Real = 10.0,
        l_b: _Real = 4.0,
        phi: _Real = 0.5235987755982988,
        ei: _Real = 3.0,
        pulley_radius: _Real = 1.0,
    ) -> Self: ...
    @staticmethod
    def preset(name: str) -> Tuple["BeltIdlerVsm", float, float]: ...
    def __getnewargs__(self) -> Tuple[float, float, float, float, float]: ...
    def __eq__(self, other: object, /) -> bool: ...
    @property
    def c(self) -> float: ...
    @property
    def l_b(self) -> float: ...
    @property
    def phi(self) -> float: ...
    @property
    def ei(self) -> float: ...
    @property
    def pulley_radius(self) -> float: ...
    @property
    def ellipse(self) -> Tuple[float, float]: ...
    @property
    def neutral_dl(self) -> float: ...
    def state(self, dl: _Real) -> VsmState: ...
    def sweep(self, dl: _ArrayLike) -> Dict[str, Any]: ...
    def state_exact(self, dl: _Real) -> ExactState: ...
    def joint_torque(self, dl: _ArrayLike, delta: _ArrayLike) -> Union[float, _F]: ...
    def joint_stiffness(self, dl: _ArrayLike) -> Union[float, _F]: ...
    def dl_for_joint_stiffness(self, k: _Real, dl_min: _Real, dl_max: _Real) -> float: ...

@final
class AntagonisticVsm:
    def __new__(cls,
        c: _Real = 10.0,
        l_b: _Real = 4.0,
        phi: _Real = 0.5235987755982988,
        ei: _Real = 3.0,
        pulley_radius: _Real = 1.0,
    ) -> Self: ...
    def __getnewargs__(self) -> Tuple[float, float, float, float, float]: ...
    def __eq__(self, other: object, /) -> bool: ...
    @property
    def span(self) -> BeltIdlerVsm: ...
    @property
    def pulley_radius(self) -> float: ...
    def joint_torque(self, dl: _ArrayLike, delta: _ArrayLike) -> Union[float, _F]: ...
    def joint_stiffness(self, dl: _ArrayLike) -> Union[float, _F]: ...
    def joint_torque_pair(self, dl_a: _Real, dl_b: _Real, delta: _Real) -> float: ...
    def pretension(self, dl: _Real) -> float: ...
    def dl_for_joint_stiffness(self, k: _Real, dl_min: _Real, dl_max: _Real) -> float: ...

@final
class QuadSpring:
    def __new__(cls, k_s: _Real, l_s0: _Real, b: _Real, l_s_max: _Real) -> Self: ...
    @staticmethod
    def linarm_prototype() -> "QuadSpring": ...
    def __getnewargs__(self) -> Tuple[float, float, float, float]: ...
    def __eq__(self, other: object, /) -> bool: ...
    @property
    def k_s(self) -> float: ...
    @property
    def l_s0(self) -> float: ...
    @property
    def b(self) -> float: ...
    @property
    def l_s_max(self) -> float: ...
    @property
    def l_q_max(self) -> float: ...
    @property
    def l_t_max(self) -> float: ...
    @property
    def stiffness_range(self) -> Tuple[float, float]: ...
    def force(self, d_q: _ArrayLike, l_q: _ArrayLike) -> Any: ...
    def stiffness(self, d_q: _ArrayLike, l_q: _ArrayLike) -> Any: ...
    def stiffness_l(self, d_q: _ArrayLike, l_q: _ArrayLike) -> Any: ...
    def estimate_force(self, d_q: _ArrayLike, l_q: _ArrayLike) -> Any: ...
    def estimate_error(
        self,
        d_q: _ArrayLike,
        l_q: _ArrayLike,
        motor_resolution: Optional[_Real] = None,
        handle_resolution: Optional[_Real] = None,
    ) -> Dict[str, Any]: ...
    def setpoints(self, x_e: _Real, k_q: _Real) -> Tuple[float, float]: ...
    def equilibrium(self, x1: _Real, x2: _Real, f_ext: _Real) -> Tuple[float, float, float]: ...

@final
class Simulator:
    def __new__(cls, baud: int = 1000000, patient: str = "reaching", realtime: bool = True, seed: int = 24301
    ) -> Self: ...
    @property
    def port(self) -> str: ...
    @property
    def baud(self) -> int: ...
    @property
    def realtime(self) -> bool: ...
    @property
    def closed(self) -> bool: ...
    def close(self) -> None: ...
    def __enter__(self) -> "Simulator": ...
    def __exit__(self, *_args: object) -> bool: ...

@final
class Linarm:
    def __new__(cls, port: _Path, baud: int = 1000000) -> Self: ...
    @property
    def port(self) -> str: ...
    @property
    def baud(self) -> int: ...
    @property
    def connected(self) -> bool: ...
    def close(self) -> None: ...
    def __enter__(self) -> "Linarm": ...
    def __exit__(self, *_args: object) -> bool: ...

@final
class Session:
    @property
    def t(self) -> _F:
        """Session time of each tick, shape (N,) [s]."""
    @property
    def x1(self) -> _F:
        """Motor carriage 1 (vertex V1) position at each tick, shape (N,) [m]; NaN on ticks without a state."""
    @property
    def x2(self) -> _F:
        """Motor carriage 2 (vertex V2) position at each tick, shape (N,) [m]; NaN on ticks without a state."""
    @property
    def x_m(self) -> _F:
        """Handle position x_m at each tick, shape (N,) [m]; NaN on ticks without a state."""
    @property
    def position(self) -> _F:
        """The handle position: the same values as `x_m`, shape (N,) [m]."""
    @property
    def x_ref(self) -> _F:
        """The exercise's reference position at each tick, shape (N,) [m]."""
    @property
    def force(self) -> _F:
        """Estimated external force on the handle f_m at each tick, shape (N,) [N]."""
    @property
    def stiffness(self) -> _F:
        """Stiffness rendered (after clamping), k_d of eq 7, at each tick, shape (N,) [N/m]."""
    @property
    def k_requested(self) -> _F:
        """Stiffness requested by the exercise at each tick, shape (N,) [N/m]."""
    @property
    def k_q(self) -> _F:
        """Mechanical stiffness targeted through the pretension, k_q, at each tick, shape (N,) [N/m]."""
    @property
    def k_c(self) -> _F:
        """Virtual series stiffness k_c (eq 7; 0 = pure damper) at each tick, shape (N,) [N/m]."""
    @property
    def rep(self) -> _F:
        """Current repetition at each tick, 1-based (0 before the start), as float64, shape (N,)."""
    @property
    def end(self) -> _SessionEnd:
        """How the session ended: "Completed", "TimeLimit", "Stopped" or "Faulted"."""
    @property
    def fault(self) -> str:
        """The fault that ended the session, as text; "" unless `end` is "Faulted"."""
    @property
    def reps(self) -> int:
        """Repetitions reached."""
    @property
    def duration(self) -> float:
        """Session time at the end [s]."""
    @property
    def ticks(self) -> int:
        """Control-loop ticks run."""
    @property
    def states(self) -> int:
        """Device states received."""
    @property
    def ticks_without_state(self) -> int:
        """Ticks without a new device state."""
    @property
    def nacks(self) -> int:
        """NACKs (refusals) received from the device, all reasons together."""
    @property
    def seq_gaps(self) -> int:
        """Sequence gaps seen in the device's frames (each one or more frames lost)."""
    @property
    def frames_lost(self) -> int:
        """Device frames lost in all sequence gaps."""
    @property
    def late_states(self) -> int:
        """States that arrived more than 1.5 state periods after the previous one."""
    @property
    def worst_state_age(self) -> float:
        """Longest time the host went without a new state [s]."""
    @property
    def link_error(self) -> str:
        """The link error behind a link fault, as the OS or the link said it; "" otherwise."""
    @property
    def max_force(self) -> float:
        """Largest |estimated force| on the handle [N]."""
    @property
    def missed_ticks(self) -> int:
        """Control-loop deadlines missed (ticks skipped after a stall)."""
    @property
    def period_error_p99(self) -> float:
        """99th percentile of the loop's period error [s]."""
    @property
    def period_error_max(self) -> float:
        """Largest period error of the loop [s]."""
    @property
    def lateness_max(self) -> float:
        """Largest wake-up lateness of the loop [s]."""
    @property
    def safety_trips(self) -> int:
        """Faults the host's safety supervisor tripped."""
    @property
    def position_clamps(self) -> int:
        """Ticks whose motor targets the safety supervisor clamped to the travel limits."""
    @property
    def rate_limits(self) -> int:
        """Ticks whose motor targets the safety supervisor rate limited."""
    @property
    def stiffness_clamped_ticks(self) -> int:
        """Ticks where the requested stiffness was clamped to what the mechanism can render."""
    @property
    def reach_clamped_ticks(self) -> int:
        """Ticks where the requested equilibrium was beyond the handle's reach."""
    @property
    def setpoints_sent(self) -> int:
        """Set-point mode: set-points written to the device (0 in TARGETS mode)."""
    @property
    def max_setpoint_gap(self) -> float:
        """Set-point mode: longest interval between two set-point writes [s]."""
    @property
    def fault_reports(self) -> int:
        """FAULT frames received from the device."""
    @property
    def log_path(self) -> str:
        """Path of the session log file; "" without `log`."""
    @property
    def kind(self) -> _ExerciseKind:
        """The exercise: "reaching" or "hand_to_mouth"."""
    @property
    def mode(self) -> _Mode:
        """The mode: "passive", "assistive", "resistive" or "corrective"."""
    def __reduce__(self) -> Tuple[Any, Tuple[bytes]]: ...
    @classmethod
    def _from_bytes(cls, data: bytes) -> Self: ...
    def to_dict(self) -> Dict[str, Any]: ...

def run_exercise(
    device: Union[Simulator, Linarm],
    kind: str = "reaching",
    mode: str = "assistive",
    stiffness: _Real = 200.0,
    reps: int = 3,
    log: Optional[_Path] = None,
    start: _Real = 0.33,
    goal: _Real = 0.48,
    t_move: _Real = 1.5,
    corridor: _Real = 0.02,
    state_watchdog: Optional[_Real] = None,
) -> Session: ...

def workspace_atlas_modes(
    robot: Robot,
    points: _ArrayLike,
    tangents: _ArrayLike,
    mode: str = "assistive",
    psi_count: int = 72,
    c_min: _Real = 0.01,
    c_max: _Real = 10.0,
    epsilon: _Real = 0.01,
    branch: int = 0,
    arm: Optional[_ArrayLike] = None,
    clearance: _Real = 0.05,
    threads: Optional[int] = None,
) -> Dict[str, Any]:
    """The mode atlas of `points` × `tangents` (see `pyvsrehab.atlas`): per point and tangent τ the ψ
    of a uniform grid of `psi_count` with the best certified mode ratio (Nelson §5; the lowest for
    "assistive"/"resistive", the highest for "corrective"/"passive") among those clear of `arm`, and
    its practical c, clearance, cond(J) (GIL released; `threads` rayon workers, None = all cores).
    τ and −τ give the same result (each tangent is reported in a canonical sign).

    Args:
        robot: the Robot.
        points: task points, shape (N, 3) [m]; N·T ≤ MAX_ROWS.
        tangents: path directions, shape (T, 3), non-zero (any length); T ≤ 10000.
        mode: "assistive", "resistive", "corrective" or "passive".
        psi_count: ψ grid size over [−π, π), 1..=100000.
        c_min: lower compliance bound [rad/(N·m)].
        c_max: upper compliance bound [rad/(N·m)].
        epsilon: ε of the practical c at the chosen ψ.
        branch: IK branch 0–3.
        arm: None or the patient's arm, a polyline (M, 3) [m], M ≥ 2.
        clearance: smallest admissible robot–arm clearance [m].
        threads: None or ≥ 1.

    Returns:
        dict: "status" (N lists of T str: "ok", "unreachable", "no-admissible-psi"), "solve" (N
        lists of T str: the mode solve's status at ψ, "relaxed" when τ could not be kept a
        principal axis), "psi", "ratio_star", "ratio", "deflection", "clearance", "cond_j" (N, T),
        "c" (N, T, 4), "admissible" (N, T) int, "tangents" (T, 3) the unit tangents in their
        canonical sign — NaN where the status is not "ok".

    Raises:
        InputError: wrong shape or type, N·T too large, branch not 0–3.
        ShapingError: unknown mode, bad options (psi_count, clearance, threads, bounds, tangents),
            a non-finite point, a zero or non-finite tangent."""

def vsm_design_sweep(
    designs: _ArrayLike,
    c: _Real = 10.0,
    dl_samples: int = 13,
    prbm_error: bool = True,
    threads: Optional[int] = None,
) -> Dict[str, Any]:
    """The VSM design sweep (see `pyvsrehab.design_sweep`): per design row (L_b, φ, EI, r, dl_min,
    dl_max) of Nelson's belt–idler–beam VSM (§6–7) with pulley half spacing `c`, over
    `dl_samples` carriage positions of its window: the joint stiffness range dτ/dΔ, K_app (eq 39),
    the worst lead-screw load, and the PRBM's error against the exact elastica (GIL released;
    `threads` rayon workers, None = all cores).

    Args:
        designs: shape (N, 6), rows (l_b [m], phi [rad], ei [N·m²], pulley_radius [m], dl_min [m],
            dl_max [m]); N ≤ MAX_ROWS.
        c: pulley half spacing [m].
        dl_samples: carriage positions per design, 2..=100000.
        prbm_error: also solve the exact elastica (the two error columns; else NaN).
        threads: None or ≥ 1.

    Returns:
        dict of (N,) arrays: "l_b", "phi", "ei", "pulley_radius", "dl_min", "dl_max" (the designs),
        "valid_samples", "exact_samples" (int), "joint_k_min", "joint_k_max" [N·m/rad],
        "k_app_min", "k_app_max" [N·m], "max_screw_load" [N], "max_screw_load_ratio",
        "max_beam_angle_ratio", "prbm_stiffness_error", "prbm_force_error" (max relative errors of
        dτ/dΔ and of the tip force against the exact elastica over the valid positions) — NaN where
        a design has no valid position.

    Raises:
        InputError: wrong shape or type, N too large, threads 0.
        VsmError: a design or option the model refuses (the message names the row), before any work."""
