"""The flow solver (the paper's section II.B) behind the stepping protocol."""

from __future__ import annotations

from typing import Callable, Optional

import numpy as np

from .. import _core
from .. import time as _time_loop
from .._validate import finite, float_array, integer, positive
from .conditions import FlowConditions, gas_model
from .mesh import Mesh, check_convex, quadrilaterals
from .results import FlowHistory, StepReport, SteadyResult, SurfaceData

__all__ = ["FlowSolver", "BOUNDARY_KINDS", "LINEAR_SOLVERS", "GUST_MODES"]

GUST_MODES = ("convected", "boundary")

LINEAR_SOLVERS = ("gmres", "direct")
MULTIGRID_CYCLES = ("V", "W")
JACOBIAN_PRODUCTS = ("linearized", "finite_difference")
BOUNDARY_KINDS = ("wall", "velocity_inlet", "pressure_outlet", "far_field", "free_stream",
                  "symmetry")


_KIND = {
    "wall": _core.fv.BoundaryKind.wall,
    "velocity_inlet": _core.fv.BoundaryKind.velocity_inlet,
    "pressure_outlet": _core.fv.BoundaryKind.pressure_outlet,
    "far_field": _core.fv.BoundaryKind.far_field,
    "free_stream": _core.fv.BoundaryKind.free_stream,
    "symmetry": _core.fv.BoundaryKind.symmetry,
}


def _phase_seconds(rep) -> dict:
    """The wall time (s) of a core solve report's phases."""
    return {"residual": rep.seconds_residual, "jacobian": rep.seconds_jacobian,
            "factorization": rep.seconds_factorization, "krylov": rep.seconds_krylov}


class FlowSolver:
    """Laminar compressible Navier-Stokes on a 2D mesh (the paper's section II.B).

    Parameters
    ----------
    mesh : Mesh
        The fluid mesh (it is copied; move it with ``step(..., nodes=...)``).
    conditions : FlowConditions
        Free stream: sets the viscosity, the far-field and inlet states and the references.
    boundaries : dict of str to str
        For every boundary group of the mesh, one of ``BOUNDARY_KINDS``:
        "wall" (no-slip, adiabatic; wall velocity zero until ``set_wall_velocity``),
        "velocity_inlet" (free-stream velocity at the current flow angle, free-stream
        temperature), "pressure_outlet" (free-stream static pressure), "far_field"
        (characteristic far field: locally 1D waves normal to each face, linearised about
        the free stream at the current flow angle; the outgoing ones are taken from the
        interior, the incoming ones from the free stream, using the waves of the system
        preconditioned with the reference speed of ``far_field_speed_ratio``, see
        docs/fluid.md), "free_stream" (the free-stream
        state as the outer state of the upwind flux: the earlier "far_field"), "symmetry".
    load_walls : list of str, optional
        Groups whose loads give cl, cd and cm. Default: every "wall" group.
    reference_point : (float, float), optional
        Moment reference (m). Default (chord / 4, 0).
    second_order, limiter : bool
        Linear reconstruction (default True) and the Venkatakrishnan limiter (default False:
        the flows here are smooth).
    far_field_speed_ratio : float
        The "far_field" condition splits the face state into the waves of the system
        preconditioned with U_r = min(c, k max(|V|, V_inf)), k this ratio and c the sound
        speed. An outgoing acoustic wave is reflected with the coefficient
        -(c - U_r) / (c + U_r). With k = 1 (U_r = V_inf, the preconditioned waves) that is
        -(1 - 2M), nearly all of it at low Mach: the domain rings in time-accurate runs, and
        on the membrane at M 0.004 its acoustic mode (period ~0.5 c/V) grows until a time
        step fails at t* ~ 17 (coarse preset, dt* 0.01). With k = 2 (default) the boundary
        loses twice as much acoustic energy, and the mode decays: cl stays constant to 1e-9
        for 40 c/V on the coarse preset and for 30 on the paper preset. The price is a far
        field a little less transparent to the flow: the steady cl is 0.16-0.32 % above that
        of k = 1 on the membrane presets (43 c far field), and a C-grid's steady solve takes
        about twice the iterations. Large k tends to the physical waves, with which a steady
        solve at low Mach does not converge. A fixed ratio to V, not to c, keeps the results
        Mach-independent while k M << 1. The same k holds in steady solves and time steps, so a
        steady state is also a steady state of the time-accurate system (docs/fluid.md).
    float_jacobian_aspect : float
        The linearised Jacobian-vector product (``jacobian_product="linearized"``) stores a
        face's flux Jacobians in single precision when both its cells' aspect ratio (longest
        over shortest face) is at most this (default 32), in double otherwise; 0: double
        everywhere. A long thin cell's product is a near-cancelling sum over its two long
        faces, whose single-precision rounding error grows as the aspect ratio x 6e-8 (the
        C-grid's wake cells, aspect ~1e4); elsewhere single precision halves the bytes the
        product streams (benchmarks/README.md, branch kern11). Results stay bitwise
        independent of the thread count either way.
    """

    def __init__(self, mesh: Mesh, conditions: FlowConditions, boundaries: dict, *,
                 load_walls=None, reference_point=None, second_order=True, limiter=False,
                 far_field_speed_ratio=2.0, float_jacobian_aspect=32.0):
        if not isinstance(mesh, Mesh):
            raise ValueError("mesh must be a dewing.fv.Mesh")
        if not isinstance(conditions, FlowConditions):
            raise ValueError("conditions must be a dewing.FlowConditions")
        if not isinstance(boundaries, dict):
            raise ValueError("boundaries must be a dict of group name -> boundary kind")
        for name, kind in boundaries.items():
            if name not in mesh.groups:
                raise ValueError(f"unknown boundary name {name!r}; the mesh has {mesh.groups}")
            if kind not in _KIND:
                raise ValueError(f"boundary {name!r}: unknown kind {kind!r}; "
                                 f"choose one of {BOUNDARY_KINDS}")
        missing = [g for g in mesh.groups if g not in boundaries]
        if missing:
            raise ValueError(f"no boundary condition for the mesh groups {missing}")
        self.mesh = mesh
        self.conditions = conditions
        self.boundaries = dict(boundaries)
        self._alpha0 = conditions.alpha_deg
        if load_walls is not None and (isinstance(load_walls, str)
                                       or not all(isinstance(g, str) for g in load_walls)):
            raise ValueError(f"load_walls must be a list of group names, got {load_walls!r}")
        load_walls = ([g for g, k in boundaries.items() if k == "wall"]
                      if load_walls is None else list(load_walls))
        for g in load_walls:
            mesh.group_index(g)
        self.load_walls = load_walls
        self.reference_point = float_array(
            (0.25 * conditions.chord, 0.0) if reference_point is None else reference_point,
            "reference_point", (2,))
        self._quads = quadrilaterals(mesh.cells)
        gas = gas_model(conditions.viscosity, conditions.pressure)
        opt = _core.fv.FlowOptions()
        opt.second_order = bool(second_order)
        opt.limiter = bool(limiter)
        # AUSM+-up cut-off at the free-stream Mach number: the dissipation scales with V.
        opt.ausm.cutoff_mach = min(conditions.mach_number, 1.0)
        opt.reference_velocity = conditions.velocity
        opt.reference_length = conditions.chord
        opt.reference_density = conditions.density
        ratio = finite(far_field_speed_ratio, "far_field_speed_ratio")
        if not 1.0 <= ratio <= 1e6:
            raise ValueError(f"far_field_speed_ratio must be within [1, 1e6], got "
                             f"{far_field_speed_ratio!r}")
        opt.far_field_speed_ratio = ratio
        self.far_field_speed_ratio = ratio
        aspect = finite(float_jacobian_aspect, "float_jacobian_aspect")
        if aspect != 0.0 and not 1.0 <= aspect <= 1e12:
            raise ValueError(f"float_jacobian_aspect must be 0 or within [1, 1e12], got "
                             f"{float_jacobian_aspect!r}")
        opt.float_jacobian_aspect = aspect
        self._gas = gas
        self._bcs = []
        for g in mesh.groups:
            n = len(mesh._core.group_faces(mesh.group_index(g)))
            self._bcs.append(_core.fv.BoundaryCondition(_KIND[boundaries[g]], self._bc_data(g, n)))
        self._model = _core.fv.FlowModel(mesh._core, gas, self._bcs, opt)
        w0 = np.tile(conditions.free_stream_state(), (mesh.n_cells, 1))
        self._solver = _core.fv.FlowSolver(self._model, w0, conditions.static_temperature)
        fs = _core.fv.FreeStream()
        fs.speed, fs.alpha_deg, fs.temperature = (conditions.velocity, conditions.alpha_deg,
                                                  conditions.static_temperature)
        self._solver.set_free_stream(fs)
        self._set_load_reference()
        self._step_options = None

    # -- boundary data ---------------------------------------------------------------------
    def _bc_data(self, group, n):
        kind = self.boundaries[group]
        w = self.conditions.free_stream_state(self._alpha0)
        if kind == "wall":
            return np.zeros((n, 4))
        return np.tile(w, (n, 1))

    def _set_load_reference(self):
        ref = _core.fv.LoadReference()
        ref.groups = [self.mesh.group_index(g) for g in self.load_walls]
        ref.point = self.reference_point
        ref.dynamic_pressure = self.conditions.dynamic_pressure
        ref.chord = self.conditions.chord
        self._solver.set_load_reference(ref)

    @property
    def alpha_deg(self) -> float:
        """The free stream's angle now (degrees): the input channel "alpha_deg"."""
        return self._solver.input(0)

    def set_flow_angle(self, alpha_deg: float):
        """Set the free-stream angle (degrees) on the inlets and far fields (a gust)."""
        self._solver.set_input(0, finite(alpha_deg, "alpha_deg"))

    # -- gusts ------------------------------------------------------------------------------
    def enable_convected_gust(self, entry_distance: Optional[float] = None,
                              reference_point=(0.0, 0.0), initial_deg: float = 0.0):
        """Switch on the convected gust (the field-velocity method, docs/fluid.md "Gusts").

        A vertical gust enters at a line across the free stream ``entry_distance`` (m; default
        two chords) upstream of ``reference_point`` (m; default the membrane's leading edge at
        the origin) and convects with the free stream: its velocity V tan(a) normal to the free
        stream enters every face as a grid velocity, and every wall follows the mesh (a fixed
        wall then moves with the gust's apparent velocity, as a plunging wing would). The input
        channel "gust_deg" is the angle at the entry line; :meth:`run` takes the gust as it
        reaches the reference point and shifts it by :attr:`gust_delay`. ``initial_deg``: the
        gust angle already present everywhere downstream of the entry line when it is enabled
        (default 0: the gust's history starts at zero, so a gust that is not zero up to the
        run's start plus ``gust_delay`` reaches the wing late). Steady solves ignore the gust.
        """
        c = self.conditions.chord
        d = 2.0 * c if entry_distance is None else positive(entry_distance, "entry_distance")
        if d > 1e3 * c:
            raise ValueError(f"entry_distance must be at most 1000 chords ({1e3 * c:g} m), got "
                             f"{entry_distance!r}")
        p = float_array(reference_point, "reference_point", (2,))
        if not (self.conditions.velocity > 0):
            raise ValueError("enable_convected_gust: the free stream velocity must be positive")
        for group, kind in self.boundaries.items():
            if kind == "wall":
                self._solver.set_wall_follows_mesh(self.mesh.group_index(group), True)
        a = np.radians(self.alpha_deg)
        g = _core.fv.GustField()
        g.enabled = True
        g.entry = float(p @ np.array([np.cos(a), np.sin(a)])) - d
        initial = finite(initial_deg, "initial_deg")
        if abs(initial) >= 90:
            raise ValueError(f"initial_deg must lie within (-90, 90) degrees, got {initial_deg!r}")
        self._solver.set_gust_field(g)
        if initial != 0:  # the history starts from the angle in force when it is enabled
            self._solver.set_input(1, initial)
            self._solver.set_gust_field(g)
        self._gust_delay = d / self.conditions.velocity

    @property
    def gust_delay(self) -> Optional[float]:
        """Time (s) the convected gust takes from its entry line to the reference point (None
        while the convected gust is off)."""
        return getattr(self, "_gust_delay", None) if self._solver.gust_field().enabled else None

    def _add_gust_inputs(self, inputs, gust, mode):
        """``inputs`` (channel -> signal) with the gust's channels added (see _gust_inputs);
        ValueError if a boundary gust would also set a given alpha_deg."""
        for k, v in self._gust_inputs(gust, mode).items():
            if k in inputs:
                raise ValueError("give either alpha_deg or a boundary gust, not both")
            inputs[k] = v
        return inputs

    def _gust_inputs(self, gust, mode, name="gust"):
        """The input-channel signals of a gust ``gust`` (degrees: a constant, a callable of t or
        samples (times, values)), the change of the flow angle reaching the reference point at
        time t: ``mode`` "boundary" turns the far field's angle to alpha_0 + gust(t) (the
        paper's reading: the change reaches the wing through the domain), "convected" feeds the
        convected gust (enabled with defaults if it is off) gust(t + gust_delay) at its entry."""
        if gust is None:
            return {}
        if mode not in GUST_MODES:
            raise ValueError(f"gust_mode must be one of {GUST_MODES}, got {mode!r}")
        if mode == "boundary":
            a0 = self.alpha_deg
            if callable(gust):
                return {"alpha_deg": lambda t: a0 + float(gust(t))}
            if isinstance(gust, tuple) and len(gust) == 2:
                return {"alpha_deg": (gust[0], a0 + np.asarray(gust[1], dtype=float))}
            return {"alpha_deg": a0 + finite(gust, name)}
        if self.gust_delay is None:
            self.enable_convected_gust()
        delay = self.gust_delay
        if callable(gust):
            return {"gust_deg": lambda t: float(gust(t + delay))}
        if isinstance(gust, tuple) and len(gust) == 2:
            return {"gust_deg": (np.asarray(gust[0], dtype=float) - delay, gust[1])}
        return {"gust_deg": finite(gust, name)}

    def _set_boundary_velocity(self, group, kind, what, velocity):
        gi = self.mesh.group_index(group)
        if self.boundaries[group] != kind:
            raise ValueError(f"boundary {group!r} is not a {kind.replace('_', ' ')}")
        d = np.array(self._model.boundary_data(gi))
        v = float_array(velocity, f"{what} of {group!r}")
        try:
            v = np.broadcast_to(v, (d.shape[0], 2))
        except ValueError:
            raise ValueError(f"{what} of {group!r} must have shape (2,) or ({d.shape[0]}, 2), "
                             f"got {np.shape(velocity)}") from None
        d[:, 1:3] = v
        self._model.set_boundary_data(gi, d)

    def set_wall_velocity(self, group: str, velocity):
        """Prescribe the wall velocity (m/s) of a wall group: shape (2,) or (n_faces, 2)."""
        self._set_boundary_velocity(group, "wall", "wall velocity", velocity)

    def set_inlet_velocity(self, group: str, velocity):
        """Prescribe the velocity (m/s) of a velocity inlet: shape (2,) or (n_faces, 2), for a
        profile (faces in the group's order, see ``Mesh.face_geometry``). ``set_flow_angle``
        and ``step(alpha_deg=...)`` reset it to the uniform free stream."""
        self._set_boundary_velocity(group, "velocity_inlet", "inlet velocity", velocity)

    def set_outlet_pressure(self, group: str, pressure):
        """Static pressure (Pa, gauge: p - p_inf) at a pressure outlet, scalar or per face."""
        gi = self.mesh.group_index(group)
        if self.boundaries[group] != "pressure_outlet":
            raise ValueError(f"boundary {group!r} is not a pressure outlet")
        d = np.array(self._model.boundary_data(gi))
        p = float_array(pressure, f"outlet pressure of {group!r}")
        try:
            p = np.broadcast_to(p, (d.shape[0],))
        except ValueError:
            raise ValueError(f"outlet pressure of {group!r} must be a scalar or have shape "
                             f"({d.shape[0]},), got {np.shape(pressure)}") from None
        d[:, 0] = p
        self._model.set_boundary_data(gi, d)

    def set_boundary_state(self, group: str, state):
        """Prescribe the whole boundary data (p - p_inf, u, v, T) of a group, shape (4,) or
        (n_faces, 4): the outer state of "free_stream" and "far_field" boundaries (for
        manufactured solutions and prescribed inflows). ``set_flow_angle`` resets the velocity
        columns of inlets and far fields to the free stream."""
        gi = self.mesh.group_index(group)
        n = np.asarray(self._model.boundary_data(gi)).shape[0]
        d = float_array(state, f"state of {group!r}")
        try:
            d = np.ascontiguousarray(np.broadcast_to(d, (n, 4)))
        except ValueError:
            raise ValueError(f"state of {group!r} must have shape (4,) or ({n}, 4), got "
                             f"{np.shape(state)}") from None
        self._model.set_boundary_data(gi, d)

    def set_source(self, source):
        """A volume source (n_cells, 4), integrated over each cell, added to the equations
        (mass, x and y momentum, energy per unit time: kg/s, N, N, W per metre of span); for
        manufactured solutions."""
        self._model.set_source(float_array(source, "source", (self.mesh.n_cells, 4)))

    @property
    def gas(self):
        """The gas model (C++): ``cp()``, ``sound_speed(T)``, ``conservative(w)``, ..."""
        return self._gas

    # -- state -----------------------------------------------------------------------------
    @property
    def state(self) -> np.ndarray:
        """Cell states (n_cells, 4): p - p_inf (Pa), u, v (m/s), T (K)."""
        return np.array(self._solver.state)

    @state.setter
    def state(self, w):
        self._solver.state = float_array(w, "state", (self.mesh.n_cells, 4))

    @property
    def time(self) -> float:
        return self._solver.time

    def residual_norm(self) -> float:
        """Normalised steady residual of the current state (see ``solve_steady``)."""
        return self._solver.steady_residual_norm(self._solver.state)

    # -- solves ------------------------------------------------------------------------------
    @staticmethod
    def _options(tolerance, max_iterations, cfl, absolute_tolerance, cfl_max, linear_solver,
                 linear_tolerance, multigrid_levels=1, multigrid_cycle="V", multigrid_strength=0.0,
                 cfl_growth=2.0, jacobian_product="linearized", multigrid_coarse_strength=None):
        if not isinstance(linear_solver, str) or linear_solver not in LINEAR_SOLVERS:
            raise ValueError(f"linear_solver must be one of {LINEAR_SOLVERS}, got {linear_solver!r}")
        if not isinstance(multigrid_cycle, str) or multigrid_cycle not in MULTIGRID_CYCLES:
            raise ValueError(f"multigrid_cycle must be one of {MULTIGRID_CYCLES}, got "
                             f"{multigrid_cycle!r}")
        if not isinstance(jacobian_product, str) or jacobian_product not in JACOBIAN_PRODUCTS:
            raise ValueError(f"jacobian_product must be one of {JACOBIAN_PRODUCTS}, got "
                             f"{jacobian_product!r}")
        strength = finite(multigrid_strength, "multigrid_strength")
        if not 0.0 <= strength < 1.0:
            raise ValueError(f"multigrid_strength must lie in [0, 1), got {multigrid_strength!r}")
        coarse_strength = -1.0  # the core's "as on the finest level"
        if multigrid_coarse_strength is not None:
            coarse_strength = finite(multigrid_coarse_strength, "multigrid_coarse_strength")
            if not 0.0 <= coarse_strength < 1.0:
                raise ValueError("multigrid_coarse_strength must lie in [0, 1), got "
                                 f"{multigrid_coarse_strength!r}")
        growth = finite(cfl_growth, "cfl_growth")
        if not 1.0 < growth <= 100.0:
            raise ValueError(f"cfl_growth must lie in (1, 100], got {cfl_growth!r}")
        o = _core.fv.PseudoTimeOptions()
        o.multigrid.levels = integer(multigrid_levels, "multigrid_levels", minimum=1, maximum=64)
        o.multigrid.cycle = MULTIGRID_CYCLES.index(multigrid_cycle) + 1
        o.multigrid.strength = strength
        o.multigrid.coarse_strength = coarse_strength
        o.cfl_growth = growth
        o.linearized_product = jacobian_product == "linearized"
        o.relative_tolerance = positive(tolerance, "tolerance")
        o.absolute_tolerance = positive(absolute_tolerance, "absolute_tolerance")
        o.max_iterations = integer(max_iterations, "max_iterations", minimum=1, maximum=10**6)
        o.cfl_initial = positive(cfl, "cfl")
        o.cfl_max = positive(cfl_max, "cfl_max")
        o.direct_solver = linear_solver == "direct"
        lt = positive(linear_tolerance, "linear_tolerance")
        if lt >= 1.0:
            raise ValueError(f"linear_tolerance must be below 1, got {linear_tolerance!r}")
        o.gmres.relative_tolerance = lt
        return o

    def solve_steady(self, tolerance=1e-8, max_iterations=300, cfl=5.0,
                     absolute_tolerance=1e-13, cfl_max=1e8, linear_solver="gmres",
                     linear_tolerance=0.01, multigrid_levels=None, multigrid_cycle="V",
                     multigrid_strength=0.25, cfl_growth=2.0,
                     jacobian_product="linearized", linear_restart=80,
                     linear_max_iterations=400, require_convergence=True) -> SteadyResult:
        """Converge to the steady state by implicit pseudo-time iterations.

        Each iteration solves (V Gamma / dtau + dR/dW) dW = -R, with the Weiss-Smith
        preconditioner Gamma and a local pseudo-time step at CFL number ``cfl``, which grows
        by ``cfl_growth`` (default 2) per iteration that lowers the residual (up to
        ``cfl_max``; 1e8 is in effect Newton's method) and is halved after one that raises it;
        it grows only while GMRES reaches 10x ``linear_tolerance``, and after an iteration
        where GMRES failed (did not halve its residual) it is halved and capped there for the
        rest of the solve: the continuation settles at the largest CFL the linear solver can
        follow (the membrane C-grid's 122 000-cell level, where ILU(0) stagnates beyond CFL
        ~1e4, stalled at a drop of 8e-4 before; benchmarks/README.md). The result records
        each iteration's CFL, GMRES iterations and GMRES residual. ``linear_solver``: "gmres"
        (default: GMRES to the relative
        ``linear_tolerance``, 0.01: 0.1 stagnates on the paper's membrane mesh) or "direct"
        (sparse LU; exact, but slow beyond ~10^3 cells). GMRES is preconditioned by an
        aggregation multigrid cycle (``multigrid_levels``; 1 is plain block ILU(0)) whose
        aggregates follow the strong couplings (``multigrid_strength``, see ``step``). The
        default (None) is 8 levels on meshes with triangles and plain ILU(0) on meshes of
        quadrilaterals only, as measured: on Gmsh triangles (DFG 2D-1, 10 000 to 45 000 cells)
        the coarse levels keep ~10 Krylov iterations per Newton iteration on every mesh,
        against ~80 with ILU(0) on 10 000 (benchmarks/README.md); on the stretched
        quadrilateral O-grid of the membrane at Re 2500 they are slower than ILU(0) (quick
        mesh: ~13 s against ~8 s). ``multigrid_cycle``: "V" (default) or "W".
        ``jacobian_product``: the Jacobian-vector product of GMRES, "linearized" (default: the
        residual linearised once per Newton iteration, see ``step``) or "finite_difference" (a
        finite difference of the whole residual per Krylov iteration). GMRES restarts after
        ``linear_restart`` (default 80) Krylov vectors and stops after
        ``linear_max_iterations`` (default 400) in all. As measured (benchmarks/README.md,
        "Steady solves"): with these, the membrane's coarse and quick O- and C-grids converge
        to 1e-8 in 14-16 Newton iterations with either product; since the difference step
        scales with 1 / M (low Mach) the two need about the same Krylov iterations (quick O:
        456 and 469, quick C: 1 961 and 1 751), the linearised one 0.87-0.92x the CPU time
        (each of its Krylov iterations is cheaper); on the DFG 2D-1 triangles and the Re 40
        cylinder both need the same iterations. With GMRES(40) stopped at 200
        iterations (the step's settings) the linear solves of the C-grid's steady solves end
        short of ``linear_tolerance`` and the CFL continuation stalls (quick C-grid: 26 Newton
        iterations with the difference, 100 with the linearised product).

        Converged when the normalised residual (RMS over cells of each equation's residual,
        divided by rho V c, rho V^2 c, rho V c_p T c; the largest of the four) has fallen by
        ``tolerance`` or is below ``absolute_tolerance``. Raises ConvergenceError otherwise,
        giving the iteration and the residual, with the solver as it was before the call;
        with ``require_convergence=False`` the last iterate is kept instead and the result's
        ``converged`` is False (a divergence still raises).
        """
        if multigrid_levels is None:
            multigrid_levels = 1 if len(self._quads[1]) == self.mesh.n_cells else 8
        opt = self._options(tolerance, max_iterations, cfl, absolute_tolerance, cfl_max,
                            linear_solver, linear_tolerance, multigrid_levels, multigrid_cycle,
                            multigrid_strength, cfl_growth, jacobian_product)
        opt.gmres.restart = integer(linear_restart, "linear_restart", minimum=1, maximum=10**4)
        opt.gmres.max_iterations = integer(linear_max_iterations, "linear_max_iterations",
                                           minimum=1, maximum=10**6)
        opt.scaled_linear_residual = False
        # The core iterates in place: a failed solve goes back to where it started.
        snapshot = self._solver.save()
        try:
            rep = self._solver.solve_steady(opt, bool(require_convergence))
        except BaseException:
            self.restore(snapshot)
            raise
        c = self.coefficients()
        return SteadyResult(c["cl"], c["cd"], c["cm"], rep.iterations, np.array(rep.history),
                            rep.converged, rep.linear_iterations, np.array(rep.cfl_history),
                            np.array(rep.linear_history, dtype=int),
                            np.array(rep.linear_residual_history), _phase_seconds(rep))

    def step(self, dt, *, alpha_deg=None, nodes=None, tolerance=1e-4,
                residual_tolerance=1e-8, max_iterations=60, cfl=1e8, absolute_tolerance=1e-13,
                cfl_max=1e8, linear_solver="gmres", linear_tolerance=0.1,
                reuse_preconditioner=True, preconditioner_steps=8, update_norm="rms",
                multigrid_levels=8, multigrid_cycle="W", multigrid_strength=0.5,
                multigrid_coarse_strength=0.25, jacobian_product="linearized") -> StepReport:
        """One BDF2 physical step of ``dt`` seconds (BDF1 on the first step).

        Each step is converged by Newton-Krylov pseudo-time iterations until the Newton update
        (from the second on) is below ``tolerance``, each variable relative to q_inf
        (pressure), V (velocity) and V^2 / c_p (temperature), measured over the cells as
        ``update_norm``: "rms" (default) or "max" (the largest cell; a few tiny cells at a sharp
        edge then set the cost of every step); or until the step's residual has fallen by
        ``residual_tolerance`` from that of the previous state (or is below
        ``absolute_tolerance``). The update measure is the one that does not degrade at low
        Mach, where a small mass residual can hide a large pressure error. Measured on the
        quick membrane mesh through a gust (dt* = 0.01): the default 1e-4 keeps cl within 1e-4
        and cd within 1e-5 of a tightly converged run (1e-7), at 2.8 Newton iterations a step.

        The pseudo-time CFL number starts at ``cfl`` = 1e8 (Newton's method: the physical-time
        term already makes the system diagonally dominant) and is cut tenfold after any
        rejected update. Each Newton step runs GMRES to ``linear_tolerance`` on the
        Jacobian-free operator, its residual measured as the block-Jacobi correction it would
        cause (in the same scaled units), preconditioned by an aggregation multigrid V-cycle
        (``multigrid_levels``; 1 is plain ILU(0)) smoothed by block ILU(0) of the first-order
        Jacobian: the coarse levels carry the globally coupled acoustic pressure error of a
        low-Mach time step, which ILU(0) alone damps slowly (quick mesh: ~15 instead of ~100
        Krylov iterations a step). ``multigrid_cycle`` "W" (default) visits each coarse level
        twice, "V" once: with piecewise-constant aggregation a V-cycle weakens as the mesh
        grows (membrane, 10 240 / 48 000 cells: 22 / 30 Krylov iterations a step; W-cycle with
        the strength threshold: 17 / 19). ``multigrid_strength`` (default 0.5): a cell joins a
        neighbour's aggregate only if their coupling is at least this fraction of its
        strongest one, so that on stretched boundary-layer cells the aggregates run across the
        layer (0: every neighbour); ``multigrid_coarse_strength`` (default 0.25; None: the
        same) is that of the coarser levels' aggregation. With 0.25 on every level the
        membrane O-grid's steps at dt* = 0.1 took 21 / 29 / 35 Krylov iterations a step on
        17 280 / 25 920 / 87 480 cells; with 0.5 on the finest level 20 / 19 / 21 (at dt* = 0.01: 7.2 / 6.5
        and 6.6 / 5.7; benchmarks/README.md, branch krylov11).
        ``jacobian_product`` "linearized" (default): GMRES's Jacobian-vector product from the
        residual linearised once per Newton iteration (AUSM+-up's exact face Jacobians, the
        viscous flux's linear part, the gradients and face states of the Krylov vector; the
        limiter, if on, held), computed with the new state's residual; "finite_difference": a
        finite difference of the whole residual per Krylov iteration. The exact product also
        takes fewer Krylov iterations (paper preset, 8 steps through a gust: 27.3 against 33.1
        a step): 0.82x the CPU time of the steps there (benchmarks/README.md).
        ``reuse_preconditioner`` keeps the preconditioner of the step's first iteration for the
        others, and for up to ``preconditioner_steps - 1`` further steps: rebuilt after any
        failure or change of the time step, and as soon as a step needs 1.5x the Krylov
        iterations per Newton iteration of the preconditioner's first step. Through the gust on
        the 20 000-cell membrane mesh, 1, 4 and 8 steps give the same Krylov counts.

        ``alpha_deg`` sets the flow angle for this step (gusts); ``nodes`` (n_nodes, 2) is the
        mesh at the end of the step (ALE). The other options are those of ``solve_steady``.
        """
        dt = positive(dt, "dt")
        # The core rolls a failed step back, but the flow angle is set before it (and setting
        # it resets the inlets): a snapshot puts it back, with everything else, bitwise.
        snapshot = None if alpha_deg is None else self._solver.save()
        self._prepare_step(alpha_deg, nodes, tolerance, residual_tolerance, max_iterations, cfl,
                           absolute_tolerance, cfl_max, linear_solver, linear_tolerance,
                           reuse_preconditioner, preconditioner_steps, update_norm,
                           multigrid_levels, multigrid_cycle, multigrid_strength, jacobian_product,
                           multigrid_coarse_strength)
        try:
            rep = self._solver.step(dt)
        except BaseException:
            if snapshot is not None:
                self.restore(snapshot)
            raise
        if nodes is not None:
            self.mesh = Mesh._from_core(self._model.mesh)
        return self._report(rep)

    def advance(self, dt, **options) -> StepReport:
        """Deprecated name of :meth:`step` (the stepping protocol's name)."""
        import warnings

        warnings.warn("FlowSolver.advance is now FlowSolver.step", DeprecationWarning, stacklevel=2)
        return self.step(dt, **options)

    def _prepare_step(self, alpha_deg=None, nodes=None, tolerance=1e-4, residual_tolerance=1e-8,
                      max_iterations=60, cfl=1e8, absolute_tolerance=1e-13, cfl_max=1e8,
                      linear_solver="gmres", linear_tolerance=0.1, reuse_preconditioner=True,
                      preconditioner_steps=8, update_norm="rms", multigrid_levels=8,
                      multigrid_cycle="W", multigrid_strength=0.5,
                      jacobian_product="linearized", multigrid_coarse_strength=0.25):
        """Validate a step's options and set them, the flow angle and the next mesh, in the
        core; nothing is changed if any is invalid."""
        if alpha_deg is not None:
            alpha_deg = finite(alpha_deg, "alpha_deg")
        if nodes is None:
            x = np.zeros((0, 2))
        else:
            x = float_array(nodes, "nodes", (self.mesh.n_nodes, 2))
            check_convex(x, self._quads, "nodes: cells")
        if not isinstance(update_norm, str) or update_norm not in ("rms", "max"):
            raise ValueError(f"update_norm must be 'rms' or 'max', got {update_norm!r}")
        opt = self._options(residual_tolerance, max_iterations, cfl, absolute_tolerance,
                            cfl_max, linear_solver, linear_tolerance, multigrid_levels,
                            multigrid_cycle, multigrid_strength,
                            jacobian_product=jacobian_product,
                            multigrid_coarse_strength=multigrid_coarse_strength)
        opt.update_tolerance = positive(tolerance, "tolerance")
        opt.update_max_norm = update_norm == "max"
        opt.scaled_linear_residual = True
        opt.reuse_preconditioner = bool(reuse_preconditioner)
        opt.preconditioner_steps = integer(preconditioner_steps, "preconditioner_steps", minimum=1,
                                             maximum=10**6)
        self._solver.set_step_options(opt)
        self._solver.set_next_nodes(x)
        if alpha_deg is not None:
            self._solver.set_input(0, alpha_deg)

    def _report(self, rep) -> StepReport:
        c = self._solver.coefficients()
        return StepReport(self.time, rep.iterations, rep.initial_residual, rep.residual_norm,
                          c.cl, c.cd, c.cm, rep.linear_iterations, tuple(rep.update_history),
                          _phase_seconds(rep))

    def _refresh_mesh(self):
        """The Python view of the mesh after the core moved it."""
        self.mesh = Mesh._from_core(self._model.mesh)

    def save(self):
        """An in-memory snapshot of everything the next step depends on (time levels, mesh
        geometry, boundary data, grid fluxes, the preconditioner and its reuse state); a step
        redone after :meth:`restore` is bitwise the same."""
        return self._solver.save()

    def restore(self, snapshot):
        """Go back to a snapshot of :meth:`save` (ValueError for another solver's)."""
        self._solver.restore(snapshot)
        self.mesh = Mesh._from_core(self._model.mesh)

    def save_checkpoint(self, path):
        """Write everything a BDF2 run needs to resume exactly (state, previous time level,
        mesh, flow angle, boundary data) to a checkpoint file (``dewing.time``'s format),
        atomically."""
        _time_loop.write_checkpoint(path, self._solver.checkpoint())

    def load_checkpoint(self, path):
        """Resume from a file of :meth:`save_checkpoint` or of a run's checkpoint (the same
        mesh, boundary kinds and conditions); ValueError naming the mismatch, with the solver
        unchanged, if it does not fit."""
        try:
            self._solver.load_checkpoint(_time_loop.read_checkpoint(path))
        except ValueError as e:
            if str(path) in str(e):
                raise
            raise ValueError(f"checkpoint {str(path)!r}: {e}") from None
        self.mesh = Mesh._from_core(self._model.mesh)

    def run(self, t_end, dt, *, alpha_deg=None, nodes: Optional[Callable[[float], np.ndarray]] = None,
            callback=None, checkpoint=None, checkpoint_every=100, progress=False,
            record_every=0.02, gust=None, gust_mode="convected", max_halvings=None,
            **step_options) -> FlowHistory:
        """Advance to ``t_end`` (s) in steps of ``dt`` in the C++ run loop; returns the
        coefficient histories (one entry per recorded step, the start excluded).

        ``alpha_deg``: the flow angle (degrees), a constant, a callable of t (sampled at the
        step ends before the run: no Python in the loop) or samples (times, values).
        ``nodes(t)``: the mesh at time t (the end of each step) and ``callback(solver,
        report)``, run after each step: both are Python called at every step (slower).
        ``checkpoint``: a file written atomically every ``checkpoint_every`` steps and at the
        end; if it exists when ``run`` starts, the run resumes from it (same mesh and ``dt``)
        and takes the same steps, bitwise, as an uninterrupted run; the returned histories
        include the steps before the restart. ``progress``: a tqdm bar when tqdm is installed,
        else a line every 10 % (time, c/V, cl, Newton iterations). ``record_every``: the
        sampling interval in convective times c / V (default 0.02, the paper's; None: every
        step); a sample is taken at the first step ending at or after each multiple.
        ``gust``: a change of the flow angle (degrees; constant, callable of t or samples)
        reaching the reference point at time t, imposed as ``gust_mode`` "convected" (default:
        see :meth:`enable_convected_gust`) or "boundary" (the far field's angle).
        ``max_halvings``: a step whose Newton iteration fails is taken again in halves, down to
        dt / 2**max_halvings (see :func:`dewing.time.run`); default 3, and 0 with ``nodes``
        (the prescribed mesh is given at the step ends only).
        ``step_options`` are those of :meth:`step`.
        """
        t_end = positive(t_end, "t_end")
        dt = positive(dt, "dt")
        if max_halvings is None:
            max_halvings = 0 if nodes is not None else 3
        max_halvings = integer(max_halvings, "max_halvings", minimum=0, maximum=30)
        if nodes is not None and max_halvings > 0:
            raise ValueError("max_halvings must be 0 with nodes (the mesh is prescribed at the "
                             "step ends only)")
        self._prepare_step(None, None, **step_options)
        before = after = None
        if nodes is not None:
            def before(k, t_next):
                x = float_array(nodes(t_next), f"nodes({t_next:g})", (self.mesh.n_nodes, 2))
                check_convex(x, self._quads, f"nodes({t_next:g}): cells")
                self._solver.set_next_nodes(x)
        if callback is not None:
            def after(k, rep):
                callback(self, self._report(rep))
        tc = self.conditions.convective_time
        inputs = self._add_gust_inputs({} if alpha_deg is None else {"alpha_deg": alpha_deg},
                                       gust, gust_mode)
        res = _time_loop.run(
            self._solver, t_end, dt,
            inputs=inputs,
            record_every=None if record_every is None else
            positive(record_every, "record_every") * tc,
            checkpoint=checkpoint, checkpoint_every=checkpoint_every,
            progress=progress, before_step=before, after_step=after, max_halvings=max_halvings,
            describe=lambda s, r: f"t* = {s.time / tc:.3f}, cl {s.outputs()[0]:.4f}, "
                                  f"{r.iterations} Newton its")
        self.mesh = Mesh._from_core(self._model.mesh)
        t = res.time[1:]
        return FlowHistory(t, t / tc, res.output("cl")[1:], res.output("cd")[1:],
                           res.output("cm")[1:], res.iterations[1:])

    # -- outputs -----------------------------------------------------------------------------
    def coefficients(self, walls=None) -> dict:
        """cl, cd, cm (and the pressure part of cd) on ``walls`` (default ``load_walls``), in
        the wind axes of the current flow angle."""
        idx = [] if walls is None else [self.mesh.group_index(g) for g in self._walls(walls)]
        c = self._solver.coefficients(idx)
        return {"cl": c.cl, "cd": c.cd, "cm": c.cm, "cd_pressure": c.cd_pressure}

    def _walls(self, walls):
        """A group name or a sequence of them, as a list (ValueError naming ``walls``)."""
        if isinstance(walls, str):
            walls = [walls]
        try:
            walls = list(walls)
        except TypeError:
            raise ValueError(f"walls must be a group name or a list of them, got {walls!r}") from None
        if not walls or not all(isinstance(g, str) for g in walls):
            raise ValueError(f"walls must be a group name or a non-empty list of them, got {walls!r}")
        for g in walls:
            if g not in self.mesh.groups:
                raise ValueError(f"walls: unknown boundary name {g!r}; the mesh has {self.mesh.groups}")
        return walls

    def wall_loads(self, walls=None, point=(0.0, 0.0)) -> dict:
        """Force (N/m, on the body: pressure and viscous parts) and z-moment (N m / m,
        counter-clockwise) about ``point`` (m) on ``walls`` (default ``load_walls``)."""
        walls = self.load_walls if walls is None else self._walls(walls)
        p = np.asarray(point, dtype=float)
        if p.shape != (2,) or not np.all(np.isfinite(p)):
            raise ValueError(f"point must be two finite coordinates, got {point!r}")
        loads = self._model.wall_loads(self._solver.state,
                                       [self.mesh.group_index(g) for g in walls], 0.0, p)
        return {"pressure_force": np.asarray(loads.pressure_force),
                "viscous_force": np.asarray(loads.viscous_force),
                "force": np.asarray(loads.pressure_force) + np.asarray(loads.viscous_force),
                "moment": float(loads.moment)}

    def surface(self, group: str) -> SurfaceData:
        """Pressure and wall shear on every face of a group."""
        gi = self.mesh.group_index(group)
        p, t = self._model.wall_distribution(self._solver.state, gi, 0.0)
        geo = self.mesh.face_geometry(group)
        q = self.conditions.dynamic_pressure
        n = geo["normal"]
        tang = np.stack([-n[:, 1], n[:, 0]], axis=1)
        # Orient tangents along the free stream's x sense.
        tang *= np.where(tang[:, 0] < 0, -1.0, 1.0)[:, None]
        cf = np.einsum("ij,ij->i", np.asarray(t), tang) / q
        return SurfaceData(geo["centre"], n, geo["length"], np.asarray(p), np.asarray(p) / q,
                           np.asarray(t), cf)

    def write_vtk(self, path):
        """Write the mesh and the cell fields to a legacy ASCII VTK file (ParaView), atomically
        (see :func:`dewing.fv.io.write_vtk`)."""
        from .io import write_vtk

        return write_vtk(self, path)

