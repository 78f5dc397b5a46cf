"""Type stubs of the native core ``kinecal._core``. Use the ``kinecal`` package; these are its building blocks.

All arrays are float64, SI units (metres, radians); joints are (n, J) C-contiguous arrays.

The batch kinematics of ``Robot`` run batches of 2048 or more configurations (``identification_jacobian``,
``joint_jacobian``; 16384 for ``fk`` and ``positions``) in parallel chunks on rayon's global thread pool, whose size
is the ``RAYON_NUM_THREADS`` environment variable (read once, at the first parallel call) or else the number of CPUs
available to the process; results are bit-identical to a serial run. Smaller batches run on the calling thread.
"""

from collections.abc import Callable
from typing import Literal, final, overload

import numpy as np
import numpy.typing as npt

__all__ = [
    "__version__",
    "Robot",
    "builtin_robots",
    "identify",
    "residual_stats",
    "measurement_kinds",
    "check_measurement_values",
    "Identification",
    "Identifiability",
    "Direction",
    "Dropped",
    "ResidualStats",
    "NormStats",
    "ParameterTable",
    "Repeats",
    "Registration",
    "register_frames",
    "read_csv_body",
    "IkBatch",
    "ik",
    "Compensation",
    "compensate",
    "ProbeConfigurations",
    "probe_configurations",
    "DeltaRobot",
    "DeltaMeasurements",
    "DeltaFactors",
    "builtin_delta_robots",
    "delta_calibrate",
    "delta_pose_errors",
    "delta_fit_factors",
    "delta_reproduction",
    "delta_paper_noise",
    "urdf_robot",
    "write_urdf",
    "robot_to_urdf",
    "robot_to_mdh",
    "urdf_link_form",
    "urdf_link_form_robot",
    "urdf_with_mdh_kinematics",
    "Pool",
    "Indices",
    "StartReport",
    "Selection",
    "DetmaxProgress",
    "design_indices",
    "detmax",
    "random_selection",
]

__version__: str

_F = npt.NDArray[np.float64]

@final
class Robot:
    """A serial robot model (immutable)."""

    @staticmethod
    def from_toml(path: str) -> Robot:
        """Read a TOML robot file."""

    @staticmethod
    def from_toml_str(text: str, name: str = "<string>") -> Robot:
        """Parse a TOML robot description."""

    @staticmethod
    def builtin(name: str) -> Robot:
        """A built-in robot by name."""

    @staticmethod
    def from_links(
        name: str,
        convention: str,
        a: list[float],
        alpha: list[float],
        d: list[float],
        theta: list[float],
        beta: list[float | None],
        joint_types: list[str],
        gain: list[float],
        lower: list[float | None],
        upper: list[float | None],
        base: list[float] | None,
        tool: list[float] | None,
    ) -> Robot:
        """Build from per-link lists (SI); base/tool are (x, y, z, rz, ry, rx)."""

    @property
    def name(self) -> str: ...
    @property
    def convention(self) -> str: ...
    @property
    def description(self) -> str | None: ...
    @property
    def source(self) -> str | None: ...
    @property
    def n_joints(self) -> int: ...
    @property
    def n_links(self) -> int: ...
    @property
    def joint_types(self) -> list[str]: ...
    @property
    def joint_limits(self) -> _F:
        """(J, 2), NaN where unknown."""

    @property
    def parameters(self) -> ParameterTable:
        """The parameters: names, units, nominal and current values, identify flags."""

    @property
    def identify_source(self) -> str:
        """Where the identify flags come from, in words."""

    @property
    def has_base(self) -> bool: ...
    @property
    def has_tool(self) -> bool: ...
    def select(self, patterns: list[str]) -> list[int]: ...
    def with_values(self, values: _F) -> Robot:
        """values: (m,)."""

    def with_identify(self, indices: list[int], source: str | None = None) -> Robot: ...
    def values_as_nominal(self) -> Robot: ...
    def with_payload(self, mass: float | None, com: list[float] | None) -> Robot:
        """Another payload (mass kg, com (x, y, z) m in the flange frame); both None: none."""

    @property
    def payload(self) -> tuple[float, tuple[float, float, float]] | None: ...
    def gravity_torques(self, joints: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """Static holding torques (N·m), joints (n, J) → (n, J)."""

    def with_frames(self, base: list[float] | None, tool: list[float] | None) -> Robot:
        """New base/tool frames (x, y, z, rz, ry, rx), SI; None removes one."""

    def to_toml(self, length: str = "mm", angle: str = "deg") -> str: ...
    def fk(self, joints: _F, base: bool = True, tool: bool = True) -> _F:
        """joints (n, J) -> poses (n, 4, 4)."""

    def positions(self, joints: _F, base: bool = True, tool: bool = True) -> _F:
        """joints (n, J) -> positions (n, 3)."""

    @overload
    def identification_jacobian(
        self,
        joints: _F,
        columns: list[int],
        kind: str = "position",
        base: bool = True,
        tool: bool = True,
        poses: Literal[True] = True,
    ) -> tuple[_F, _F]:
        """joints (n, J) -> (jac (r·n, m), poses (n, 4, 4)), r = 3 (position) or 6 (pose)."""

    @overload
    def identification_jacobian(
        self,
        joints: _F,
        columns: list[int],
        kind: str = "position",
        base: bool = True,
        tool: bool = True,
        *,
        poses: Literal[False],
    ) -> tuple[_F, None]:
        """joints (n, J) -> (jac (r·n, m), None): the poses are not computed."""

    @overload
    def identification_jacobian(
        self,
        joints: _F,
        columns: list[int],
        kind: str = "position",
        base: bool = True,
        tool: bool = True,
        poses: bool = True,
    ) -> tuple[_F, _F | None]:
        """joints (n, J) -> (jac (r·n, m), poses (n, 4, 4) if ``poses`` else None)."""

    def joint_jacobian(self, joints: _F, base: bool = True, tool: bool = True) -> _F:
        """joints (n, J) -> (n, 6, J)."""

def builtin_robots() -> list[tuple[str, str]]:
    """(name, description) of every built-in robot."""

def check_measurement_values(kind: str, points: _F, quaternions: _F | None, sigma: _F | None) -> None:
    """The value checks that need no robot: finite points (n, 3), unit quaternions (n, 4), positive sigma (n,);
    a DataError carries the 0-based ``row``."""

def measurement_kinds() -> list[str]:
    """The measurement kinds: "position", "pose", "target", "relative"."""

@final
class NormStats:
    """Mean, RMS, max and sample standard deviation of per-point error norms (m or rad)."""

    @property
    def n(self) -> int: ...
    @property
    def mean(self) -> float: ...
    @property
    def rms(self) -> float: ...
    @property
    def max(self) -> float: ...
    @property
    def std(self) -> float: ...

@final
class ResidualStats:
    """Residual statistics of a model on a data set."""

    @property
    def n_points(self) -> int: ...
    @property
    def position(self) -> NormStats | None:
        """Position-error norms (m), if the data have positions."""

    @property
    def orientation(self) -> NormStats | None:
        """Orientation-error norms (rad), if the data have orientations."""

    @property
    def other(self) -> NormStats | None: ...
    @property
    def weighted_norm(self) -> float: ...

@final
class Direction:
    """A direction in parameter space (right singular vector of the column-scaled Jacobian), in names."""

    @property
    def singular_value(self) -> float: ...
    @property
    def terms(self) -> list[tuple[str, float]]:
        """(name, coefficient in parameter units), largest first; the leading coefficient is 1."""

    @property
    def description(self) -> str: ...
    @property
    def scaled(self) -> _F:
        """(m,) unit singular vector, scaled coordinates."""

    @property
    def physical(self) -> _F:
        """(m,) the direction in parameter units, leading entry +1."""

@final
class Dropped:
    """A parameter left out of the base set and what it is (nearly) a combination of."""

    @property
    def name(self) -> str: ...
    @property
    def zero_column(self) -> bool: ...
    @property
    def combination(self) -> list[tuple[str, float]]: ...
    @property
    def fit_residual(self) -> float: ...
    @property
    def description(self) -> str: ...

@final
class Identifiability:
    """What the data determine: SVD and pivoted QR of the column-scaled identification Jacobian."""

    @property
    def parameter_names(self) -> list[str]: ...
    @property
    def column_scale(self) -> _F:
        """(m,) weighted column norms (0 for a structurally zero column)."""

    @property
    def singular_values(self) -> _F:
        """(m,) singular values of the column-scaled Jacobian, descending."""

    @property
    def condition_number(self) -> float: ...
    @property
    def condition_number_identifiable(self) -> float: ...
    @property
    def threshold(self) -> float: ...
    @property
    def threshold_rule(self) -> str:
        """The rule: "relative", "absolute" or "hayes"."""

    @property
    def threshold_tolerance(self) -> float | None: ...
    @property
    def rank(self) -> int: ...
    @property
    def n_params(self) -> int: ...
    @property
    def n_equations(self) -> int: ...
    @property
    def null_directions(self) -> list[Direction]: ...
    @property
    def weak_directions(self) -> list[Direction]: ...
    @property
    def base_parameters(self) -> list[str]: ...
    @property
    def dropped(self) -> list[Dropped]: ...
    @property
    def null_component(self) -> _F:
        """(m,) projection of each parameter onto the null space (0 identifiable … 1 not at all)."""

    @property
    def full_rank(self) -> bool: ...
    def combinations(self) -> list[str]: ...

@final
class ParameterTable:
    """Named parameters: names, SI units, nominal and current values, identify flags."""

    @property
    def names(self) -> list[str]: ...
    @property
    def units(self) -> list[str]: ...
    @property
    def nominal(self) -> _F: ...
    @property
    def values(self) -> _F: ...
    @property
    def identify(self) -> list[bool]: ...
    def index(self, name: str) -> int:
        """Index of a parameter; UnknownParameterError if there is none."""

    def __len__(self) -> int: ...
    def __contains__(self, key: str, /) -> bool: ...

@final
class Repeats:
    """How repeated configurations were averaged before the fit."""

    @property
    def rows(self) -> int: ...
    @property
    def configurations(self) -> int: ...
    @property
    def max_repeats(self) -> int: ...
    @property
    def repeatability(self) -> float:
        """Pooled standard deviation of the repeats about their means, per coordinate (m)."""

@final
class Identification:
    """The result of an identification."""

    @property
    def x(self) -> _F:
        """(p,) all model parameter values (robot's first, then the model's own)."""

    @property
    def parameters(self) -> ParameterTable: ...
    @property
    def initial(self) -> _F: ...
    @property
    def std(self) -> _F:
        """(p,) standard errors, NaN where not available."""

    @property
    def identifiable(self) -> list[bool]: ...
    @property
    def at_bound(self) -> list[bool]: ...
    @property
    def free(self) -> list[str]: ...
    @property
    def covariance(self) -> _F:
        """(k, k) covariance of the free parameters."""

    @property
    def correlation(self) -> _F: ...
    @property
    def sigma2(self) -> float: ...
    @property
    def dof(self) -> int: ...
    @property
    def before(self) -> Identifiability: ...
    @property
    def after(self) -> Identifiability: ...
    @property
    def residuals_before(self) -> ResidualStats: ...
    @property
    def residuals_after(self) -> ResidualStats: ...
    @property
    def iterations(self) -> int: ...
    @property
    def reweightings(self) -> int: ...
    @property
    def convergence(self) -> str: ...
    @property
    def fully_identified(self) -> bool: ...
    @property
    def unidentifiable(self) -> list[str]: ...
    @property
    def message(self) -> str: ...
    @property
    def method(self) -> str: ...
    @property
    def loss(self) -> str: ...
    @property
    def weights(self) -> _F: ...
    @property
    def residuals(self) -> _F: ...
    @property
    def robust_scale(self) -> float: ...
    @property
    def outliers(self) -> list[int]: ...
    @property
    def active_bounds(self) -> list[str]: ...
    @property
    def data_rows(self) -> list[int]:
        """For each point of the fit, the 0-based data row it came from."""

    @property
    def repeats(self) -> Repeats | None: ...
    @property
    def jac(self) -> _F | None: ...
    def combination_std(self, coefficients: list[tuple[str, float]]) -> float | None: ...

@final
class Registration:
    """The rigid transform b ≈ R·a + t between two frames."""

    @property
    def rotation(self) -> _F:
        """(3, 3)."""

    @property
    def translation(self) -> _F:
        """(3,)."""

    @property
    def frame(self) -> _F:
        """(6,) x, y, z, rz, ry, rx (xyz + ZYX Euler)."""

    @property
    def residuals(self) -> _F: ...
    @property
    def rms(self) -> float: ...
    @property
    def max(self) -> float: ...
    @property
    def conditioning(self) -> float: ...
    def apply(self, points: _F) -> _F:
        """(n, 3) → (n, 3)."""

def register_frames(a: _F, b: _F, weights: _F | None = None) -> Registration:
    """Least-squares rigid transform from points a (n, 3) onto b (n, 3)."""

def identify(
    robot: Robot,
    kind: str,
    joints: _F,
    points: _F,
    quaternions: _F | None,
    pairs: list[tuple[int, int]],
    targets: list[int],
    target_xyz: _F,
    target_names: list[str],
    sigma: _F | None,
    *,
    point_of_row: list[int] = ...,
    point_names: list[str] = ...,
    point_offsets: _F | None = None,
    distances: list[tuple[int, int, float]] = ...,
    planes: _F | None = None,
    unknown_planes: bool = False,
    method: str = "lm",
    subspace: bool = False,
    rank_rtol: float | None = None,
    hayes_threshold: bool = False,
    loss: str = "squared",
    huber_k: float = 1.5,
    bounds: list[tuple[str, float]] | None = None,
    damping: float = 1e-6,
    toward_nominal: bool = False,
    free: list[str] | None = None,
    sigma_position: float | None = None,
    sigma_orientation: float | None = None,
    max_iterations: int = 100,
    return_jacobian: bool = False,
    repeats: str = "average",
) -> Identification:
    """Identify the robot's parameters from measurement arrays (n rows; points (n, 3) or pairs × 3 for relative
    data; quaternions (n, 4); target_xyz (k, 3); sigma (n,))."""

def residual_stats(
    robot: Robot,
    kind: str,
    joints: _F,
    points: _F,
    quaternions: _F | None,
    pairs: list[tuple[int, int]],
    targets: list[int],
    target_xyz: _F,
    target_names: list[str],
    sigma: _F | None,
    *,
    point_of_row: list[int] = ...,
    point_names: list[str] = ...,
    point_offsets: _F | None = None,
    distances: list[tuple[int, int, float]] = ...,
    planes: _F | None = None,
    unknown_planes: bool = False,
) -> ResidualStats:
    """Residual statistics of the robot on measurement arrays."""

def read_csv_body(
    data: bytes,
    offset: int,
    first_line: int,
    names: list[str],
    roles: list[str],
    source: str,
    delimiter: str = ",",
    allow_unterminated: bool = False,
    blocks: list[list[tuple[int, float]]] | None = None,
) -> tuple[list[_F], list[list[str]], npt.NDArray[np.int64], bool]:
    """The rows of ``data[offset:]``, a CSV body whose first byte is on file line ``first_line``, one role per column
    (``number``, ``number_or_blank``, ``text``, ``unique_text``, ``ignore``; ``names`` for messages), number cells
    gathered into ``blocks`` of ``(column, scale)`` (default: one block of every number column, unscaled): one (n, k)
    array per block (values × scales), the text columns, the file line of each row, and whether the last line lacked
    its line end.

    Raises ``DataError`` naming ``source``, the line and the column (also as the exception's ``line`` and
    ``column`` attributes) for anything that cannot be read exactly (docs/ingestion.md)."""

# ---------------------------------------------------------------- inverse kinematics (docs/conventions.md)
@final
class IkBatch:
    """Solutions of n poses: read-only arrays."""
    @property
    def joints(self) -> _F:
        """(n, k, J) solutions, rad (m for prismatic joints); NaN past ``count[i]``."""
    @property
    def count(self) -> npt.NDArray[np.int64]:
        """(n,) solutions written per pose."""
    @property
    def flags(self) -> npt.NDArray[np.uint8]:
        """(n, k) bits 0–2 configuration, 8 singular, 16 no configuration, 128 empty."""
    @property
    def status(self) -> list[str]:
        """Per pose: solved, truncated, unreachable, outside_limits, singular, not_converged or error."""
    @property
    def messages(self) -> list[str]:
        """Per pose: "" when solved, else the reason."""
    @property
    def method(self) -> str:
        """closed_form, seeded_numerical or numerical."""

def ik(
    robot: Robot,
    poses: _F,
    mode: str = "all",
    method: str = "auto",
    seed_robot: Robot | None = None,
    reference: _F | None = None,
    seeds: _F | None = None,
    position_only: bool = False,
    limits: bool = True,
    turns: str = "nearest",
    tolerance: tuple[float, float] = ...,  # (1e-10, 1e-10): m, rad
    max_iterations: int = 100,
    max_solutions: int | None = None,
    reject_singular: bool = False,
    singular_tolerance: float = 1e-6,
) -> IkBatch:
    """Batch inverse kinematics: poses (n, 16) row-major 4 × 4; reference (J,) or (n, J); seeds (k, J) or
    (n, k, J)."""

@final
class Compensation:
    """Compensation of n targets: read-only arrays."""
    @property
    def joints(self) -> _F:
        """(n, J) calibrated joints."""
    @property
    def nominal_joints(self) -> _F:
        """(n, J) nominal joints."""
    @property
    def fake_targets(self) -> _F:
        """(n, 4, 4)."""
    @property
    def position_shift(self) -> _F:
        """(n,) m."""
    @property
    def rotation_shift(self) -> _F:
        """(n,) rad."""
    @property
    def status(self) -> list[str]:
        """Per target: ok, unreachable, outside_limits, singular, not_converged or error."""
    @property
    def messages(self) -> list[str]: ...

def compensate(
    nominal: Robot,
    calibrated: Robot,
    poses: _F,
    approach: _F | None = None,
    selection: str = "nearest",
    reference: _F | None = None,
    configuration: int | None = None,
    limits: bool = True,
    tolerance: tuple[float, float] = ...,  # (1e-10, 1e-10): m, rad
    max_iterations: int = 100,
) -> Compensation:
    """Fake targets and calibrated joints: poses (n, 16); approach (n, J); reference (1, J) or (n, J)."""

@final
class ProbeConfigurations:
    """Configurations that put the TCP on a point: read-only arrays (m rows)."""
    def __len__(self) -> int: ...
    @property
    def joints(self) -> _F:
        """(m, J) rad."""
    @property
    def direction_index(self) -> npt.NDArray[np.int64]:
        """(m,) 0-based."""
    @property
    def directions(self) -> _F:
        """(m, 3) TCP z axes, world frame."""
    @property
    def rotations(self) -> _F:
        """(m,) rad."""
    @property
    def configuration(self) -> npt.NDArray[np.int8]:
        """(m,) 0–7, −1 unknown."""
    @property
    def sigma_min(self) -> _F:
        """(m,) smallest singular value of the scaled joint Jacobian."""

def probe_configurations(
    robot: Robot,
    point: tuple[float, float, float],
    directions: int = 100,
    rotations: int = 4,
    axis: tuple[float, float, float] = ...,  # (0.0, 0.0, -1.0)
    cone: float = ...,
    min_singular_value: float = 0.05,
    length_scale: float = 1.0,
    seed: int = 0,
    limits: bool = True,
    reference: list[float] | None = None,
    seed_robot: Robot | None = None,
) -> ProbeConfigurations:
    """Probe configurations of a point (world frame, m); cone in rad."""

# ------------------------------------------------------------------------------------------------ Delta robot
_B = npt.NDArray[np.bool_]

@final
class DeltaRobot:
    """A Delta robot model (Vischer & Clavel 1998 model 24 or 54): parameters chain-major, SI units. Immutable."""

    @staticmethod
    def from_toml(path: str) -> DeltaRobot: ...
    @staticmethod
    def from_toml_str(text: str, name: str = "<string>") -> DeltaRobot: ...
    @staticmethod
    def builtin(name: str) -> DeltaRobot: ...
    @property
    def name(self) -> str: ...
    @property
    def model(self) -> int:
        """24 or 54."""
    @property
    def description(self) -> str | None: ...
    @property
    def source(self) -> str | None: ...
    @property
    def parameters(self) -> ParameterTable: ...
    def select(self, patterns: list[str]) -> list[int]: ...
    def with_values(self, values: _F) -> DeltaRobot: ...
    def with_identify(self, indices: list[int]) -> DeltaRobot: ...
    def values_as_nominal(self) -> DeltaRobot: ...
    def to_model24(self) -> DeltaRobot: ...
    def to_model54(self, p2: DeltaRobot) -> DeltaRobot: ...
    def with_name(self, name: str) -> DeltaRobot: ...
    def to_toml(self, length: str = "mm", angle: str = "deg") -> str: ...
    def fk(
        self,
        motors: _F,
        *,
        poses: bool,
        assembly: str,
        method: str,
        tolerance: float | None = None,
        max_iterations: int | None = None,
        half_steps: int | None = None,
        steps: int | None = None,
        raise_errors: bool = True,
    ) -> tuple[_F, _B]:
        """motors (n, 3) rad → (positions (n, 3) or poses (n, 4, 4) m, ok (n,))."""
    def ik(
        self,
        positions: _F,
        *,
        branch: str,
        tolerance: float | None = None,
        max_iterations: int | None = None,
        return_poses: bool = False,
        raise_errors: bool = True,
    ) -> tuple[_F, _B, _F | None]:
        """positions (n, 3) m → (motors (n, 3) rad, ok (n,), poses (n, 4, 4) or None)."""
    def ik_poses(
        self,
        poses: _F,
        *,
        branch: str,
        rotation_tolerance: float,
        tolerance: float | None = None,
        max_iterations: int | None = None,
        return_poses: bool = False,
        raise_errors: bool = True,
    ) -> tuple[_F, _B, _F | None]:
        """poses (n, 4, 4) → (motors (n, 3) rad, ok (n,), poses (n, 4, 4) or None)."""

@final
class DeltaMeasurements:
    """Delta measurements (SI): motors (n, 3) rad, positions (n, 3) m, optional orientations."""

    def __new__(
        cls, motors: _F, positions: _F, quaternions: _F | None = None, rotations: _F | None = None
    ) -> DeltaMeasurements: ...
    def __len__(self) -> int: ...
    @property
    def motors(self) -> _F:
        """(n, 3) rad."""
    @property
    def positions(self) -> _F:
        """(n, 3) m."""
    @property
    def rotations(self) -> _F | None:
        """(n, 3, 3)."""
    @property
    def quaternions(self) -> _F | None:
        """(n, 4) (w, x, y, z), w ≥ 0."""
    @property
    def has_orientations(self) -> bool: ...
    def select(self, rows: list[int]) -> DeltaMeasurements: ...

@final
class DeltaFactors:
    """The semiparametric model: 12 linear factors per chain."""

    @property
    def factors(self) -> _F:
        """(3, 12), dimensionless."""
    @property
    def scale(self) -> float: ...
    @property
    def singular_values(self) -> list[_F]: ...
    @property
    def rms_residual(self) -> _F:
        """(3,)."""
    def fk(self, motors: _F, assembly: str = "below") -> _F:
        """motors (n, 3) rad → positions (n, 3) m."""
    def ik(self, positions: _F, branch: str = "out") -> _F:
        """positions (n, 3) m → motors (n, 3) rad."""

def builtin_delta_robots() -> list[tuple[str, str]]: ...
def delta_calibrate(
    robot: DeltaRobot,
    data: DeltaMeasurements,
    *,
    method: str,
    noise: tuple[float, float, float] | None = None,
    assembly: str = "below",
    solver: str = "lm",
    subspace: bool = False,
    rank_rtol: float | None = None,
    loss: str = "squared",
    huber_k: float = 1.5,
    bounds: list[tuple[str, float]] | None = None,
    damping: float = 1e-6,
    toward_nominal: bool = False,
    free: list[str] | None = None,
    max_iterations: int = 100,
    return_jacobian: bool = False,
) -> tuple[Identification, DeltaRobot, DeltaFactors | None]:
    """(identification, calibrated robot, semiparametric factors or None)."""

def delta_pose_errors(robot: DeltaRobot, data: DeltaMeasurements, *, assembly: str = "below") -> ResidualStats: ...
def delta_fit_factors(data: DeltaMeasurements, *, noise: tuple[float, float, float] | None = None) -> DeltaFactors: ...
def delta_reproduction(seed: int = 1998) -> str: ...
def delta_paper_noise() -> tuple[float, float, float]:
    """(position m, orientation rad, motor rad)."""

def urdf_robot(path: str, base_link: str, tip_link: str) -> Robot:
    """The serial chain from ``base_link`` to ``tip_link`` of the URDF file at ``path`` (URDF link form)."""

def write_urdf(robot: Robot, original: str, base_link: str, tip_link: str) -> str:
    """The text of the URDF file ``original`` with the chain set to ``robot``'s values (changed numbers only)."""

def robot_to_urdf(robot: Robot) -> str:
    """A new URDF text for any robot (links ``world``/``base_link`` … ``tip_link``)."""

def robot_to_mdh(robot: Robot) -> Robot:
    """The exact modified-DH (Hayati β) equivalent of any robot, with base and tool frames."""

def urdf_link_form(robot: Robot) -> str:
    """The URDF link-form document (TOML) of a URDF robot."""

def urdf_link_form_robot(text: str, name: str) -> Robot:
    """The robot of a URDF link-form document; ``name`` labels it in error messages."""

def urdf_with_mdh_kinematics(robot: Robot, mdh: Robot) -> Robot:
    """The URDF robot with the kinematics of ``mdh``, a changed copy of its MDH form."""

# ----------------------------------------------------------------------------- configuration selection (kinecal.design)
@final
class Pool:
    """N candidate configurations: blocks of σ-weighted identification-Jacobian rows (Σr_i, m), column-scaled."""

    def __new__(
        cls,
        rows: _F,
        block_rows: list[int],
        *,
        scaling: str = "rms",
        scales: list[float] | None = None,
        groups: list[int] | None = None,
        joints: _F | None = None,
        must_include: list[int] | None = None,
        names: list[str] | None = None,
        keep: list[bool] | None = None,
    ) -> Pool:
        """rows (Σr_i, m); block_rows [r] or one count per candidate; joints (N, dof); keep (N,)."""
    def with_must_include(self, must_include: list[int]) -> Pool: ...
    def __len__(self) -> int: ...
    @property
    def n_params(self) -> int: ...
    @property
    def max_rows(self) -> int: ...
    @property
    def block_rows(self) -> list[int]: ...
    @property
    def scale(self) -> _F:
        """(m,) column scales."""
    @property
    def scaling(self) -> str: ...
    @property
    def groups(self) -> list[int] | None: ...
    @property
    def n_groups(self) -> int: ...
    @property
    def joints(self) -> _F | None:
        """(N, dof)."""
    @property
    def must_include(self) -> list[int]: ...
    @property
    def origin(self) -> list[int]: ...
    @property
    def names(self) -> list[str] | None: ...

@final
class Indices:
    """Observability indices O1–O5 of one set of configurations."""

    @property
    def o1(self) -> float: ...
    @property
    def o2(self) -> float: ...
    @property
    def o3(self) -> float: ...
    @property
    def o4(self) -> float: ...
    @property
    def o5(self) -> float: ...
    @property
    def log_det(self) -> float: ...
    @property
    def singular_values(self) -> _F:
        """(m,) descending."""
    @property
    def n_configurations(self) -> int: ...

@final
class StartReport:
    """The outcome of one DETMAX start."""

    @property
    def selected(self) -> list[int]: ...
    @property
    def objective(self) -> float: ...
    @property
    def moves(self) -> int: ...
    @property
    def excursions(self) -> int: ...
    @property
    def sweeps(self) -> int: ...
    @property
    def refactors(self) -> int: ...
    @property
    def converged(self) -> bool: ...

@final
class Selection:
    """A DETMAX selection."""

    @property
    def selected(self) -> list[int]: ...
    @property
    def origin(self) -> list[int]: ...
    @property
    def indices(self) -> Indices: ...
    @property
    def objective(self) -> str: ...
    @property
    def best_start(self) -> int: ...
    @property
    def starts(self) -> list[StartReport]: ...
    @property
    def seconds(self) -> float: ...

@final
class DetmaxProgress:
    """Progress of one DETMAX start, passed to a progress callback."""

    @property
    def start(self) -> int: ...
    @property
    def starts(self) -> int: ...
    @property
    def finished(self) -> int: ...
    @property
    def moves(self) -> int: ...
    @property
    def excursions(self) -> int: ...
    @property
    def objective(self) -> float: ...

def design_indices(pool: Pool, selection: list[int]) -> Indices:
    """Exact O1–O5 of the candidates `selection`."""

def random_selection(
    pool: Pool,
    n: int,
    *,
    per_group: int | None = None,
    quotas: list[int] | None = None,
    min_distance: float | None = None,
    seed: int = 0,
) -> list[int]:
    """A random admissible selection of n candidates, sorted."""

def detmax(
    pool: Pool,
    n: int,
    *,
    objective: str = "O1",
    per_group: int | None = None,
    quotas: list[int] | None = None,
    min_distance: float | None = None,
    starts: int | None = None,
    seed: int = 0,
    start: str = "random",
    max_excursion: int = 4,
    max_moves: int = 1_000_000,
    refactor_every: int = 128,
    screen: int = 64,
    progress: Callable[[DetmaxProgress], object] | None = None,
    poll_interval: float = 0.1,
) -> Selection:
    """DETMAX (Mitchell 1974) selection of n candidates."""
