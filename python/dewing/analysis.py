"""Analysis shared by the user API, the tests and the benchmarks: zero crossings, periods and
the statistics of periodic signals over whole periods, and the grid-convergence index of a
mesh-refinement study."""

from __future__ import annotations

import math

import numpy as np

__all__ = ["zero_crossings", "periodic_statistics", "grid_convergence"]


def zero_crossings(t, y, direction: str = "up") -> np.ndarray:
    """Times where ``y`` crosses zero, linearly interpolated between samples.

    Parameters
    ----------
    t, y : array_like, shape (n,)
        Sample times (any unit) and values.
    direction : {"up", "down", "both"}
        Crossings from below ("up"), from above ("down") or both.
    """
    t, y = np.asarray(t, dtype=float), np.asarray(y, dtype=float)
    if t.shape != y.shape or t.ndim != 1:
        raise ValueError(f"t and y must be 1-D arrays of equal length, got {t.shape} and {y.shape}")
    if direction not in ("up", "down", "both"):
        raise ValueError(f"direction must be 'up', 'down' or 'both', got {direction!r}")
    up = (y[:-1] < 0) & (y[1:] >= 0)
    down = (y[:-1] > 0) & (y[1:] <= 0)
    sel = {"up": up, "down": down, "both": up | down}[direction]
    i = np.flatnonzero(sel)
    return t[i] - y[i] * (t[i + 1] - t[i]) / (y[i + 1] - y[i])


def periodic_statistics(t, y, other=None) -> dict:
    """Frequency, mean and amplitude of a periodic signal ``y`` (and the mean and amplitude of
    ``other``, e.g. cd beside cl), over the whole periods between its first and last upward
    crossing of its mean, so that no partial cycle biases them.

    Parameters
    ----------
    t : array_like, shape (n,)
        Uniformly spaced sample times (in t V / c units the frequency is a Strouhal number).
    y, other : array_like, shape (n,)

    Returns
    -------
    dict with ``frequency`` (1 / mean period, from the crossings), ``frequency_fft`` (the
    spectral peak of a Hann-windowed FFT, refined by a parabola: a check), ``period_spread``
    (std / mean of the periods), ``periods`` (how many), ``mean``, ``amplitude`` (half the
    peak-to-peak value per period, averaged), and ``other_mean``, ``other_amplitude``.

    Raises ValueError when fewer than three upward crossings are found (no periodic signal).
    """
    t, y = np.asarray(t, dtype=float), np.asarray(y, dtype=float)
    c = y - y.mean()
    tc = zero_crossings(t, c, "up")
    if len(tc) < 3:
        raise ValueError(f"only {len(tc)} upward crossings of the mean: no periodic signal in the "
                         "window (a longer history?)")
    periods = np.diff(tc)
    sel = (t >= tc[0]) & (t < tc[-1])
    amps = [0.5 * np.ptp(y[(t >= a) & (t < b)]) for a, b in zip(tc[:-1], tc[1:])]
    dt = t[1] - t[0]
    spec = np.abs(np.fft.rfft(c * np.hanning(len(c))))
    freq = np.fft.rfftfreq(len(c), dt)
    k = int(np.argmax(spec[1:])) + 1
    shift = 0.0
    if 1 <= k < len(spec) - 1:
        a, b, g = spec[k - 1], spec[k], spec[k + 1]
        shift = 0.5 * (a - g) / (a - 2 * b + g)
    out = {
        "frequency": float(1.0 / periods.mean()),
        "frequency_fft": float((k + shift) * (freq[1] - freq[0])),
        "period_spread": float(periods.std() / periods.mean()),
        "periods": int(len(periods)),
        "mean": float(y[sel].mean()),
        "amplitude": float(np.mean(amps)),
    }
    if other is not None:
        o = np.asarray(other, dtype=float)
        out["other_mean"] = float(o[sel].mean())
        out["other_amplitude"] = float(0.5 * np.ptp(o[sel]))
    return out


def grid_convergence(spacing, values, safety_factor: float = 1.25, max_iterations: int = 100
                     ) -> dict:
    """Observed order, Richardson extrapolation and grid-convergence index of three solutions
    (Roache's three-grid GCI, in the form of Celik et al., J. Fluids Eng. 130, 078001, 2008).

    Parameters
    ----------
    spacing : array_like, shape (3,)
        Representative cell sizes h1 < h2 < h3 (fine, medium, coarse; any unit, e.g.
        N^(-1/2) in 2D, N the cell count).
    values : array_like, shape (3,)
        The quantity f1, f2, f3 on those meshes.
    safety_factor : float
        Fs of the GCI: 1.25 (Roache's value for three grids), 3 for two.

    Returns
    -------
    dict with ``order`` p (from |e32 / e21|, solved by fixed-point iteration when the
    refinement ratios r21 = h2 / h1 and r32 = h3 / h2 differ), ``extrapolated``
    f1 + (f1 - f2) / (r21^p - 1), ``gci_fine`` and ``gci_medium`` (relative uncertainty bands
    Fs |e| / (r^p - 1), e the relative change), ``asymptotic_ratio`` GCI_32 / (r21^p GCI_21)
    (near 1 in the asymptotic range), ``ratio`` (r21, r32) and ``convergence``: "monotone"
    (e32 / e21 > 0), "oscillatory" (< 0; the order then uses |e32 / e21|) or "converged" (a
    change below round-off; order nan, the fine value returned).

    Raises ValueError when the spacings are not strictly increasing or not positive.
    """
    h = np.asarray(spacing, dtype=float)
    f = np.asarray(values, dtype=float)
    if h.shape != (3,) or f.shape != (3,):
        raise ValueError(f"spacing and values must have three entries, got {h.shape} and {f.shape}")
    if not (np.all(h > 0) and h[0] < h[1] < h[2]):
        raise ValueError(f"spacing must be positive and increasing (fine to coarse), got {h}")
    if not safety_factor >= 1.0:
        raise ValueError(f"safety_factor must be >= 1, got {safety_factor!r}")
    r21, r32 = h[1] / h[0], h[2] / h[1]
    e21, e32 = f[1] - f[0], f[2] - f[1]
    scale = max(np.max(np.abs(f)), np.finfo(float).tiny)
    if abs(e21) <= 64 * np.finfo(float).eps * scale or abs(e32) <= 64 * np.finfo(float).eps * scale:
        return {"order": float("nan"), "extrapolated": float(f[0]), "gci_fine": 0.0,
                "gci_medium": 0.0, "asymptotic_ratio": float("nan"), "ratio": (r21, r32),
                "convergence": "converged"}
    s = np.sign(e32 / e21)
    p = abs(math.log(abs(e32 / e21))) / math.log(r21)  # exact for r21 == r32
    for _ in range(max_iterations):
        q = math.log((r21**p - s) / (r32**p - s)) if r21 != r32 else 0.0
        p_new = abs(math.log(abs(e32 / e21)) + q) / math.log(r21)
        if abs(p_new - p) < 1e-12:
            p = p_new
            break
        p = p_new
    rp21, rp32 = r21**p, r32**p
    extrapolated = f[0] + (f[0] - f[1]) / (rp21 - 1.0)
    gci21 = safety_factor * abs(e21 / f[0]) / (rp21 - 1.0)
    gci32 = safety_factor * abs(e32 / f[1]) / (rp32 - 1.0)
    return {"order": float(p), "extrapolated": float(extrapolated), "gci_fine": float(gci21),
            "gci_medium": float(gci32), "asymptotic_ratio": float(gci32 / (rp21 * gci21)),
            "ratio": (float(r21), float(r32)),
            "convergence": "monotone" if s > 0 else "oscillatory"}
