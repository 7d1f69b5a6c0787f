"""Argument checks shared by the user API. Every failure names the argument."""

import math

import numpy as np


def positive(value, name):
    """Return ``value`` as a float, or raise ValueError unless it is positive and finite."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None
    if not (v > 0.0) or not math.isfinite(v):
        raise ValueError(f"{name} must be positive and finite, got {value!r}")
    return v


def finite(value, name):
    """Return ``value`` as a float, or raise ValueError if it is NaN or infinite."""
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
        arr = np.asarray(value(np.asarray(x)), dtype=float)
        if arr.ndim == 0:
            arr = np.full(n_st, float(arr))
    elif np.ndim(value) == 0:
        arr = np.full(n_st, finite(value, name))
    else:
        arr = np.asarray(value, dtype=float)
    if arr.ndim != 1 or arr.shape[0] not in (n_st, n_st - 1):
        raise ValueError(
            f"{name} must be a scalar, a callable, or an array of shape ({n_st},) (one value per "
            f"station) or ({n_st - 1},) (one per element); got shape {np.shape(arr)}"
        )
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains NaN or inf")
    return np.ascontiguousarray(arr)
