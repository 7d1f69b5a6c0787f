"""The structure-based ROM of the paper's section III.A (Eqs. 3-5).

POD of the out-of-plane displacements gives Phi (m x n); the displacement, velocity and
acceleration histories projected on it give a, a', a''; the mass-normalised C*, K*, G* of

    a'' + C* a' + K* a = G* V^2 (+ g0)                                  (Eq. 3)

and Gamma of

    Cl = Gamma {a'', a', a} (+ Cl0)                                      (Eq. 5)

are the least-squares solutions over every instant, Tikhonov-regularised (parameter by GCV or
the L-curve, reported). The constants g0 and Cl0 (``intercept=True``, the default) carry the
static aeroelastic state at V = 0 (the membrane is cambered and lifts without voltage), which
Eqs. 3 and 5 as printed cannot; ``intercept=False`` is the literal form. The state space of
Eq. 4 with q = {a', a} is kept in deviations from the equilibrium at V^2 = 0.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._lstsq import regularized_lstsq
from .pod import DEFAULT_ENERGY, POD, pod
from .statespace import StateSpaceROM, optional_scale, register_kind

__all__ = ["StructureBasedROM", "snapshot_matrix"]


def snapshot_matrix(value, name, m=None, n=None, like=None):
    """``value`` as a float array of shape (m, n) (one snapshot per column), or ValueError
    naming ``name`` (and ``like``, the argument the shape came from)."""
    X = np.asarray(value, dtype=float)
    if X.ndim != 2:
        raise ValueError(f"{name} must be a 2-D array with one snapshot per column, got shape {X.shape}")
    if (m is not None and X.shape[0] != m) or (n is not None and X.shape[1] != n):
        want = f"({m if m is not None else 'm'}, {n if n is not None else 'n_snapshots'})"
        src = f" (that of {like})" if like else ""
        raise ValueError(f"{name} must have shape {want}{src}, got {X.shape}")
    if not np.all(np.isfinite(X)):
        raise ValueError(f"{name} holds NaN or inf")
    return X


def history(value, name, n, like=None):
    """A scalar history of ``n`` samples, or ValueError naming ``name`` (and ``like``, the
    argument whose snapshots set n)."""
    v = np.asarray(value, dtype=float)
    if v.shape != (n,):
        src = f" of {like}" if like else ""
        raise ValueError(f"{name} must have shape ({n},) (one value per snapshot{src}), got {v.shape}")
    if not np.all(np.isfinite(v)):
        raise ValueError(f"{name} holds NaN or inf")
    return v


@register_kind
@dataclass(repr=False)
class StructureBasedROM(StateSpaceROM):
    """Eqs. 3-5, identified by :meth:`identify`. Attributes beyond :class:`StateSpaceROM`:

    Attributes
    ----------
    damping, stiffness : ndarray, shape (n, n)
        C* (1/s) and K* (1/s^2) of Eq. 3.
    gain : ndarray, shape (n,)
        G* (amplitude units / (s^2 V^2)).
    constant : ndarray, shape (n,)
        g0 (zeros without intercept).
    gamma : ndarray, shape (3 n,)
        Gamma of Eq. 5, acting on {a'', a', a}.
    cl0 : float
    modes : ndarray, shape (m, n)
        The POD basis Phi.
    """

    damping: np.ndarray = None
    stiffness: np.ndarray = None
    gain: np.ndarray = None
    constant: np.ndarray = None
    gamma: np.ndarray = None
    cl0: float = 0.0
    modes: np.ndarray = None

    kind = "StructureBasedROM"

    @classmethod
    def identify(cls, displacement, velocity, acceleration, v2, cl, *, energy=DEFAULT_ENERGY,
                 n_modes=None, basis: POD = None, regularization="gcv", intercept=True,
                 chord=None, velocity_inf=None, training_case=None):
        """Identify Eqs. 3-5 from one full-order history.

        Parameters
        ----------
        displacement, velocity, acceleration : array_like, shape (m, N)
            Out-of-plane displacement (m), velocity (m/s) and acceleration (m/s^2) at the m
            structural stations, one snapshot per column.
        v2 : array_like, shape (N,)
            The input V^2 (V^2) at each snapshot.
        cl : array_like, shape (N,)
            Lift coefficient at each snapshot.
        energy : float
            POD energy criterion in (0, 1] (default 0.9995, the paper's).
        n_modes : int, optional
            Keep this many POD modes instead.
        basis : POD, optional
            A basis computed beforehand (then ``energy`` and ``n_modes`` are not used).
        regularization : {"gcv", "lcurve", "none"} or float
            Tikhonov parameter choice (see :func:`~dewing.rom._lstsq.regularized_lstsq`).
        intercept : bool
            Identify the constants g0 and Cl0 (default True; see the module docstring).
        chord, velocity_inf : float, optional
            c (m) and V_inf (m/s), kept for Strouhal numbers.
        training_case : dict, optional
            A description of the training run, stored with the ROM.
        """
        W = snapshot_matrix(displacement, "displacement")
        m, N = W.shape
        Wd = snapshot_matrix(velocity, "velocity", m, N, like="displacement")
        Wdd = snapshot_matrix(acceleration, "acceleration", m, N, like="displacement")
        u = history(v2, "v2", N, like="displacement")
        y = history(cl, "cl", N, like="displacement")
        chord = optional_scale(chord, "chord")
        velocity_inf = optional_scale(velocity_inf, "velocity_inf")
        if basis is None:
            basis = pod(W, energy, n_modes=n_modes, name="displacement")
        elif basis.modes.shape[0] != m:
            raise ValueError(f"basis: its modes have {basis.modes.shape[0]} rows, the snapshots {m}")
        Phi = basis.modes
        n = Phi.shape[1]
        # Projection on the orthonormal basis; a mean subtracted by the POD only shapes the
        # basis (Eq. 3 acts on the total amplitudes).
        a, ad, add = Phi.T @ W, Phi.T @ Wd, Phi.T @ Wdd
        one = np.ones((1, N)) if intercept else np.zeros((0, N))
        # Eq. (3): a'' = [-C*, -K*, G*, g0] {a', a, V^2, 1}
        X3 = np.vstack([ad, a, u[None, :], one]).T
        fit3 = regularized_lstsq(X3, add.T, regularization, name="displacement")
        theta = fit3.coefficients.T
        Cs, Ks = -theta[:, :n], -theta[:, n:2 * n]
        G = theta[:, 2 * n]
        g0 = theta[:, 2 * n + 1] if intercept else np.zeros(n)
        # Eq. (5): Cl = Gamma {a'', a', a} + Cl0
        X5 = np.vstack([add, ad, a, one]).T
        fit5 = regularized_lstsq(X5, y, regularization, name="cl")
        gamma = fit5.coefficients[:3 * n]
        cl0 = float(fit5.coefficients[3 * n]) if intercept else 0.0
        settings = {
            "rom": "structure-based (Eqs. 3-5)", "n_modes": n, "energy": basis.energy_criterion,
            "pod_cumulative_energy": basis.cumulative_energy[:n], "subtract_mean": basis.subtract_mean,
            "intercept": bool(intercept), "n_snapshots": N,
            "eq3_fit": fit3.as_dict(), "eq5_fit": fit5.as_dict(),
            "training_case": training_case or {},
        }
        return cls._assemble(Cs, Ks, G, g0, gamma, cl0, Phi, chord, velocity_inf, settings)

    @classmethod
    def _assemble(cls, Cs, Ks, G, g0, gamma, cl0, Phi, chord, velocity, settings):
        n = Cs.shape[0]
        I, Z = np.eye(n), np.zeros((n, n))
        # Eq. (4): q = {a', a}
        A = np.block([[-Cs, -Ks], [I, Z]])
        B = np.concatenate([G, np.zeros(n)])[:, None]
        g_dd, g_d, g_a = gamma[:n], gamma[n:2 * n], gamma[2 * n:]
        # Eq. (5) with a'' from Eq. (3): Cl = (G_d - G_dd C*) a' + (G_a - G_dd K*) a + G_dd G* V^2
        C = np.concatenate([g_d - g_dd @ Cs, g_a - g_dd @ Ks])[None, :]
        D = np.array([[g_dd @ G]])
        b0 = np.concatenate([g0, np.zeros(n)])
        x_eq = -np.linalg.solve(A, b0) if np.any(b0) else np.zeros(2 * n)
        y_eq = C @ x_eq + g_dd @ g0 + cl0
        names = [f"da{i}" for i in range(n)] + [f"a{i}" for i in range(n)]
        return cls(A, B, C, D, names, ["cl"], x_eq, np.atleast_1d(y_eq), chord, velocity, settings,
                   damping=Cs, stiffness=Ks, gain=G, constant=g0, gamma=gamma, cl0=cl0, modes=Phi)

    def _extra_arrays(self):
        return {"damping": self.damping, "stiffness": self.stiffness, "gain": self.gain,
                "constant": self.constant, "gamma": self.gamma, "cl0": np.array(self.cl0),
                "modes": self.modes}

    @classmethod
    def _from_file(cls, kw, extra):
        e = dict(extra)
        e["cl0"] = float(e["cl0"])
        return cls(**kw, **e)
