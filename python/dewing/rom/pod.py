"""Proper orthogonal decomposition by the snapshot method (the paper's section III).

The snapshots are the columns of a matrix (one instant per column). The modes are the left
singular vectors of the snapshot matrix (thin SVD, or a randomized SVD for large sets); the
energy of mode i is sigma_i^2 / sum_j sigma_j^2 and the basis is the fewest modes whose
cumulative energy reaches the criterion (the paper's 99.95 %, section IV.A).

Mean subtraction: the paper does not subtract the mean. Its modes at V0 = 150 and 250 V "are
very similar in shape ... and their amplitudes proportional to the square ratio of the applied
voltages" (section IV.A), which holds for modes of the raw fields, where the mean camber (driven
by the mean of V^2) is part of the first mode. ``subtract_mean=False`` is therefore the default;
with True the modes describe the fluctuations about the temporal mean, kept in ``mean``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._validate import integer

__all__ = ["DEFAULT_ENERGY", "POD", "pod"]

DEFAULT_ENERGY = 0.9995


@dataclass
class POD:
    """A POD basis.

    Attributes
    ----------
    modes : ndarray, shape (m, n_modes)
        Orthonormal spatial modes (columns), in the units of the snapshots divided by their
        scale: they are unit vectors in R^m.
    singular_values : ndarray, shape (r,)
        All singular values computed (r = min(m, n_snapshots) for the thin SVD, the sketch
        size for the randomized one), descending.
    energy : ndarray, shape (r,)
        Energy fraction of each computed mode, sigma_i^2 / ||X||_F^2.
    cumulative_energy : ndarray, shape (r,)
        Cumulative sum of ``energy`` (the paper's Fig. 2b).
    n_modes : int
        Modes kept: the fewest reaching ``energy_criterion`` (or the number asked for).
    mean : ndarray, shape (m,)
        The temporal mean subtracted before the decomposition (zeros without subtraction).
    energy_criterion : float
    subtract_mean : bool
    method : str
        "svd" or "randomized".
    n_snapshots : int
        Snapshots decomposed (0 if unknown): sigma_i / sqrt(n_snapshots) is mode i's rms
        amplitude over the record.
    """

    modes: np.ndarray
    singular_values: np.ndarray
    energy: np.ndarray
    cumulative_energy: np.ndarray
    n_modes: int
    mean: np.ndarray
    energy_criterion: float
    subtract_mean: bool
    method: str
    n_snapshots: int = 0

    def project(self, snapshots):
        """Modal amplitudes a = Phi^T (X - mean), shape (n_modes, n_snapshots) (or (n_modes,))."""
        X = np.asarray(snapshots, dtype=float)
        centred = X - (self.mean[:, None] if X.ndim == 2 else self.mean)
        return self.modes.T @ centred

    def reconstruct(self, amplitudes):
        """Snapshots mean + Phi a from amplitudes of shape (n_modes, ...)."""
        a = np.asarray(amplitudes, dtype=float)
        out = self.modes @ a
        return out + (self.mean[:, None] if out.ndim == 2 else self.mean)

    def plot(self, ax=None, n=None, label=None):
        """The cumulative energy against the number of modes (the paper's Fig. 2b)."""
        from ..plots import pod_energy_plot

        return pod_energy_plot(self, ax=ax, n=n, label=label)

    def plot_modes(self, x, chord, n=4, axes=None, label=None):
        """The first ``n`` kept modes against x/c (the paper's Fig. 2a), one panel a mode; see
        :func:`dewing.plots.pod_modes_plot`."""
        from ..plots import pod_modes_plot

        return pod_modes_plot({label: self}, x, chord, n=n, axes=axes)


def _randomized_svd(X, rank, oversampling, power_iterations, rng):
    # Halko, Martinsson & Tropp (2011), Algorithm 4.4: a range finder with subspace iterations.
    m, n = X.shape
    k = min(rank + oversampling, m, n)
    Q = np.linalg.qr(X @ rng.standard_normal((n, k)))[0]
    for _ in range(power_iterations):
        Q = np.linalg.qr(X.T @ Q)[0]
        Q = np.linalg.qr(X @ Q)[0]
    Ub, s, _ = np.linalg.svd(Q.T @ X, full_matrices=False)
    return Q @ Ub, s


def pod(snapshots, energy: float = DEFAULT_ENERGY, *, n_modes: int | None = None,
        subtract_mean: bool = False, method: str = "svd", rank: int | None = None,
        oversampling: int = 10, power_iterations: int = 2, seed: int = 0,
        name: str = "snapshots") -> POD:
    """POD of a snapshot matrix.

    Parameters
    ----------
    snapshots : array_like, shape (m, n_snapshots)
        One snapshot per column (e.g. the deflection at the m stations, in m).
    energy : float
        Energy criterion in (0, 1]: the basis is the fewest modes whose cumulative energy is at
        least this. Default 0.9995 (the paper's 99.95 %).
    n_modes : int, optional
        Keep exactly this many modes instead.
    subtract_mean : bool
        Decompose the fluctuations about the temporal mean (default False, the paper's
        reading; see the module docstring).
    method : {"svd", "randomized"}
        Thin SVD (default) or a randomized SVD for large snapshot sets, which computes
        ``rank`` modes (default: n_modes or 20) with ``oversampling`` extra columns and
        ``power_iterations`` subspace iterations, seeded by ``seed``. Energies are fractions
        of the exact total ||X||_F^2 in both cases.
    name : str
        The argument named in error messages.

    Returns
    -------
    POD

    Raises
    ------
    ValueError
        A snapshot matrix that is not 2-D, is empty or holds NaN or inf; an energy outside
        (0, 1]; an unknown method; or an energy criterion the computed modes cannot reach.
    """
    X = np.asarray(snapshots, dtype=float)
    if X.ndim != 2 or X.shape[0] < 1 or X.shape[1] < 1:
        raise ValueError(f"{name} must be a 2-D array with one snapshot per column, got shape {X.shape}")
    if not np.all(np.isfinite(X)):
        raise ValueError(f"{name} holds NaN or inf")
    try:
        energy = float(energy)
    except (TypeError, ValueError):
        raise ValueError(f"energy must be a number in (0, 1], got {energy!r}") from None
    if not (0.0 < energy <= 1.0):
        raise ValueError(f"energy must be in (0, 1], got {energy!r}")
    if method not in ("svd", "randomized"):
        raise ValueError(f"method must be 'svd' or 'randomized', got {method!r}")
    m, ns = X.shape
    if n_modes is not None:
        n_modes = integer(n_modes, "n_modes", minimum=1, maximum=min(m, ns))
    mean = X.mean(axis=1) if subtract_mean else np.zeros(m)
    Xc = X - mean[:, None]
    total = float(np.sum(Xc * Xc))
    if total == 0.0:
        raise ValueError(f"{name} are all zero{' after subtracting the mean' if subtract_mean else ''}")
    if method == "svd":
        U, s, _ = np.linalg.svd(Xc, full_matrices=False)
    else:
        r = integer(rank if rank is not None else (n_modes or 20), "rank", minimum=1)
        U, s = _randomized_svd(Xc, r, integer(oversampling, "oversampling", minimum=0),
                               integer(power_iterations, "power_iterations", minimum=0),
                               np.random.default_rng(seed))
    if n_modes is not None and n_modes > len(s):
        raise ValueError(f"n_modes: {n_modes} modes asked for, the randomized SVD computed {len(s)}; "
                         f"raise rank")
    frac = s * s / total
    cum = np.cumsum(frac)
    if n_modes is None:
        # Round-off: a criterion of 1 is reached when the remainder is at round-off level.
        reached = np.nonzero(cum >= energy - 64 * np.finfo(float).eps)[0]
        if reached.size == 0:
            raise ValueError(f"energy: the {len(s)} computed modes hold {cum[-1]:.6g} of the energy, "
                             f"less than the criterion {energy:g}; raise rank (randomized) or lower energy")
        n_modes = int(reached[0]) + 1
    return POD(U[:, :n_modes].copy(), s, frac, cum, n_modes, mean, energy, bool(subtract_mean), method,
               ns)
