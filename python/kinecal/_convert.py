"""Type conversion of user arguments: every conversion failure is a :class:`~kinecal.DataError` naming the argument.

Validation of values (ranges, shapes that depend on a model, units) happens once, in the Rust core; this module only
turns Python objects into the types the core takes, so that a bad type never escapes as a ``TypeError``,
``OverflowError`` or a conversion message of the binding layer.
"""

from __future__ import annotations

import operator
import os

import numpy as np
import numpy.typing as npt

from .exceptions import DataError

__all__ = ["as_float_array", "to_float", "to_int", "to_bool", "to_path", "check_finite"]

FloatArray = npt.NDArray[np.float64]

#: Largest iteration count or other count the core accepts (it is a machine-size unsigned integer).
MAX_COUNT = 2**63 - 1


def as_float_array(x: object, name: str) -> FloatArray:
    """``x`` as a C-contiguous, aligned float64 array, or :class:`DataError` naming ``name``.

    Masked arrays are refused (their mask would be ignored); so are booleans, strings and non-numeric objects.
    """
    if type(x) is np.ndarray and x.dtype == np.float64 and x.flags.c_contiguous and x.flags.aligned:
        return x  # the common case, without the checks below
    if isinstance(x, np.ma.MaskedArray):
        raise DataError(f"`{name}` is a masked array: remove or fill the masked values first (the mask is not used)")
    if isinstance(x, (str, bytes)):
        raise DataError(f"`{name}` must be numeric, got {type(x).__name__}")
    try:
        a = np.asarray(x)
    except (TypeError, ValueError, OverflowError) as e:  # ragged nested sequences, huge Python ints
        raise DataError(f"`{name}` must be a numeric array: {e}") from None
    if a.dtype.kind not in "iuf":  # signed/unsigned integers and floats; not bool, complex, strings, objects
        raise DataError(f"`{name}` must be a real numeric array, got dtype {a.dtype}")
    out = np.array(a, dtype=np.float64, order="C", copy=True) if not a.flags.aligned else a
    return np.ascontiguousarray(out, dtype=np.float64)


def check_finite(a: FloatArray, name: str) -> None:
    """:class:`DataError` naming ``name`` and the index of the first NaN or infinity in ``a``."""
    if a.size and not np.isfinite(a).all():
        bad = np.argwhere(~np.isfinite(a))[0]
        where = ", ".join(str(int(i)) for i in bad)
        raise DataError(f"`{name}` must be finite, got {a[tuple(bad)]} at index ({where})")


def to_float(value: object, name: str) -> float:
    """``value`` as a Python float (any real number type, not bool), or :class:`DataError` naming ``name``."""
    if isinstance(value, (bool, np.bool_, str, bytes, complex, np.complexfloating)):
        raise DataError(f"`{name}` must be a real number, got {value!r}")
    if isinstance(value, np.ndarray) and value.dtype.kind == "c":
        raise DataError(f"`{name}` must be a real number, got {value!r}")
    try:
        v = float(operator.index(value)) if isinstance(value, (int, np.integer)) else float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError, OverflowError):
        raise DataError(f"`{name}` must be a number, got {value!r}") from None
    return v


def to_int(value: object, name: str) -> int:
    """``value`` as a non-negative int the core can hold, or :class:`DataError` naming ``name``."""
    if isinstance(value, (bool, np.bool_)):
        raise DataError(f"`{name}` must be an integer, got {value!r}")
    try:
        v = operator.index(value)  # type: ignore[arg-type]
    except TypeError:
        raise DataError(f"`{name}` must be an integer, got {value!r}") from None
    if not 0 <= v <= MAX_COUNT:
        raise DataError(f"`{name}` must be between 0 and {MAX_COUNT}, got {v}")
    return v


def to_path(value: object, name: str) -> str:
    """``value`` (a ``str`` or ``os.PathLike``) as a path string, or :class:`DataError` naming ``name``."""
    try:
        p: str | bytes = os.fspath(value)  # type: ignore[call-overload]
    except TypeError:
        raise DataError(f"`{name}` must be a file path, got {value!r}") from None
    if isinstance(p, bytes):
        raise DataError(f"`{name}` must be a text path, got {value!r}")
    if "\x00" in p:
        raise DataError(f"`{name}` contains a NUL character")
    return p


def to_bool(value: object, name: str) -> bool:
    """``value`` as a bool (True/False or numpy booleans only), or :class:`DataError` naming ``name``."""
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    raise DataError(f"`{name}` must be True or False, got {value!r}")
