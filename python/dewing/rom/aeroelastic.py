"""The aeroelastic ROM of the paper's section III.B (Eqs. 9-12), and its nonlinear form.

Structure: the string model (Eqs. 6 and 8) projected on its first n vacuum modes Phi_s at a
chosen voltage (mass-normalised, so M_s = I),

    M_s a_s'' + K_s a_s = psi V^2 + F_sf a_pf                                  (Eq. 9)

Fluid: the POD of the pressure jump on the membrane gives Phi_f (k = n modes, the paper's
choice; or the energy criterion), a_pf = Phi_f^T dp, and

    a_pf' = A_p a_pf + B_a a_s'' + C_v a_s' + D_d a_s (+ c0)                  (Eq. 10)

by regularised least squares over every instant. Coupled: q = {a_s', a_s, a_pf},
q' = Omega q + Sigma V^2 (Eqs. 11-12). Cl is a linear output Cl = gamma_s a_s + gamma_f a_pf
(+ Cl0) fitted to the data (the paper's "linear combination of the system states a_s and
a_pf"); pressure taps dp(x_tap) = Phi_f(x_tap) a_pf are further outputs.

Projections (``projection``):

* "galerkin" (default): psi = Phi_s^T Psi theta and F_sf = Phi_s^T F Phi_f, the exact
  projections of the nodal loads of Eq. 8 and of the pressure jump.
* "paper": psi = Psi_s theta_s and F_sf = F_s a_ps-map, with Psi_s = Phi_s^T Psi Phi_s,
  F_s = Phi_s^T F Phi_s, theta_s = Phi_s^+ theta and a_ps = Phi_s^+ Phi_f a_pf (Eq. 9 and the text
  after Eq. 10 as printed; Phi_s^+ is the Euclidean pseudo-inverse, which is Phi_s^T for the
  orthonormal shapes the paper's notation assumes). The fields theta and dp are first
  approximated in the span of the structural modes, so a half-chord electrode is smeared.

Nonlinear ROM (section IV.B, Fig. 5): K_s(V) = Phi_s^T K^V Phi_s of Eq. 6 at the instantaneous
voltage and no psi term (Eq. 7); the model is then bilinear in (q, V^2) and needs no new
training. Another electrode layout (Fig. 6) changes theta only: :meth:`with_electrode`.
The linear ROM identified by least squares from a record whose V^2 has the mean V2m holds the
membrane softened by V2m (reading, ``linearization_v2``; docs/rom.md): the nonlinear ROM
updates the stiffness of the deviations by (V^2 - V2m) K1, K1 of the training electrode for
the part it holds.

The constants c0 and Cl0 (``intercept=True``, default) carry the static aerodynamic load at
V = 0 (the membrane lifts without voltage), which Eq. 10 as printed cannot.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._lstsq import regularized_lstsq
from .pod import DEFAULT_ENERGY, POD, pod
from .statespace import StateSpaceROM, optional_scale, register_kind
from .string_model import StringModel
from .structure_based import history, snapshot_matrix

__all__ = ["PROJECTIONS", "AeroelasticROM"]

PROJECTIONS = ("galerkin", "paper")


def _loads(string, Phi_s, Phi_f, electrode, projection):
    """(psi, F_sf): the modal electromechanical load per V^2 and the modal pressure load."""
    F = string.pressure_load()
    f_psi = string.electromechanical_load(electrode)
    if projection == "galerkin":
        return Phi_s.T @ f_psi, Phi_s.T @ F @ Phi_f
    pinv = np.linalg.pinv(Phi_s)
    Psi_s = Phi_s.T @ _psi_matrix(string) @ Phi_s
    th = string.electrode if electrode is None else np.asarray(electrode, dtype=float)
    theta_s = pinv @ th
    F_s = Phi_s.T @ F @ Phi_s
    return Psi_s @ theta_s, F_s @ (pinv @ Phi_f)


def _psi_matrix(string):
    # Psi of Eq. (8) assembled, shape (m, m): Psi theta = electromechanical_load(theta).
    m = string.n_stations
    P = np.zeros((m, m))
    for j in range(m):
        e = np.zeros(m)
        e[j] = 1.0
        P[:, j] = string.electromechanical_load(e)
    return P


@register_kind
@dataclass(repr=False)
class AeroelasticROM(StateSpaceROM):
    """Eqs. 9-12, identified by :meth:`identify`. Attributes beyond :class:`StateSpaceROM`
    (n structural and k fluid modes):

    Attributes
    ----------
    structural_modes : ndarray, shape (m, n)
        Phi_s, mass-normalised string modes.
    fluid_modes : ndarray, shape (m, k)
        Phi_f, orthonormal POD modes of the pressure jump (Pa per unit amplitude).
    modal_stiffness : ndarray, shape (n, n)
        K_s = Phi_s^T K^V(0) Phi_s (1/s^2).
    modal_voltage_stiffness : ndarray, shape (n, n)
        Phi_s^T K1 Phi_s with K^V = K(0) - V^2 K1 (1/(s^2 V^2)).
    electromechanical_load : ndarray, shape (n,)
        psi (per V^2).
    pressure_load : ndarray, shape (n, k)
        F_sf.
    A_p, B_a, C_v, D_d : ndarray, shape (k, k), (k, n), (k, n), (k, n)
        Eq. 10.
    fluid_constant : ndarray, shape (k,)
        c0 (zeros without intercept).
    structural_constant : ndarray, shape (n,)
        s0 of a_s'' = -K_s a_s + psi V^2 + F_sf a_pf + s0: zeros, except when identified about
        a reference sample (``reference=``), where it makes that sample the equilibrium.
    added_mass : ndarray, shape (k, n)
        E of a_pf = E a_s'' + a~_pf (zeros unless identified with ``added_mass=True``; the
        fluid states are then a~_pf).
    cl_structure, cl_fluid : ndarray, shape (n,), (k,)
        Cl = cl_structure a_s + cl_fluid a_pf + cl0.
    cl0 : float
    linearization_stiffness : ndarray, shape (n, n)
        V2m K1_t: the voltage softening the identified linear ROM holds (V2m the
        ``linearization_v2`` of the identification, K1_t = Phi_s^T K1 Phi_s of the training
        electrode); used by :meth:`bilinear` only (zeros: the paper's literal reading).
    taps : ndarray, shape (n_taps,)
        Stations (m) of the pressure outputs.
    string_arrays : dict
        The string model (to change the electrode layout or build the nonlinear ROM).
    """

    structural_modes: np.ndarray = None
    fluid_modes: np.ndarray = None
    modal_stiffness: np.ndarray = None
    modal_voltage_stiffness: np.ndarray = None
    electromechanical_load: np.ndarray = None
    pressure_load: np.ndarray = None
    A_p: np.ndarray = None
    B_a: np.ndarray = None
    C_v: np.ndarray = None
    D_d: np.ndarray = None
    fluid_constant: np.ndarray = None
    structural_constant: np.ndarray = None
    added_mass: np.ndarray = None
    cl_structure: np.ndarray = None
    cl_fluid: np.ndarray = None
    cl0: float = 0.0
    linearization_stiffness: np.ndarray = None
    taps: np.ndarray = None
    string_arrays: dict = None

    kind = "AeroelasticROM"

    # -- identification ------------------------------------------------------------------------
    @classmethod
    def identify(cls, string: StringModel, displacement, velocity, acceleration, pressure_jump,
                 v2, cl, *, dt=None, pressure_rate=None, n_modes=None, energy=DEFAULT_ENERGY,
                 fluid_basis: POD = None, mode_voltage=0.0, projection="galerkin",
                 regularization="gcv", intercept=True, taps=None, chord=None,
                 velocity_inf=None, training_case=None, reference=None, added_mass=False,
                 linearization_v2="mean"):
        """Identify Eqs. 9-12 from one full-order history.

        Parameters
        ----------
        string : StringModel
            The string model at the data's stations (m of them).
        displacement, velocity, acceleration : array_like, shape (m, N)
            Out-of-plane mid-surface displacement (m), velocity (m/s), acceleration (m/s^2).
        pressure_jump : array_like, shape (m, N)
            p_lower - p_upper at the stations (Pa).
        v2 : array_like, shape (N,)
            V^2 (V^2).
        cl : array_like, shape (N,)
        dt : float, optional
            Sampling interval (s); needed when ``pressure_rate`` is not given, which is then
            the second-order finite difference of the fluid amplitudes (np.gradient).
        pressure_rate : array_like, shape (m, N), optional
            d(dp)/dt (Pa/s), when the data have it.
        n_modes : int, optional
            n = k. Default: the fewest pressure POD modes reaching ``energy`` (the paper's rule).
        energy : float
            POD energy criterion in (0, 1] (default 0.9995).
        fluid_basis : POD, optional
            A pressure basis computed beforehand.
        mode_voltage : float
            Voltage (V) of the vacuum modes Phi_s (default 0).
        projection : {"galerkin", "paper"}
            See the module docstring.
        regularization : {"gcv", "lcurve", "none"} or float
        intercept : bool
            Identify c0 and Cl0 (default True).
        taps : array_like, optional
            Stations (m) at which the pressure jump is an output ("pressure[i]").
        chord, velocity_inf : float, optional
            c (m), V_inf (m/s) for Strouhal numbers.
        training_case : dict, optional
            Stored with the ROM.
        reference : int, optional
            A snapshot at rest in equilibrium at V = 0 (e.g. 0, the quasi-steady start of a
            coupled run) about which to identify: Eq. 10 and the Cl map are fitted to the
            deviations from it (no intercept), and the constants s0, c0, Cl0 are set so that
            it is exactly the ROM's equilibrium at V^2 = 0 (otherwise the string's static
            balance K_s a_s = F_sf a_pf, which the full-order structure need not obey, and the
            fitted intercepts set the equilibrium). See docs/rom.md.
        added_mass : bool
            Beyond the paper: split the pressure amplitudes into a part proportional to the
            structural acceleration and a lagged part, a_pf = E a_s'' + a~_pf, with Eq. 10
            acting on a~_pf. E is identified with Eq. 10 (the jerk, the finite difference of
            the recorded acceleration, is then one more regressor) and moves into the
            structural mass, (I - F_sf E) a_s'' = -K_s a_s + psi V^2 + F_sf a~_pf. Eq. 10 as
            printed (False, default) has no term for it; see docs/rom.md.
        linearization_v2 : "mean", "fit" or float
            V^2 (V^2) at which the identified linear ROM's stiffness holds, for the nonlinear ROM
            (:meth:`bilinear`), which updates the stiffness of the deviations from the V = 0
            equilibrium by (V^2 - linearization_v2) K1. "mean" (default): the mean of ``v2``
            over the record. The fitted Eq. 10 absorbs the record's mean softening, so the
            linear ROM's modes are those of the full-order model at that mean (measured on the
            coupled 250 V sweep, docs/rom.md); "fit": the value in [0, max V^2] that minimises
            the nonlinear ROM's rms Cl error over the record (a bounded scalar search, 8-20
            simulations of the record; needs ``dt``); 0: Eq. 6 applied to the total stiffness
            of Eq. 9 (the paper's text read literally), which counts that softening twice when
            the fit has absorbed it. Stored in ``settings["linearization_v2"]``.
        """
        chord = optional_scale(chord, "chord")
        velocity_inf = optional_scale(velocity_inf, "velocity_inf")
        if not isinstance(string, StringModel):
            raise ValueError("string must be a StringModel")  # noqa: TRY004 - bad input is a ValueError here
        if projection not in PROJECTIONS:
            raise ValueError(f"projection must be one of {PROJECTIONS}, got {projection!r}")
        m = string.n_stations
        W = snapshot_matrix(displacement, "displacement", m, like="string")
        N = W.shape[1]
        Wd = snapshot_matrix(velocity, "velocity", m, N, like="displacement")
        Wdd = snapshot_matrix(acceleration, "acceleration", m, N, like="displacement")
        P = snapshot_matrix(pressure_jump, "pressure_jump", m, N, like="displacement")
        u = history(v2, "v2", N, like="displacement")
        y = history(cl, "cl", N, like="displacement")
        if isinstance(linearization_v2, str):
            if linearization_v2 not in ("mean", "fit"):
                raise ValueError(f'linearization_v2 must be "mean", "fit" or a V^2 >= 0, got '
                                 f"{linearization_v2!r}")
            if linearization_v2 == "fit" and dt is None:
                raise ValueError('dt: the sampling interval is needed to simulate the record '
                                 '(linearization_v2="fit")')
            v2_lin = float(np.mean(u))
        else:
            from .._validate import finite

            v2_lin = finite(linearization_v2, "linearization_v2")
            if v2_lin < 0:
                raise ValueError(f"linearization_v2 must be >= 0 (V^2), got {v2_lin}")
        if fluid_basis is None:
            fluid_basis = pod(P, energy, n_modes=n_modes, name="pressure_jump")
        Phi_f = fluid_basis.modes
        k = Phi_f.shape[1]
        n = k if n_modes is None else int(n_modes)
        smodes = string.modes(n, voltage=mode_voltage)
        Phi_s = smodes.shapes
        M = string.mass()
        # M-orthogonal projection on the mass-normalised modes: a_s = Phi_s^T M w.
        PtM = Phi_s.T @ M
        a_s, ad_s, add_s = PtM @ W, PtM @ Wd, PtM @ Wdd
        a_f = Phi_f.T @ P
        if reference is not None:
            from .._validate import integer

            j = integer(reference, "reference", minimum=0, maximum=N - 1)
            intercept = False
            ref_s, ref_f, ref_cl = a_s[:, j].copy(), a_f[:, j].copy(), float(y[j])
        if pressure_rate is not None:
            ad_f = Phi_f.T @ snapshot_matrix(pressure_rate, "pressure_rate", m, N, like="displacement")
        else:
            if dt is None:
                raise ValueError("dt: the sampling interval is needed to differentiate the pressure "
                                 "amplitudes (or give pressure_rate)")
            if N < 3:
                raise ValueError("pressure_jump: at least 3 snapshots are needed to differentiate")
            ad_f = np.gradient(a_f, float(dt), axis=1, edge_order=2)
        one = np.ones((1, N)) if intercept else np.zeros((0, N))
        # Eq. (10): a_pf' = [A_p, B_a, C_v, D_d, c0] {a_pf, a_s'', a_s', a_s, 1}
        dv_s, dv_f = (a_s, a_f) if reference is None else (a_s - ref_s[:, None], a_f - ref_f[:, None])
        if added_mass:
            if dt is None:
                raise ValueError("dt: the sampling interval is needed to differentiate the "
                                 "acceleration (added_mass=True)")
            # With a_pf = E a_s'' + a~ and a~' = A_p a~ + B_a a_s'' + C_v a_s' + D_d a_s + c0:
            # a_pf' = A_p a_pf + (B_a - A_p E) a_s'' + C_v a_s' + D_d a_s + E (a_s'')' + c0.
            jerk = np.gradient(add_s, float(dt), axis=1, edge_order=2)
        else:
            jerk = np.zeros((0, N))
        X = np.vstack([dv_f, add_s, ad_s, dv_s, jerk, one]).T
        fit10 = regularized_lstsq(X, ad_f.T, regularization, name="pressure_jump")
        th = fit10.coefficients.T
        A_p, B_a, C_v, D_d = th[:, :k], th[:, k:k + n], th[:, k + n:k + 2 * n], th[:, k + 2 * n:k + 3 * n]
        j = k + 3 * n
        E = np.zeros((k, n))
        if added_mass:
            E = th[:, j:j + n]
            B_a = B_a + A_p @ E
            j += n
        c0 = th[:, j] if intercept else np.zeros(k)
        # Cl = gamma_s a_s + gamma_f a_pf + Cl0
        Xc = np.vstack([dv_s, dv_f, one]).T
        fitc = regularized_lstsq(Xc, y if reference is None else y - ref_cl, regularization, name="cl")
        g = fitc.coefficients
        psi, F_sf = _loads(string, Phi_s, Phi_f, None, projection)
        K_s = Phi_s.T @ string.stiffness(0.0) @ Phi_s
        s0 = np.zeros(n)
        cl0 = float(g[n + k]) if intercept else 0.0
        if reference is not None:
            # The reference at rest is the equilibrium at V = 0: a_s'' = 0, a_pf' = 0 there.
            s0 = K_s @ ref_s - F_sf @ ref_f
            c0 = -(A_p @ ref_f + D_d @ ref_s)
            cl0 = ref_cl - float(g[:n] @ ref_s + g[n:n + k] @ ref_f)
        K1 = Phi_s.T @ string.voltage_stiffness() @ Phi_s
        settings = {
            "rom": "aeroelastic (Eqs. 9-12)", "n_structural_modes": n, "n_fluid_modes": k,
            "energy": fluid_basis.energy_criterion,
            "pod_cumulative_energy": fluid_basis.cumulative_energy[:k],
            "subtract_mean": fluid_basis.subtract_mean, "mode_voltage": float(mode_voltage),
            "string_frequencies_hz": smodes.frequencies, "projection": projection,
            "intercept": bool(intercept), "n_snapshots": N,
            "reference": None if reference is None else int(reference),
            "added_mass": bool(added_mass), "linearization_v2": v2_lin,
            "pressure_rate": "given" if pressure_rate is not None else "finite difference",
            "eq10_fit": fit10.as_dict(), "cl_fit": fitc.as_dict(),
            "training_case": training_case or {},
        }
        parts = {
            "structural_modes": Phi_s, "fluid_modes": Phi_f,
            "modal_stiffness": K_s, "modal_voltage_stiffness": K1,
            "electromechanical_load": psi, "pressure_load": F_sf, "A_p": A_p, "B_a": B_a, "C_v": C_v, "D_d": D_d,
            "fluid_constant": c0, "structural_constant": s0, "added_mass": E, "cl_structure": g[:n],
            "cl_fluid": g[n:n + k], "cl0": cl0, "linearization_stiffness": v2_lin * K1,
            "taps": np.zeros(0) if taps is None else np.atleast_1d(np.asarray(taps, dtype=float)),
            "string_arrays": _string_arrays(string),
        }
        r = cls._assemble(parts, chord, velocity_inf, settings)
        if linearization_v2 == "fit":
            r = r._fit_linearization(K1, u, y, float(dt))
        return r

    def _fit_linearization(self, K1, v2, cl, dt):
        """The ROM whose nonlinear form has the linearization V^2 that minimises its rms Cl
        error over the record (v2, cl) sampled at dt, starting from the V = 0 equilibrium."""
        from scipy.optimize import minimize_scalar

        from .baselines import prediction_error

        t = np.arange(v2.size) * dt
        p = self._parts()

        def with_v2(v2m):
            p["linearization_stiffness"] = v2m * K1
            settings = dict(self.settings, linearization_v2=float(v2m))
            return type(self)._assemble(p, self.chord, self.velocity, settings)

        def error(v2m):
            with np.errstate(all="ignore"):
                y = with_v2(v2m).simulate(t, v2, nonlinear=True)[:, 0]
            e = prediction_error(y, cl, "rms")
            return e if np.isfinite(e) else 1e300

        top = float(np.max(v2))
        if top <= 0:
            return with_v2(0.0)
        res = minimize_scalar(error, bounds=(0.0, top), method="bounded",
                              options={"xatol": 1e-3 * top})
        r = with_v2(res.x)
        r.settings["linearization_fit"] = {"rms_error": float(res.fun), "evaluations": int(res.nfev),
                                           "mean_v2": float(np.mean(v2))}
        return r

    # -- the monolithic system -----------------------------------------------------------------
    @staticmethod
    def _mass_inverse(p):
        """(I - F_sf E)^-1: the structural mass with the added mass E (identity without)."""
        E = p.get("added_mass")
        n = p["B_a"].shape[1]
        if E is None or not np.any(E):
            return np.eye(n)
        Mt = np.eye(n) - p["pressure_load"] @ E
        if np.linalg.cond(Mt) > 1e12:
            raise ValueError("added_mass: I - F_sf E is singular (the identified added mass "
                             "cancels the structural mass)")
        return np.linalg.inv(Mt)

    @classmethod
    def _blocks(cls, p, stiffness, psi):
        """Omega, Sigma of Eq. (12) for a modal stiffness and electromechanical load; with an
        added mass E the structural rows are premultiplied by (I - F_sf E)^-1."""
        n, k = p["B_a"].shape[1], p["A_p"].shape[0]
        I, Zn = np.eye(n), np.zeros((n, n))
        Mi = cls._mass_inverse(p)
        MiK, MiF = Mi @ stiffness, Mi @ p["pressure_load"]  # M_s = I (mass-normalised modes)
        Omega = np.block([
            [Zn, -MiK, MiF],
            [I, Zn, np.zeros((n, k))],
            [p["C_v"], p["D_d"] - p["B_a"] @ MiK, p["A_p"] + p["B_a"] @ MiF],
        ])
        Sigma = np.concatenate([Mi @ psi, np.zeros(n), p["B_a"] @ Mi @ psi])
        return Omega, Sigma

    @classmethod
    def _assemble(cls, p, chord, velocity, settings):
        n, k = p["B_a"].shape[1], p["A_p"].shape[0]
        Omega, Sigma = cls._blocks(p, p["modal_stiffness"], p["electromechanical_load"])
        Mi = cls._mass_inverse(p)
        s0 = p.get("structural_constant")
        s0 = np.zeros(n) if s0 is None else np.asarray(s0, dtype=float)
        sigma0 = np.concatenate([Mi @ s0, np.zeros(n), p["fluid_constant"] + p["B_a"] @ Mi @ s0])
        x_eq = -np.linalg.solve(Omega, sigma0) if np.any(sigma0) else np.zeros(2 * n + k)
        x = np.asarray(p["string_arrays"]["x"])
        taps = p["taps"]
        tap_rows = np.array([[np.interp(xt, x, p["fluid_modes"][:, j]) for j in range(k)]
                             for xt in taps]).reshape(len(taps), k)
        if len(taps) and (np.min(taps) < x[0] or np.max(taps) > x[-1]):
            raise ValueError(f"taps must lie within the stations [{x[0]:g}, {x[-1]:g}] m")
        # a_pf = E a_s'' + a~, a_s'' the first n rows of the state equation: the pressure
        # amplitudes as a state map, an input map and a constant (a_pf = a~ without E).
        E = p.get("added_mass")
        E = np.zeros((k, n)) if E is None else np.asarray(E, dtype=float)
        P_x = np.hstack([np.zeros((k, 2 * n)), np.eye(k)]) + E @ Omega[:n]
        P_u, P_c = E @ Sigma[:n], E @ sigma0[:n]
        cl_row = np.concatenate([np.zeros(n), p["cl_structure"], np.zeros(k)]) + p["cl_fluid"] @ P_x
        C = np.vstack([cl_row[None, :], tap_rows @ P_x])
        D = np.concatenate([[p["cl_fluid"] @ P_u], tap_rows @ P_u])[:, None]
        y_eq = C @ x_eq + np.concatenate([[p["cl0"] + p["cl_fluid"] @ P_c], tap_rows @ P_c])
        names = ([f"da_s{i}" for i in range(n)] + [f"a_s{i}" for i in range(n)]
                 + [f"a_f{i}" for i in range(k)])
        outputs = ["cl"] + [f"pressure[{i}]" for i in range(len(taps))]
        return cls(Omega, Sigma[:, None], C, D, names, outputs, x_eq, y_eq, chord, velocity,
                   settings, **p)

    def _parts(self):
        return {f: getattr(self, f) for f in _PART_FIELDS}

    def with_electrode(self, electrode):
        """The same ROM with another electrode layout theta (one value per station, e.g. ones on
        the first half of the chord, the paper's Fig. 6): psi and the voltage stiffness are
        re-projected; nothing is re-identified."""
        string = self.string()
        th = string._nodal(electrode, "electrode", 1.0)
        if np.any(th < 0) or np.any(th > 1):
            raise ValueError("electrode must lie in [0, 1]")
        return self._with_string(string.with_electrode(th), electrode="custom")

    def with_reference_deflection(self, deflection):
        """The same ROM linearised about another reference deflection y of Eq. 8 (m, one
        value per station)."""
        s = self.string()
        y = s._nodal(deflection, "deflection", 0.0)
        string = StringModel(s.x, s.tension, s.thickness, s.density, s.permittivity,
                             electrode=s.electrode, reference_deflection=y)
        return self._with_string(string, reference_deflection="custom")

    def _with_string(self, string, **note):
        p = self._parts()
        p["electromechanical_load"], _ = _loads(string, self.structural_modes, self.fluid_modes,
                                                None, self.settings.get("projection", "galerkin"))
        Phi_s = self.structural_modes
        p["modal_voltage_stiffness"] = Phi_s.T @ string.voltage_stiffness() @ Phi_s
        p["string_arrays"] = _string_arrays(string)
        return type(self)._assemble(p, self.chord, self.velocity, dict(self.settings, **note))

    def string(self) -> StringModel:
        """The string model the ROM was built with."""
        s = self.string_arrays
        return StringModel(s["x"], s["tension"], s["thickness"], float(s["density"]),
                           float(s["permittivity"]), electrode=s["electrode"],
                           reference_deflection=s["reference_deflection"])

    def bilinear(self):
        """The nonlinear ROM (Eq. 6 at every instant, Eq. 7's structure) in deviations x from
        the equilibrium x_eq at V^2 = 0: x' = A x + B u + u N x with u = V^2, B = N x_eq.
        The deviations' stiffness is K_s + V2m K1_t - V^2 K1 (V2m: ``linearization_v2`` of the
        identification, K1_t the voltage stiffness of the training electrode, K1 the current
        one), so at u = V2m and x = 0 the state matrix is the linear ROM's. Returns (A, B, N)."""
        p = self._parts()
        n, _k = self.B_a.shape[1], self.A_p.shape[0]
        shift = 0.0 if self.linearization_stiffness is None else self.linearization_stiffness
        Omega0, _ = self._blocks(p, p["modal_stiffness"] + shift, np.zeros(n))
        K1 = self._mass_inverse(p) @ self.modal_voltage_stiffness
        # K_s(V) = K_s + V2m K1_t - V^2 K1: Omega(V) = Omega0 + V^2 Nmat
        Nmat = np.zeros_like(Omega0)
        Nmat[:n, n:2 * n] = K1
        Nmat[2 * n:, n:2 * n] = self.B_a @ K1
        return Omega0, Nmat @ self.state_offset, Nmat

    def to_stepper(self, *, v2_limits=None, dt=0.0, nonlinear=False):
        """The ROM as a C++ stepper: linear (Eqs. 11-12, :class:`~dewing.rom.LinearSystem`) or,
        with ``nonlinear=True``, the bilinear ROM of :meth:`bilinear`
        (:class:`~dewing.rom.BilinearSystem`, continuous only). Outputs as in
        :meth:`StateSpaceROM.to_stepper`."""
        if not nonlinear:
            return super().to_stepper(v2_limits=v2_limits, dt=dt)
        if dt:
            raise ValueError("dt: the nonlinear ROM is continuous (stepped exactly by ZOH)")
        from .linear_system import BilinearSystem

        A, B, N = self.bilinear()
        return BilinearSystem(A, B[:, None], self.C, self.D, N=[N], inputs=self.input_names,
                              outputs=self._output_fields(),
                              input_limits=None if v2_limits is None else {"V2": v2_limits})

    # -- files ---------------------------------------------------------------------------------
    def _extra_arrays(self):
        out = {f: np.asarray(getattr(self, f)) for f in _PART_FIELDS if f != "string_arrays"}
        for key, v in self.string_arrays.items():
            out["string_" + key] = np.asarray(v)
        return out

    @classmethod
    def _from_file(cls, kw, extra):
        p = {f: extra[f] for f in _PART_FIELDS
             if f not in ("string_arrays", "structural_constant", "added_mass",
                          "linearization_stiffness")}
        # Files written before s0 and E existed: zeros.
        p["structural_constant"] = extra.get("structural_constant", np.zeros(extra["B_a"].shape[1]))
        p["added_mass"] = extra.get("added_mass", np.zeros(extra["B_a"].shape))
        # Files written before linearization_v2 existed: the literal reading (zeros).
        n = extra["B_a"].shape[1]
        p["linearization_stiffness"] = extra.get("linearization_stiffness", np.zeros((n, n)))
        p["cl0"] = float(p["cl0"])
        p["string_arrays"] = {k[len("string_"):]: v for k, v in extra.items() if k.startswith("string_")}
        return cls(**kw, **p)


_PART_FIELDS = ("structural_modes", "fluid_modes", "modal_stiffness", "modal_voltage_stiffness",
                "electromechanical_load", "pressure_load", "A_p", "B_a", "C_v", "D_d",
                "fluid_constant", "structural_constant", "added_mass", "cl_structure", "cl_fluid",
                "cl0", "linearization_stiffness", "taps",
                "string_arrays")


def _string_arrays(s: StringModel):
    return {"x": s.x, "tension": s.tension, "thickness": s.thickness, "density": np.array(s.density),
            "permittivity": np.array(s.permittivity), "electrode": s.electrode,
            "reference_deflection": s.reference_deflection}

