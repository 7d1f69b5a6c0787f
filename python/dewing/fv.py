"""The fluid model of the paper (section II.B): 2D laminar compressible Navier-Stokes equations
for an ideal gas, cell-centred finite volumes on unstructured meshes of quadrilaterals and
triangles, with an all-speed (low-Mach) flux, implicit pseudo-time iterations and BDF2 dual time
stepping on moving (ALE) meshes.

Conventions:

* SI units; forces and moments per metre of span.
* x runs along the free stream at zero incidence, y is up. The free stream comes at
  ``alpha_deg`` to the x axis (positive: from below, the usual angle of attack).
* Pressure coefficients use the free-stream static pressure and dynamic pressure
  q = rho V^2 / 2; moments are about ``reference_point`` (default the quarter chord,
  ``(chord / 4, 0)``), positive nose up.
* The solver's state is one row ``(p - p_inf, u, v, T)`` per cell (Pa, m/s, m/s, K).

Example::

    import dewing
    cond = dewing.FlowConditions(reynolds=40, velocity=1.0, chord=1.0, alpha_deg=0, mach=0.05)
    mesh = dewing.fv.cylinder_mesh(diameter=1.0, n_around=64, n_radial=48)
    solver = dewing.FlowSolver(mesh, cond, boundaries={"wall": "wall", "far_field": "far_field"})
    result = solver.solve_steady()
    print(result.cd)
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np

from . import _core
from ._validate import finite, positive

__all__ = [
    "FlowConditions",
    "Mesh",
    "FlowSolver",
    "SteadyResult",
    "StepReport",
    "FlowHistory",
    "SurfaceData",
    "BOUNDARY_KINDS",
    "membrane_mesh",
    "cylinder_mesh",
    "read_mesh",
    "MEMBRANE_PRESETS",
]

GAS_CONSTANT = 287.05  # J/(kg K), air
GAMMA = 1.4
PRANDTL = 0.72

LINEAR_SOLVERS = ("gmres", "direct")
BOUNDARY_KINDS = ("wall", "velocity_inlet", "pressure_outlet", "far_field", "free_stream",
                  "symmetry")


@dataclass(frozen=True)
class FlowConditions:
    """Free-stream conditions of a flow.

    Parameters
    ----------
    reynolds : float
        Reynolds number rho V c / mu on the chord (-). Sets the viscosity.
    velocity : float
        Free-stream speed V (m/s).
    chord : float
        Reference length c (m): the chord, or the diameter of a cylinder.
    alpha_deg : float
        Flow angle to the x axis (degrees).
    density : float
        Free-stream density (kg/m^3). Default 1.225.
    temperature : float
        Free-stream temperature (K). Default 288.15. Ignored when ``mach`` is given.
    mach : float, optional
        When given, sets the speed of sound to V / mach (through the temperature), for
        studies of Mach-number dependence. The paper's case is M = V / 340 ~ 0.004.
    """

    reynolds: float
    velocity: float
    chord: float
    alpha_deg: float
    density: float = 1.225
    temperature: float = 288.15
    mach: Optional[float] = None

    def __post_init__(self):
        object.__setattr__(self, "reynolds", positive(self.reynolds, "reynolds"))
        object.__setattr__(self, "velocity", positive(self.velocity, "velocity"))
        object.__setattr__(self, "chord", positive(self.chord, "chord"))
        object.__setattr__(self, "alpha_deg", finite(self.alpha_deg, "alpha_deg"))
        object.__setattr__(self, "density", positive(self.density, "density"))
        object.__setattr__(self, "temperature", positive(self.temperature, "temperature"))
        if self.mach is not None:
            m = positive(self.mach, "mach")
            if m >= 0.9:
                raise ValueError(f"mach must be below 0.9 (subsonic solver), got {self.mach!r}")
            object.__setattr__(self, "mach", m)

    @property
    def static_temperature(self) -> float:
        """Free-stream temperature (K), from ``mach`` when it is given."""
        if self.mach is None:
            return self.temperature
        a = self.velocity / self.mach
        return a * a / (GAMMA * GAS_CONSTANT)

    @property
    def speed_of_sound(self) -> float:
        """Free-stream speed of sound (m/s)."""
        return math.sqrt(GAMMA * GAS_CONSTANT * self.static_temperature)

    @property
    def mach_number(self) -> float:
        """Free-stream Mach number V / a (-)."""
        return self.velocity / self.speed_of_sound

    @property
    def viscosity(self) -> float:
        """Dynamic viscosity rho V c / Re (Pa s)."""
        return self.density * self.velocity * self.chord / self.reynolds

    @property
    def pressure(self) -> float:
        """Free-stream static pressure rho R T (Pa)."""
        return self.density * GAS_CONSTANT * self.static_temperature

    @property
    def dynamic_pressure(self) -> float:
        """rho V^2 / 2 (Pa)."""
        return 0.5 * self.density * self.velocity**2

    @property
    def convective_time(self) -> float:
        """c / V (s)."""
        return self.chord / self.velocity

    def velocity_vector(self, alpha_deg: Optional[float] = None) -> np.ndarray:
        """Free-stream velocity (m/s) at ``alpha_deg`` (default: the conditions' angle)."""
        a = math.radians(self.alpha_deg if alpha_deg is None else alpha_deg)
        return self.velocity * np.array([math.cos(a), math.sin(a)])

    def free_stream_state(self, alpha_deg: Optional[float] = None) -> np.ndarray:
        """The solver's state ``(p - p_inf, u, v, T)`` of the free stream."""
        u = self.velocity_vector(alpha_deg)
        return np.array([0.0, u[0], u[1], self.static_temperature])


class Mesh:
    """An unstructured 2D mesh of triangles and quadrilaterals with named boundary groups.

    Parameters
    ----------
    nodes : array (n_nodes, 2)
        Coordinates (m).
    cells : sequence of sequences of int
        Node indices of each cell, 3 or 4 of them, counter-clockwise.
    boundaries : dict of str to array (n_edges, 2)
        For each boundary group, its edges as node pairs. Every boundary edge belongs to
        exactly one group. The order of the edges is the order of the group's faces in
        surface outputs.
    max_skewness : float
        Largest equiangle skewness accepted (0 = ideal, 1 = degenerate). Default 0.95.

    Raises ValueError naming the cell or edge on an inverted or degenerate cell, a cell above
    ``max_skewness``, an untagged boundary edge or NaN coordinates.
    """

    def __init__(self, nodes, cells, boundaries: dict, max_skewness: float = 0.95):
        nodes = np.ascontiguousarray(nodes, dtype=float)
        if nodes.ndim != 2 or nodes.shape[1] != 2:
            raise ValueError(f"nodes must have shape (n_nodes, 2), got {nodes.shape}")
        if not np.all(np.isfinite(nodes)):
            raise ValueError("nodes contain NaN or inf")
        if not isinstance(boundaries, dict) or not boundaries:
            raise ValueError("boundaries must be a non-empty dict of group name -> edges")
        names = list(boundaries)
        edges, group = [], []
        for g, name in enumerate(names):
            e = np.asarray(boundaries[name], dtype=np.int64).reshape(-1, 2)
            edges.extend(map(tuple, e.tolist()))
            group.extend([g] * len(e))
        cell_list = [list(map(int, c)) for c in cells]
        self._core = _core.FvMesh(nodes, cell_list, edges, group, names, float(max_skewness))
        self._names = names

    @classmethod
    def _from_core(cls, core):
        self = cls.__new__(cls)
        self._core = core
        self._names = list(core.group_names)
        return self

    @property
    def n_cells(self) -> int:
        return self._core.n_cells

    @property
    def n_nodes(self) -> int:
        return self._core.n_nodes

    @property
    def nodes(self) -> np.ndarray:
        """Node coordinates (n_nodes, 2) (m)."""
        return np.array(self._core.nodes)

    @property
    def cells(self) -> list:
        return self._core.cells

    @property
    def groups(self) -> list:
        """Names of the boundary groups."""
        return list(self._names)

    @property
    def centroids(self) -> np.ndarray:
        return np.array(self._core.centroids)

    @property
    def volumes(self) -> np.ndarray:
        """Cell areas (m^2)."""
        return np.array(self._core.volumes)

    @property
    def skewness(self) -> np.ndarray:
        return np.array(self._core.skewness)

    def group_index(self, name: str) -> int:
        if name not in self._names:
            raise ValueError(f"unknown boundary name {name!r}; the mesh has {self._names}")
        return self._names.index(name)

    def face_geometry(self, name: str) -> dict:
        """Face centres (n, 2), unit normals out of the fluid (n, 2) and lengths (n,) of a group."""
        g = np.array(self._core.face_geometry(self._core.group_faces(self.group_index(name))))
        return {"centre": g[:, 0:2], "normal": g[:, 2:4], "length": g[:, 4]}

    def __repr__(self):
        return f"Mesh({self.n_cells} cells, {self.n_nodes} nodes, groups {self._names})"


def _structured_o_grid(x, groups_inner, outer_name):
    """Cells and boundary edges of an O-grid given nodes x[j, i] (j across, i around, periodic)."""
    n_across1, n_around = x.shape[0], x.shape[1]
    nodes = x.reshape(-1, 2)

    def nid(j, i):
        return j * n_around + (i % n_around)

    cells = []
    for j in range(n_across1 - 1):
        for i in range(n_around):
            cells.append([nid(j, i), nid(j + 1, i), nid(j + 1, i + 1), nid(j, i + 1)])
    boundaries = {}
    for name, idx in groups_inner:
        boundaries[name] = [(nid(0, i), nid(0, i + 1)) for i in idx]
    j = n_across1 - 1
    boundaries[outer_name] = [(nid(j, i), nid(j, i + 1)) for i in range(n_around)]
    return nodes, cells, boundaries


def _layers(first, total, n):
    """Distances 0..total of n + 1 grid lines from a wall: geometric spacing starting at
    ``first``, with the growth ratio (found by bisection) that reaches ``total`` in n cells."""
    if first * n >= total:
        raise ValueError("first_cell_height * cells across exceeds the distance to the far field")
    lo, hi = 1.0 + 1e-12, 2.0
    while first * (hi**n - 1) / (hi - 1) < total:
        hi *= 2
    for _ in range(200):
        g = 0.5 * (lo + hi)
        if first * (g**n - 1) / (g - 1) > total:
            hi = g
        else:
            lo = g
    g = 0.5 * (lo + hi)
    d = np.concatenate([[0.0], first * np.cumsum(g ** np.arange(n))])
    d[-1] = total
    return d


def cylinder_mesh(diameter=1.0, n_around=64, n_radial=48, far_field_diameters=30.0,
                  first_cell_height=None):
    """O-grid of quadrilaterals around a circular cylinder centred at the origin.

    Parameters
    ----------
    diameter : float
        Cylinder diameter D (m).
    n_around, n_radial : int
        Cells around and across.
    far_field_diameters : float
        Radius of the far-field circle in diameters.
    first_cell_height : float, optional
        Height of the first cell (m). Default: the one that makes the cells at the wall square
        to geometric growth (pi D / n_around * 0.5).

    Groups: ``"wall"`` and ``"far_field"``.
    """
    r0 = 0.5 * positive(diameter, "diameter")
    n_around, n_radial = int(n_around), int(n_radial)
    if n_around < 8 or n_radial < 2:
        raise ValueError("cylinder_mesh needs n_around >= 8 and n_radial >= 2")
    r1 = positive(far_field_diameters, "far_field_diameters") * 2 * r0
    h1 = first_cell_height or 0.5 * math.pi * 2 * r0 / n_around
    r = r0 + _layers(positive(h1, "first_cell_height"), r1 - r0, n_radial)
    th = 2 * math.pi * np.arange(n_around) / n_around
    # theta increasing: cells (j, i), (j+1, i), (j+1, i+1), (j, i+1) are counter-clockwise.
    x = np.stack([np.outer(r, np.cos(th)), np.outer(r, np.sin(th))], axis=-1)
    nodes, cells, b = _structured_o_grid(x, [("wall", range(n_around))], "far_field")
    return Mesh(nodes, cells, b)


MEMBRANE_PRESETS = {
    # cells along the walls (around), across, first cell (m), far field (chords)
    "paper": dict(n_around=400, n_across=120, first_cell_height=50e-6, far_field_chords=100.0),
    "quick": dict(n_around=160, n_across=64, first_cell_height=150e-6, far_field_chords=30.0),
    "coarse": dict(n_around=96, n_across=40, first_cell_height=300e-6, far_field_chords=20.0),
}


def membrane_mesh(preset: Optional[str] = "quick", *, chord=0.03, thickness=0.05e-3,
                  support_length=None, n_around=None, n_across=None, first_cell_height=None,
                  growth_ratio=None, far_field_chords=None):
    """O-grid of quadrilaterals around the undeformed membrane wing.

    The body is the thin ellipse of the given chord and thickness, in elliptic coordinates
    (x = c/2 + a cosh(mu) cos(nu), y = a sinh(mu) sin(nu), a = c/2), so that the grid is
    orthogonal everywhere and clusters cells at the rounded leading and trailing edges.
    The leading edge is at x = 0, the trailing edge at x = chord.

    Parameters
    ----------
    preset : {"paper", "quick", "coarse"} or None
        Defaults for the resolution (see ``MEMBRANE_PRESETS``): "paper" has about 400 wall
        faces and a 50 um first cell at 100 chords; explicit arguments override it.
    chord, thickness : float
        Membrane chord and thickness (m). Defaults 0.03 and 0.05e-3 (the paper's membrane).
    support_length : float, optional
        Chordwise extent (m) of the rigid leading- and trailing-edge supports, tagged as their
        own groups. Default 2 % of the chord.
    n_around : int
        Cells around the body (even).
    n_across : int, optional
        Cells from the body to the far field; the growth ratio follows. Give this or
        ``growth_ratio``.
    first_cell_height : float
        Height of the first cell at mid-chord (m).
    growth_ratio : float, optional
        Growth ratio of the cell heights; ``n_across`` then follows.
    far_field_chords : float
        Distance of the far field, in chords.

    Groups: ``"upper"``, ``"lower"`` (the membrane surfaces), ``"leading_edge"``,
    ``"trailing_edge"`` (the supports) and ``"far_field"``.
    """
    if preset is not None and preset not in MEMBRANE_PRESETS:
        raise ValueError(f"unknown preset {preset!r}; choose one of {list(MEMBRANE_PRESETS)}")
    p = dict(MEMBRANE_PRESETS[preset]) if preset is not None else {}
    for k, v in dict(n_around=n_around, n_across=n_across, first_cell_height=first_cell_height,
                     far_field_chords=far_field_chords).items():
        if v is not None:
            p[k] = v
    if growth_ratio is not None:
        p["n_across"] = None
    c = positive(chord, "chord")
    t = positive(thickness, "thickness")
    if t >= c:
        raise ValueError("thickness must be smaller than chord")
    n_around = int(p["n_around"])
    if n_around < 8 or n_around % 2:
        raise ValueError("n_around must be an even number >= 8")
    h1 = positive(p["first_cell_height"], "first_cell_height")
    far = positive(p["far_field_chords"], "far_field_chords")
    ls = 0.02 * c if support_length is None else positive(support_length, "support_length")
    a = 0.5 * c
    mu0 = math.asinh(0.5 * t / a)
    mu1 = math.acosh(2.0 * far)  # semi-major axis = far * c
    # Elliptic-coordinate spacing: physical height ~ a cosh(mu) dmu near mid-chord.
    if p.get("n_across") is None:
        g = positive(growth_ratio, "growth_ratio")
        mus = [mu0]
        h = h1
        while mus[-1] < mu1:
            dmu = h / (a * math.cosh(mus[-1]))
            dmu = min(dmu, 2 * math.pi / n_around)  # far out: square cells
            mus.append(mus[-1] + dmu)
            h *= g
        mu = np.array(mus)
        mu[-1] = mu1
    else:
        n_across = int(p["n_across"])
        # Geometric in mu from dmu1 = h1/(a cosh mu0).
        mu = mu0 + _layers(h1 / (a * math.cosh(mu0)), mu1 - mu0, n_across)
    # nu from 0 (trailing edge, x = c) through pi (leading edge), counter-clockwise so that
    # cells (j, i), (j+1, i), (j+1, i+1), (j, i+1) are counter-clockwise.
    # Cosine clustering in nu towards the edges: near a tip the elliptic map squares angles,
    # so a cell stays convex and of low skewness only if its nu-extent is of the order of mu0.
    xi = np.arange(n_around) / (n_around // 2)
    nu = 0.5 * math.pi * (1 - np.cos(math.pi * xi)) + np.where(xi > 1, math.pi, 0.0)
    nu = np.where(xi > 1, math.pi + 0.5 * math.pi * (1 - np.cos(math.pi * (xi - 1))), nu)
    x = np.stack([a + a * np.outer(np.cosh(mu), np.cos(nu)),
                  a * np.outer(np.sinh(mu), np.sin(nu))], axis=-1)
    xb = x[0, :, 0]
    xm = 0.5 * (xb + np.roll(xb, -1))
    ym = 0.5 * (x[0, :, 1] + np.roll(x[0, :, 1], -1))
    idx = np.arange(n_around)
    le = idx[xm < ls]
    te = idx[xm > c - ls]
    mid = idx[(xm >= ls) & (xm <= c - ls)]
    groups = [("upper", mid[ym[mid] > 0]), ("lower", mid[ym[mid] < 0]),
              ("leading_edge", le), ("trailing_edge", te)]
    # Keep each group's faces ordered from leading to trailing edge along the chord.
    groups = [(n, i[np.argsort(xm[i])]) for n, i in groups]
    nodes, cells, b = _structured_o_grid(x, groups, "far_field")
    return Mesh(nodes, cells, b)


def _bandwidth_order(cells):
    """Cells in reverse Cuthill-McKee order of their face adjacency: a narrow matrix band
    makes the ILU(0) preconditioner of the implicit solver far more effective."""
    import scipy.sparse as sp
    from scipy.sparse.csgraph import reverse_cuthill_mckee

    owner = {}
    rows, cols = [], []
    for c, cell in enumerate(cells):
        for k in range(len(cell)):
            e = tuple(sorted((cell[k], cell[(k + 1) % len(cell)])))
            if e in owner:
                rows += [owner[e], c]
                cols += [c, owner[e]]
            else:
                owner[e] = c
    n = len(cells)
    adj = sp.csr_matrix((np.ones(len(rows)), (rows, cols)), shape=(n, n))
    perm = reverse_cuthill_mckee(adj, symmetric_mode=True)
    return [cells[i] for i in perm]


def read_mesh(path, max_skewness: float = 0.95) -> Mesh:
    """Read a 2D Gmsh mesh (through meshio); its physical names become the boundary groups.

    Triangles and quadrilaterals are the cells (renumbered in reverse Cuthill-McKee order, which
    the implicit solver's preconditioner needs); line elements tagged with a physical name are
    the boundary edges. Cells are reoriented counter-clockwise if the whole mesh is clockwise;
    a mesh with cells of both orientations has inverted cells and raises ValueError.
    """
    try:
        import meshio
    except ImportError as e:  # pragma: no cover
        raise ImportError("dewing.fv.read_mesh needs meshio (pip install meshio)") from e
    m = meshio.read(path)
    pts = np.asarray(m.points, dtype=float)[:, :2]
    names = {}
    for name, data in m.field_data.items():
        if len(data) >= 2 and int(data[1]) == 1:
            names[int(data[0])] = name
    phys = m.cell_data.get("gmsh:physical")
    cells, boundaries = [], {}
    for k, block in enumerate(m.cells):
        if block.type in ("triangle", "quad"):
            cells.extend(block.data.tolist())
        elif block.type == "line":
            if phys is None:
                raise ValueError(f"{path}: line elements carry no physical tags")
            for e, tag in zip(block.data, phys[k]):
                name = names.get(int(tag), f"group_{int(tag)}")
                boundaries.setdefault(name, []).append(tuple(int(v) for v in e))
    if not cells:
        raise ValueError(f"{path}: no triangles or quadrilaterals")
    area = []
    for c in cells:
        p = pts[c]
        area.append(0.5 * np.sum(p[:, 0] * np.roll(p[:, 1], -1) - np.roll(p[:, 0], -1) * p[:, 1]))
    area = np.array(area)
    if np.all(area < 0):
        cells = [c[::-1] for c in cells]
    cells = _bandwidth_order(cells)
    used = np.unique(np.concatenate([np.ravel(c) for c in cells]))
    # Drop nodes not used by a cell (Gmsh keeps geometry points).
    remap = -np.ones(len(pts), dtype=np.int64)
    remap[used] = np.arange(len(used))
    cells = [remap[np.asarray(c)].tolist() for c in cells]
    boundaries = {n: remap[np.asarray(e)] for n, e in boundaries.items()}
    return Mesh(pts[used], cells, boundaries, max_skewness=max_skewness)


@dataclass
class SteadyResult:
    """A converged steady flow: coefficients on the load walls and the convergence record."""

    cl: float
    cd: float
    cm: float
    iterations: int
    residual_history: np.ndarray
    converged: bool
    linear_iterations: int = 0


@dataclass
class StepReport:
    """One physical time step."""

    time: float
    iterations: int
    initial_residual: float
    final_residual: float
    cl: float
    cd: float
    cm: float


@dataclass
class FlowHistory:
    """Coefficient histories of a run (one entry per step), time in s and in c/V units."""

    time: np.ndarray
    time_convective: np.ndarray
    cl: np.ndarray
    cd: np.ndarray
    cm: np.ndarray
    iterations: np.ndarray


@dataclass
class SurfaceData:
    """Wall distributions of one group, per face, in the group's face order."""

    centre: np.ndarray     # (n, 2) m
    normal: np.ndarray     # (n, 2) unit, out of the fluid into the body
    length: np.ndarray     # (n,) m
    pressure: np.ndarray   # (n,) p - p_inf (Pa)
    cp: np.ndarray         # (n,) (p - p_inf) / q
    shear: np.ndarray      # (n, 2) viscous traction on the body (Pa)
    cf: np.ndarray         # (n,) tangential skin friction / q, along the free stream's sense


_KIND = {
    "wall": _core.BoundaryKind.wall,
    "velocity_inlet": _core.BoundaryKind.velocity_inlet,
    "pressure_outlet": _core.BoundaryKind.pressure_outlet,
    "far_field": _core.BoundaryKind.far_field,
    "free_stream": _core.BoundaryKind.free_stream,
    "symmetry": _core.BoundaryKind.symmetry,
}


class FlowSolver:
    """Laminar compressible Navier-Stokes on a 2D mesh (the paper's section II.B).

    Parameters
    ----------
    mesh : Mesh
        The fluid mesh (it is copied; move it with ``advance(..., nodes=...)``).
    conditions : FlowConditions
        Free stream: sets the viscosity, the far-field and inlet states and the references.
    boundaries : dict of str to str
        For every boundary group of the mesh, one of ``BOUNDARY_KINDS``:
        "wall" (no-slip, adiabatic; wall velocity zero until ``set_wall_velocity``),
        "velocity_inlet" (free-stream velocity at the current flow angle, free-stream
        temperature), "pressure_outlet" (free-stream static pressure), "far_field"
        (characteristic far field: locally 1D waves normal to each face, linearised about
        the free stream at the current flow angle; the outgoing ones are taken from the
        interior, the incoming ones from the free stream, using the wave speeds of the
        low-Mach preconditioned system, see docs/fluid.md), "free_stream" (the free-stream
        state as the outer state of the upwind flux: the earlier "far_field"), "symmetry".
    load_walls : list of str, optional
        Groups whose loads give cl, cd and cm. Default: every "wall" group.
    reference_point : (float, float), optional
        Moment reference (m). Default (chord / 4, 0).
    second_order, limiter : bool
        Linear reconstruction (default True) and the Venkatakrishnan limiter (default False:
        the flows here are smooth).
    """

    def __init__(self, mesh: Mesh, conditions: FlowConditions, boundaries: dict, *,
                 load_walls=None, reference_point=None, second_order=True, limiter=False):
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
        self.alpha_deg = conditions.alpha_deg
        self.load_walls = ([g for g, k in boundaries.items() if k == "wall"]
                           if load_walls is None else list(load_walls))
        for g in self.load_walls:
            mesh.group_index(g)
        self.reference_point = np.array(
            (0.25 * conditions.chord, 0.0) if reference_point is None else reference_point,
            dtype=float)
        gas = _core.GasModel()
        gas.gas_constant = GAS_CONSTANT
        gas.gamma = GAMMA
        gas.prandtl = PRANDTL
        gas.viscosity = conditions.viscosity
        gas.reference_pressure = conditions.pressure
        opt = _core.FlowOptions()
        opt.second_order = bool(second_order)
        opt.limiter = bool(limiter)
        # AUSM+-up cut-off at the free-stream Mach number: the dissipation scales with V.
        opt.cutoff_mach = min(conditions.mach_number, 1.0)
        opt.reference_velocity = conditions.velocity
        opt.reference_length = conditions.chord
        opt.reference_density = conditions.density
        self._gas = gas
        self._bcs = []
        for g in mesh.groups:
            n = len(mesh._core.group_faces(mesh.group_index(g)))
            self._bcs.append(_core.BoundaryCondition(_KIND[boundaries[g]], self._bc_data(g, n)))
        self._model = _core.FlowModel(mesh._core, gas, self._bcs, opt)
        w0 = np.tile(conditions.free_stream_state(), (mesh.n_cells, 1))
        self._solver = _core.FlowSolverCore(self._model, w0, conditions.static_temperature)
        self._history = []

    # -- boundary data ---------------------------------------------------------------------
    def _bc_data(self, group, n):
        kind = self.boundaries[group]
        w = self.conditions.free_stream_state(self.alpha_deg)
        if kind == "wall":
            return np.zeros((n, 4))
        return np.tile(w, (n, 1))

    def set_flow_angle(self, alpha_deg: float):
        """Set the free-stream angle (degrees) on the inlets and far fields (a gust)."""
        self.alpha_deg = finite(alpha_deg, "alpha_deg")
        w = self.conditions.free_stream_state(self.alpha_deg)
        for g, kind in self.boundaries.items():
            if kind in ("velocity_inlet", "far_field", "free_stream"):
                gi = self.mesh.group_index(g)
                d = np.array(self._model.boundary_data(gi))
                d[:, 1:3] = w[1:3]
                self._model.set_boundary_data(gi, d)

    def _set_boundary_velocity(self, group, kind, what, velocity):
        gi = self.mesh.group_index(group)
        if self.boundaries[group] != kind:
            raise ValueError(f"boundary {group!r} is not a {kind.replace('_', ' ')}")
        d = np.array(self._model.boundary_data(gi))
        try:
            v = np.broadcast_to(np.asarray(velocity, dtype=float), (d.shape[0], 2))
        except ValueError:
            raise ValueError(f"{what} of {group!r} must have shape (2,) or ({d.shape[0]}, 2), "
                             f"got {np.shape(velocity)}") from None
        if not np.all(np.isfinite(v)):
            raise ValueError(f"{what} of {group!r} contains NaN or inf")
        d[:, 1:3] = v
        self._model.set_boundary_data(gi, d)

    def set_wall_velocity(self, group: str, velocity):
        """Prescribe the wall velocity (m/s) of a wall group: shape (2,) or (n_faces, 2)."""
        self._set_boundary_velocity(group, "wall", "wall velocity", velocity)

    def set_inlet_velocity(self, group: str, velocity):
        """Prescribe the velocity (m/s) of a velocity inlet: shape (2,) or (n_faces, 2), for a
        profile (faces in the group's order, see ``Mesh.face_geometry``). ``set_flow_angle``
        and ``advance(alpha_deg=...)`` reset it to the uniform free stream."""
        self._set_boundary_velocity(group, "velocity_inlet", "inlet velocity", velocity)

    def set_outlet_pressure(self, group: str, pressure):
        """Static pressure (Pa, gauge: p - p_inf) at a pressure outlet, scalar or per face."""
        gi = self.mesh.group_index(group)
        if self.boundaries[group] != "pressure_outlet":
            raise ValueError(f"boundary {group!r} is not a pressure outlet")
        d = np.array(self._model.boundary_data(gi))
        p = np.broadcast_to(np.asarray(pressure, dtype=float), (d.shape[0],))
        if not np.all(np.isfinite(p)):
            raise ValueError(f"outlet pressure of {group!r} contains NaN or inf")
        d[:, 0] = p
        self._model.set_boundary_data(gi, d)

    # -- state -----------------------------------------------------------------------------
    @property
    def state(self) -> np.ndarray:
        """Cell states (n_cells, 4): p - p_inf (Pa), u, v (m/s), T (K)."""
        return np.array(self._solver.state)

    @state.setter
    def state(self, w):
        w = np.ascontiguousarray(w, dtype=float)
        if w.shape != (self.mesh.n_cells, 4):
            raise ValueError(f"state must have shape ({self.mesh.n_cells}, 4), got {w.shape}")
        if not np.all(np.isfinite(w)):
            raise ValueError("state contains NaN or inf")
        self._solver.state = w

    @property
    def time(self) -> float:
        return self._solver.time

    def residual_norm(self) -> float:
        """Normalised steady residual of the current state (see ``solve_steady``)."""
        return self._solver.steady_residual_norm(self._solver.state)

    # -- solves ------------------------------------------------------------------------------
    @staticmethod
    def _options(tolerance, max_iterations, cfl, absolute_tolerance, cfl_max, linear_solver,
                 linear_tolerance):
        if linear_solver not in LINEAR_SOLVERS:
            raise ValueError(f"linear_solver must be one of {LINEAR_SOLVERS}, got {linear_solver!r}")
        o = _core.PseudoTimeOptions()
        o.relative_tolerance = positive(tolerance, "tolerance")
        o.absolute_tolerance = positive(absolute_tolerance, "absolute_tolerance")
        o.max_iterations = int(max_iterations)
        o.cfl_initial = positive(cfl, "cfl")
        o.cfl_max = positive(cfl_max, "cfl_max")
        o.direct_solver = linear_solver == "direct"
        o.linear_tolerance = positive(linear_tolerance, "linear_tolerance")
        return o

    def solve_steady(self, tolerance=1e-8, max_iterations=300, cfl=5.0,
                     absolute_tolerance=1e-13, cfl_max=1e8, linear_solver="gmres",
                     linear_tolerance=0.01) -> SteadyResult:
        """Converge to the steady state by implicit pseudo-time iterations.

        Each iteration solves (V Gamma / dtau + dR/dW) dW = -R, with the Weiss-Smith
        preconditioner Gamma and a local pseudo-time step at CFL number ``cfl``, which grows
        2x per iteration that lowers the residual (up to ``cfl_max``; 1e8 is in effect Newton's
        method). ``linear_solver``: "gmres" (default: block-ILU(0) GMRES to the relative
        ``linear_tolerance``: 0.01 converges the paper's 48 000-cell membrane mesh in 18 iterations,
        where 0.1 stagnates) or "direct" (sparse LU; exact, but slow beyond ~10^3 cells).

        Converged when the normalised residual (RMS over cells of each equation's residual,
        divided by rho V c, rho V^2 c, rho V c_p T c; the largest of the four) has fallen by
        ``tolerance`` or is below ``absolute_tolerance``. Raises ConvergenceError otherwise,
        giving the iteration and the residual.
        """
        rep = self._solver.solve_steady(self._options(tolerance, max_iterations, cfl,
                                                      absolute_tolerance, cfl_max, linear_solver,
                                                      linear_tolerance))
        c = self.coefficients()
        return SteadyResult(c["cl"], c["cd"], c["cm"], rep.iterations, np.array(rep.history),
                            rep.converged, rep.linear_iterations)

    def advance(self, dt, *, alpha_deg=None, nodes=None, tolerance=1e-4,
                residual_tolerance=1e-8, max_iterations=60, cfl=1e8, absolute_tolerance=1e-13,
                cfl_max=1e8, linear_solver="gmres", linear_tolerance=0.1,
                reuse_preconditioner=True, preconditioner_steps=1) -> StepReport:
        """One BDF2 physical step of ``dt`` seconds (BDF1 on the first step).

        Each step is converged by Newton-Krylov pseudo-time iterations until the last Newton
        update is below ``tolerance`` in every cell, relative to q_inf (pressure), V (velocity)
        and V^2 / c_p (temperature); or until the step's residual has fallen by
        ``residual_tolerance`` from that of the previous state (or is below
        ``absolute_tolerance``). The update measure is the one that does not degrade at low
        Mach, where a small mass residual can hide a large pressure error.

        The pseudo-time CFL number starts at ``cfl`` = 1e8 (Newton's method: the physical-time
        term already makes the system diagonally dominant) and is cut tenfold after any
        rejected update. 2-5 iterations per step are typical at dt* = 0.01.
        ``reuse_preconditioner`` keeps the ILU(0) of the step's first iteration for the others,
        and for the next ``preconditioner_steps - 1`` steps (rebuilt after any failure).

        ``alpha_deg`` sets the flow angle for this step (gusts); ``nodes`` (n_nodes, 2) is the
        mesh at the end of the step (ALE). The other options are those of ``solve_steady``.
        """
        dt = positive(dt, "dt")
        if alpha_deg is not None:
            self.set_flow_angle(alpha_deg)
        if nodes is None:
            x = np.zeros((0, 2))
        else:
            x = np.ascontiguousarray(nodes, dtype=float)
            if x.shape != (self.mesh.n_nodes, 2):
                raise ValueError(f"nodes must have shape ({self.mesh.n_nodes}, 2)")
            if not np.all(np.isfinite(x)):
                raise ValueError("nodes contain NaN or inf")
        opt = self._options(residual_tolerance, max_iterations, cfl, absolute_tolerance,
                            cfl_max, linear_solver, linear_tolerance)
        opt.update_tolerance = positive(tolerance, "tolerance")
        # One preconditioner per step: the Jacobian-free operator keeps Newton's convergence.
        opt.reuse_preconditioner = bool(reuse_preconditioner)
        opt.preconditioner_steps = int(preconditioner_steps)
        if opt.preconditioner_steps < 1:
            raise ValueError("preconditioner_steps must be >= 1")
        rep = self._solver.advance(dt, opt, x)
        if nodes is not None:
            self.mesh = Mesh._from_core(self._model.mesh)
        c = self.coefficients()
        out = StepReport(self.time, rep.iterations, rep.initial_residual, rep.final_residual,
                         c["cl"], c["cd"], c["cm"])
        self._history.append(out)
        return out

    def run(self, t_end, dt, *, alpha_deg: Optional[Callable[[float], float]] = None,
            nodes: Optional[Callable[[float], np.ndarray]] = None, callback=None,
            **step_options) -> FlowHistory:
        """Advance to ``t_end`` (s) in steps of ``dt``; returns the coefficient histories.

        ``alpha_deg(t)`` and ``nodes(t)`` give the flow angle and the mesh at time t (the end
        of each step); ``callback(solver, report)`` runs after each step.
        """
        t_end = positive(t_end, "t_end")
        dt = positive(dt, "dt")
        n = max(1, int(round((t_end - self.time) / dt)))
        reps = []
        for _ in range(n):
            t1 = self.time + dt
            rep = self.advance(dt, alpha_deg=None if alpha_deg is None else alpha_deg(t1),
                               nodes=None if nodes is None else nodes(t1), **step_options)
            reps.append(rep)
            if callback is not None:
                callback(self, rep)
        t = np.array([r.time for r in reps])
        return FlowHistory(t, t / self.conditions.convective_time, np.array([r.cl for r in reps]),
                           np.array([r.cd for r in reps]), np.array([r.cm for r in reps]),
                           np.array([r.iterations for r in reps]))

    # -- outputs -----------------------------------------------------------------------------
    def coefficients(self, walls=None) -> dict:
        """cl, cd, cm on ``walls`` (default ``load_walls``), by the current flow angle."""
        walls = self.load_walls if walls is None else list(walls)
        idx = [self.mesh.group_index(g) for g in walls]
        loads = self._model.wall_loads(self._solver.state, idx, 0.0, self.reference_point)
        f = np.asarray(loads.pressure_force) + np.asarray(loads.viscous_force)
        a = math.radians(self.alpha_deg)
        q = self.conditions.dynamic_pressure
        c = self.conditions.chord
        drag = f[0] * math.cos(a) + f[1] * math.sin(a)
        lift = -f[0] * math.sin(a) + f[1] * math.cos(a)
        return {"cl": lift / (q * c), "cd": drag / (q * c), "cm": -loads.moment / (q * c * c),
                "cd_pressure": (np.asarray(loads.pressure_force) @ [math.cos(a), math.sin(a)])
                / (q * c)}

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
        """Write the mesh and the cell fields to a legacy ASCII VTK file (ParaView)."""
        w = self.state
        nodes = self.mesh.nodes
        cells = self.mesh.cells
        gas_r = GAS_CONSTANT
        p = self.conditions.pressure + w[:, 0]
        rho = p / (gas_r * w[:, 3])
        mach = np.hypot(w[:, 1], w[:, 2]) / np.sqrt(GAMMA * gas_r * w[:, 3])
        with open(path, "w") as f:
            f.write("# vtk DataFile Version 3.0\ndewing fv\nASCII\nDATASET UNSTRUCTURED_GRID\n")
            f.write(f"POINTS {len(nodes)} double\n")
            for x, y in nodes:
                f.write(f"{x:.12g} {y:.12g} 0\n")
            size = sum(len(c) + 1 for c in cells)
            f.write(f"CELLS {len(cells)} {size}\n")
            for c in cells:
                f.write(f"{len(c)} " + " ".join(map(str, c)) + "\n")
            f.write(f"CELL_TYPES {len(cells)}\n")
            for c in cells:
                f.write("5\n" if len(c) == 3 else "9\n")
            f.write(f"CELL_DATA {len(cells)}\n")
            for name, arr in (("pressure_gauge", w[:, 0]), ("temperature", w[:, 3]),
                              ("density", rho), ("mach", mach)):
                f.write(f"SCALARS {name} double 1\nLOOKUP_TABLE default\n")
                f.write("\n".join(f"{v:.12g}" for v in arr) + "\n")
            f.write("VECTORS velocity double\n")
            for u, v in w[:, 1:3]:
                f.write(f"{u:.12g} {v:.12g} 0\n")
