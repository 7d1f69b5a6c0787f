"""Structured meshes of the flow solver's test and paper geometries: the circular cylinder and
the membrane wing on its rounded supports (O- and C-grids)."""

from __future__ import annotations

import math
from typing import Optional

import numpy as np

from .._validate import finite, integer, positive
from . import _membrane_geometry as geometry
from .mesh import Mesh

__all__ = ["cylinder_mesh", "membrane_mesh", "MEMBRANE_PRESETS", "MEMBRANE_TOPOLOGIES", "PRESET_CHORD"]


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


#: Meshes of the Re 100 cylinder chosen by the refinement study (benchmarks/
#: study_mesh_refinement.py --part cylinder, docs/fluid.md): the family refined by 1.5 from
#: 64 x 40 at 40 D (first cell by the default rule), M 0.05, dt* = 0.1, shedding over t* 65-100.
#: Errors against its Richardson-extrapolated St 0.16405 and mean cd 1.3252: "quick" (level 2)
#: St -1.48 %, cd -0.56 %; "paper" (level 3.5; level 3 misses 0.5 % in St) St -0.38 %, cd -0.13 %.
CYLINDER_PRESETS = {
    "quick": dict(n_around=144, n_radial=90, far_field_diameters=40.0),
    "paper": dict(n_around=264, n_radial=165, far_field_diameters=40.0),
}

_CYLINDER_DEFAULTS = dict(n_around=64, n_radial=48, far_field_diameters=30.0)


def cylinder_mesh(diameter=1.0, n_around=None, n_radial=None, far_field_diameters=None,
                  first_cell_height=None, *, preset=None):
    """O-grid of quadrilaterals around a circular cylinder centred at the origin.

    Parameters
    ----------
    diameter : float
        Cylinder diameter D (m).
    n_around, n_radial : int
        Cells around and across. Default: the preset's, else 64 and 48.
    far_field_diameters : float
        Radius of the far-field circle in diameters. Default: the preset's, else 30.
    first_cell_height : float, optional
        Height of the first cell (m). Default: the one that makes the cells at the wall square
        to geometric growth (pi D / n_around * 0.5).
    preset : {"quick", "paper"} or None
        A mesh of ``CYLINDER_PRESETS`` (chosen by the refinement study at Re 100: "quick"
        within 2 %, "paper" within 0.5 % of the extrapolated St and cd); arguments given
        explicitly override its values.

    Groups: ``"wall"`` and ``"far_field"``.
    """
    if preset is not None and (not isinstance(preset, str) or preset not in CYLINDER_PRESETS):
        raise ValueError(f"unknown preset {preset!r}; choose one of {list(CYLINDER_PRESETS)}")
    base = CYLINDER_PRESETS[preset] if preset is not None else _CYLINDER_DEFAULTS
    n_around = base["n_around"] if n_around is None else n_around
    n_radial = base["n_radial"] if n_radial is None else n_radial
    if far_field_diameters is None:
        far_field_diameters = base["far_field_diameters"]
    r0 = 0.5 * positive(diameter, "diameter")
    n_around = integer(n_around, "n_around", minimum=8, maximum=10**5)
    n_radial = integer(n_radial, "n_radial", minimum=2, maximum=10**5)
    r1 = positive(far_field_diameters, "far_field_diameters") * 2 * r0
    if not r1 > 2 * r0:
        raise ValueError(f"far_field_diameters must exceed 1 (the far field lies outside the "
                         f"cylinder), got {far_field_diameters!r}")
    h1 = (0.5 * math.pi * 2 * r0 / n_around if first_cell_height is None
          else positive(first_cell_height, "first_cell_height"))
    r = r0 + _layers(h1, r1 - r0, n_radial)
    th = 2 * math.pi * np.arange(n_around) / n_around
    # theta increasing: cells (j, i), (j+1, i), (j+1, i+1), (j, i+1) are counter-clockwise.
    x = np.stack([np.outer(r, np.cos(th)), np.outer(r, np.sin(th))], axis=-1)
    nodes, cells, b = _structured_o_grid(x, [("wall", range(n_around))], "far_field")
    return Mesh(nodes, cells, b)


#: The chord (m) the presets' ``first_cell_height`` is given for (the paper's membrane): on
#: another chord, ``membrane_mesh`` scales it by chord / PRESET_CHORD, so that a geometrically
#: similar body at the same Reynolds number gets a similar mesh (docs/robustness.md).
PRESET_CHORD = 0.03

MEMBRANE_PRESETS = {
    # Chosen by the refinement study (benchmarks/study_mesh_refinement.py, docs/fluid.md):
    # errors against the Richardson-extrapolated cl 0.3893, cd 0.06415 of the paper's
    # 100-chord domain (rigid membrane, Re 2500, alpha 4 deg), O-grid: paper +0.33 % / -0.15 %,
    # quick +0.78 % / -0.11 %, coarse +0.42 % / +0.73 % (its 50-chord domain lowers cl by
    # about 0.5 %, the coarse wall raises it). What drives the error: the first cell (it must
    # be well below the 50 um of the paper's mesh: cl -3.4 % from 150 to 50 um, -0.3 % more
    # to 15 um), the faces on the caps, the wall-normal growth (cd) and the far field.
    "paper": dict(n_around=240, cap_cells=24, n_across=108, first_cell_height=13e-6,
                  wall_growth=1.24, far_field_chords=100.0, n_wake=48),
    "quick": dict(n_around=96, cap_cells=10, n_across=36, first_cell_height=25e-6,
                  wall_growth=1.4, far_field_chords=100.0, n_wake=24),
    "coarse": dict(n_around=80, cap_cells=8, n_across=30, first_cell_height=30e-6,
                   wall_growth=1.5, far_field_chords=50.0, n_wake=20),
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


def _wall_stations(chord, r, n_around, cap_cells, support_length, wall_growth):
    """Normal parameters (a, b) of the wall nodes (s = a + b R on the offset of half-thickness
    R, see ``_membrane_geometry``) and the index of the node at the support end on the flat
    sides: counter-clockwise from the trailing-edge tip, ``cap_cells`` faces on each cap and
    n_around / 2 - cap_cells on each flat side."""
    n_flat = n_around // 2 - cap_cells
    # Flat-side stations clustered towards both ends, where the first and last faces match the
    # cap faces (pi r / cap_cells): the supports are resolved and the spacing is continuous.
    x = geometry.two_sided_spacing(n_flat, chord, math.pi * r / cap_cells, wall_growth)
    # Move the station nearest the support end onto it exactly (and its mirror image), by the
    # affine maps of [0, x_k] onto [0, ls] and of [x_k, c/2] onto [ls, c/2]: monotone, and the
    # support groups then cover exactly support_length of flat surface.
    # support_length 0: the supports are the caps alone, the whole flat surface is membrane.
    k = 0 if support_length == 0 else max(1, int(np.argmin(np.abs(x - support_length))))
    if k >= n_flat // 2:
        raise ValueError(f"support_length {support_length!r} m leaves no membrane between the "
                         f"supports at n_around={n_around}")
    if k > 0:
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
    # Cell numbering (what the block ILU(0) preconditioner eliminates in): the wake first, layer
    # by layer from the upper far field down to the cut and on from the cut to the lower far
    # field, each layer from the exit to the tip; then the body's layers from the wall out. So
    # every line across the cut is numbered in one direction. Row by row along the C, the two
    # cells at the cut came before the layers above and below them, and ILU(0) dropped the
    # strong coupling between those layers that their elimination creates: 2.4x the Krylov
    # iterations of a time step and 1.3x those of a steady solve (benchmarks/README.md, issue 11).
    jj, ii = j.ravel(), i.ravel()
    upper, lower = ii < n_wake, ii >= n_wake + n_body
    wake = upper | lower
    layer = np.where(upper, -1 - jj, jj)        # signed: upper far field ... cut ... lower
    column = np.where(lower, (ni - 2) - ii, ii)  # a lower wake cell takes its upper partner's
    cells = cells[np.lexsort((column, layer, ~wake))]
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
                  cap_cells=None, wall_growth=None):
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
        Defaults for the resolution (see ``MEMBRANE_PRESETS``), chosen by a refinement study
        (docs/fluid.md): "paper" (25 920 cells as an O-grid, far field at the paper's 100
        chords) is within 0.5 % of the mesh-converged cl and cd, "quick" (3 456 cells, 100
        chords) within 1 %, "coarse" (2 400 cells, 50 chords) within 1 %. Explicit arguments
        override it. The paper's own mesh (400 wall faces, a 50 um first cell) is 1 % high in
        cl: its first cell is too tall for the 25 um radius of the supports' noses.
    chord, thickness : float
        Membrane chord c and thickness t (m). Defaults 0.03 and 0.05e-3 (the paper's membrane,
        stress free).
    support_length : float, optional
        Flat length (m) of each rigid support's surface next to its cap, on each side.
        Default 2 % of the chord. 0: the supports are the caps alone and the whole flat surface
        between x = 0 and x = chord is membrane (the coupled model's reading: the structure's
        free chord is wetted from pin to pin).
    n_around : int
        Faces on the body (even): ``cap_cells`` on each cap, the rest split evenly between the
        flat sides and clustered towards their ends.
    n_across : int, optional
        Cells from the body to the far field. Give this or ``growth_ratio``.
    first_cell_height : float
        Height of the first cell at the wall (m). A preset's is given for the chord
        ``PRESET_CHORD`` (0.03 m) and scales with ``chord``; an explicit value is taken as is.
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
        Faces on each semicircular cap (even). Default: the preset's, else
        max(6, 2 round(n_around / 50)).
    wall_growth : float, optional
        Largest ratio of neighbouring face lengths on the flat sides, from the cap faces at
        both ends to the uniform middle (raised only when there are too few faces to reach the
        middle spacing). Default: the preset's, else 1.15.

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
    c = positive(chord, "chord")
    p = dict(MEMBRANE_PRESETS[preset]) if preset is not None else {}
    if "first_cell_height" in p:
        p["first_cell_height"] *= c / PRESET_CHORD  # the preset's, at this chord
    for k, v in dict(n_around=n_around, n_across=n_across, first_cell_height=first_cell_height,
                     far_field_chords=far_field_chords, n_wake=n_wake, cap_cells=cap_cells,
                     wall_growth=wall_growth).items():
        if v is not None:
            p[k] = v
    if growth_ratio is not None:
        p["n_across"] = None
    for k in ("n_around", "first_cell_height", "far_field_chords"):
        if p.get(k) is None:
            raise ValueError(f"{k} must be given when preset is None")
    t = positive(thickness, "thickness")
    if t >= c:
        raise ValueError(f"thickness ({t} m) must be smaller than chord ({c} m)")
    r = 0.5 * t
    n_around = integer(p["n_around"], "n_around")
    if n_around % 2:
        raise ValueError(f"n_around must be even, got {n_around}")
    cap_cells = p.get("cap_cells")
    if cap_cells is None:
        cap_cells = max(6, 2 * round(n_around / 50))
    cap_cells = integer(cap_cells, "cap_cells", minimum=2)
    if cap_cells % 2:
        raise ValueError(f"cap_cells must be even, got {cap_cells}")
    if n_around < 2 * cap_cells + 16:
        raise ValueError(f"n_around must be >= 2 cap_cells + 16 = {2 * cap_cells + 16} (8 faces "
                         f"on each flat side at least), got {n_around}")
    h1 = positive(p["first_cell_height"], "first_cell_height")
    wg = finite(p.get("wall_growth", 1.15), "wall_growth")
    if not 1.0 < wg <= 2.0:
        raise ValueError(f"wall_growth must be in (1, 2], got {wg!r}")
    far = positive(p["far_field_chords"], "far_field_chords")
    distance = far * c
    if support_length is None:
        ls = 0.02 * c
    else:
        ls = finite(support_length, "support_length")
        if ls < 0:
            raise ValueError(f"support_length must be >= 0, got {support_length!r}")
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
    a, b, k_support = _wall_stations(c, r, n_around, cap_cells, ls, wg)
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


