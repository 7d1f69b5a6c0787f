"""Lift references of the paper's tracking scenarios, as the (times, values) samples that the
controllers' ``to_core(dt, reference)`` take (linear in between, constant beyond the ends)."""

import numpy as np

from .._validate import finite, positive
from .law import reference_samples
from .units import PAPER_CHORD, PAPER_VELOCITY

__all__ = ["sine_reference", "step_reference"]


def step_reference(cl0, fraction=0.05, t_step=0.0):
    """Cl_ref = cl0 before ``t_step`` (s) and cl0 (1 + fraction) from it on (the paper's
    Fig. 10: a 5 % step). With t_step <= 0 the constant cl0 (1 + fraction)."""
    cl0, fraction, t_step = finite(cl0, "cl0"), finite(fraction, "fraction"), finite(t_step, "t_step")
    high = cl0 * (1.0 + fraction)
    if t_step <= 0:
        return high
    # The ramp between the two samples is 1e-9 t_step wide, far inside one sample time.
    return np.array([0.0, t_step * (1 - 1e-9), t_step]), np.array([cl0, cl0, high])


def sine_reference(cl0, amplitude=0.025, strouhal=0.02, *, t_end, dt, velocity=PAPER_VELOCITY,
                   chord=PAPER_CHORD):
    """The paper's Eq. 15, read as Cl_ref = cl0 {1 + amplitude [1 - cos(2 pi St t*)]},
    t* = t V_inf / c: it starts at cl0 and swings to cl0 (1 + 2 amplitude) (as printed,
    cl0 (1 + amplitude)[1 - cos], it would start at Cl_ref = 0, which Fig. 11 does not show).

    Sampled at multiples of ``dt`` (s) up to ``t_end`` (s): exact at every update of a
    controller with that sample time. Fig. 11: amplitude 2.5 %, ``strouhal`` St_Cl = 0.02 and 0.04.
    """
    cl0, amplitude = finite(cl0, "cl0"), finite(amplitude, "amplitude")
    st, dt, t_end = positive(strouhal, "strouhal"), positive(dt, "dt"), positive(t_end, "t_end")
    scale = positive(velocity, "velocity") / positive(chord, "chord")
    return reference_samples(lambda t: cl0 * (1.0 + amplitude * (1.0 - np.cos(2 * np.pi * st * t * scale))),
                             dt=dt, t_end=t_end)
