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
from . import time as _time_loop
from . import _membrane_geometry as geometry
from ._validate import finite, integer, positive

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
    "MEMBRANE_TOPOLOGIES",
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
        self._core = _core.fv.Mesh(nodes, cell_list, edges, group, names, float(max_skewness))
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
    # cells along the walls (around), across, first cell (m), far field (chords), wake cells
    # per side (C-grid only). "paper": the paper's 400 wall and 400 wake cells and 50 um first
    # cell at 100 chords; 120 cells across converge the steady coefficients to 0.2 % (docs).
    "paper": dict(n_around=400, n_across=120, first_cell_height=50e-6, far_field_chords=100.0,
                  n_wake=400),
    "quick": dict(n_around=160, n_across=64, first_cell_height=150e-6, far_field_chords=30.0,
                  n_wake=48),
    "coarse": dict(n_around=96, n_across=40, first_cell_height=300e-6, far_field_chords=20.0,
                   n_wake=32),
}

MEMBRANE_TOPOLOGIES = ("o", "c")

# The wall-normal offsets carry the nodes along the normal up to BLEND_START (times the larger
# of the first cell and the thickness, so the first cell is always orthogonal), and along the
# confocal hyperbolas from BLEND_END chords on; between them the two are blended smoothly in
# log(distance). A late end keeps the skewness low (0.42 at 2 chords, 0.53 at 0.05 chords on
# the paper preset) where the hyperbolas cross the round offsets obliquely above the supports.
_BLEND_START = 1.0
_BLEND_END_CHORDS = 2.0
# C-grid: the wake's first columns are kept at most this many times taller than wide.
_WAKE_ASPECT = 20.0


def _wall_stations(chord, r, n_around, cap_cells, support_length):
    """Normal parameters (a, b) of the wall nodes (s = a + b R on the offset of half-thickness
    R, see ``_membrane_geometry``) and the index of the node at the support end on the flat
    sides: counter-clockwise from the trailing-edge tip, ``cap_cells`` faces on each cap and
    n_around / 2 - cap_cells on each flat side."""
    n_flat = n_around // 2 - cap_cells
    # Flat-side stations clustered towards both ends, where the first and last faces match the
    # cap faces (pi r / cap_cells): the supports are resolved and the spacing is continuous.
    x = geometry.two_sided_spacing(n_flat, chord, math.pi * r / cap_cells)
    # Move the station nearest the support end onto it exactly (and its mirror image), by the
    # affine maps of [0, x_k] onto [0, ls] and of [x_k, c/2] onto [ls, c/2]: monotone, and the
    # support groups then cover exactly support_length of flat surface.
    k = max(1, int(np.argmin(np.abs(x - support_length))))
    if k >= n_flat // 2:
        raise ValueError(f"support_length {support_length!r} m leaves no membrane between the "
                         f"supports at n_around={n_around}")
    half = 0.5 * chord
    left = x <= half
    xs = np.where(x <= x[k], x * support_length / x[k],
                  support_length + (x - x[k]) * (half - support_length) / (half - x[k]))
    x = np.where(left, xs, chord - xs[::-1])
    x[0], x[-1] = 0.0, chord
    quarter = np.arange(cap_cells // 2) * math.pi / cap_cells
    a = np.concatenate([0.0 * quarter, x[:-1], np.full(cap_cells, chord), chord + x[:-1],
                        np.full(cap_cells // 2, 2.0 * chord)])
    b = np.concatenate([quarter, np.full(n_flat, 0.5 * math.pi),
                        0.5 * math.pi + np.arange(cap_cells) * math.pi / cap_cells,
                        np.full(n_flat, 1.5 * math.pi), 1.5 * math.pi + quarter])
    return a, b, k


def _wall_groups(n_around, cap_cells, k_support):
    """Face indices (face i joins wall nodes i and i + 1) of the five wall groups, each in the
    documented order: upper and lower from the leading to the trailing edge, the supports
    counter-clockwise around their cap."""
    nq = cap_cells // 2
    n_flat = n_around // 2 - cap_cells
    upper0 = nq                       # first upper flat face (at x = c)
    le0 = nq + n_flat                 # first leading-edge cap face
    lower0 = le0 + cap_cells          # first lower flat face (at x = 0)
    te0 = lower0 + n_flat             # first lower trailing-edge cap face
    upper = np.arange(upper0, upper0 + n_flat)   # from x = c to 0
    lower = np.arange(lower0, lower0 + n_flat)   # from x = 0 to c
    ks = k_support
    leading = np.concatenate([upper[n_flat - ks:], np.arange(le0, lower0), lower[:ks]])
    trailing = np.concatenate([lower[n_flat - ks:], np.arange(te0, n_around), np.arange(nq),
                               upper[:ks]])
    return {"upper": upper[ks:n_flat - ks][::-1], "lower": lower[ks:n_flat - ks],
            "leading_edge": leading, "trailing_edge": trailing}


def _blend_weights(d, d_start, d_end):
    """Weight (0 at the wall ... 1 far out) of the far-field node distribution at wall
    distances d (m): smooth in log(d) between d_start and d_end."""
    u = np.log(np.maximum(d, 1e-300) / d_start) / math.log(d_end / d_start)
    return geometry.smoothstep(u)


def _membrane_o_grid(chord, r, d, a, b, w):
    """Nodes x[j, i] of the O-grid: row j on the offset at wall distance d[j], the nodes moved
    along it from the wall normals (weight 1 - w[j]) to the confocal hyperbolas (w[j])."""
    R = r + d
    s_normal = a[None, :] + b[None, :] * R[:, None]
    wall = geometry.point(a + b * r, chord, r)
    nu = geometry.elliptic_angle(wall, chord, r)
    nu[0] = 0.0  # the trailing-edge tip is a focus
    s_hyp = geometry.hyperbola_arclength(nu, chord, r, R)
    s_hyp[:, 0] = 0.0
    s = (1.0 - w[:, None]) * s_normal + w[:, None] * s_hyp
    return geometry.point(s, chord, R[:, None]), s


def _membrane_c_grid(chord, r, d, a, b, w, n_wake, wake_first):
    """Nodes x[j, i] of the C-grid, i from the upper end of the wake cut through the body to
    the lower end. Row j is the offset at distance d[j] of the body and the cut together: the
    lines y = +-d[j] over the wake joined to the body's offset where they meet it (the kink,
    at cap angle theta_k = asin(d / (r + d)) about the trailing-edge cap's centre)."""
    R = r + d
    P = geometry.perimeter(chord, R)
    theta_k = np.arcsin(d / R)
    x_kink = chord + R * np.cos(theta_k)
    a = np.append(a, 2.0 * chord)
    b = np.append(b, 2.0 * math.pi)  # the tip again, closing the body on the lower side
    nq = len(a) - 1
    n_cap_quarter = int(np.sum(b < 0.5 * math.pi))
    # Normal parameters, with the trailing-edge cap angles squeezed into the part of the
    # offset that lies between the kinks, [theta_k, pi/2] and [3 pi/2, 2 pi - theta_k].
    s_normal = a[None, :] + b[None, :] * R[:, None]
    squeeze = (1.0 - 2.0 * theta_k / math.pi)[:, None]
    up = slice(0, n_cap_quarter)
    lo = slice(nq - n_cap_quarter, nq + 1)
    s_normal[:, up] = R[:, None] * (theta_k[:, None] + b[None, up] * squeeze)
    s_normal[:, lo] = 2.0 * chord + R[:, None] * (
        2.0 * math.pi - theta_k[:, None] - (2.0 * math.pi - b[None, lo]) * squeeze)
    # Far out: the O-grid's hyperbolas, their arc-length fractions mapped between the kinks,
    # which far away leaves the upstream half circle to the body and the rest to the wake.
    wall = geometry.point(a + b * r, chord, r)
    nu = geometry.elliptic_angle(wall, chord, r)
    nu[0], nu[-1] = 0.0, 2.0 * math.pi
    s_hyp = geometry.hyperbola_arclength(nu, chord, r, R)
    s_hyp[:, 0], s_hyp[:, -1] = 0.0, P
    s_kink = (R * theta_k)[:, None]
    s_far = s_kink + s_hyp * (P[:, None] - 2.0 * s_kink) / P[:, None]
    s = (1.0 - w[:, None]) * s_normal + w[:, None] * s_far
    s[:, 0], s[:, -1] = s_kink[:, 0], P - s_kink[:, 0]
    body = geometry.point(s, chord, R[:, None])
    # Wake stations: geometric from the tip; near the tip they move with the kink (the line
    # from the tip bisects its 90 degree corner, then turns downstream-vertical), downstream
    # they stay on vertical lines (the shift decays over twice the kink's travel).
    x_tip = chord + r
    length = d[-1]
    xi = _layers(wake_first, length, n_wake)
    decay = 2.0 * (x_kink[-1] - x_tip)
    taper = (length - xi) / length
    shift = np.exp(-xi / decay) * taper
    # Away from the cut the first columns widen with the layers (to a first spacing of a
    # twentieth of the layer height; thinner far-field cells stall the solver): the stations
    # move by sigma_j (1 - exp(-k / kappa)), which spreads the first kappa columns and only
    # shifts the ones downstream, so that no cell shears between two thin layers.
    height = np.diff(d, prepend=0.0)
    spread = np.sqrt(wake_first**2 + (height / _WAKE_ASPECT) ** 2) - wake_first
    kappa = max(2.0, n_wake / 8.0)
    sigma = kappa * spread
    k = np.arange(n_wake + 1)
    xw = (x_tip + xi[None, :] + (x_kink - x_tip)[:, None] * shift[None, :]
          + sigma[:, None] * (1.0 - np.exp(-k / kappa))[None, :] * taper[None, :])
    dw = np.broadcast_to(d[:, None], xw.shape)
    upper = np.stack([xw[:, ::-1], dw], axis=-1)
    lower = np.stack([xw, -dw], axis=-1)
    return np.concatenate([upper[:, :-1], body, lower[:, 1:]], axis=1)


def _structured_c_grid(x, n_wake, n_body, wall_groups, outer_name):
    """Cells and boundary edges of a C-grid of nodes x[j, i] (j across, i along the C); the
    nodes of the cut on row 0 are shared by its upper and lower sides."""
    nj, ni = x.shape[0], x.shape[1]
    ids = np.arange(nj * ni).reshape(nj, ni)
    lower_cut = n_wake + n_body + np.arange(n_wake + 1)
    ids[0, lower_cut] = ids[0, n_wake - np.arange(n_wake + 1)]
    used = np.unique(ids)
    renumber = np.full(nj * ni, -1)
    renumber[used] = np.arange(len(used))
    ids = renumber[ids]
    nodes = x.reshape(-1, 2)[used]
    j, i = np.meshgrid(np.arange(nj - 1), np.arange(ni - 1), indexing="ij")
    cells = np.stack([ids[j, i], ids[j + 1, i], ids[j + 1, i + 1], ids[j, i + 1]],
                     axis=-1).reshape(-1, 4)
    boundaries = {name: np.stack([ids[0, n_wake + f], ids[0, n_wake + f + 1]], axis=1)
                  for name, f in wall_groups.items()}
    # The whole outer boundary is free stream: the outer C and the two ends of the wake.
    top = np.arange(ni - 1)
    side = np.arange(nj - 1)
    boundaries[outer_name] = np.concatenate([
        np.stack([ids[side, 0], ids[side + 1, 0]], axis=1),
        np.stack([ids[nj - 1, top], ids[nj - 1, top + 1]], axis=1),
        np.stack([ids[side[::-1] + 1, ni - 1], ids[side[::-1], ni - 1]], axis=1)])
    return nodes, cells, boundaries


def membrane_mesh(preset: Optional[str] = "quick", *, chord=0.03, thickness=0.05e-3,
                  support_length=None, n_around=None, n_across=None, first_cell_height=None,
                  growth_ratio=None, far_field_chords=None, topology="o", n_wake=None,
                  cap_cells=None):
    """Structured quadrilateral mesh about the undeformed membrane wing on its rigid supports.

    **Body.** A flat membrane of uniform thickness t from x = 0 (leading edge) to x = chord
    (trailing edge), upper surface y = t/2 and lower surface y = -t/2, closed at each end by a
    rigid support with a semicircular nose of radius t/2 centred on the membrane's end, at
    (0, 0) and (chord, 0): the body spans -t/2 <= x <= chord + t/2 (a "stadium", perimeter
    2 chord + pi t). The support groups cover the caps and ``support_length`` of flat surface
    next to them on both sides; the membrane groups the flat surface between.

    **Grid.** Grid line j across is the exact offset of the body at the wall distance d_j
    (geometric from ``first_cell_height`` to the far field), so the first cell height and the
    far-field distance hold everywhere and every line is convex and nested in the next. Along
    the lines, the nodes follow the wall normals near the wall (orthogonal first cells) and
    bend smoothly onto the confocal hyperbolas about the body's tips farther out (foci at
    (-t/2, 0) and (chord + t/2, 0)), which gather the wall's clustering at the edges into the
    wake and towards the oncoming flow: rays through mid-chord at the far field.

    * ``topology="o"``: an O-grid; the far field is the body's offset at
      ``far_field_chords`` chords (a circle to 1 % at 100 chords). Cells:
      n_around x n_across.
    * ``topology="c"``: a C-grid with a wake cut from the trailing-edge tip (chord + t/2, 0)
      downstream to the far field, ``n_wake`` cells on it. Its lines are the offsets of body and
      cut together (y = +-d_j over the wake); the far field, all of it ``"far_field"``, is that
      offset at ``far_field_chords`` chords (upstream half circle, lines y = +-D) and the exit
      x = chord + t/2 + D. Cells: (n_around + 2 n_wake) x n_across.

    Parameters
    ----------
    preset : {"paper", "quick", "coarse"} or None
        Defaults for the resolution (see ``MEMBRANE_PRESETS``): "paper" has 400 wall faces
        and a 50 um first cell at 100 chords (48 000 cells as an O-grid), "quick" 10 240 and
        "coarse" 3 840 cells. Explicit arguments override it.
    chord, thickness : float
        Membrane chord c and thickness t (m). Defaults 0.03 and 0.05e-3 (the paper's membrane,
        stress free).
    support_length : float, optional
        Flat length (m) of each rigid support's surface next to its cap, on each side.
        Default 2 % of the chord.
    n_around : int
        Faces on the body (even): ``cap_cells`` on each cap, the rest split evenly between the
        flat sides and clustered towards their ends.
    n_across : int, optional
        Cells from the body to the far field. Give this or ``growth_ratio``.
    first_cell_height : float
        Height of the first cell at the wall (m).
    growth_ratio : float, optional
        Growth ratio (> 1) of the cell heights; ``n_across`` then follows (the ratio is adjusted
        slightly so that the layers end exactly at the far field).
    far_field_chords : float
        Distance of the far field from the body, in chords.
    topology : {"o", "c"}
        O-grid (default) or C-grid with a wake cut.
    n_wake : int, optional
        C-grid only: cells along the wake cut on each side, the first as long as a cap face.
    cap_cells : int, optional
        Faces on each semicircular cap (even). Default max(6, 2 round(n_around / 50)), 16 on
        the paper preset.

    Groups: ``"upper"`` and ``"lower"`` (the membrane's surfaces, faces ordered from the leading
    to the trailing edge), ``"leading_edge"`` and ``"trailing_edge"`` (the supports, faces
    counter-clockwise around the body, from the upper surface round the nose for the leading
    edge and from the lower surface round the tip for the trailing edge), ``"far_field"``.
    Cells are counter-clockwise; ``Mesh`` rejects inverted or over-skewed cells.

    Raises ValueError naming the argument on an unknown preset or topology, an odd or too small
    count, a non-positive size, or a first cell too tall for the distance to the far field.
    """
    if preset is not None and preset not in MEMBRANE_PRESETS:
        raise ValueError(f"unknown preset {preset!r}; choose one of {list(MEMBRANE_PRESETS)}")
    if topology not in MEMBRANE_TOPOLOGIES:
        raise ValueError(f"topology must be one of {MEMBRANE_TOPOLOGIES}, got {topology!r}")
    p = dict(MEMBRANE_PRESETS[preset]) if preset is not None else {}
    for k, v in dict(n_around=n_around, n_across=n_across, first_cell_height=first_cell_height,
                     far_field_chords=far_field_chords, n_wake=n_wake).items():
        if v is not None:
            p[k] = v
    if growth_ratio is not None:
        p["n_across"] = None
    for k in ("n_around", "first_cell_height", "far_field_chords"):
        if p.get(k) is None:
            raise ValueError(f"{k} must be given when preset is None")
    c = positive(chord, "chord")
    t = positive(thickness, "thickness")
    if t >= c:
        raise ValueError(f"thickness ({t} m) must be smaller than chord ({c} m)")
    r = 0.5 * t
    n_around = integer(p["n_around"], "n_around")
    if n_around % 2:
        raise ValueError(f"n_around must be even, got {n_around}")
    if cap_cells is None:
        cap_cells = max(6, 2 * round(n_around / 50))
    cap_cells = integer(cap_cells, "cap_cells", minimum=2)
    if cap_cells % 2:
        raise ValueError(f"cap_cells must be even, got {cap_cells}")
    if n_around < 2 * cap_cells + 16:
        raise ValueError(f"n_around must be >= 2 cap_cells + 16 = {2 * cap_cells + 16} (8 faces "
                         f"on each flat side at least), got {n_around}")
    h1 = positive(p["first_cell_height"], "first_cell_height")
    far = positive(p["far_field_chords"], "far_field_chords")
    distance = far * c
    ls = 0.02 * c if support_length is None else positive(support_length, "support_length")
    if ls >= 0.5 * c:
        raise ValueError(f"support_length must be below half the chord, got {ls!r}")
    if h1 >= distance:
        raise ValueError(f"first_cell_height ({h1} m) must be below the distance to the far "
                         f"field ({distance} m)")
    if p.get("n_across") is None:
        if growth_ratio is None:
            raise ValueError("give n_across or growth_ratio")
        g = positive(growth_ratio, "growth_ratio")
        if g <= 1.0:
            raise ValueError(f"growth_ratio must be > 1, got {growth_ratio!r}")
        n = max(2, math.ceil(math.log1p(distance * (g - 1.0) / h1) / math.log(g)))
    else:
        n = integer(p["n_across"], "n_across", minimum=2)
    if h1 * n >= distance:
        raise ValueError(f"first_cell_height ({h1} m) x n_across ({n}) reaches past the far "
                         f"field at {distance} m: lower one of them or raise far_field_chords")
    d = _layers(h1, distance, n)
    a, b, k_support = _wall_stations(c, r, n_around, cap_cells, ls)
    groups = _wall_groups(n_around, cap_cells, k_support)
    d_start = _BLEND_START * max(h1, t)
    w = _blend_weights(d, d_start, max(_BLEND_END_CHORDS * c, 10.0 * d_start))
    if topology == "o":
        x, _ = _membrane_o_grid(c, r, d, a, b, w)
        nodes, cells, bnd = _structured_o_grid(x, list(groups.items()), "far_field")
    else:
        nw = integer(p.get("n_wake"), "n_wake", minimum=2)
        wake_first = math.pi * r / cap_cells
        if wake_first * nw >= distance:
            raise ValueError(f"n_wake ({nw}) cells of {wake_first} m reach past the far field")
        x = _membrane_c_grid(c, r, d, a, b, w, nw, wake_first)
        nodes, cells, bnd = _structured_c_grid(x, nw, n_around, groups, "far_field")
    return Mesh(nodes, cells, bnd)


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
    #: GMRES iterations summed over the step's Newton iterations.
    linear_iterations: int = 0
    #: Scaled size of each Newton update (the measure ``tolerance`` applies to).
    updates: tuple = ()
    #: Wall time (s) of the step's phases: residuals, Jacobian assembly, preconditioner
    #: factorisation, Krylov solves.
    seconds: dict = None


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
    "wall": _core.fv.BoundaryKind.wall,
    "velocity_inlet": _core.fv.BoundaryKind.velocity_inlet,
    "pressure_outlet": _core.fv.BoundaryKind.pressure_outlet,
    "far_field": _core.fv.BoundaryKind.far_field,
    "free_stream": _core.fv.BoundaryKind.free_stream,
    "symmetry": _core.fv.BoundaryKind.symmetry,
}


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
        self._alpha0 = conditions.alpha_deg
        self.load_walls = ([g for g, k in boundaries.items() if k == "wall"]
                           if load_walls is None else list(load_walls))
        for g in self.load_walls:
            mesh.group_index(g)
        self.reference_point = np.array(
            (0.25 * conditions.chord, 0.0) if reference_point is None else reference_point,
            dtype=float)
        gas = _core.fv.GasModel()
        gas.gas_constant = GAS_CONSTANT
        gas.gamma = GAMMA
        gas.prandtl = PRANDTL
        gas.viscosity = conditions.viscosity
        gas.reference_pressure = conditions.pressure
        opt = _core.fv.FlowOptions()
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
        and ``step(alpha_deg=...)`` reset it to the uniform free stream."""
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
                 linear_tolerance, multigrid_levels=1):
        if linear_solver not in LINEAR_SOLVERS:
            raise ValueError(f"linear_solver must be one of {LINEAR_SOLVERS}, got {linear_solver!r}")
        o = _core.fv.PseudoTimeOptions()
        o.multigrid_levels = integer(multigrid_levels, "multigrid_levels", minimum=1)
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
                     linear_tolerance=0.01, multigrid_levels=1) -> SteadyResult:
        """Converge to the steady state by implicit pseudo-time iterations.

        Each iteration solves (V Gamma / dtau + dR/dW) dW = -R, with the Weiss-Smith
        preconditioner Gamma and a local pseudo-time step at CFL number ``cfl``, which grows
        2x per iteration that lowers the residual (up to ``cfl_max``; 1e8 is in effect Newton's
        method). ``linear_solver``: "gmres" (default: block-ILU(0) GMRES to the relative
        ``linear_tolerance``: 0.01 converges the paper's 48 000-cell membrane mesh in 18 iterations,
        where 0.1 stagnates) or "direct" (sparse LU; exact, but slow beyond ~10^3 cells).
        ``multigrid_levels`` > 1 adds aggregation coarse levels to the ILU(0) preconditioner
        (see ``step``); for steady solves the default is 1, plain ILU(0): at large CFL the
        operator is convection-dominated and the piecewise-constant coarse levels cost more
        than they save (quick membrane mesh: 1535 Krylov iterations with ILU(0), 2048 with
        eight levels).

        Converged when the normalised residual (RMS over cells of each equation's residual,
        divided by rho V c, rho V^2 c, rho V c_p T c; the largest of the four) has fallen by
        ``tolerance`` or is below ``absolute_tolerance``. Raises ConvergenceError otherwise,
        giving the iteration and the residual.
        """
        opt = self._options(tolerance, max_iterations, cfl, absolute_tolerance, cfl_max,
                            linear_solver, linear_tolerance, multigrid_levels)
        opt.scaled_linear_residual = False
        rep = self._solver.solve_steady(opt)
        c = self.coefficients()
        return SteadyResult(c["cl"], c["cd"], c["cm"], rep.iterations, np.array(rep.history),
                            rep.converged, rep.linear_iterations)

    def step(self, dt, *, alpha_deg=None, nodes=None, tolerance=1e-4,
                residual_tolerance=1e-8, max_iterations=60, cfl=1e8, absolute_tolerance=1e-13,
                cfl_max=1e8, linear_solver="gmres", linear_tolerance=0.1,
                reuse_preconditioner=True, preconditioner_steps=8, update_norm="rms",
                multigrid_levels=8) -> StepReport:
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
        Krylov iterations a step).
        ``reuse_preconditioner`` keeps the preconditioner of the step's first iteration for the
        others, and for up to ``preconditioner_steps - 1`` further steps: rebuilt after any
        failure or change of the time step, and as soon as a step needs 1.5x the Krylov
        iterations per Newton iteration of the preconditioner's first step. Through the gust on
        the 20 000-cell membrane mesh, 1, 4 and 8 steps give the same Krylov counts.

        ``alpha_deg`` sets the flow angle for this step (gusts); ``nodes`` (n_nodes, 2) is the
        mesh at the end of the step (ALE). The other options are those of ``solve_steady``.
        """
        dt = positive(dt, "dt")
        self._prepare_step(alpha_deg, nodes, tolerance, residual_tolerance, max_iterations, cfl,
                           absolute_tolerance, cfl_max, linear_solver, linear_tolerance,
                           reuse_preconditioner, preconditioner_steps, update_norm,
                           multigrid_levels)
        rep = self._solver.step(dt)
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
                      preconditioner_steps=8, update_norm="rms", multigrid_levels=8):
        """Validate a step's options and set them, the flow angle and the next mesh, in the
        core; nothing is changed if any is invalid."""
        if alpha_deg is not None:
            alpha_deg = finite(alpha_deg, "alpha_deg")
        if nodes is None:
            x = np.zeros((0, 2))
        else:
            x = np.ascontiguousarray(nodes, dtype=float)
            if x.shape != (self.mesh.n_nodes, 2):
                raise ValueError(f"nodes must have shape ({self.mesh.n_nodes}, 2), got {x.shape}")
            if not np.all(np.isfinite(x)):
                raise ValueError("nodes contain NaN or inf")
        if update_norm not in ("rms", "max"):
            raise ValueError(f"update_norm must be 'rms' or 'max', got {update_norm!r}")
        opt = self._options(residual_tolerance, max_iterations, cfl, absolute_tolerance,
                            cfl_max, linear_solver, linear_tolerance, multigrid_levels)
        opt.update_tolerance = positive(tolerance, "tolerance")
        opt.update_max_norm = update_norm == "max"
        opt.scaled_linear_residual = True
        opt.reuse_preconditioner = bool(reuse_preconditioner)
        opt.preconditioner_steps = integer(preconditioner_steps, "preconditioner_steps", minimum=1)
        self._solver.set_step_options(opt)
        self._solver.set_next_nodes(x)
        if alpha_deg is not None:
            self._solver.set_input(0, alpha_deg)

    def _report(self, rep) -> StepReport:
        c = self._solver.coefficients()
        return StepReport(self.time, rep.iterations, rep.initial_residual, rep.residual_norm,
                          c.cl, c.cd, c.cm, rep.linear_iterations, tuple(rep.update_history),
                          {"residual": rep.seconds_residual, "jacobian": rep.seconds_jacobian,
                           "factorization": rep.seconds_factorization,
                           "krylov": rep.seconds_krylov})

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
        self._solver.load_checkpoint(_time_loop.read_checkpoint(path))
        self.mesh = Mesh._from_core(self._model.mesh)

    def run(self, t_end, dt, *, alpha_deg=None, nodes: Optional[Callable[[float], np.ndarray]] = None,
            callback=None, checkpoint=None, checkpoint_every=100, progress=False,
            record_every=None, **step_options) -> FlowHistory:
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
        sampling interval (s), default every step. ``step_options`` are those of :meth:`step`.
        """
        t_end = positive(t_end, "t_end")
        dt = positive(dt, "dt")
        self._prepare_step(None, None, **step_options)
        before = after = None
        if nodes is not None:
            def before(k, t_next):
                x = np.ascontiguousarray(nodes(t_next), dtype=float)
                if x.shape != (self.mesh.n_nodes, 2) or not np.all(np.isfinite(x)):
                    raise ValueError(f"nodes({t_next:g}) must be a finite array of shape "
                                     f"({self.mesh.n_nodes}, 2)")
                self._solver.set_next_nodes(x)
        if callback is not None:
            def after(k, rep):
                callback(self, self._report(rep))
        tc = self.conditions.convective_time
        res = _time_loop.run(
            self._solver, t_end, dt,
            inputs={} if alpha_deg is None else {"alpha_deg": alpha_deg},
            record_every=record_every, checkpoint=checkpoint, checkpoint_every=checkpoint_every,
            progress=progress, before_step=before, after_step=after,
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
        idx = [] if walls is None else [self.mesh.group_index(g) for g in walls]
        c = self._solver.coefficients(idx)
        return {"cl": c.cl, "cd": c.cd, "cm": c.cm, "cd_pressure": c.cd_pressure}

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
