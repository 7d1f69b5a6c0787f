"""A correction of the design ROM fitted to a full-order closed-loop run: the input lag.

The coupled model's lift builds up more slowly than the aeroelastic ROM's (docs/control.md,
"The LQG's step overshoot"): replaying a full-order run's recorded V^2 through the ROM gives
a lift 20 % of the step too high at t* 3-8, while the DC gain agrees. The correction is a
lead-lag on the ROM's V^2 input with unit DC gain,

    W(s) = (tau (1 - k) s + 1) / (tau s + 1) = 1 - k tau s / (tau s + 1),

so the corrected plant G W keeps G's DC gain and takes a fraction k of each change in V^2
over the time constant tau. (k, tau) are fitted by least squares (``scipy.optimize``) to the
lift of a full-order run against the corrected plant driven by that run's recorded V^2.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._validate import finite, positive
from ._plant import as_statespace
from .disturbance import _sampled_response

__all__ = ["InputLag", "identify_input_lag", "input_lag", "with_input_lag"]


def input_lag(k, tau):
    """W(s) = 1 - k tau s / (tau s + 1) as a ``control.StateSpace`` (one state), ``tau`` in s."""
    import control

    k = finite(k, "k")
    tau = positive(tau, "tau")
    if not k < 1:
        raise ValueError(f"k must be < 1 (W's high-frequency gain is 1 - k), got {k!r}")
    return control.ss(control.tf([tau * (1.0 - k), 1.0], [tau, 1.0]))


def with_input_lag(plant, k, tau):
    """The plant with its input 0 (V^2) through :func:`input_lag`; further inputs (a gust
    channel) unchanged. States [w; plant's], outputs the plant's (labels kept)."""
    import control

    p = as_statespace(plant)
    if not p.isctime():
        raise ValueError("plant must be continuous in time")
    w = input_lag(k, tau)
    if p.ninputs > 1:
        w = control.append(w, control.ss(np.zeros((0, 0)), np.zeros((0, p.ninputs - 1)),
                                          np.zeros((p.ninputs - 1, 0)), np.eye(p.ninputs - 1)))
    s = p * w  # states [w; p]
    return control.ss(s.A, s.B, s.C, s.D, outputs=list(p.output_labels))


@dataclass
class InputLag:
    """The fitted correction: ``k``, ``tau`` (s), the rms lift error of the plant before
    and after it over the fitted samples."""

    k: float
    tau: float
    rms_before: float
    rms_after: float


def identify_input_lag(plant, dt, v2, cl_change, *, skip=0, start=(0.3, None)):
    """Fit (k, tau) of :func:`with_input_lag` to a run sampled every ``dt`` (s): ``v2``
    (V^2) held over each interval, ``cl_change`` the lift minus the plant's lift at V = 0
    (output 0). ``skip``: samples dropped from the start of the fit; ``start``: the initial
    (k, tau), tau default 100 dt. ValueError naming the argument on bad data."""
    import control
    from scipy.optimize import least_squares

    p = as_statespace(plant)
    dt = positive(dt, "dt")
    v2 = np.asarray(v2, dtype=float).ravel()
    y = np.asarray(cl_change, dtype=float).ravel()
    for name, arr in (("v2", v2), ("cl_change", y)):
        if arr.size != y.size or arr.size < 10 or not np.all(np.isfinite(arr)):
            raise ValueError(f"{name} must be {y.size} finite samples (at least 10), like cl_change")
    if np.ptp(v2) == 0:
        raise ValueError("v2: a constant input cannot identify a lag")
    p = control.ss(p.A, np.asarray(p.B)[:, [0]], np.asarray(p.C)[[0]], np.asarray(p.D)[[0], :1])

    def response(sys):  # the V^2 held over each sample through the whole (lagged) plant
        return _sampled_response(*(np.asarray(m, dtype=float) for m in (sys.A, sys.B, sys.C, sys.D)),
                                 v2, dt)

    def residual(x):
        return (response(with_input_lag(p, x[0], x[1])) - y)[skip:]

    k0, tau0 = start[0], (100 * dt if start[1] is None else start[1])
    fit = least_squares(residual, [k0, tau0], bounds=([-10.0, dt], [0.999, 1e4 * dt]),
                        x_scale=[1.0, tau0])
    rms0 = float(np.sqrt(np.mean((response(p) - y)[skip:] ** 2)))
    return InputLag(float(fit.x[0]), float(fit.x[1]), rms0, float(np.sqrt(np.mean(fit.fun**2))))
