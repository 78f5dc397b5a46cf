"""The parameter-table accessors that the serial and the Delta robot share (both wrap a native robot whose
``parameters`` is one :class:`kinecal._core.ParameterTable`)."""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

import numpy as np
import numpy.typing as npt

from .exceptions import DataError

__all__ = ["ParameterAccess"]

F = npt.NDArray[np.float64]


class ParameterAccess:
    """Names, units, values and identify flags of a robot's parameters, read from its one parameter table."""

    __slots__ = ()
    _r: Any  # the native robot (kinecal._core.Robot or kinecal._core.DeltaRobot)

    @property
    def parameters(self) -> Any:
        """The parameters as one table (:class:`kinecal._core.ParameterTable`): names, SI units, nominal and
        current values, identify flags."""
        return self._r.parameters

    @property
    def parameter_names(self) -> list[str]:
        """Parameter names in the table's order (serial robots: base, links, tool; Delta robots: chain-major)."""
        names: list[str] = self._r.parameters.names
        return names

    @property
    def parameter_units(self) -> list[str]:
        """SI unit of each parameter: ``"m"``, ``"rad"``, ``"1"`` (gains) or that of a joint-error term."""
        units: list[str] = self._r.parameters.units
        return units

    @property
    def values(self) -> F:
        """Current parameter values (SI), in the table's order."""
        v: F = self._r.parameters.values
        return v

    @property
    def nominal(self) -> F:
        """Nominal parameter values (SI), in the table's order."""
        v: F = self._r.parameters.nominal
        return v

    @property
    def identify(self) -> list[str]:
        """Names of the parameters marked for identification (``identify_source`` says where the flags come from)."""
        t = self._r.parameters
        return [n for n, f in zip(t.names, t.identify, strict=True) if f]

    @property
    def params(self) -> dict[str, float]:
        """``{name: current value}`` (SI)."""
        t = self._r.parameters
        return dict(zip(t.names, t.values.tolist(), strict=True))

    def select(self, patterns: str | Iterable[str]) -> list[int]:
        """Indices of the parameters matching names or ``*``-patterns (``"j*.theta"``, ``"base.*"``,
        ``"chain*.Lb"``)."""
        if isinstance(patterns, str):
            items: list[object] = [patterns]
        else:
            try:
                items = list(patterns)
            except TypeError:
                raise DataError(f"`patterns` must be a name, a pattern or a list of them, got {patterns!r}") from None
        pats = [p for p in items if isinstance(p, str)]
        if len(pats) != len(items):
            raise DataError(f"`patterns` must be parameter names or patterns (strings), got {items!r}")
        out: list[int] = self._r.select(pats)
        return out
