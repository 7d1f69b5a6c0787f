"""Baselines for the paper's ROMs on the same data: the eigensystem realization algorithm (ERA)
from measured input-output data, and operator inference (the ``opinf`` package) from the POD
states. The numerics are their libraries' (python-control's ``eigensys_realization``, scipy's
``lfilter``, opinf's ``ContinuousModel``) and the regularised least squares of the ROMs; this
module prepares the data and returns comparable results (:func:`modal_table`,
:func:`prediction_error`).

ERA needs the system's Markov parameters (its discrete impulse response). Estimating them
directly from a sweep (``control.markov``, a finite impulse response fitted by least squares)
needs the response to decay within the parameters estimated, which the paper's slow, lightly
damped membrane does not do in a record of useful length (its reason (i) for preferring POD),
and the fit is ill-conditioned for a narrow-band sweep. The observer form of Juang's OKID is
used instead: an ARX model y_k = sum_j a_j y_k-j + sum_j b_j u_k-j (an observer with a deadbeat
gain, so ``arx_order`` of a few times the order suffices whatever the damping) by least
squares, whose impulse response (``scipy.signal.lfilter``) gives as many Markov parameters as
the Hankel matrix needs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._validate import integer, positive
from .statespace import modal_table, run_states
from .structure_based import history

__all__ = ["ERAResult", "OpInfLift", "OpInfResult", "era", "modal_table", "operator_inference",
           "operator_inference_on_pod", "prediction_error", "simulate_era"]


@dataclass
class ERAResult:
    """An ERA model of V^2 -> output.

    Attributes
    ----------
    system : control.StateSpace
        Discrete, sample time ``dt`` (s), in deviations from the data's first sample.
    markov : ndarray, shape (n_markov,)
        The Markov parameters [D, CB, CAB, ...] of the identified ARX model.
    hankel_singular_values : ndarray
        Of the Hankel matrix (to choose the order).
    dt : float
        Sample time (s).
    y0 : float
        The output at the start (the offset of the deviations).
    arx_fit : dict
        Diagnostics of the ARX least squares.
    """

    system: object
    markov: np.ndarray
    hankel_singular_values: np.ndarray
    dt: float
    y0: float
    arx_fit: dict


def era(v2, y, dt, order, *, arx_order=None, hankel_size=100, regularization="gcv") -> ERAResult:
    """ERA from one input-output record that starts at rest at V^2 = 0.

    Parameters
    ----------
    v2 : array_like, shape (N,)
        Input V^2 (V^2), held over each sample interval.
    y : array_like, shape (N,)
        Output (e.g. Cl); its first sample is the offset of the deviations.
    dt : float
        Sampling interval (s).
    order : int
        State dimension of the realization.
    arx_order : int, optional
        Past inputs and outputs of the ARX (observer) model (default ``order``: exact for
        noise-free data of a system of that order; a few times more with noise).
    hankel_size : int
        Rows and columns of the Hankel matrix (2 hankel_size + 1 Markov parameters); with
        samples much finer than the periods, it must span a good part of the slowest one.
    regularization : {"gcv", "lcurve", "none"} or float
        Of the ARX least squares (:func:`~dewing.rom.regularized_lstsq`; the lagged samples
        are nearly collinear at fine sampling).
    """
    import control
    from scipy.signal import lfilter

    from ._lstsq import regularized_lstsq

    u = np.asarray(v2, dtype=float)
    u = history(u, "v2", u.size)
    y = history(y, "y", u.size, like="v2")
    dt = positive(dt, "dt")
    order = integer(order, "order", minimum=1)
    p = integer(order if arx_order is None else arx_order, "arx_order", minimum=order)
    hankel_size = integer(hankel_size, "hankel_size", minimum=2 * order)
    n_markov = 2 * hankel_size + 1
    yd = y - y[0]
    N = u.size
    # y_k = b_0 u_k + sum_{j=1..p} (b_j u_k-j + a_j y_k-j), k = p .. N-1
    cols = [u[p - j:N - j] for j in range(p + 1)] + [yd[p - j:N - j] for j in range(1, p + 1)]
    fit = regularized_lstsq(np.column_stack(cols), yd[p:], regularization, name="y")
    b, a = fit.coefficients[:p + 1], fit.coefficients[p + 1:]
    impulse = np.zeros(n_markov)
    impulse[0] = 1.0
    h = lfilter(b, np.concatenate([[1.0], -a]), impulse)
    sys, s = control.eigensys_realization(h, order, m=hankel_size, n=hankel_size)
    return ERAResult(control.ss(sys.A, sys.B, sys.C, sys.D, dt), h, np.asarray(s), dt, float(y[0]),
                     fit.as_dict())


@dataclass
class OpInfResult:
    """An operator-inference model q' = A q + B u + c, fitted by ``opinf``.

    Attributes
    ----------
    A : ndarray, shape (r, r)
    B : ndarray, shape (r, 1)
    c : ndarray, shape (r,)
    model : opinf.models.ContinuousModel
    """

    A: np.ndarray
    B: np.ndarray
    c: np.ndarray
    model: object

    def simulate(self, t, v2, C, D=None, x0=None):
        """Outputs C q + D V^2 over ``t`` (s) for V^2 held over each interval, by the C++
        loop (a :class:`~dewing.rom.LinearSystem` with the constant c as a second input held
        at 1). ``x0``: initial q (default zeros). Returns shape (len(t), p)."""
        from .linear_system import LinearSystem

        C = np.atleast_2d(np.asarray(C, dtype=float))
        D = np.zeros((C.shape[0], 1)) if D is None else np.atleast_2d(D)
        s = LinearSystem(self.A, np.column_stack([self.B[:, 0], self.c]), C,
                         np.column_stack([D[:, 0], np.zeros(C.shape[0])]), inputs=["V2", "one"],
                         state=x0)
        s.set_input(1, 1.0)
        x, v2 = run_states(s, t, v2)
        return x @ C.T + np.outer(v2, D[:, 0])

    def statespace(self, C):
        """A ``control.StateSpace`` with the output rows ``C`` (p x r), in deviations."""
        import control

        return control.ss(self.A, self.B, np.atleast_2d(C), np.zeros((np.atleast_2d(C).shape[0], 1)))


def operator_inference(states, ddts, v2, *, regularization=0.0) -> OpInfResult:
    """Operator inference of q' = A q + B V^2 + c with ``opinf`` (operators "cAB", Tikhonov
    regulariser ``regularization`` on all operator entries, opinf's L2Solver).

    Parameters
    ----------
    states : array_like, shape (r, N)
        Reduced states (e.g. {a', a} of the structure-based ROM).
    ddts : array_like, shape (r, N)
        Their time derivatives.
    v2 : array_like, shape (N,)
    """
    import opinf

    Q = np.asarray(states, dtype=float)
    dQ = np.asarray(ddts, dtype=float)
    if Q.ndim != 2 or dQ.shape != Q.shape:
        raise ValueError("states and ddts must be 2-D arrays of the same shape (r, N)")
    u = history(v2, "v2", Q.shape[1])
    # Scale the input to order one: opinf's regulariser acts on the raw operator entries.
    scale = float(np.max(np.abs(u))) or 1.0
    solver = opinf.lstsq.L2Solver(regularizer=float(regularization)) if regularization else None
    model = opinf.models.ContinuousModel("cAB", solver=solver)
    model.fit(Q, dQ, (u / scale)[None, :])
    A = model.A_.entries
    B = model.B_.entries.reshape(-1, 1) / scale
    c = model.c_.entries.reshape(-1)
    return OpInfResult(A, B, c, model)


@dataclass
class OpInfLift:
    """Operator inference on POD states with the lift as its output (the baseline beside the
    structure-based ROM, :func:`operator_inference_on_pod`).

    Attributes
    ----------
    model : OpInfResult
        q' = A q + B V^2 + c on q = {Phi^T w', Phi^T w}.
    modes : ndarray, shape (m, r)
        The orthonormal POD modes Phi.
    C : ndarray, shape (2 r,)
    D : float
        Cl = C q + D V^2 + cl0, fitted by the regularised least squares.
    cl0 : float
    q0 : ndarray, shape (2 r,)
        The training record's first state (the start of :meth:`simulate` by default).
    """

    model: OpInfResult
    modes: np.ndarray
    C: np.ndarray
    D: float
    cl0: float
    q0: np.ndarray

    def simulate(self, t, v2, q0=None):
        """Cl over ``t`` (s) for V^2 held over each interval, from ``q0`` (default: the
        training record's first state). Returns shape (len(t),)."""
        x0 = self.q0 if q0 is None else np.asarray(q0, dtype=float)
        return self.model.simulate(t, v2, self.C[None, :], [[self.D]], x0=x0)[:, 0] + self.cl0

    def modal_table(self, chord, velocity):
        """St and damping ratio of the fitted operator A (:func:`modal_table`)."""
        import control

        n = self.model.A.shape[0]
        return modal_table(control.ss(self.model.A, self.model.B, np.eye(n), np.zeros((n, 1))),
                           chord, velocity)


def operator_inference_on_pod(modes, displacement, velocity, acceleration, v2, cl, *,
                              regularization=0.0, cl_regularization="gcv") -> OpInfLift:
    """opinf on the POD states of a structural record, q = {Phi^T w', Phi^T w} with their
    derivatives {Phi^T w'', Phi^T w'} (no second-order structure imposed), and Cl fitted on
    {q, V^2, 1}.

    Parameters
    ----------
    modes : array_like, shape (m, r)
        Orthonormal POD modes Phi (e.g. a :class:`~dewing.rom.StructureBasedROM`'s ``modes``).
    displacement, velocity, acceleration : array_like, shape (m, N)
        Out-of-plane displacement (m), velocity (m/s), acceleration (m/s^2) at the stations.
    v2, cl : array_like, shape (N,)
    regularization : float
        opinf's Tikhonov regulariser (:func:`operator_inference`).
    cl_regularization : {"gcv", "lcurve", "none"} or float
        Of the Cl map (:func:`~dewing.rom.regularized_lstsq`).
    """
    from ._lstsq import regularized_lstsq
    from .structure_based import snapshot_matrix

    Phi = np.asarray(modes, dtype=float)
    if Phi.ndim != 2:
        raise ValueError(f"modes must be a 2-D array (m, r), got shape {Phi.shape}")
    W = snapshot_matrix(displacement, "displacement", Phi.shape[0], like="modes")
    N = W.shape[1]
    Wd = snapshot_matrix(velocity, "velocity", Phi.shape[0], N, like="displacement")
    Wdd = snapshot_matrix(acceleration, "acceleration", Phi.shape[0], N, like="displacement")
    u = history(v2, "v2", N, like="displacement")
    y = history(cl, "cl", N, like="displacement")
    q = np.vstack([Phi.T @ Wd, Phi.T @ W])
    dq = np.vstack([Phi.T @ Wdd, Phi.T @ Wd])
    oi = operator_inference(q, dq, u, regularization=regularization)
    r = q.shape[0]
    fit = regularized_lstsq(np.column_stack([q.T, u, np.ones(N)]), y, cl_regularization, name="cl")
    g = fit.coefficients
    return OpInfLift(oi, Phi, g[:r], float(g[r]), float(g[r + 1]), q[:, 0].copy())


def simulate_era(result: ERAResult, t, v2):
    """The ERA model's output (with its offset y0) over ``t`` (s, sampled at its dt) for V^2
    held over each interval, by the C++ loop."""
    from .linear_system import LinearSystem

    s = LinearSystem.from_statespace(result.system, inputs=["V2"])
    x, v2 = run_states(s, t, v2)
    sys = result.system
    return (x @ np.asarray(sys.C).T)[:, 0] + np.asarray(sys.D)[0, 0] * v2 + result.y0


def prediction_error(y_model, y_data, norm="max"):
    """The error norms of the comparisons: ``norm="max"``: max |y_model - y_data| / (max y_data
    - min y_data); ``"rms"``: ||y_model - y_data||_2 / ||y_data - mean(y_data)||_2."""
    y_model, y_data = np.asarray(y_model, dtype=float), np.asarray(y_data, dtype=float)
    if norm == "max":
        return float(np.max(np.abs(y_model - y_data)) / np.ptp(y_data))
    if norm == "rms":
        return float(np.linalg.norm(y_model - y_data) / np.linalg.norm(y_data - y_data.mean()))
    raise ValueError(f"norm must be 'max' or 'rms', got {norm!r}")
