"""Tikhonov-regularised least squares with the parameter chosen by GCV or the L-curve: the one
solver behind every identification of the reduced-order models (Eqs. 3, 5 and 10).

The regressors of an identification have very different scales (modal accelerations,
velocities, displacements, V^2 in V^2), so each column of the design matrix is scaled to unit
norm before the fit and the coefficients are scaled back afterwards: the penalty acts on the
scaled coefficients, and the parameter is relative to the largest singular value of the scaled
design matrix.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["REGULARIZATION_METHODS", "LeastSquaresFit", "regularized_lstsq"]

REGULARIZATION_METHODS = ("gcv", "lcurve", "none")

# The parameter's search range, relative to the largest singular value of the scaled design
# matrix: below 1e-12 it no longer changes a double-precision solution.
_LAMBDA_RANGE = (1e-12, 1.0)
_GRID = 241


@dataclass
class LeastSquaresFit:
    """The solution of min ||X theta - Y||^2 + lam^2 ||S theta||^2 (S: the column scaling).

    Attributes
    ----------
    coefficients : ndarray, shape (n_regressors, n_targets)
    regularization : float
        The parameter lam, relative to the largest singular value of the column-scaled design
        matrix (0: plain least squares).
    method : str
        "gcv", "lcurve", "none" or "fixed".
    relative_residual : float
        ||X theta - Y||_F / ||Y||_F.
    condition_number : float
        Of the column-scaled design matrix.
    n_samples : int
    """

    coefficients: np.ndarray
    regularization: float
    method: str
    relative_residual: float
    condition_number: float
    n_samples: int

    def as_dict(self):
        return {"regularization": self.regularization, "method": self.method,
                "relative_residual": self.relative_residual,
                "condition_number": self.condition_number, "n_samples": self.n_samples}


def _curvature_corner(rho, eta):
    """Index of maximum curvature of the curve (log rho, log eta) (the L-curve's corner)."""
    x, y = np.log(rho), np.log(eta)
    t = np.arange(len(x), dtype=float)
    dx, dy = np.gradient(x, t), np.gradient(y, t)
    ddx, ddy = np.gradient(dx, t), np.gradient(dy, t)
    kappa = (dx * ddy - dy * ddx) / np.maximum((dx * dx + dy * dy) ** 1.5, 1e-300)
    return int(np.argmax(kappa[1:-1]) + 1)


def regularized_lstsq(X, Y, regularization="gcv", *, name="data"):
    """Solve X theta ~ Y in the Tikhonov sense.

    Parameters
    ----------
    X : ndarray, shape (n_samples, n_regressors)
        The design matrix, one sample per row.
    Y : ndarray, shape (n_samples,) or (n_samples, n_targets)
    regularization : {"gcv", "lcurve", "none"} or float
        How lam is chosen: generalized cross-validation (default), the corner of the L-curve,
        none (plain least squares, lam = 0), or a given value (relative to the largest singular
        value of the column-scaled X).
    name : str
        Named in error messages.

    Returns
    -------
    LeastSquaresFit

    Raises
    ------
    ValueError
        Fewer samples than regressors, non-finite data, or an unknown method.
    """
    X = np.asarray(X, dtype=float)
    Y = np.asarray(Y, dtype=float)
    vector = Y.ndim == 1
    if vector:
        Y = Y[:, None]
    n, p = X.shape
    if n < p:
        raise ValueError(f"{name}: {n} snapshots for {p} unknowns per equation; the least-squares "
                         f"identification needs at least as many snapshots as unknowns")
    if not (np.all(np.isfinite(X)) and np.all(np.isfinite(Y))):
        raise ValueError(f"{name}: the snapshots hold NaN or inf")
    scale = np.linalg.norm(X, axis=0)
    scale[scale == 0] = 1.0
    U, s, Vt = np.linalg.svd(X / scale, full_matrices=False)
    beta = U.T @ Y
    s_max = s[0] if s.size else 1.0
    cond = float(s[0] / s[-1]) if s[-1] > 0 else float("inf")
    # The part of Y outside the column space of X: a residual no lam removes.
    r0 = max(np.linalg.norm(Y) ** 2 - np.linalg.norm(beta) ** 2, 0.0)

    def solve(lam):
        f = s / (s * s + (lam * s_max) ** 2)
        return Vt.T @ (f[:, None] * beta)

    if isinstance(regularization, str):
        method = regularization.lower()
        if method not in REGULARIZATION_METHODS:
            raise ValueError(f"regularization must be one of {REGULARIZATION_METHODS} or a "
                             f"non-negative number, got {regularization!r}")
    else:
        lam = float(regularization)
        if not (lam >= 0.0) or not np.isfinite(lam):
            raise ValueError(f"regularization must be non-negative and finite, got {regularization!r}")
        method = "fixed"

    if method == "none":
        lam = 0.0
    elif method in ("gcv", "lcurve"):
        lams = np.logspace(np.log10(_LAMBDA_RANGE[0]), np.log10(_LAMBDA_RANGE[1]), _GRID)
        filt = (s * s)[None, :] / ((s * s)[None, :] + (lams[:, None] * s_max) ** 2)  # (grid, k)
        resid = np.sum(((1 - filt)[:, :, None] * beta[None]) ** 2, axis=(1, 2)) + r0
        if method == "gcv":
            dof = n - np.sum(filt, axis=1)
            gcv = resid / np.maximum(dof, 1e-300) ** 2
            lam = float(lams[int(np.argmin(gcv))])
        else:
            eta = np.sum(((filt / np.maximum(s, 1e-300)[None, :])[:, :, None] * beta[None]) ** 2, axis=(1, 2))
            lam = float(lams[_curvature_corner(np.sqrt(np.maximum(resid, 1e-300)), np.sqrt(eta))])
    theta = solve(lam) / scale[:, None]
    res = np.linalg.norm(X @ theta - Y)
    ny = np.linalg.norm(Y)
    fit = LeastSquaresFit(theta[:, 0] if vector else theta, lam, method,
                          float(res / ny) if ny > 0 else float(res), cond, n)
    return fit
