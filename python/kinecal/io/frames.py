"""Named frames: derive the rigid transform between two frames from reference points measured in both (with
:func:`kinecal.register_frames`, the registration routine the calibration start uses) and apply it to measurements.

>>> import numpy as np
>>> from kinecal.io.frames import derive_transform
>>> ref = {"b1": [0, 0, 0], "b2": [1, 0, 0], "b3": [0, 1, 0], "b4": [0, 0, 1.0]}
>>> world = {k: np.array(v) + [0.5, 0, 0] for k, v in ref.items()}
>>> t = derive_transform(ref, world, "tracker", "world")
>>> bool(t.rms < 1e-12), t.from_frame, t.to_frame
(True, 'tracker', 'world')
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace

import numpy as np
import numpy.typing as npt

from .._convert import as_float_array
from ..exceptions import DataError
from ..frames import Registration, register_frames
from .measurements import Measurements

__all__ = ["FrameTransform", "derive_transform"]

F = npt.NDArray[np.float64]


@dataclass(frozen=True)
class FrameTransform:
    """``to ≈ R·from + t`` between two named frames, with the reference points' residuals."""

    from_frame: str
    to_frame: str
    registration: Registration
    names: list[str]
    """The reference points used (names, or ``"0"``, ``"1"`` … for arrays)."""

    @property
    def rms(self) -> float:
        return float(self.registration.rms)

    @property
    def residuals(self) -> dict[str, float]:
        """Residual distance (m) of every reference point."""
        return dict(zip(self.names, np.asarray(self.registration.residuals).tolist(), strict=True))

    def apply_points(self, points: npt.ArrayLike) -> F:
        return np.asarray(self.registration.apply(as_float_array(points, "points")))

    def apply(self, data: Measurements) -> Measurements:
        """``data`` expressed in ``to_frame`` (points, and orientations of pose data); :class:`DataError` if ``data``
        is not in ``from_frame``. Relative displacements are rotated only."""
        if data.frame != self.from_frame:
            raise DataError(
                f"{data.source}: the data are in frame `{data.frame}`, the transform maps `{self.from_frame}` to "
                f"`{self.to_frame}`"
            )
        r = np.asarray(self.registration.rotation)
        if data.kind == "relative":
            pts = data.points @ r.T
        else:
            pts = self.apply_points(data.points)
        quats = data.quaternions
        if quats is not None:
            quats = _rotate_quaternions(r, quats)
        return replace(data, points=pts, quaternions=quats, frame=self.to_frame)

    def summary(self) -> str:
        worst = max(self.residuals.items(), key=lambda kv: kv[1])
        return (
            f"{self.from_frame} → {self.to_frame} from {len(self.names)} reference points: RMS "
            f"{self.rms * 1e3:.4f} mm, largest {worst[1] * 1e3:.4f} mm at `{worst[0]}`"
        )


def _rotate_quaternions(r: F, q: F) -> F:
    """R·R_i for unit quaternions q (n, 4) (w, x, y, z)."""
    from ..rotations import quaternions_to_matrices

    m = r @ quaternions_to_matrices(q)
    w = np.sqrt(np.maximum(0.0, 1 + m[:, 0, 0] + m[:, 1, 1] + m[:, 2, 2])) / 2
    x = np.sqrt(np.maximum(0.0, 1 + m[:, 0, 0] - m[:, 1, 1] - m[:, 2, 2])) / 2
    y = np.sqrt(np.maximum(0.0, 1 - m[:, 0, 0] + m[:, 1, 1] - m[:, 2, 2])) / 2
    z = np.sqrt(np.maximum(0.0, 1 - m[:, 0, 0] - m[:, 1, 1] + m[:, 2, 2])) / 2
    x = np.copysign(x, m[:, 2, 1] - m[:, 1, 2])
    y = np.copysign(y, m[:, 0, 2] - m[:, 2, 0])
    z = np.copysign(z, m[:, 1, 0] - m[:, 0, 1])
    out = np.stack([w, x, y, z], axis=1)
    return np.asarray(out / np.linalg.norm(out, axis=1)[:, None])


def _pairs(a: object, b: object) -> tuple[F, F, list[str]]:
    if isinstance(a, Mapping) and isinstance(b, Mapping):
        common = [k for k in a if k in b]
        only = sorted(set(a) ^ set(b))
        if only:
            raise DataError(f"reference points measured in only one frame: {', '.join(map(str, only))}")
        pa = as_float_array([np.asarray(a[k], dtype=float) for k in common], "from_points")
        pb = as_float_array([np.asarray(b[k], dtype=float) for k in common], "to_points")
        return pa, pb, [str(k) for k in common]
    pa, pb = as_float_array(a, "from_points"), as_float_array(b, "to_points")
    if pa.shape != pb.shape:
        raise DataError(f"`from_points` and `to_points` must have the same shape, got {pa.shape} and {pb.shape}")
    return pa, pb, [str(i) for i in range(len(pa))]


def derive_transform(
    from_points: object,
    to_points: object,
    from_frame: str,
    to_frame: str,
    weights: npt.ArrayLike | None = None,
) -> FrameTransform:
    """The transform from ``from_frame`` to ``to_frame`` from reference points (n, 3) measured in both (arrays in the
    same order, or ``{name: (3,)}`` mappings such as :func:`kinecal.read_targets_csv` gives, paired by name; a name
    in only one of them is an error). Metres."""
    for k, v in (("from_frame", from_frame), ("to_frame", to_frame)):
        if not isinstance(v, str) or not v:
            raise DataError(f"`{k}` must be a frame name, got {v!r}")
    pa, pb, names = _pairs(from_points, to_points)
    return FrameTransform(from_frame, to_frame, register_frames(pa, pb, weights), names)
