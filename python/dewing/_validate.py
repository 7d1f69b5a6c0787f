"""Argument checks shared by the user API. Every failure names the argument."""

import math

import numpy as np


def positive(value, name):
    """Return ``value`` as a float, or raise ValueError unless it is positive and finite."""
    _number(value, name)
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None
    if not (v > 0.0) or not math.isfinite(v):
        raise ValueError(f"{name} must be positive and finite, got {value!r}")
    return v


def _number(value, name):
    """Strings ("1") and bools are not numbers here, though float() takes them."""
    if isinstance(value, (str, bytes, bool, np.bool_)):
        raise ValueError(f"{name} must be a number, got {value!r}")


def bounded(value, name, low, high, unit=""):
    """Return ``value`` as a float, or raise ValueError unless low <= value <= high: for scalars
    whose products and quotients in the core would overflow or underflow (1e300, 1e-300)."""
    v = positive(value, name) if low > 0 else finite(value, name)
    if not low <= v <= high:
        u = f" {unit}" if unit else ""
        raise ValueError(f"{name} must lie in [{low:g}, {high:g}]{u} (the solver's floating-point "
                         f"range), got {value!r}")
    return v


def finite(value, name):
    """Return ``value`` as a float, or raise ValueError if it is NaN or infinite."""
    _number(value, name)
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(v):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return v


def integer(value, name, minimum=None, maximum=None):
    """Return ``value`` as an int, or raise ValueError naming ``name`` unless it is an integer
    (bools excluded) within [minimum, maximum]."""
    import operator

    if isinstance(value, bool):
        raise ValueError(f"{name} must be an integer, got {value!r}")
    try:
        v = operator.index(value)
    except TypeError:
        if isinstance(value, float) and math.isfinite(value) and value == int(value):
            v = int(value)
        else:
            raise ValueError(f"{name} must be an integer, got {value!r}") from None
    if minimum is not None and v < minimum:
        raise ValueError(f"{name} must be >= {minimum}, got {value!r}")
    if maximum is not None and v > maximum:
        raise ValueError(f"{name} must be <= {maximum}, got {value!r}")
    return v


def float_array(value, name, shape=None):
    """Return ``value`` as a contiguous float64 array, or raise ValueError naming ``name`` if it
    is not numeric, has another ``shape`` (None entries match any size) or holds NaN or inf."""
    try:
        arr = np.ascontiguousarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be an array of numbers, got {_short(value)}") from None
    if shape is not None and (arr.ndim != len(shape) or any(
            n is not None and m != n for m, n in zip(arr.shape, shape))):
        want = "(" + ", ".join("n" if n is None else str(n) for n in shape) + \
            ("," if len(shape) == 1 else "") + ")"
        raise ValueError(f"{name} must have shape {want}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains NaN or inf")
    return arr


def index_array(value, name):
    """Return ``value`` as an int64 array, or raise ValueError naming ``name`` unless every
    entry is an integer (floats with a fraction, NaN, strings and bools are refused, never
    truncated)."""
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be an array of integer indices, got {_short(value)}") from None
    if raw.dtype == object:
        try:
            raw = np.asarray(raw.tolist(), dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f"{name} must be an array of integer indices, got "
                             f"{_short(value)}") from None
    if raw.dtype == bool or not (np.issubdtype(raw.dtype, np.integer)
                                 or np.issubdtype(raw.dtype, np.floating)):
        raise ValueError(f"{name} must be an array of integer indices, got {_short(value)}")
    if np.issubdtype(raw.dtype, np.floating):
        if not np.all(np.isfinite(raw)) or np.any(raw != np.round(raw)):
            raise ValueError(f"{name} must hold integer indices, got non-integer values "
                             f"(e.g. {float(raw[~np.isfinite(raw) | (raw != np.round(raw))].flat[0])!r})")
        if raw.size and np.max(np.abs(raw)) >= 2**62:
            raise ValueError(f"{name} holds indices too large")
    return raw.astype(np.int64)


def _short(value):
    r = repr(value)
    return r if len(r) <= 60 else r[:57] + "..."


def face_ends(value, name, x):
    """A distributed load as the values at the two ends of each element face, shape (n, 2),
    which is what the C++ core takes: station values (n + 1) and face values (n) are both
    represented exactly, without smearing. ``value`` takes the forms of :func:`station_array`."""
    arr = station_array(value, name, x)
    if arr.shape[0] == len(x):
        return np.ascontiguousarray(np.column_stack([arr[:-1], arr[1:]]))
    return np.ascontiguousarray(np.column_stack([arr, arr]))


def station_array(value, name, x):
    """Distributed quantity along the chord as an array the C++ core accepts.

    ``value`` is a scalar (uniform), a callable of the stations ``x`` (m), an array of
    ``len(x)`` values at the stations (linear in between) or of ``len(x) - 1`` values, one per
    element (constant on each). Returns a float64 array; raises ValueError naming ``name``.
    """
    n_st = len(x)
    if callable(value):
        arr = float_array(value(np.asarray(x)), name)
        if arr.ndim == 0:
            arr = np.full(n_st, float(arr))
    elif np.ndim(value) == 0:
        arr = np.full(n_st, finite(value, name))
    else:
        arr = float_array(value, name)
    if arr.ndim != 1 or arr.shape[0] not in (n_st, n_st - 1):
        raise ValueError(
            f"{name} must be a scalar, a callable, or an array of shape ({n_st},) (one value per "
            f"station) or ({n_st - 1},) (one per element); got shape {np.shape(arr)}"
        )
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains NaN or inf")
    return np.ascontiguousarray(arr)
