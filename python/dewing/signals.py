"""Input signals of the paper, as callables of the time t (s), for the run loops (which sample
them at the step ends before a run: no Python in the loop).

All take the convective time c / V (s) so that their parameters are the paper's
non-dimensional ones (t* = t V / c, St = f c / V).
"""

from __future__ import annotations

import math

import numpy as np

from ._validate import finite, positive

__all__ = ["chirp", "harmonic", "step", "gust", "CHIRP_READINGS"]

#: How "St_v rising linearly from 0 to St_end over T*" is read: "frequency" (default): the
#: instantaneous reduced frequency rises linearly, V = V0 sin(2 pi St_end t*^2 / (2 T*)); or
#: "literal": V = V0 sin(2 pi St_v(t*) t*) with St_v(t*) = St_end t* / T* (whose instantaneous
#: frequency rises twice as fast).
CHIRP_READINGS = ("frequency", "literal")


def chirp(amplitude, convective_time, strouhal_end=0.4, duration=90.0, reading="frequency"):
    """The training signal of section IV.A: V = V0 sin(2 pi St_v t*), St_v rising linearly from
    0 to ``strouhal_end`` over ``duration`` convective times (then held). ``amplitude`` V0 (V);
    see :data:`CHIRP_READINGS` for ``reading``."""
    v0 = finite(amplitude, "amplitude")
    tc = positive(convective_time, "convective_time")
    st = finite(strouhal_end, "strouhal_end")
    big_t = positive(duration, "duration")
    if reading not in CHIRP_READINGS:
        raise ValueError(f"reading must be one of {CHIRP_READINGS}, got {reading!r}")

    def voltage(t):
        ts = t / tc
        if reading == "literal":
            return v0 * math.sin(2 * math.pi * st * min(ts, big_t) / big_t * ts)
        if ts <= big_t:
            phase = st * ts * ts / (2 * big_t)
        else:
            phase = st * big_t / 2 + st * (ts - big_t)
        return v0 * math.sin(2 * math.pi * phase)

    return voltage


def harmonic(amplitude, convective_time, strouhal, mean=0.0):
    """V = mean + V0 sin(2 pi St t*) (the paper's Fig. 5 case: V0 250 V, St 0.08)."""
    v0, m = finite(amplitude, "amplitude"), finite(mean, "mean")
    tc, st = positive(convective_time, "convective_time"), finite(strouhal, "strouhal")
    return lambda t: m + v0 * math.sin(2 * math.pi * st * t / tc)


def step(value, time=0.0, before=0.0):
    """``before`` until ``time`` (s), then ``value``."""
    v, t0, b = finite(value, "value"), finite(time, "time"), finite(before, "before")
    return lambda t: v if t > t0 else b


def gust(alpha0_deg, delta_deg, convective_time, strouhal):
    """Eq. (16): alpha = alpha0 + delta [1 - cos(2 pi St_alpha t*)] (degrees)."""
    a0, da = finite(alpha0_deg, "alpha0_deg"), finite(delta_deg, "delta_deg")
    tc, st = positive(convective_time, "convective_time"), finite(strouhal, "strouhal")
    return lambda t: a0 + da * (1.0 - math.cos(2 * math.pi * st * t / tc))


def sampled(times, values):
    """Samples (times in s, values), linear in between: the form the run loops take as is."""
    t, v = np.asarray(times, dtype=float), np.asarray(values, dtype=float)
    return (t, v)
