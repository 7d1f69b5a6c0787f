"""Closed-loop analysis of a lift controller on a linear plant: the transfer functions H1
(Cl_ref -> Cl, tracking) and H2 (an output disturbance on Cl -> Cl), their magnitude and phase
against St = f c / V_inf, bandwidths, stability margins and gain sweeps with the stability
limit. Results are objects; ``.plot()`` delegates to ``dewing.plots``.
"""

from dataclasses import dataclass

import numpy as np

from .._validate import positive
from ._plant import as_statespace, flow_scales
from .units import PAPER_CHORD, PAPER_VELOCITY

__all__ = ["ClosedLoop", "FrequencyResponse", "GainSweep", "closed_loop", "gain_sweep",
           "stability_limit", "strouhal"]


def strouhal(frequency_hz, *, velocity=PAPER_VELOCITY, chord=PAPER_CHORD):
    """St = f c / V_inf for f in Hz (the paper's velocity 1.445 m/s and chord 0.03 m by default)."""
    return np.asarray(frequency_hz) * positive(chord, "chord") / positive(velocity, "velocity")


def _plant_for(plant, dt):
    """The plant of a closed loop: continuous, or held over a sample (zoh). Held, a direct
    feedthrough D is seen as the run loop sees it: the outputs are measured after each step,
    with the input of that step still set, y_k = C x_k + D u_(k-1) (one more state per input,
    the input of the last step); D = 0 plants are c2d's alone."""
    import control

    if dt is None:
        return plant
    pd = control.c2d(plant, dt, method="zoh")
    D = np.asarray(pd.D)
    if not np.any(D):
        return pd
    n, m = pd.nstates, pd.ninputs
    A = np.block([[np.asarray(pd.A), np.zeros((n, m))], [np.zeros((m, n + m))]])
    B = np.vstack([np.asarray(pd.B), np.eye(m)])
    C = np.hstack([np.asarray(pd.C), D])
    return control.ss(A, B, C, np.zeros_like(D), pd.dt)


@dataclass
class ClosedLoop:
    """A controller in closed loop with a linear plant.

    Attributes
    ----------
    H1, H2 : control.StateSpace
        Cl_ref -> Cl and d -> Cl: d an output disturbance added to Cl (measured and performance
        output alike), or a plant input (a gust channel) with ``closed_loop(disturbance=j)``.
    H2_open : control.StateSpace
        d -> Cl without the controller: 1 for the output disturbance, the plant's gust response
        otherwise.
    loop : control.StateSpace
        The loop transfer function broken at the command, L = -K_y G (its margins are those of
        the loop a single-input actuator sees).
    dt : float or None
        Sample time (s) of a discrete loop (plant held over a sample), None if continuous.
    velocity, chord : float
        For St = f c / V_inf (m/s, m).
    controller : control.StateSpace
        The law from the measured outputs to the command V^2 (reference off), K_y; the loop
        is L = -K_y G.
    """

    H1: object
    H2: object
    H2_open: object
    loop: object
    dt: object
    velocity: float = PAPER_VELOCITY
    chord: float = PAPER_CHORD
    controller: object = None

    def controller_gain(self, strouhal):
        """|K_y| from the measured Cl to V^2 (V^2 per unit Cl) at Strouhal numbers ``strouhal``:
        the law's roll-off (a PID's tends to K_p, an LQG's with a measurement filter falls
        with the filter)."""
        K = self.controller
        import control

        k0 = control.ss(K.A, np.asarray(K.B)[:, [0]], K.C, np.asarray(K.D)[:, [0]], K.dt)
        return np.abs(self._eval(k0, strouhal))

    def loop_gain(self, strouhal):
        """|L| = |K_y G| of the loop broken at the command, at Strouhal numbers ``strouhal``."""
        return np.abs(self._eval(self.loop, strouhal))

    def poles(self):
        return self.H1.poles()

    @property
    def stable(self):
        """All closed-loop poles in the open left half plane (|z| < 1 if discrete)."""
        return _stable(self.poles(), self.dt)

    def margins(self):
        """(gain margin, phase margin in degrees, gain crossover St, phase crossover St) from
        ``control.stability_margins`` of the loop L (the smallest margins where there are
        several crossings). A continuous loop: python-control's polynomial method. A discrete
        loop: its frequency response at 20 000 log-spaced points from St 1e-5 to the Nyquist
        St (a ``control.frd``, crossings by python-control's spline interpolation): the
        polynomial method goes through the transfer function of the loop, which for the
        15-25 states of an LQG on an aeroelastic ROM is too ill-conditioned (it reported a
        negative phase margin for a stable loop whose Nyquist plot does not come near -1)."""
        import control

        to_st = lambda w: strouhal(w / (2 * np.pi), velocity=self.velocity, chord=self.chord)
        sys = self.loop
        if self.dt is not None:
            w_top = 2 * np.pi * self._nyquist_st() * self.velocity / self.chord
            w_low = 2 * np.pi * 1e-5 * self.velocity / self.chord
            sys = control.frd(self.loop, np.logspace(np.log10(w_low), np.log10(w_top), 20000))
        gm, pm, _, wpc, wgc, _ = control.stability_margins(sys)
        return float(gm), float(pm), float(to_st(wgc)), float(to_st(wpc))

    def _eval(self, sys, st):
        f = np.asarray(st, dtype=float) * self.velocity / self.chord
        w = 2 * np.pi * f
        s = np.exp(1j * w * self.dt) if self.dt is not None else 1j * w
        return np.atleast_1d(np.squeeze(sys(np.atleast_1d(s)))).astype(complex)

    def _nyquist_st(self):
        return 0.999 * strouhal(0.5 / self.dt, velocity=self.velocity, chord=self.chord)

    def frequency_response(self, strouhal=None):
        """H1, H2 and the open-loop H2 at Strouhal numbers ``strouhal`` (default 200 points,
        log-spaced 1e-3 .. 0.5, or up to the Nyquist St of a discrete loop)."""
        st = strouhal
        if st is None:
            top = 0.5 if self.dt is None else min(0.5, self._nyquist_st())
            st = np.logspace(-3, np.log10(top), 200)
        st = np.asarray(st, dtype=float)
        return FrequencyResponse(strouhal=st, H1=self._eval(self.H1, st), H2=self._eval(self.H2, st),
                                 H2_open=self._eval(self.H2_open, st),
                                 tracking_bandwidth=self.tracking_bandwidth(),
                                 rejection_bandwidth=self.rejection_bandwidth())

    def _crossing(self, magnitude, level, st_max=2.0):
        """The lowest St where ``magnitude(st)`` crosses ``level`` (from a 2000-point log scan
        from St = 1e-5, refined by bisection to 1e-10 relative), or nan if it does not below
        st_max (or the Nyquist St of a discrete loop). python-control's ``bandwidth`` is not
        used: it evaluates discrete systems at s = j w."""
        top = st_max if self.dt is None else min(st_max, self._nyquist_st())
        grid = np.logspace(-5, np.log10(top), 2000)
        g = magnitude(grid) - level
        idx = np.nonzero(np.sign(g[1:]) != np.sign(g[:-1]))[0]
        if idx.size == 0:
            return float("nan")
        lo, hi = grid[idx[0]], grid[idx[0] + 1]
        glo = g[idx[0]]
        while hi - lo > 1e-10 * hi:
            mid = np.sqrt(lo * hi)
            gm = magnitude(np.array([mid]))[0] - level
            if np.sign(gm) == np.sign(glo):
                lo, glo = mid, gm
            else:
                hi = mid
        return float(np.sqrt(lo * hi))

    def tracking_bandwidth(self):
        """The lowest St at which |H1| falls to 1/sqrt(2) (half power, -3.01 dB)."""
        return self._crossing(lambda st: np.abs(self._eval(self.H1, st)), 1 / np.sqrt(2))

    def rejection_bandwidth(self):
        """The lowest St at which |H2| meets the open loop's |H2_open|: below it the controller
        attenuates the disturbance (the paper's "higher frequency of disturbance rejection")."""
        return self._crossing(
            lambda st: np.abs(self._eval(self.H2, st)) / np.abs(self._eval(self.H2_open, st)), 1.0)


@dataclass
class FrequencyResponse:
    """H1, H2 and H2_open of a :class:`ClosedLoop` at Strouhal numbers ``strouhal`` (complex,
    shape (n,))."""

    strouhal: np.ndarray
    H1: np.ndarray
    H2: np.ndarray
    H2_open: np.ndarray
    tracking_bandwidth: float
    rejection_bandwidth: float

    def magnitude(self):
        return np.abs(self.H1), np.abs(self.H2)

    def phase_deg(self):
        """Unwrapped phases of H1 and H2 (degrees)."""
        return (np.degrees(np.unwrap(np.angle(self.H1))), np.degrees(np.unwrap(np.angle(self.H2))))

    def plot(self, axes=None, label=None, **kwargs):
        from .. import plots

        return plots.closed_loop_plot(self, axes=axes, label=label, **kwargs)


def _stable(poles, dt):
    poles = np.asarray(poles)
    if poles.size == 0:
        return True
    return bool(np.max(np.abs(poles)) < 1.0) if dt is not None else bool(np.max(poles.real) < 0.0)


def _closed_loop_system(G, K, meas, Bw, Dw):
    """The loop of plant G (input 0 the command u, outputs y) and law K (inputs the measured
    outputs y[meas] and the reference r; output u), with a disturbance w entering the plant
    through Bw and its outputs through Dw: the state space from [r, w] to y[0] on the states
    [plant, law]. The feedthrough of both is kept: u = K's direct gain times y[meas], which
    holds u again when the plant has a direct term (an algebraic loop, solved here exactly,
    e.g. the Cl of Eq. 5 through the acceleration); ValueError if it is singular."""
    import control

    A, B, C, D = (np.asarray(M, dtype=float) for M in (G.A, G.B, G.C, G.D))
    Ak, Bk, Ck, Dk = (np.asarray(M, dtype=float) for M in (K.A, K.B, K.C, K.D))
    n, nk = A.shape[0], Ak.shape[0]
    Bky, Bkr, Dky, Dkr = Bk[:, :-1], Bk[:, -1:], Dk[:, :-1], Dk[:, -1:]
    Cm, Dmu, Dmw = C[meas, :], D[meas, :][:, [0]], Dw[meas, :]
    loop = 1.0 - (Dky @ Dmu)
    if abs(loop[0, 0]) < 1e-12:
        raise ValueError("design: the loop is ill-posed (1 - the law's direct gain times the "
                         "plant's direct term from V^2 to the measurements is zero)")
    E = 1.0 / loop[0, 0]
    # u = Fx [x; xk] + Fr r + Fw w
    Fx = E * np.hstack([Dky @ Cm, Ck])
    Fr, Fw = E * Dkr, E * (Dky @ Dmw)
    A0 = np.block([[A, np.zeros((n, nk))], [Bky @ Cm, Ak]])
    Bu0 = np.vstack([B[:, [0]], Bky @ Dmu])
    Bw0 = np.vstack([Bw, Bky @ Dmw])
    Cz0 = np.hstack([C[[0], :], np.zeros((1, nk))])
    Dzu, Dzw = D[[0], :][:, [0]], Dw[[0], :]
    Acl = A0 + Bu0 @ Fx
    Bcl = np.hstack([Bu0 @ Fr + np.vstack([np.zeros((n, 1)), Bkr]), Bw0 + Bu0 @ Fw])
    Ccl = Cz0 + Dzu @ Fx
    Dcl = np.hstack([Dzu @ Fr, Dzw + Dzu @ Fw])
    return control.ss(Acl, Bcl, Ccl, Dcl, G.dt)


def closed_loop(plant, design, *, dt=None, disturbance=None, velocity=None, chord=None):
    """The closed loop of ``design`` (a :class:`~dewing.control.PID` or
    :class:`~dewing.control.LQG`) with ``plant``.

    Parameters
    ----------
    plant : control.StateSpace or a ROM with ``to_statespace()``
        Continuous model from V^2 (input 0; other inputs left open) to the outputs, output 0 Cl.
    design : PID or LQG
        Its ``system(dt)`` gives the law from [measured outputs, Cl_ref] to V^2.
    dt : float, optional
        Sample time (s): the discrete law with the plant held over a sample (``control.c2d``).
        None: the continuous law.
    disturbance : int, optional
        The plant input through which the disturbance of H2 enters (an identified gust
        channel). None (default): an output disturbance added to Cl.
    velocity, chord : float, optional
        For St (m/s, m). Default: the plant's own (a ROM's training run), else the paper's.
    """
    import control

    velocity, chord = flow_scales(plant, velocity, chord)

    K = design.system(dt)
    G = _plant_for(as_statespace(plant), dt)
    meas = tuple(getattr(design, "measurements", (0,)))
    ny = G.noutputs
    B, D = np.asarray(G.B), np.asarray(G.D)
    if disturbance is None:
        # Cl measured = Cl of the plant + d.
        Bw, Dw = np.zeros((G.nstates, 1)), np.eye(ny)[:, [0]]
        H2_open = control.ss([], [], [], [[1.0]], G.dt)
    else:
        j = int(disturbance)
        if not 0 < j < G.ninputs:
            raise ValueError(f"disturbance must name a plant input 1..{G.ninputs - 1} (input 0 is V^2), got {disturbance!r}")
        Bw, Dw = B[:, [j]], D[:, [j]]
        H2_open = control.ss(G.A, B[:, [j]], np.asarray(G.C)[[0], :], D[[0], :][:, [j]], G.dt)
    T = _closed_loop_system(G, K, list(meas), Bw, Dw)
    H1 = control.ss(T.A, T.B[:, [0]], T.C, T.D[:, [0]], T.dt)
    H2 = control.ss(T.A, T.B[:, [1]], T.C, T.D[:, [1]], T.dt)
    # The loop broken at the command: v2 -> plant -> law (reference off), negated.
    Ky = control.ss(K.A, np.asarray(K.B)[:, :-1], K.C, np.asarray(K.D)[:, :-1], K.dt)
    Gm = control.ss(G.A, B[:, [0]], np.asarray(G.C)[list(meas), :], D[list(meas), :][:, [0]], G.dt)
    loop = -control.series(Gm, Ky)
    return ClosedLoop(H1=H1, H2=H2, H2_open=H2_open, loop=loop, dt=dt,
                      velocity=positive(velocity, "velocity"), chord=positive(chord, "chord"),
                      controller=Ky)


@dataclass
class GainSweep:
    """Closed loops over a family of designs (a K_i, K_p or Q_i sweep).

    Attributes
    ----------
    name : str
        What is swept (for labels), e.g. "K_i (V^2/s)".
    values : ndarray
        The swept values, shape (n,).
    loops : list of ClosedLoop
    stable : ndarray of bool
    responses : list of FrequencyResponse
    stability_limit : float
        The value at which the loop loses stability (bisection between the last stable and
        the first unstable value of the sweep), nan if the sweep does not cross it.
    """

    name: str
    values: np.ndarray
    loops: list
    stable: np.ndarray
    responses: list
    stability_limit: float

    def bandwidths(self):
        """(tracking, rejection) St for each value, shape (n, 2)."""
        return np.array([[r.tracking_bandwidth, r.rejection_bandwidth] for r in self.responses])

    def plot(self, axes=None, selected=None):
        from .. import plots

        return plots.gain_sweep_plot(self, axes=axes, selected=selected)


def stability_limit(plant, make_design, low, high, *, dt=None, rtol=1e-6):
    """The parameter value between ``low`` (stable loop) and ``high`` (unstable loop) at which
    the closed loop of ``make_design(value)`` with ``plant`` loses stability, by bisection to
    ``rtol`` relative (geometric midpoints when both are positive). ValueError if the ends do
    not bracket a loss of stability."""
    def is_stable(v):
        return closed_loop(plant, make_design(v), dt=dt).stable

    if not is_stable(low) or is_stable(high):
        raise ValueError(f"stability_limit: low ({low:g}) must give a stable loop and high ({high:g}) "
                         f"an unstable one")
    while abs(high - low) > rtol * max(abs(high), abs(low)):
        mid = np.sqrt(low * high) if low > 0 and high > 0 else 0.5 * (low + high)
        if is_stable(mid):
            low = mid
        else:
            high = mid
    return 0.5 * (low + high)


def gain_sweep(plant, make_design, values, *, name="gain", dt=None, strouhal=None, disturbance=None,
               velocity=None, chord=None):
    """Closed loops of ``make_design(v)`` with ``plant`` for each v in ``values`` (increasing),
    their frequency responses at ``strouhal``, and the stability limit where the sweep crosses it.

    Example: the paper's Q_i sweep, ``gain_sweep(rom, lambda q: LQG(rom, q_states, q), np.arange(
    0.6e10, 1.7e10, 0.2e10), name="Q_i")``.
    """
    values = np.asarray(values, dtype=float)
    if values.ndim != 1 or values.size == 0 or np.any(np.diff(values) <= 0):
        raise ValueError("values must be a non-empty increasing 1-D sequence")
    loops = [closed_loop(plant, make_design(v), dt=dt, disturbance=disturbance, velocity=velocity,
                         chord=chord) for v in values]
    stable = np.array([cl.stable for cl in loops])
    responses = [cl.frequency_response(strouhal) for cl in loops]
    limit = float("nan")
    first_unstable = np.nonzero(~stable)[0]
    if first_unstable.size and first_unstable[0] > 0 and stable[first_unstable[0] - 1]:
        i = first_unstable[0]
        limit = stability_limit(plant, make_design, values[i - 1], values[i], dt=dt)
    return GainSweep(name=name, values=values, loops=loops, stable=stable, responses=responses,
                     stability_limit=limit)
