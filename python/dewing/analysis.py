"""Analysis of time histories, shared by the user API, the tests and the benchmarks: zero
crossings, periods and the statistics of periodic signals over whole periods."""

from __future__ import annotations

import numpy as np

__all__ = ["zero_crossings", "periodic_statistics"]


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
