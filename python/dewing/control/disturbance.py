"""A gust input channel identified from a full-order run, and gust feed-forward.

**Gust channel.** The ROM (input V^2) is extended by a second input, the far-field angle change
alpha - alpha0 (deg), through the ROM's own dynamics: x' = A x + B V^2 + b_g da,
Cl = C x + D V^2 + d_g da. With A, B, C, D fixed, the lift of a run is linear in (b_g, d_g):
each state's unit response to da (the sampled system held over the record interval) is one
regressor column, da itself the last, fitted by least squares to the lift the ROM's V^2 path
leaves unexplained. H2 then uses a real disturbance model (``closed_loop(..., disturbance=1)``).

**Feed-forward.** An upstream measurement of the gust, read as the angle the wing will see
``lead`` seconds later (a probe a distance lead V upstream of a frozen gust), enters the law as
one more reference-like input: v += -k_ff da_probe, with the static inverse k_ff =
G_g(0) / G_v(0) (V^2 per deg) that cancels the gust's steady lift; the clip and the
anti-windup act on the sum.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from .._validate import finite, positive
from ._plant import as_statespace

__all__ = ["GustChannel", "identify_gust_channel", "feedforward_gain", "with_feedforward"]


@dataclass
class GustChannel:
    """The plant with a gust input (input 1, deg), and the fit.

    Attributes
    ----------
    plant : control.StateSpace
        Inputs [V^2, da], outputs as the given plant (the gust's D only on output 0).
    b_gust : ndarray, shape (n,)
    d_gust : float
    relative_residual : float
        ||fit - data|| / ||data - mean|| of the lift the V^2 path leaves.
    """

    plant: object
    b_gust: np.ndarray
    d_gust: float
    relative_residual: float


def _sampled_response(A, B, C, D, u, dt):
    import control

    sys = control.c2d(control.ss(A, B, C, D), dt, method="zoh")
    t = np.arange(u.size) * dt
    return np.asarray(control.forced_response(sys, t, u).outputs).reshape(-1)


def identify_gust_channel(plant, dt, v2, alpha_change_deg, cl_change, *, skip=0):
    """Fit the gust channel from a run sampled every ``dt`` (s): ``v2`` (V^2) held over each
    interval, ``alpha_change_deg`` alpha - alpha0 (deg) held likewise, ``cl_change`` the lift
    minus the plant's lift at V = 0 (same length). ``skip``: samples dropped from the start of
    the fit (a start-up transient). ValueError naming the argument on mismatched or flat data.
    """
    p = as_statespace(plant)
    if not p.isctime():
        raise ValueError("plant must be continuous in time")
    dt = positive(dt, "dt")
    v2 = np.asarray(v2, dtype=float).ravel()
    da = np.asarray(alpha_change_deg, dtype=float).ravel()
    y = np.asarray(cl_change, dtype=float).ravel()
    for name, arr in (("v2", v2), ("alpha_change_deg", da), ("cl_change", y)):
        if arr.size != y.size or arr.size < 3 or not np.all(np.isfinite(arr)):
            raise ValueError(f"{name} must be {y.size} finite samples (at least 3), like cl_change")
    if np.ptp(da) == 0:
        raise ValueError("alpha_change_deg: the run has no gust (constant angle)")
    A, B, C, D = (np.asarray(m, dtype=float) for m in (p.A, p.B, p.C, p.D))
    n = A.shape[0]
    left = y - _sampled_response(A, B[:, [0]], C[[0]], D[[0], :1], v2, dt)
    cols = [_sampled_response(A, np.eye(n)[:, [j]], C[[0]], np.zeros((1, 1)), da, dt) for j in range(n)]
    X = np.column_stack([*cols, da])[skip:]
    # Column scaling: the state responses and the angle differ by orders of magnitude.
    s = np.linalg.norm(X, axis=0)
    s[s == 0] = 1.0
    theta, *_ = np.linalg.lstsq(X / s, left[skip:], rcond=None)
    theta /= s
    fit = X @ theta
    den = np.linalg.norm(left[skip:] - np.mean(left[skip:]))
    rr = float(np.linalg.norm(fit - left[skip:]) / den) if den > 0 else float("nan")
    import control

    Bg = np.column_stack([B[:, 0], theta[:n]])
    Dg = np.zeros((C.shape[0], 2))
    Dg[:, 0] = D[:, 0]
    Dg[0, 1] = theta[n]
    names = dict(inputs=["V2", "alpha"], outputs=list(p.output_labels), states=list(p.state_labels))
    return GustChannel(control.ss(A, Bg, C, Dg, **names), theta[:n], float(theta[n]), rr)


def feedforward_gain(plant_with_gust):
    """k_ff = G_g(0) / G_v(0) (V^2 per deg): the V^2 that cancels the steady lift of a unit
    angle change is -k_ff."""
    g = np.real(np.atleast_2d(as_statespace(plant_with_gust).dcgain()))
    if g.shape[1] < 2:
        raise ValueError("plant_with_gust: needs a gust input (input 1)")
    if g[0, 0] == 0:
        raise ValueError("plant_with_gust: zero DC gain from V^2")
    return float(g[0, 1] / g[0, 0])


def with_feedforward(design, dt, gain):
    """The discrete law of ``design`` (PID or LQG) at dt (s) with one more input after its
    references, the measured gust (deg), added to the command as -gain * da (V^2). A PID's
    state does not see it; an LQG's estimator is told of the command it adds (the estimator
    models every V^2 it applies), its integral is not."""
    from .design import LQG

    k = finite(gain, "gain")
    law = design.law(dt)
    col = np.zeros(law.n_states)
    if isinstance(design, LQG):
        Phi, Gam, _, D = design.discrete_model(dt)
        L = design.kalman_gain(dt)
        Gp = Gam - L @ D
        n = Phi.shape[0]
        col[:n] = -k * Gp[:, 0] / design.v_max**2
    B = np.column_stack([law.B, col])
    D = np.column_stack([law.D, np.full(law.D.shape[0], -k)])
    names = tuple(law.input_names) + ("alpha_probe",) if law.input_names else ()
    return dataclasses.replace(law, B=B, D=D, w_op=np.append(law.w_op, 0.0), input_names=names)
