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
