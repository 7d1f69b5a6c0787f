"""The string finite-element model of the paper's section III.B (Eqs. 6 and 8): the membrane
as a taut string of linear two-node elements at the structural stations, no bending stiffness,
constant chordwise positions, pinned ends.

Per element e of length L_e, thickness h_e, in-plane prestress sigma0 (so tension
T_e = sigma0 h_e, N/m), density rho, permittivity eps and electrode coverage theta_e:

    M_e   = rho h_e L_e / 6 [[2, 1], [1, 2]]                  consistent mass (kg/m per span)
    K_e^V = (sigma0 h_e - theta_e eps V^2 / h_e) / L_e [[1, -1], [-1, 1]]          (Eq. 6)
    F_e   = L_e / 6 [[2, 1], [1, 2]]                           pressure-jump load
    Psi_e = eps / (h_e L_e) [[y_i, -y_i+1], [-y_i, y_i+1]]                         (Eq. 8)

with y the deflection of the reference configuration and theta_e the mean of the nodal
electrode indicators theta_j (the paper's theta, one per node). M w'' + K(V) w = F dp is the
string under the pressure jump dp (Pa, positive up); the linearised Maxwell load Psi theta V^2
is what K(V) w loses against K(0) w at w = y (Eq. 9's input).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from .._validate import integer, positive

__all__ = ["StringModel", "StringModes"]


@dataclass
class StringModes:
    """Vacuum modes K(V) phi = omega^2 M phi of a :class:`StringModel`.

    Attributes
    ----------
    frequencies : ndarray, shape (n,)
        Natural frequencies (Hz), ascending.
    shapes : ndarray, shape (m, n)
        Mass-normalised mode shapes at the m stations (zero at the pinned ends), phi^T M phi = I.
    voltage : float
        The voltage (V) of the stiffness they were computed with.
    """

    frequencies: np.ndarray
    shapes: np.ndarray
    voltage: float

    def strouhal(self, chord, velocity):
        """St = f c / V_inf (-)."""
        return self.frequencies * positive(chord, "chord") / positive(velocity, "velocity")


def _per_element(value, name, n_el):
    v = np.broadcast_to(np.asarray(value, dtype=float), (n_el,)).copy()
    if not np.all(np.isfinite(v)) or np.any(v <= 0):
        raise ValueError(f"{name} must be positive and finite (one value or one per element)")
    return v


class StringModel:
    """The string model of Eqs. 6 and 8.

    Parameters
    ----------
    x : array_like, shape (m,)
        Stations (m), strictly increasing, from the leading-edge to the trailing-edge support.
    tension : float or array_like, shape (m - 1,)
        Prestress resultant sigma0 h_e per element (N/m), e.g. a prestressed structural state's
        chordwise tension.
    thickness : float or array_like, shape (m - 1,)
        h_e (m), the prestretched thickness.
    density : float
        rho (kg/m^3).
    permittivity : float
        eps (F/m), e.g. 2.7 eps0.
    electrode : array_like, shape (m,), optional
        The nodal electrode indicators theta_j in [0, 1] (default ones: the integral actuation).
    reference_deflection : array_like, shape (m,), optional
        y of Eq. 8 (m), the deflection of the reference configuration (default zeros).
    """

    def __init__(self, x, tension, thickness, density, permittivity, *, electrode=None,
                 reference_deflection=None):
        x = np.asarray(x, dtype=float)
        if x.ndim != 1 or x.size < 3 or not np.all(np.isfinite(x)) or np.any(np.diff(x) <= 0):
            raise ValueError("x must be a 1-D array of at least 3 strictly increasing stations")
        self.x = x
        n_el = x.size - 1
        self.length = np.diff(x)
        self.tension = _per_element(tension, "tension", n_el)
        self.thickness = _per_element(thickness, "thickness", n_el)
        self.density = positive(density, "density")
        self.permittivity = positive(permittivity, "permittivity")
        self.electrode = self._nodal(electrode, "electrode", 1.0)
        if np.any(self.electrode < 0) or np.any(self.electrode > 1):
            raise ValueError("electrode must lie in [0, 1]")
        self.reference_deflection = self._nodal(reference_deflection, "reference_deflection", 0.0)

    @property
    def n_stations(self):
        return self.x.size

    def _nodal(self, value, name, default):
        if value is None:
            return np.full(self.x.size, default)
        v = np.asarray(value, dtype=float)
        if v.shape != self.x.shape or not np.all(np.isfinite(v)):
            raise ValueError(f"{name} must be finite with one value per station, shape {self.x.shape}")
        return v

    def with_electrode(self, electrode):
        """The same string with another electrode layout theta (one value per station)."""
        out = StringModel(self.x, self.tension, self.thickness, self.density, self.permittivity,
                          electrode=electrode, reference_deflection=self.reference_deflection)
        return out

    def _assemble(self, coef, pattern):
        # Sum of coef_e * pattern (2 x 2) over elements into an (m, m) matrix.
        m = self.x.size
        K = np.zeros((m, m))
        i = np.arange(m - 1)
        K[i, i] += coef * pattern[0, 0]
        K[i, i + 1] += coef * pattern[0, 1]
        K[i + 1, i] += coef * pattern[1, 0]
        K[i + 1, i + 1] += coef * pattern[1, 1]
        return K

    def mass(self):
        """M (kg/m per metre of span), shape (m, m)."""
        return self._assemble(self.density * self.thickness * self.length / 6,
                              np.array([[2.0, 1.0], [1.0, 2.0]]))

    def stiffness(self, voltage=0.0):
        """K^V of Eq. (6) assembled (N/m^2 per metre of span), shape (m, m)."""
        v2 = float(voltage) ** 2
        return self.stiffness_prestress() - v2 * self.voltage_stiffness()

    def stiffness_prestress(self):
        """The prestress part sigma0 h_e / L_e [[1, -1], [-1, 1]] of Eq. (6)."""
        return self._assemble(self.tension / self.length, np.array([[1.0, -1.0], [-1.0, 1.0]]))

    def voltage_stiffness(self, electrode=None):
        """K1 with K^V = K(0) - V^2 K1: the theta_e eps / (h_e L_e) [[1, -1], [-1, 1]] of Eq. (6)."""
        th = self.electrode if electrode is None else self._nodal(electrode, "electrode", 1.0)
        theta_e = 0.5 * (th[:-1] + th[1:])
        return self._assemble(theta_e * self.permittivity / (self.thickness * self.length),
                              np.array([[1.0, -1.0], [-1.0, 1.0]]))

    def pressure_load(self):
        """F (m per metre of span): nodal forces F dp of a pressure jump dp at the stations."""
        return self._assemble(self.length / 6, np.array([[2.0, 1.0], [1.0, 2.0]]))

    def electromechanical_load(self, electrode=None):
        """Psi theta of Eq. (8) assembled, shape (m,): the nodal force per V^2 (N/(m V^2) per
        metre of span) of the electrode layout theta (default the model's).

        With the element coverage theta_e = (theta_i + theta_i+1) / 2 of Eq. (6) this is K1 y,
        the exact linearisation of Eq. (6) at the reference deflection y; it is Eq. (8) as
        printed wherever theta is the same at both nodes of an element (everywhere for the
        integral electrode) and differs only in the element where an electrode ends.
        """
        return self.voltage_stiffness(electrode) @ self.reference_deflection

    def modes(self, n=2, voltage=0.0) -> StringModes:
        """The ``n`` lowest vacuum modes at a constant voltage (V)."""
        free = slice(1, self.x.size - 1)
        n = integer(n, "n", minimum=1, maximum=self.x.size - 2)
        K = self.stiffness(voltage)[free, free]
        M = self.mass()[free, free]
        lam, vec = sla.eigh(K, M, subset_by_index=[0, n - 1])
        if lam[0] <= 0:
            raise ValueError(f"voltage: the string is slack at {voltage:g} V (eigenvalue {lam[0]:.3g})")
        shapes = np.zeros((self.x.size, n))
        shapes[free] = vec  # eigh normalises vec^T M vec = I
        # Sign: positive where the shape is largest in magnitude, for reproducible bases.
        peak = shapes[np.argmax(np.abs(shapes), axis=0), np.arange(n)]
        shapes *= np.sign(peak)
        return StringModes(np.sqrt(lam) / (2 * np.pi), shapes, float(voltage))

    def static_deflection(self, pressure_jump, voltage=0.0):
        """w (m) at the stations solving K^V w = F dp for a pressure jump dp (Pa, one value or
        one per station)."""
        dp = np.broadcast_to(np.asarray(pressure_jump, dtype=float), self.x.shape)
        free = slice(1, self.x.size - 1)
        w = np.zeros(self.x.size)
        w[free] = np.linalg.solve(self.stiffness(voltage)[free, free], (self.pressure_load() @ dp)[free])
        return w
