"""Type stubs of the native core ``kinecal._core``. Use the ``kinecal`` package; these are its building blocks.

All arrays are float64, SI units (metres, radians); joints are (n, J) C-contiguous arrays.

The batch kinematics of ``Robot`` run batches of 2048 or more configurations (``identification_jacobian``,
``joint_jacobian``; 16384 for ``fk`` and ``positions``) in parallel chunks on rayon's global thread pool, whose size
is the ``RAYON_NUM_THREADS`` environment variable (read once, at the first parallel call) or else the number of CPUs
available to the process; results are bit-identical to a serial run. Smaller batches run on the calling thread.
"""

from typing import Any, Literal, final, overload

import numpy as np
import numpy.typing as npt

__all__ = ["__version__", "Robot", "builtin_robots", "identify", "residual_stats"]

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
    def parameter_names(self) -> list[str]: ...
    @property
    def parameter_units(self) -> list[str]: ...
    @property
    def values(self) -> _F:
        """(m,) current values."""

    @property
    def nominal(self) -> _F:
        """(m,) nominal values."""

    @property
    def identify_mask(self) -> list[bool]: ...
    @property
    def has_base(self) -> bool: ...
    @property
    def has_tool(self) -> bool: ...
    def select(self, patterns: list[str]) -> list[int]: ...
    def with_values(self, values: _F) -> Robot:
        """values: (m,)."""

    def with_identify(self, indices: list[int]) -> Robot: ...
    def values_as_nominal(self) -> Robot: ...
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

def identify(
    robot: Robot,
    kind: str,
    joints: _F,
    points: _F,
    poses: _F | None,
    pairs: list[tuple[int, int]],
    targets: list[int],
    target_xyz: _F,
    sigma: _F | None,
    *,
    method: str = "lm",
    subspace: bool = False,
    rank_rtol: float | None = None,
    hayes_threshold: bool = False,
    loss: str = "squared",
    huber_k: float = 1.5,
    bounds: _F | None = None,
    damping: float = 1e-6,
    toward_nominal: bool = False,
    free: list[int] | None = None,
    sigma_position: float | None = None,
    sigma_orientation: float | None = None,
    max_iterations: int = 100,
    return_jacobian: bool = False,
) -> dict[str, Any]:
    """Identify parameters. joints (n, J); points (n, 3) (positions, or (p, 3) displacements for `pairs`); poses
    (n, 16) row-major 4 × 4 for kind "pose"; target_xyz (k, 3); sigma (n,). Returns a dict (kinecal/calibration.py)."""

def residual_stats(
    robot: Robot,
    kind: str,
    joints: _F,
    points: _F,
    poses: _F | None,
    pairs: list[tuple[int, int]],
    targets: list[int],
    target_xyz: _F,
    sigma: _F | None,
) -> dict[str, Any]:
    """Residual statistics (per-point error norms) of the robot on measurements."""
