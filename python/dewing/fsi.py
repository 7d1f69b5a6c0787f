"""The coupled full-order model (the paper's section II.C): the membrane and the flow coupled
implicitly, the fluid mesh following the membrane.

Conventions and readings (``docs/fsi.md``):

* **One frame.** The structure's lower face passes through the supports at y = 0 and its chord
  runs from x = 0 to x = c. The fluid body is built in that frame by :func:`coupled_mesh`: the
  membrane's body at its prestressed thickness, its mid-plane at the structure's, and the rigid
  supports reduced to the semicircular caps (``support_length=0``), so that the wetted, moving
  walls ``"upper"`` and ``"lower"`` are exactly the structure's upper and lower faces from pin
  to pin. The supports ``"end_faces"`` (both corners of each end pinned, a flat prestressed
  strip) make the structure's faces coincide with the flat fluid body; with the paper's
  ``"lower_edge"`` pins the end elements rotate, the ends are not flat, and the coupling
  refuses the mismatch.
* **Loads.** The fluid's whole traction on each wetted face (pressure along the face normal
  and the viscous traction) goes to the structural nodes through the structural shape
  functions (``cpp/dewing/fsi/interface.h``): total force and moment conserved to round-off.
* **Motion.** The wall nodes follow the structural faces through the same shape functions; the
  wall's no-slip velocity is the mesh's own grid velocity at the wall (so a rigid motion of the
  whole system leaves the flow unchanged), and the interior nodes move by the distance-weighted
  scheme of ``cpp/dewing/fsi/mesh_motion.h``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np

from . import _core
from . import time as _time_loop
from ._validate import finite, integer, positive
from .errors import ConvergenceError
from .fe import StaticState, StructuralModel
from .fv import FlowSolver, membrane_mesh

__all__ = ["CoupledModel", "CoupledHistory", "coupled_mesh", "read_history", "COUPLING_METHODS"]

#: Units of the history's arrays (written into its files).
HISTORY_UNITS = {"time": "s", "time_convective": "-", "cl": "-", "cd": "-", "cm": "-",
                 "deflection": "m", "velocity": "m/s", "acceleration": "m/s^2", "x": "m",
                 "voltage": "V", "alpha_deg": "deg", "sub_iterations": "-",
                 "interface_residual": "thicknesses", "chord": "m",
                 "pressure_upper": "Pa", "pressure_lower": "Pa", "pressure_jump": "Pa",
                 "gust_deg": "deg", "station_force": "N/m"}
#: History arrays that files written before they existed may lack (read back as None).
_OPTIONAL = ("pressure_upper", "pressure_lower", "pressure_jump", "gust_deg", "station_force")

COUPLING_METHODS = ("iqn-ils", "aitken", "fixed-point")
_METHOD = {"iqn-ils": _core.fsi.CouplingMethod.iqn_ils,
           "aitken": _core.fsi.CouplingMethod.aitken,
           "fixed-point": _core.fsi.CouplingMethod.fixed_point}


def coupled_mesh(structure: StructuralModel, preset: Optional[str] = "quick", **options):
    """The fluid mesh about a structural model, in its frame (see the module docstring): the
    body of the prestressed membrane (its chord, its mean prestressed thickness), its mid-plane
    at the structure's mid-surface height, the supports the caps alone. ``preset`` and
    ``options`` are those of :func:`dewing.fv.membrane_mesh` (chord, thickness and
    support_length are set here)."""
    if not isinstance(structure, StructuralModel):
        raise ValueError("structure must be a dewing.StructuralModel")
    for k in ("chord", "thickness", "support_length"):
        if k in options:
            raise ValueError(f"{k} is set from the structure; do not pass it")
    pre = structure.prestressed
    h = float(np.mean(pre.thickness_element))
    mesh = membrane_mesh(preset, chord=structure.membrane.chord, thickness=h, support_length=0.0,
                         **options)
    y_mid = float(np.median(pre.position[:, 1]))
    nodes = mesh.nodes + np.array([0.0, y_mid])
    from .fv import Mesh

    groups = {g: _group_edges(mesh, g) for g in mesh.groups}
    return Mesh(nodes, mesh.cells, groups)


def _group_edges(mesh, group):
    core = mesh._core
    faces = core.group_faces(mesh.group_index(group))
    return np.array(core.face_nodes(faces))


@dataclass
class CoupledHistory:
    """A coupled run's record, one row per sample (the start included).

    Attributes
    ----------
    time, time_convective : ndarray, shape (n,)
        t (s) and t* = t V / c.
    cl, cd, cm : ndarray, shape (n,)
    deflection, velocity, acceleration : ndarray, shape (n, n_chord + 1)
        Mid-surface y at the structural stations (m, m/s, m/s^2), the deflection from the flat
        prestressed state.
    x : ndarray, shape (n_chord + 1,)
        Stations (m).
    voltage, alpha_deg : ndarray, shape (n,)
        The voltage (V) and the far field's flow angle (degrees) in force over the step ending
        at each sample.
    sub_iterations : ndarray, shape (n,)
        Coupling sub-iterations of the step ending at each sample (0 at the start).
    interface_residual : ndarray, shape (n,)
        Its final interface residual (thicknesses).
    chord : float
    pressure_upper, pressure_lower, pressure_jump : ndarray, shape (n, n_chord + 1)
        Surface pressures at the stations (Pa, gauge: against the flow's reference pressure),
        interpolated linearly in x from the wetted faces' centres, and the jump lower minus upper
        (positive lifts).
    gust_deg : ndarray, shape (n,)
        The convected gust's angle reaching the reference point (the leading edge) at each
        sample (degrees; zeros without a convected gust).
    station_force : ndarray, shape (n, n_chord + 1)
        The fluid's vertical nodal force at each station, both faces summed (N per metre of
        span): the consistent load of the pressure jump, F dp (the ROMs' pressure data; None in
        files written before it was recorded).
    """

    time: np.ndarray
    time_convective: np.ndarray
    cl: np.ndarray
    cd: np.ndarray
    cm: np.ndarray
    deflection: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    x: np.ndarray
    voltage: np.ndarray
    alpha_deg: np.ndarray
    sub_iterations: np.ndarray
    interface_residual: np.ndarray
    chord: float
    pressure_upper: Optional[np.ndarray] = None
    pressure_lower: Optional[np.ndarray] = None
    pressure_jump: Optional[np.ndarray] = None
    gust_deg: Optional[np.ndarray] = None
    station_force: Optional[np.ndarray] = None

    def write(self, path, case: Optional[dict] = None):
        """Write the history to an HDF5 file (h5py), atomically, with the units, the code
        version and ``case`` (any JSON-able description of the run) as attributes."""
        from . import __version__
        from .io import atomic_write_h5

        arrays = {k: getattr(self, k) for k in HISTORY_UNITS
                  if k != "chord" and getattr(self, k) is not None}
        return atomic_write_h5(path, arrays, {"units": HISTORY_UNITS, "dewing_version": __version__,
                                              "chord": self.chord, "case": case or {},
                                              "kind": "dewing.fsi.CoupledHistory"})

    @property
    def voltage_squared(self) -> np.ndarray:
        """V^2 (V^2), the input the membrane's electrostatic load is linear in."""
        return self.voltage ** 2

    @property
    def camber(self) -> np.ndarray:
        """Largest deflection / c at each sample, and where (x / c): shape (n, 2)."""
        j = np.argmax(np.abs(self.deflection), axis=1)
        return np.column_stack([self.deflection[np.arange(len(j)), j] / self.chord,
                                self.x[j] / self.chord])


class CoupledModel:
    """The membrane and the flow coupled implicitly (strong coupling).

    Parameters
    ----------
    structure : StructuralModel
        The membrane (``supports="end_faces"`` for a fluid body that matches it, see the module
        docstring).
    flow : FlowSolver
        The flow about it, on a mesh from :func:`coupled_mesh` (or any mesh whose ``"upper"``
        and ``"lower"`` wall groups lie on the structure's faces).
    method : {"iqn-ils", "aitken", "fixed-point"}
        The interface update (default IQN-ILS, quasi-Newton with the secant pairs of the last
        ``reuse_steps`` steps).
    tolerance : float
        Sub-iterations stop when the largest interface residual (structural face-node position
        out minus in) is below ``tolerance`` times the thickness. Default 1e-5, chosen by the
        study in docs/fsi.md: the flow feels an interface error δ as a wall acceleration δ/dt²,
        so cl carries noise of about 2 (h/c) tolerance / dt*² (0.3 % of cl at dt* = 0.01 and
        1e-5; 3 % at 1e-4, 30 % at 1e-3).
    max_sub_iterations : int
        Default 30; a step that does not converge raises ConvergenceError and changes nothing.
    max_backtracks : int
        A sub-iteration whose interface a solver refuses (an inverted fluid cell or structural
        element, a flow step that does not converge: a quasi-Newton guess too far off) backs
        off halfway to the last interface both took, and the earlier steps' secant pairs are
        dropped; this many times a step at most (default 3), then the step fails.
    relaxation : float
        The first sub-iteration's relaxation (and Aitken's start), in (0, 1]. Default 0.5.
    reuse_steps : int
        IQN-ILS: how many earlier steps' secant pairs are kept. Default 4.
    rho_inf : float
        The structure's generalized-alpha spectral radius. Default 0.8.
    state : StaticState, optional
        The structure's starting state (default: prestressed, or what ``solve_quasi_steady``
        finds).
    sides : dict of str to str, optional
        Fluid wall group -> structural face ("upper" or "lower"). Default
        ``{"upper": "upper", "lower": "lower"}``.
    flow_options : dict, optional
        Options of the flow's steps (those of :meth:`dewing.FlowSolver.step`: ``tolerance``,
        ``linear_tolerance``, ...); default the flow solver's defaults.
    """

    def __init__(self, structure: StructuralModel, flow: FlowSolver, *, method="iqn-ils",
                 tolerance=1e-5, max_sub_iterations=30, max_backtracks=3, relaxation=0.5,
                 reuse_steps=4,
                 rho_inf=0.8, state: Optional[StaticState] = None, sides=None,
                 flow_options: Optional[dict] = None):
        if not isinstance(structure, StructuralModel):
            raise ValueError("structure must be a dewing.StructuralModel")
        if not isinstance(flow, FlowSolver):
            raise ValueError("flow must be a dewing.FlowSolver")
        if method not in COUPLING_METHODS:
            raise ValueError(f"method must be one of {COUPLING_METHODS}, got {method!r}")
        sides = {"upper": "upper", "lower": "lower"} if sides is None else dict(sides)
        core_sides = []
        for group, face in sides.items():
            if group not in flow.mesh.groups:
                raise ValueError(f"sides: the flow mesh has no group {group!r} ({flow.mesh.groups})")
            if flow.boundaries[group] != "wall":
                raise ValueError(f"sides: the fluid group {group!r} is not a wall")
            if face not in ("upper", "lower"):
                raise ValueError(f"sides: the structural face of {group!r} must be 'upper' or "
                                 f"'lower', got {face!r}")
            s = _core.fsi.CouplingSide()
            s.fluid_group = flow.mesh.group_index(group)
            s.structural_face = 1 if face == "upper" else 0
            core_sides.append(s)
        fixed = [flow.mesh.group_index(g) for g in flow.mesh.groups if g not in sides]
        opt = _core.fsi.CouplingOptions()
        opt.method = _METHOD[method]
        opt.tolerance = positive(tolerance, "tolerance")
        if opt.tolerance > 1.0:
            raise ValueError(f"tolerance must lie in (0, 1] thicknesses, got {tolerance!r}")
        opt.max_sub_iterations = integer(max_sub_iterations, "max_sub_iterations", minimum=1,
                                         maximum=1000)
        opt.max_backtracks = integer(max_backtracks, "max_backtracks", minimum=0, maximum=100)
        r = positive(relaxation, "relaxation")
        if r > 1.0:
            raise ValueError(f"relaxation must lie in (0, 1], got {relaxation!r}")
        opt.relaxation = r
        opt.reuse_steps = integer(reuse_steps, "reuse_steps", minimum=0, maximum=100)
        self.structure, self.flow = structure, flow
        self.method = method
        self._sides = list(sides.items())
        self.stepper = structure.time_stepper(state, rho_inf=rho_inf)
        flow._prepare_step(**(flow_options or {}))
        self._core = _core.fsi.CoupledModel(structure._core, self.stepper._core, flow._model,
                                            flow._solver, core_sides, fixed, opt)
        self._check_wall_match()
        self._core.place_mesh()
        flow._refresh_mesh()

    def _check_wall_match(self):
        """The fluid's wetted walls must lie on the structure's faces (to a quarter of the
        thickness): otherwise the mesh placement would crush the cells at the supports."""
        h = self.structure.membrane.thickness
        mesh = self.flow.mesh
        nodes = mesh.nodes
        d = np.asarray(self._core.interface).reshape(-1, 2)
        ns = len(self.structure.x)
        worst = 0.0
        for k, (group, face) in enumerate(self._sides_list()):
            st = d[k * ns:(k + 1) * ns]
            ids = np.unique(np.asarray(mesh._core.face_nodes(
                mesh._core.group_faces(mesh.group_index(group)))).ravel())
            y_struct = np.interp(nodes[ids, 0], st[:, 0], st[:, 1])
            worst = max(worst, float(np.max(np.abs(nodes[ids, 1] - y_struct))))
        if worst > 0.25 * h:
            raise ValueError(
                f"the fluid mesh's wetted walls do not match the structure: a wall node lies "
                f"{worst:.3g} m (more than a quarter of the thickness {h:g} m) off the structural "
                f"face. Build the mesh with dewing.fsi.coupled_mesh(structure), and use "
                f"supports='end_faces' for a flat prestressed membrane")

    def _sides_list(self):
        return self._sides

    # -- the quasi-steady start -----------------------------------------------------------
    def solve_quasi_steady(self, voltage=0.0, alpha_deg=None, *, tolerance=1e-3,
                           max_iterations=40, relaxation=0.5, flow_tolerance=1e-6):
        """The static aeroelastic equilibrium (the paper's quasi-steady step: steady flow and
        static structure, inertia and velocities neglected) at ``voltage`` (V) and
        ``alpha_deg``, by Aitken-relaxed fixed point on the structural displacement: steady
        flow on the mesh of the current shape, its loads on the static structure. Converged
        when the largest change of the mid-surface deflection is below ``tolerance``
        thicknesses. The structure then starts at rest in that state. Returns the static state.
        """
        v = finite(voltage, "voltage")
        tol = positive(tolerance, "tolerance")
        n_max = integer(max_iterations, "max_iterations", minimum=1, maximum=1000)
        omega = positive(relaxation, "relaxation")
        if alpha_deg is not None:
            self.flow.set_flow_angle(alpha_deg)
        model, h = self.structure, self.structure.membrane.thickness
        state = self.stepper.state
        u = np.array(state.u)
        r_prev = None
        # Each steady solve starts from the last one's flow: its residual is converged by
        # flow_tolerance relative to the first solve's start (relative to its own warm start,
        # already small, it would ask for more than the solver can give).
        absolute = None
        for it in range(n_max):
            self._core.place_mesh()
            self.flow._refresh_mesh()
            absolute = self._steady(flow_tolerance, absolute)
            f = np.asarray(self._core.nodal_forces())
            s = model.solve_static(voltage=v, nodal_forces=f, initial=state)
            r = np.asarray(s.u) - u
            res = float(np.max(np.abs(s.deflection - StaticState(model, u, s._actuation).deflection))) / h
            if res <= tol:
                state = s
                break
            if r_prev is not None:
                dr = r - r_prev
                den = float(dr @ dr)
                if den > 0:
                    omega = float(np.clip(-omega * (r_prev @ dr) / den, 0.05, 1.0))
            u = u + omega * r
            r_prev = r
            state = s
            self.stepper._core.reset_state(u, s._actuation)
        else:
            raise ConvergenceError(f"quasi-steady start: not converged in {n_max} iterations "
                                   f"(change {res:.3g} thicknesses, tolerance {tol:g})")
        self.stepper._core.reset_state(np.asarray(state.u), state._actuation)
        self._core.place_mesh()
        self.flow._refresh_mesh()
        self._steady(flow_tolerance, absolute)
        act = model.actuation(voltage=v, nodal_forces=np.asarray(self._core.nodal_forces()))
        self.stepper._core.reset_actuation(act)
        self.quasi_steady_iterations = it + 1
        return self.stepper.state

    def _steady(self, tolerance, absolute):
        """A steady flow solve to ``tolerance`` relative, or to ``absolute`` (the first
        solve's start times ``tolerance``); returns that absolute level."""
        first = absolute is None
        start = float(self.flow.residual_norm())
        if first:
            absolute = max(tolerance * start, 1e-13)
        r = self.flow.solve_steady(tolerance=tolerance, absolute_tolerance=absolute,
                                   require_convergence=False)
        # A solve from a nearly converged flow that stalls (measured on the 3 456-cell quick
        # mesh about the cambered membrane: from 4e-5 to 1e-5 in 300 iterations, 2.7 orders
        # below the first solve's start) is kept once it is 2.5 orders below that start: the
        # structure's fixed point, converged on the displacement, decides, and the dynamic
        # steps that follow converge each step's flow tightly.
        final = float(r.residual_history[-1]) if len(r.residual_history) else start
        first_start = absolute / tolerance
        if not r.converged and (first or final > 10 ** -2.5 * first_start):
            raise ConvergenceError(f"quasi-steady start: the steady flow did not converge "
                                   f"(residual {final:.3g}, target {absolute:.3g})")
        return absolute

    def nodal_forces(self) -> np.ndarray:
        """The fluid's loads on the wetted faces now, as structural nodal forces (full vector,
        4 (n_chord + 1) entries, N per metre of span)."""
        return np.asarray(self._core.nodal_forces())

    # -- stepping -------------------------------------------------------------------------
    @property
    def time(self) -> float:
        return self._core.time

    def enable_convected_gust(self, entry_distance=None):
        """Switch on the convected gust (:meth:`dewing.FlowSolver.enable_convected_gust`): it
        enters ``entry_distance`` (m, default two chords) upstream of the leading edge."""
        self.flow.enable_convected_gust(entry_distance)

    def step(self, dt, *, voltage=None, alpha_deg=None):
        """One coupled step of ``dt`` (s). Returns the step report (``history``: the interface
        residual of each sub-iteration, in thicknesses)."""
        dt = positive(dt, "dt")
        if voltage is not None:
            self._core.set_input(0, finite(voltage, "voltage"))
        if alpha_deg is not None:
            self._core.set_input(1, finite(alpha_deg, "alpha_deg"))
        rep = self._core.step(dt)
        self.flow._refresh_mesh()
        return rep

    def save(self):
        """An in-memory snapshot of both solvers and the interface."""
        return self._core.save()

    def restore(self, snapshot):
        self._core.restore(snapshot)
        self.flow._refresh_mesh()

    def run(self, t_end, dt, *, voltage=None, alpha_deg=None, gust=None, gust_mode="convected",
            record_every=0.02, checkpoint=None, checkpoint_every=50, progress=False,
            controller=None, measured=("cl",), commanded=("voltage",), vtk_every=None,
            vtk_folder=None, metadata=None, max_halvings=3) -> CoupledHistory:
        """Advance to ``t_end`` (s) in steps of ``dt`` (s) in the C++ run loop.

        ``voltage`` (V) and ``alpha_deg``: constants, callables of t (sampled at the step ends
        before the run) or samples (times, values); None keeps the current input.
        ``record_every``: the sampling interval in convective times c / V (default 0.02, the
        paper's; None: every step). ``checkpoint``: a file written atomically every
        ``checkpoint_every`` steps; a run started with an existing file resumes from it.
        ``controller``: a controller in the loop (a C++ law from :mod:`dewing.control`, or a
        ``dewing._core.time.Controller`` written in Python), fed with the ``measured`` outputs
        after every step and setting the ``commanded`` inputs (default: Cl in, the voltage out;
        give the voltage command with ``to_core(command="voltage")``).
        ``gust``: the change of the flow angle (degrees; constant, callable of t or samples)
        reaching the leading edge at time t, as ``gust_mode`` "convected" (default: the
        field-velocity gust entering upstream, see :meth:`enable_convected_gust`) or "boundary"
        (the far field's angle turns, the paper's way: it reaches the wing only after crossing
        the domain). Measured outputs for a controller may be any output field entry, e.g.
        ``"pressure_jump[40]"`` (a pressure tap at station 40).
        ``vtk_every`` (convective times) with ``vtk_folder``: the flow fields on the moving mesh
        written to ``vtk_folder/flow_NNNNNN.vtk`` (the step number) at the first step ending at
        or after each multiple (a Python call after each step: slower by microseconds a step).
        ``metadata`` (str -> str): recorded in the checkpoint with the code version; resuming
        from a file with other values is refused (see :func:`dewing.time.run`).
        ``max_halvings`` (default 3): a coupled step that fails (its sub-iterations or a
        solver do not converge) is taken again in halves, down to dt / 2**max_halvings, the
        inputs held (see :func:`dewing.time.run`).
        """
        tc = self.flow.conditions.convective_time
        inputs = {}
        if voltage is not None:
            inputs["voltage"] = voltage
        if alpha_deg is not None:
            inputs["alpha_deg"] = alpha_deg
        self.flow._add_gust_inputs(inputs, gust, gust_mode)
        after = None
        if (vtk_every is None) != (vtk_folder is None):
            raise ValueError("give both vtk_every and vtk_folder, or neither")
        if vtk_every is not None:
            from pathlib import Path

            interval = positive(vtk_every, "vtk_every") * tc
            folder = Path(vtk_folder)
            folder.mkdir(parents=True, exist_ok=True)
            last = [np.floor(self.time / interval + 1e-9)]

            def after(k, rep):
                slot = np.floor(self._core.time / interval + 1e-9)
                if slot > last[0]:
                    last[0] = slot
                    self.flow._refresh_mesh()
                    self.flow.write_vtk(folder / f"flow_{self.flow._solver.step_count:06d}.vtk")
        res = _time_loop.run(
            self._core, t_end, dt, inputs=inputs,
            record_every=None if record_every is None else positive(record_every, "record_every") * tc,
            checkpoint=checkpoint, checkpoint_every=checkpoint_every, progress=progress,
            controller=controller, measured=measured, commanded=commanded, after_step=after,
            metadata=metadata, max_halvings=max_halvings,
            describe=lambda s, r: f"t* = {s.time / tc:.3f}, cl {s.outputs()[0]:.4f}, "
                                  f"{len(r.history)} sub-its")
        self.flow._refresh_mesh()
        c = self.structure.membrane.chord
        gust_entry = res.input("gust_deg")
        delay = self.flow.gust_delay
        # The gust reaching the leading edge at t entered the domain at t - delay.
        gust_le = (np.zeros_like(gust_entry) if delay is None else
                   np.interp(res.time - delay, res.time, gust_entry, left=gust_entry[0]))
        return CoupledHistory(res.time, res.time / tc, res.output("cl"), res.output("cd"),
                              res.output("cm"), res.output("deflection"), res.output("velocity"),
                              res.output("acceleration"), np.array(self.structure.x),
                              res.input("voltage"), res.input("alpha_deg"),
                              res.output("sub_iterations").astype(int),
                              res.output("interface_residual"), c,
                              res.output("pressure_upper"), res.output("pressure_lower"),
                              res.output("pressure_jump"), gust_le,
                              res.output("station_force"))

    def __repr__(self):
        return (f"CoupledModel({self.structure.membrane.n_chord} elements, "
                f"{self.flow.mesh.n_cells} cells, {self.method}, t = {self.time:.4g} s)")


def read_history(path) -> CoupledHistory:
    """A :class:`CoupledHistory` from a file of :meth:`CoupledHistory.write`; ValueError naming
    the file if it is not one."""
    from .io import read_h5

    arrays, attrs = read_h5(path)
    if attrs.get("kind") != "dewing.fsi.CoupledHistory":
        raise ValueError(f"{path}: not a coupled history (kind {attrs.get('kind')!r})")
    missing = [k for k in HISTORY_UNITS if k != "chord" and k not in arrays
               and k not in _OPTIONAL]
    if missing:
        raise ValueError(f"{path}: the coupled history lacks {missing}")
    return CoupledHistory(**{k: arrays.get(k) for k in HISTORY_UNITS if k != "chord"},
                          chord=float(attrs["chord"]))
