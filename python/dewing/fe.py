"""The structural model of the paper (section II.A): a dielectric-elastomer membrane discretised
with 8-node hybrid (Q1/P0) hexahedra, with Gent hyperelasticity and the Maxwell stress.

Conventions (see ``docs/structure.md``):

* x runs along the chord from the leading-edge support (x = 0) to the trailing-edge support
  (x = c); y is up, out of the membrane plane. Forces are per metre of span.
* ``pressure_jump`` is p_lower - p_upper (Pa): a positive value pushes the membrane up. It is
  applied as +pressure_jump/2 on the lower face and -pressure_jump/2 on the upper face, both as
  follower pressures on the deformed faces.
* Shear tractions (Pa) act along the deformed chordwise tangent, positive towards the trailing
  edge.
* ``thickness`` is the stress-free thickness; the prestretch is applied to the stress-free strip
  of chord ``chord/prestretch`` (equibiaxially by default).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Optional

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from . import _core
from . import time as _time_loop
from ._validate import bounded, face_ends, finite, float_array, integer, positive
from .errors import ConvergenceError, InstabilityError
from .materials import GentMaterial

__all__ = ["Membrane", "StructuralModel", "StaticState", "Modes", "TimeStepper", "TimeHistory",
           "PRESTRETCH_MODES", "SUPPORTS"]

PRESTRETCH_MODES = ("equibiaxial", "chordwise")
SUPPORTS = ("lower_edge", "end_faces")
_ELECTRODE_PRESETS = ("full", "first_half", "second_half")


@dataclass(frozen=True)
class Membrane:
    """A dielectric-elastomer membrane wing section on pinned supports.

    Parameters
    ----------
    chord : float
        Distance c between the pinned supports (m). Default 0.03.
    thickness : float
        Stress-free thickness h0 (m). Default 0.05e-3.
    prestretch : float
        lambda_p, prestretched over stress-free length (-), above 1. Default 1.02.
    n_chord : int
        Elements along the chord (one through the thickness, one along the span), at least 2.
        Default 800.
    material : GentMaterial
        Default: the paper's VHB 4905 fit.
    prestretch_mode : {"equibiaxial", "chordwise"}
        "equibiaxial" (default) stretches the strip by lambda_p along the chord and the span;
        "chordwise" leaves the span at its stress-free length (plane strain at stretch 1).
    electrode : None, str, array_like or callable
        Electrode coverage per element, theta in [0, 1]. None or "full": the whole chord;
        "first_half" / "second_half": elements whose centre lies in the front / rear half;
        an array of ``n_chord`` values; or a callable of the element-centre stations x (m).
    supports : {"lower_edge", "end_faces"}
        "lower_edge" (default, the paper): only the lower corners of the leading and trailing
        edges are pinned; the tension then runs through the pins and the interior prestress
        is about 1.7 % below the homogeneous value at the default mesh. "end_faces": both
        corners of each end face are pinned, and the prestressed strip is homogeneous.
    """

    chord: float = 0.03
    thickness: float = 0.05e-3
    prestretch: float = 1.02
    n_chord: int = 800
    material: GentMaterial = field(default_factory=GentMaterial)
    prestretch_mode: str = "equibiaxial"
    electrode: object = None
    supports: str = "lower_edge"

    def __post_init__(self):
        # Ranges far beyond any membrane wing, inside which the core's scales stay representable.
        object.__setattr__(self, "chord", bounded(self.chord, "chord", 1e-6, 1e3, "m"))
        object.__setattr__(self, "thickness", bounded(self.thickness, "thickness", 1e-9, 1.0, "m"))
        if not self.thickness < self.chord:
            raise ValueError(f"thickness ({self.thickness!r} m) must be below the chord "
                             f"({self.chord!r} m)")
        lp = finite(self.prestretch, "prestretch")
        if not lp > 1.0:
            raise ValueError(f"prestretch must be > 1 (a strip without prestress is slack), got {lp}")
        if lp > 100.0:
            raise ValueError(f"prestretch must be at most 100, got {lp}")
        object.__setattr__(self, "prestretch", lp)
        # 2 at least: one element has no free station (its deflection is 0 whatever the load)
        object.__setattr__(self, "n_chord", integer(self.n_chord, "n_chord", minimum=2, maximum=10**6))
        if not isinstance(self.material, GentMaterial):
            raise ValueError(f"material must be a dewing.GentMaterial, got {type(self.material).__name__}")
        if self.prestretch_mode not in PRESTRETCH_MODES:
            raise ValueError(f"prestretch_mode must be one of {PRESTRETCH_MODES}, got {self.prestretch_mode!r}")
        if self.supports not in SUPPORTS:
            raise ValueError(f"supports must be one of {SUPPORTS}, got {self.supports!r}")
        coverage = self._coverage(self.electrode)
        coverage.setflags(write=False)
        object.__setattr__(self, "_electrode_coverage", coverage)

    def _coverage(self, electrode):
        n = self.n_chord
        xc = (np.arange(n) + 0.5) * self.chord / n
        if electrode is None or (isinstance(electrode, str) and electrode == "full"):
            return np.ones(n)
        if isinstance(electrode, str):
            if electrode == "first_half":
                return (xc < 0.5 * self.chord).astype(float)
            if electrode == "second_half":
                return (xc > 0.5 * self.chord).astype(float)
            raise ValueError(f"electrode must be None, one of {_ELECTRODE_PRESETS}, an array or a callable; got {electrode!r}")
        arr = np.asarray(electrode(xc) if callable(electrode) else electrode, dtype=float)
        if arr.shape != (n,):
            raise ValueError(f"electrode must have shape ({n},) (one value per element), got {arr.shape}")
        if not np.all(np.isfinite(arr)) or np.any(arr < 0) or np.any(arr > 1):
            raise ValueError("electrode coverage must lie in [0, 1]")
        return arr

    @property
    def electrode_coverage(self):
        """Electrode coverage theta of each element, shape (n_chord,)."""
        return self._electrode_coverage

    @property
    def spanwise_stretch(self):
        """Held spanwise stretch: lambda_p (equibiaxial) or 1 (chordwise)."""
        return self.prestretch if self.prestretch_mode == "equibiaxial" else 1.0

    @property
    def stress_free_chord(self):
        """Chord of the stress-free strip, c / lambda_p (m)."""
        return self.chord / self.prestretch

    def _to_core(self):
        p = _core.fe.MembraneParams()
        p.chord, p.thickness, p.prestretch, p.n_chord = self.chord, self.thickness, self.prestretch, self.n_chord
        p.material = self.material._to_core()
        p.prestretch_mode = getattr(_core.fe.PrestretchMode, self.prestretch_mode)
        p.supports = getattr(_core.fe.Supports, self.supports)
        cov = self._electrode_coverage
        p.electrode = [] if np.all(cov == 1.0) else list(cov)
        return p


def _renamed(old_value, old_name, value, name):
    """The value of a renamed keyword: the new one, or the old one with a DeprecationWarning."""
    if old_value is None:
        return value
    import warnings

    warnings.warn(f"{old_name} is now called {name}", DeprecationWarning, stacklevel=3)
    return old_value


class StaticState:
    """An equilibrium (or, from a time stepper, instantaneous) state of the membrane.

    Attributes are computed on first access. Arrays over the stations have shape (n_chord + 1,).

    Attributes
    ----------
    x : ndarray
        Chordwise stations i*c/n_chord of the prestretched flat membrane (m).
    deflection : ndarray
        Vertical (out-of-plane) displacement of the mid-surface from the flat prestressed state
        (m), positive up.
    tension : ndarray
        Chordwise stress resultant t.sigma.t h including the Maxwell stress (N/m).
    position : ndarray, shape (n_chord + 1, 2)
        Current mid-surface coordinates (m).
    voltage : float
        Electrode voltage (V).
    u : ndarray
        Full displacement vector of the section nodes (m), see ``docs/structure.md``.
    """

    def __init__(self, model, u, actuation, report=None):
        self.model = model
        self.u = np.asarray(u)
        self._actuation = actuation
        self.voltage = float(actuation.voltage)
        self.report = report
        self._out = None

    def _output(self):
        if self._out is None:
            self._out = self.model._core.output(self.u, self.voltage)
        return self._out

    x = property(lambda self: self._output().x)

    @property
    def deflection(self):
        """Vertical displacement of the mid-surface from the flat prestressed state (m)."""
        return self.position[:, 1] - self.model.prestressed.position[:, 1]

    tension = property(lambda self: self._output().tension)
    position = property(lambda self: self._output().position)
    tension_element = property(lambda self: self._output().tension_element)
    thickness_element = property(lambda self: self._output().thickness_element)

    @property
    def node_positions(self) -> np.ndarray:
        """Current positions of the section nodes, shape (n_chord + 1, 2, 2): station, face
        (0 lower, 1 upper), (x, y) (m)."""
        x = np.asarray(self.model._core.reference_coordinates) + self.u
        return x.reshape(-1, 2, 2)

    @property
    def max_deflection(self):
        """Largest |deflection| (m)."""
        return float(np.max(np.abs(self.deflection)))

    def plot(self, ax=None, label=None):
        """Deflection / c against x / c."""
        from .plots import static_shapes_plot

        return static_shapes_plot([self], None if label is None else [label], ax=ax)

    def __repr__(self):
        return (f"StaticState(voltage={self.voltage:g} V, max_deflection/c="
                f"{self.max_deflection / self.model.membrane.chord:.4g}, "
                f"mean tension={np.mean(self.tension):.4g} N/m)")


@dataclass
class Modes:
    """Natural modes about a state, K_T phi = omega^2 M phi.

    Attributes
    ----------
    frequencies : ndarray, shape (n,)
        Natural frequencies (Hz), ascending.
    shapes : ndarray, shape (n, n_chord + 1)
        Out-of-plane mid-surface displacement of each mode at the stations, scaled to a maximum
        of 1 in absolute value.
    vectors : ndarray, shape (n_free, n)
        Mass-normalised eigenvectors on the free degrees of freedom.
    x : ndarray
        Stations (m).
    state : StaticState
        The state the modes are taken about.
    """

    frequencies: np.ndarray
    shapes: np.ndarray
    vectors: np.ndarray
    x: np.ndarray
    state: StaticState

    def plot(self, ax=None):
        """The mode shapes against x / c, labelled with their frequencies
        (:func:`dewing.plots.modes_plot`)."""
        from .plots import modes_plot

        return modes_plot(self, ax=ax)

    def strouhal(self, velocity, chord=None):
        """Reduced frequencies St = f c / V (-) for free-stream speed ``velocity`` (m/s)."""
        c = self.state.model.membrane.chord if chord is None else chord
        return self.frequencies * c / positive(velocity, "velocity")


class StructuralModel:
    """Finite-element model of a :class:`Membrane` (C++ core, 8-node hybrid hexahedra).

    Parameters
    ----------
    membrane : Membrane
    relative_tolerance : float
        Static Newton tolerance, relative to the force scale mu*h0 (N per m of span). Default
        1e-8. (``rtol`` is its former, deprecated name.)
    """

    def __init__(self, membrane: Membrane = None, relative_tolerance: float = 1e-8, *,
                 rtol: Optional[float] = None):
        relative_tolerance = _renamed(rtol, "rtol", relative_tolerance, "relative_tolerance")
        if membrane is None:
            membrane = Membrane()
        if not isinstance(membrane, Membrane):
            raise ValueError(f"membrane must be a dewing.Membrane, got {type(membrane).__name__}")
        self.membrane = membrane
        self._core = _core.fe.StructuralModel(membrane._to_core())
        n = membrane.n_chord
        self.x = np.arange(n + 1) * membrane.chord / n
        self._relative_tolerance = positive(relative_tolerance, "relative_tolerance")
        self._prestressed = None
        self._mass = None

    # -- loads ------------------------------------------------------------------------------
    def actuation(self, pressure_jump=0.0, voltage=0.0, *, upper_pressure=0.0, lower_pressure=0.0,
                  upper_shear=0.0, lower_shear=0.0, nodal_forces=None):
        """Build the loads and voltage for the C++ core (see the module docstring for signs).

        Every load may be a scalar, station values (n_chord + 1), face values (n_chord) or a
        callable of the stations; each face is stored by the values at its two ends, so the
        forms combine without smearing. ``nodal_forces`` (full vector, 4 (n_chord + 1), N per
        metre of span, x and y of each section node) are dead forces on the nodes: what the
        fluid-structure coupling applies.
        """
        v = finite(voltage, "voltage")
        if v < 0:
            raise ValueError(f"voltage must be >= 0 (only V^2 acts), got {voltage!r}")
        x = self.x
        jump = face_ends(pressure_jump, "pressure_jump", x)
        up = face_ends(upper_pressure, "upper_pressure", x) - 0.5 * jump
        lo = face_ends(lower_pressure, "lower_pressure", x) + 0.5 * jump
        act = _core.fe.Actuation()
        act.voltage = v
        for name, arr in (("upper_pressure", up), ("lower_pressure", lo),
                          ("upper_shear", face_ends(upper_shear, "upper_shear", x)),
                          ("lower_shear", face_ends(lower_shear, "lower_shear", x))):
            if np.any(arr != 0.0):
                setattr(act, name, arr)
        if nodal_forces is not None:
            act.nodal = float_array(nodal_forces, "nodal_forces", (self._core.n_dofs,))
        return act

    # -- static -----------------------------------------------------------------------------
    #: A membrane counts as slack when its tension falls below this fraction of the prestress
    #: tension somewhere (it would buckle into a wrinkle of arbitrary sign).
    SLACK_TENSION_RATIO = 0.01

    def _solver(self, check_stability=True, voltage_tolerance=0.5):
        opt = _core.fe.NewtonOptions()
        opt.relative_tolerance = self._relative_tolerance
        opt.check_stability = bool(check_stability)
        opt.voltage_tolerance = voltage_tolerance
        if self._prestressed is not None:
            opt.slack_tension = self.SLACK_TENSION_RATIO * float(
                np.median(self._prestressed.tension_element))
        return _core.fe.StaticSolver(self._core, opt)

    @property
    def prestressed(self) -> StaticState:
        """The flat prestressed state: no load, no voltage."""
        if self._prestressed is None:
            act = _core.fe.Actuation()
            try:
                u, rep = self._solver().solve(self._core.prestretched_guess(), act, act)
            except ConvergenceError:
                # Continuation from the stress-free strip (prestretch fraction 0 -> 1).
                free = _core.fe.Actuation()
                free.prestretch_fraction = 0.0
                u, rep = self._solver().solve(np.zeros(self._core.n_dofs), free, act)
            self._prestressed = StaticState(self, u, act, rep)
        return self._prestressed

    def solve_static(self, pressure_jump=0.0, voltage=0.0, *, upper_pressure=0.0,
                     lower_pressure=0.0, upper_shear=0.0, lower_shear=0.0, nodal_forces=None,
                     initial: Optional[StaticState] = None, check_stability=True) -> StaticState:
        """Static equilibrium under a pressure difference, surface tractions and a voltage.

        Parameters
        ----------
        pressure_jump : float, array_like or callable
            p_lower - p_upper (Pa); positive pushes the membrane up. A scalar, one value per
            station (shape (n_chord+1,), linear in between), one per element (shape
            (n_chord,)) or a callable of the stations x (m).
        voltage : float
            Electrode voltage V >= 0 (V).
        upper_pressure, lower_pressure, upper_shear, lower_shear : float, array_like or callable
            Further tractions on each face (Pa), in the same forms as ``pressure_jump``.
        initial : StaticState, optional
            Continue from this converged state (default: the prestressed state).
        check_stability : bool
            Test the tangent for indefiniteness after each load step (default True).

        Returns
        -------
        StaticState

        Raises
        ------
        InstabilityError
            The membrane goes slack on the way (its tension falls below
            ``SLACK_TENSION_RATIO`` of the prestress tension somewhere, or its tangent becomes
            indefinite); ``.voltage`` says where, to 0.5 V.
        ConvergenceError
            Newton fails even with small load steps.
        """
        target = self.actuation(pressure_jump, voltage, upper_pressure=upper_pressure,
                                lower_pressure=lower_pressure, upper_shear=upper_shear,
                                lower_shear=lower_shear, nodal_forces=nodal_forces)
        start = self.prestressed if initial is None else initial
        self._own(start, "initial")
        solver = self._solver(check_stability)
        u, act = start.u, start._actuation
        if act.voltage != target.voltage:
            # Loads first at the starting voltage, then the voltage alone, so that a slack
            # voltage is found (and named) under the full load.
            loads_only = self.actuation(0.0, act.voltage)
            for name in ("upper_pressure", "lower_pressure", "upper_shear", "lower_shear",
                         "nodal"):
                setattr(loads_only, name, getattr(target, name))
            u, rep = solver.solve(u, act, loads_only)
            act = loads_only
        u, rep = solver.solve(u, act, target)
        return StaticState(self, u, target, rep)

    def slack_voltage(self, pressure_jump=0.0, v_max=None, tolerance=0.5):
        """Voltage (V) at which the membrane goes slack or unstable under the full
        ``pressure_jump`` (applied first, at 0 V), to ``tolerance`` (V); ``inf`` if it stays
        stable up to ``v_max`` (V; default 10 times :meth:`flat_slack_voltage`, which scales
        with the membrane: a fixed 2000 V missed a 5 mm membrane's 47 kV)."""
        v_max = 10.0 * self.flat_slack_voltage() if v_max is None else positive(v_max, "v_max")
        loaded = self.solve_static(pressure_jump=pressure_jump)
        solver = self._solver(voltage_tolerance=positive(tolerance, "tolerance"))
        # Up in V^2 steps of at most 4x from the flat membrane's estimate, so that the load path
        # resolves the slack voltage whatever v_max is (a single path from 0 to 1e9 V cannot).
        u, act, v = loaded.u, loaded._actuation, self.flat_slack_voltage()
        while True:
            target = self.actuation(pressure_jump, min(v, v_max))
            try:
                u, _ = solver.solve(u, act, target)
            except InstabilityError as err:
                return err.voltage
            if v >= v_max:
                return float("inf")
            act, v = target, 2.0 * v

    def flat_slack_voltage(self):
        """Eq. (6) on the flat prestressed membrane under a full electrode (V): its tension
        T0 - eps V^2 / h reaches ``SLACK_TENSION_RATIO`` T0 at this voltage. A partial electrode
        or a load moves the actual one (:meth:`slack_voltage`)."""
        pre = self.prestressed
        tension = float(np.median(pre.tension_element))
        h = float(np.median(pre.thickness_element))
        eps = self.membrane.material.permittivity
        return math.sqrt((1.0 - self.SLACK_TENSION_RATIO) * tension * h / eps)

    # -- matrices ---------------------------------------------------------------------------
    def mass(self):
        """Consistent mass matrix on the free dofs (kg), scipy CSC."""
        if self._mass is None:
            self._mass = sp.csc_matrix(self._core.mass())
        return self._mass

    def tangent(self, state: StaticState):
        """Tangent stiffness dr/du at ``state`` on the free dofs (N/m), scipy CSC."""
        self._own(state, "state")
        return sp.csc_matrix(self._core.evaluate(state.u, state._actuation, True).tangent)

    @property
    def free_dofs(self) -> np.ndarray:
        """Indices of the free degrees of freedom in a full vector (4 (n_chord + 1) entries:
        x and y of the lower and upper node of each station, see docs/structure.md)."""
        return np.asarray(self._core.free_dofs)

    def external_force(self, state: StaticState, pressure_jump=0.0, **loads) -> np.ndarray:
        """The external force (N per metre of span) of the given loads (the forms of
        :meth:`solve_static`) on the nodes at ``state``'s geometry, as a full vector (zero on
        the pinned entries, whose reactions are not included)."""
        act = self.actuation(pressure_jump, state.voltage, **loads)
        ext = np.zeros(self._core.n_dofs)
        ext[self.free_dofs] = self._core.evaluate(state.u, act, False).external
        return ext

    def residual(self, state: StaticState):
        """Out-of-balance force on the free dofs at ``state`` (N)."""
        self._own(state, "state")
        return self._core.evaluate(state.u, state._actuation, False).residual

    def _own(self, state, name):
        """ValueError unless ``state`` is a StaticState of this model (another model's state of
        the same size would give another model's numbers)."""
        if not isinstance(state, StaticState) or state.model is not self:
            raise ValueError(f"{name} must be a StaticState of this model, got "
                             f"{'a state of another model' if isinstance(state, StaticState) else type(state).__name__}")

    # -- modes ------------------------------------------------------------------------------
    def modes(self, n=3, voltage=0.0, state: Optional[StaticState] = None) -> Modes:
        """The ``n`` lowest natural modes about a prestressed, possibly actuated and loaded state.

        Solves K_T phi = omega^2 M phi by shift-invert Lanczos (scipy ARPACK) about 0. With
        follower pressures K_T is not symmetric and the general eigensolver is used.

        Parameters
        ----------
        n : int
            Number of modes.
        voltage : float
            Voltage (V) of the unloaded state to take the modes about (ignored when ``state``
            is given).
        state : StaticState, optional
            The state to linearise about.

        Raises
        ------
        InstabilityError
            If the state is slack (a non-positive eigenvalue).
        """
        n = integer(n, "n", minimum=1, maximum=self._core.n_free - 2)
        if state is None:
            state = self.solve_static(voltage=voltage)
        self._own(state, "state")
        K, M = self.tangent(state), self.mass()
        asym = spla.norm(K - K.T) / spla.norm(K)
        if asym < 1e-12:
            lam, vec = spla.eigsh(0.5 * (K + K.T), k=n, M=M, sigma=0.0, which="LM")
        else:
            lam, vec = spla.eigs(K, k=n, M=M, sigma=0.0, which="LM")
            lam, vec = lam.real, vec.real
        order = np.argsort(lam)
        lam, vec = lam[order], vec[:, order]
        if lam[0] <= 0.0:
            raise InstabilityError(
                f"modes: the state at {state.voltage:g} V is unstable (eigenvalue {lam[0]:.3g})",
                state.voltage)
        # Mass-normalise and extract the mid-surface out-of-plane component.
        for k in range(n):
            vec[:, k] /= np.sqrt(vec[:, k] @ (M @ vec[:, k]))
        full = np.zeros((self._core.n_dofs, n))
        full[self._core.free_dofs, :] = vec
        ny = len(self.x)
        lower_y = full[1::4][:ny]
        upper_y = full[3::4][:ny]
        shapes = (0.5 * (lower_y + upper_y)).T
        for k in range(n):
            s = shapes[k]
            peak = s[np.argmax(np.abs(s))]
            if peak != 0:
                shapes[k] = s / peak
        return Modes(np.sqrt(lam) / (2 * np.pi), shapes, vec, self.x.copy(), state)

    # -- dynamics ---------------------------------------------------------------------------
    def time_stepper(self, state: Optional[StaticState] = None, *, rho_inf=0.8,
                     relative_tolerance=1e-8, reuse_tangent=True, max_iterations=25,
                     reuse_contraction=0.5, check_slack=True, max_substeps=8,
                     rtol=None) -> "TimeStepper":
        """An implicit (generalized-alpha) time stepper starting at rest in ``state``
        (default: the prestressed state). See :class:`TimeStepper`."""
        relative_tolerance = _renamed(rtol, "rtol", relative_tolerance, "relative_tolerance")
        return TimeStepper(self, state, rho_inf=rho_inf, relative_tolerance=relative_tolerance,
                           reuse_tangent=reuse_tangent,
                           max_iterations=max_iterations, reuse_contraction=reuse_contraction,
                           check_slack=check_slack, max_substeps=max_substeps)


class TimeStepper:
    """Implicit dynamics of the membrane by the generalized-alpha method (Chung & Hulbert).

    Second-order accurate; ``rho_inf`` in [0, 1] sets the numerical damping of high
    frequencies (1: none, 0: the most). Each step is converged by Newton to
    ``relative_tolerance`` times the
    force scale mu*h0 (N per m of span), reusing the factorised tangent across iterations and
    steps while each iteration reduces the residual by at least ``reuse_contraction``.

    A step can be redone: ``snap = stepper.save()``, ``stepper.step(...)``,
    ``stepper.restore(snap)``, as strong FSI coupling does when it sub-iterates.

    ``check_slack`` (default True) applies the slack limit of :meth:`StructuralModel.solve_static`
    and :meth:`StructuralModel.modes` to every step: a converged step after which the tension
    of some element is below ``StructuralModel.SLACK_TENSION_RATIO`` of the prestress tension
    raises :class:`~dewing.InstabilityError` (its message gives the voltage and the time) and
    leaves the stepper unchanged. ``check_slack=False`` lets the membrane carry compression
    (a model of a slack membrane that it cannot represent: for studies of the limit only).

    ``max_substeps`` (default 8): a step whose Newton iterations do not converge (a sudden load
    on the light membrane can take the iterate out of Newton's reach: measured, a 300 -> 250 V
    drop on 100 elements at dt* = 0.01 under aerodynamic load) is retried as 2, 4, ... up to
    this many sub-steps over the same interval, the loads linear in between (V^2 linear); the
    step report's ``substeps`` says how many it took. 1 turns sub-stepping off.
    """

    def __init__(self, model: StructuralModel, state: Optional[StaticState] = None, *,
                 rho_inf=0.8, relative_tolerance=1e-8, reuse_tangent=True, max_iterations=25,
                 reuse_contraction=0.5, check_slack=True, max_substeps=8):
        if not isinstance(model, StructuralModel):
            raise ValueError(f"model must be a dewing.StructuralModel, got {type(model).__name__}")
        if state is not None:
            model._own(state, "state")
        if not isinstance(check_slack, bool):
            raise ValueError(f"check_slack must be True or False, got {check_slack!r}")
        self.model = model
        state = model.prestressed if state is None else state
        opt = _core.fe.GeneralizedAlphaOptions()
        r = finite(rho_inf, "rho_inf")
        if not 0.0 <= r <= 1.0:
            raise ValueError(f"rho_inf must lie in [0, 1], got {rho_inf!r}")
        opt.rho_inf = r
        opt.relative_tolerance = positive(relative_tolerance, "relative_tolerance")
        opt.reuse_tangent = bool(reuse_tangent)
        opt.max_iterations = integer(max_iterations, "max_iterations", minimum=1, maximum=10**6)
        rc = finite(reuse_contraction, "reuse_contraction")
        if not 0.0 < rc < 1.0:
            raise ValueError(f"reuse_contraction must lie in (0, 1), got {reuse_contraction!r}")
        opt.reuse_contraction = rc
        self._core = _core.fe.TimeStepper(model._core, state.u, np.zeros(0), state._actuation, opt)
        self._core.max_substeps = integer(max_substeps, "max_substeps", minimum=1, maximum=1024)
        self._core.set_reference_deflection(model.prestressed.position[:, 1])
        tension = float(np.median(model.prestressed.tension_element))
        limit = model.SLACK_TENSION_RATIO * tension
        if check_slack:
            self._core.slack_tension = limit
        # A step that fails to converge above the flat membrane's slack voltage is reported
        # as slack.
        full = bool(np.all(model.membrane.electrode_coverage == 1.0))
        self._flat_slack_voltage = (model.flat_slack_voltage() if check_slack and full
                                    else math.inf)
        self.last_report = None

    def step(self, dt, pressure_jump=0.0, voltage=0.0, **tractions):
        """Advance by ``dt`` (s) to the given loads and voltage (their values at the end of the
        step; they vary linearly within it). Returns the step report (iterations,
        factorizations, residual_norm). Raises ConvergenceError, leaving the state unchanged."""
        dt = positive(dt, "dt")
        act = self.model.actuation(pressure_jump, voltage, **tractions)
        target, load_factor = self._core.target, self._core.input(1)
        self._core.set_actuation(act)
        self._core.set_input(1, 1.0)  # load_factor
        try:
            report = self._core.step(dt)
        except BaseException as err:
            # A failed step leaves the state as it was: put the next step's inputs back too.
            self._core.set_actuation(target)
            self._core.set_input(1, load_factor)
            if type(err) is ConvergenceError and act.voltage > self._flat_slack_voltage:
                raise InstabilityError(
                    f"{err}; the voltage {act.voltage:g} V at t = {self.time + dt:g} s is above "
                    f"the slack voltage of the flat membrane ({self._flat_slack_voltage:.4g} V, "
                    f"Eq. (6)): the membrane goes slack; lower the voltage",
                    act.voltage) from err
            raise
        self.last_report = report
        return report

    def save(self):
        """An in-memory snapshot (state, actuation, the next step's inputs and the reusable
        factorisation) to :meth:`restore` later: a restored step is repeated bitwise."""
        return self._core.save()

    def restore(self, snapshot):
        """Go back to a snapshot from :meth:`save` of this model (ValueError for another's)."""
        self._core.restore(snapshot)

    @property
    def time(self):
        """Time since the start (s)."""
        return self._core.time

    @property
    def state(self) -> StaticState:
        """The current (instantaneous) state, with the loads and voltage acting on it."""
        return StaticState(self.model, self._core.u, self._core.actuation)

    @property
    def velocity(self):
        """Velocity of the free dofs (m/s)."""
        return self._core.v

    def run(self, t_end, dt, pressure_jump=0.0, voltage=0.0, *, stations=None, checkpoint=None,
            checkpoint_every=200, progress=False, record_every=None, **tractions) -> "TimeHistory":
        """Step from the current time to ``t_end`` (s) with steps ``dt`` (s), in the C++ run
        loop (``dewing.time.run``).

        Parameters
        ----------
        pressure_jump, tractions
            Constants, or callables of the time t (s), in the forms :meth:`step` takes.
            Callables are evaluated in Python at every step (slower); constants are not.
        voltage : float, callable or (times, values)
            The voltage (V): a constant, a callable of t sampled at the step ends before the
            run, or samples (linear in between). No Python runs in the loop for it.
        stations : array_like of int, optional
            Station indices whose deflection is returned (default: all).
        checkpoint : str or Path, optional
            A checkpoint file written atomically every ``checkpoint_every`` steps and at the
            end. If it exists when ``run`` starts, the run resumes from it (same model and
            ``dt``) and takes the same steps, bitwise, as an uninterrupted run.
        progress : bool
            Report progress (tqdm when installed, else a line every 10 %).
        record_every : float, optional
            Sampling interval (s) of the history; default every step.

        Returns
        -------
        TimeHistory
        """
        t_end, dt = finite(t_end, "t_end"), positive(dt, "dt")
        n_st = len(self.model.x)
        if stations is None:
            idx = np.arange(n_st)
        else:
            raw = np.atleast_1d(np.asarray(stations))
            if raw.ndim != 1 or raw.size == 0 or not np.issubdtype(raw.dtype, np.integer):
                raise ValueError(f"stations must be a 1-D array of integer indices, got {stations!r}")
            idx = raw.astype(int)
        if idx.min() < 0 or idx.max() >= n_st:
            raise ValueError(f"stations must be indices in [0, {n_st - 1}]")
        loads = dict(pressure_jump=pressure_jump, **tractions)
        before = None
        if any(callable(v) for v in loads.values()):
            def before(k, t_next):
                value = {n: (f(t_next) if callable(f) else f) for n, f in loads.items()}
                volts = self._core.input(0)
                self._core.set_actuation(self.model.actuation(voltage=volts, **value))
        else:
            volts = self._core.input(0)
            self._core.set_actuation(self.model.actuation(voltage=volts, **loads))
        self._core.set_input(1, 1.0)
        inputs = {"voltage": voltage}
        res = _time_loop.run(
            self._core, t_end, dt, inputs=inputs, record_every=record_every,
            checkpoint=checkpoint, checkpoint_every=checkpoint_every, progress=progress,
            before_step=before,
            describe=lambda s, r: f"t = {s.time:.4g} s, {r.iterations} Newton its")
        return TimeHistory(res.time, self.model.x[idx], res.output("deflection")[:, idx],
                           res.input("voltage"), res.iterations[1:],
                           self.model.membrane.chord)


@dataclass
class TimeHistory:
    """Result of :meth:`TimeStepper.run`.

    Attributes
    ----------
    time : ndarray, shape (n + 1,)
        Times (s), the start included.
    x : ndarray, shape (m,)
        Recorded stations (m).
    deflection : ndarray, shape (n + 1, m)
        Mid-surface deflection at the stations (m).
    voltage : ndarray, shape (n + 1,)
        Voltage (V).
    iterations : ndarray, shape (n,)
        Newton iterations of each step.
    chord : float
        Chord (m), for non-dimensional plots.
    """

    time: np.ndarray
    x: np.ndarray
    deflection: np.ndarray
    voltage: np.ndarray
    iterations: np.ndarray
    chord: float

    def plot(self, station=None, ax=None):
        """Deflection / c at one station (default: the one nearest mid-chord) against t
        (:func:`dewing.plots.time_history_plot`)."""
        from .plots import time_history_plot

        return time_history_plot(self, station=station, ax=ax)
