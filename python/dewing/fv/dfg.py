"""The DFG 2D-1 benchmark (Schäfer and Turek 1996): steady flow at Re = 20 past a cylinder in a
channel, on unstructured Gmsh triangle meshes.

The geometry: channel 0 <= x <= 2.2 m, 0 <= y <= 0.41 m; cylinder of diameter D = 0.1 m
centred at (0.2, 0.2) m (slightly off the centre line, so that the lift is not zero); parabolic
inflow u = 4 U_max y (H - y) / H^2 with U_max = 0.3 m/s (mean 0.2 m/s); no slip on the channel
walls and the cylinder; the outlet at x = 2.2 m at a fixed pressure. Re = U_mean D / nu = 20.
The drag and lift coefficients use U_mean and D: c = 2 F / (rho U_mean^2 D).
"""

from __future__ import annotations

import os
import tempfile

import numpy as np

from .._validate import positive
from .mesh import Mesh, read_mesh

__all__ = ["DFG_2D1_REFERENCE", "DFG_2D1_GEOMETRY", "dfg_mesh", "dfg_inlet_profile",
           "dfg_solver", "dfg_pressure_difference"]

#: Reference values of DFG 2D-1 (John and Matthies 2001 / Nabh's high-accuracy values, the
#: benchmark's converged numbers): drag and lift coefficients, pressure difference
#: p(0.15, 0.2) - p(0.25, 0.2) (Pa, for rho = 1).
DFG_2D1_REFERENCE = {"cd": 5.57953523384, "cl": 0.010618948146, "delta_p": 0.11752016697}

#: Channel length and height, cylinder centre and diameter (m), the inflow profile's U_max and mean (m/s).
DFG_2D1_GEOMETRY = {"length": 2.2, "height": 0.41, "centre": (0.2, 0.2), "diameter": 0.1,
                    "u_max": 0.3, "u_mean": 0.2}


def dfg_mesh(h: float = 0.02, cylinder_refinement: float = 8.0, quads: bool = False,
             boundary_layer: bool = False, ring: str | None = None, ring_radius: float = 0.1,
             mirror: bool = True, wake_refinement: float = 1.0) -> Mesh:
    """A Gmsh (Frontal-Delaunay) triangle mesh of the DFG 2D-1 channel.

    Element size ``h`` (m) away from the cylinder, ``h / cylinder_refinement`` on it, growing
    linearly with the distance from the cylinder's surface over 0.15 m (1.5 D), and at most
    ``h / wake_refinement`` in the near wake (0.25 <= x <= 1.0; 1: no wake box). The cell
    count is about 3.2 / h^2 with the defaults (h = 0.0085: ~45 000 triangles; 3.7 / h^2 with
    ``mirror=False, cylinder_refinement=5, wake_refinement=1.5``).

    ``mirror`` (default): the channel below the cylinder's centre line (y <= 0.2) is meshed
    and reflected about that line, the reflection's nodes above y = 0.2 + max(D,
    ``ring_radius``) stretched linearly in y to reach the top wall (0.41 instead of 0.4, the
    cells there 1 + 0.01 / (0.2 - max(D, ring_radius)) times taller, 10 % by default): a mesh
    symmetric about the cylinder's centre line but for that stretch. The lift, 0.2 % of the drag, is an antisymmetric quantity: on a triangulation
    without that symmetry its discretisation error has a part of random sign and size that
    changes from one triangulation to the next (standard deviation 1.9 % of cL at 45 000
    cells, mirror=False); on the mirrored mesh the error is smooth in h (docs/fluid.md,
    "DFG 2D-1 on Gmsh triangles"). ``mirror=False``: the whole channel triangulated at once
    (the meshes of sessions 8 and before with ``cylinder_refinement=5, wake_refinement=1.5``).

    ``quads``: recombine into quadrilaterals (Blossom), for comparison. ``boundary_layer``
    (only with ``mirror=False``): quadrilateral layers on the cylinder (Gmsh's BoundaryLayer
    field: first layer h / (2 cylinder_refinement), growth 1.1, 4 h / cylinder_refinement
    thick), the rest triangles; Gmsh's boundary-layer meshes are not reproducible to the cell
    (h = 0.0192: 9 862 or 9 882 cells from one run to the next), the triangle meshes are.
    ``ring``: a structured ring D/2 <= r <= ``ring_radius`` round the cylinder (transfinite
    quarter sectors, the wall spacing h / cylinder_refinement, square cells growing with r),
    of "quads" or "triangles" (each quadrilateral split in two), the rest triangles.
    Groups: "inlet" (x = 0), "outlet" (x = 2.2), "walls" (y = 0
    and 0.41), "cylinder". Needs the gmsh Python package (``pip install gmsh``).
    """
    h = positive(h, "h")
    ref = positive(cylinder_refinement, "cylinder_refinement")
    if not 1.0 <= ref <= 100.0:
        raise ValueError(f"cylinder_refinement must lie in [1, 100], got {cylinder_refinement!r}")
    if not 1e-4 <= h <= 0.2:
        raise ValueError(f"h must lie in [1e-4, 0.2] m, got {h!r}")
    if ring not in (None, "quads", "triangles"):
        raise ValueError(f"ring must be None, 'quads' or 'triangles', got {ring!r}")
    ring_radius = positive(ring_radius, "ring_radius")
    if ring is not None and not 0.06 <= ring_radius <= 0.14:
        raise ValueError(f"ring_radius must lie in [0.06, 0.14] m, got {ring_radius!r}")
    if ring is not None and (quads or boundary_layer):
        raise ValueError("ring excludes quads and boundary_layer")
    if mirror and boundary_layer:
        raise ValueError("mirror excludes boundary_layer (pass mirror=False)")
    wake_ref = positive(wake_refinement, "wake_refinement")
    if not 1.0 <= wake_ref <= 10.0:
        raise ValueError(f"wake_refinement must lie in [1, 10], got {wake_refinement!r}")
    try:
        import gmsh
    except ImportError as e:  # pragma: no cover
        raise ImportError("dewing.fv.dfg_mesh needs gmsh (pip install gmsh)") from e
    g = DFG_2D1_GEOMETRY
    L, H, (xc, yc), D = g["length"], g["height"], g["centre"], g["diameter"]
    top = yc if mirror else H  # the meshed part of the channel: 0 <= y <= top
    initialised = gmsh.isInitialized()
    if not initialised:
        gmsh.initialize(["-noenv"])
    path = None
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.model.add("dfg_2d1")
        if ring is None:
            occ = gmsh.model.occ
            box = occ.addRectangle(0.0, 0.0, 0.0, L, top)
            disk = occ.addDisk(xc, yc, 0.0, D / 2, D / 2)
            out, _ = occ.cut([(2, box)], [(2, disk)])
            occ.synchronize()
            surfaces = [out[0][1]]
            groups = {"inlet": [], "outlet": [], "walls": [], "cylinder": []}
            for _, tag in gmsh.model.getBoundary([(2, surfaces[0])], oriented=False):
                x0, y0, _, x1, y1, _ = gmsh.model.getBoundingBox(1, tag)
                # (gmsh pads bounding boxes by ~1e-7)
                if x1 - x0 < 1e-5 and abs(x0) < 1e-5:
                    groups["inlet"].append(tag)
                elif x1 - x0 < 1e-5:
                    groups["outlet"].append(tag)
                elif y1 - y0 < 1e-5 and mirror and abs(y0 - yc) < 1e-5:
                    pass  # the centre line: interior once reflected
                elif y1 - y0 < 1e-5:
                    groups["walls"].append(tag)
                else:
                    groups["cylinder"].append(tag)
        else:
            surfaces, groups = _ring_geometry(gmsh, h / ref, ring_radius, ring == "quads", mirror)
        f = gmsh.model.mesh.field
        dist = f.add("Distance")
        f.setNumbers(dist, "CurvesList", groups["cylinder"])
        f.setNumber(dist, "Sampling", 400)
        near = f.add("Threshold")
        f.setNumber(near, "InField", dist)
        f.setNumber(near, "SizeMin", h / ref)
        f.setNumber(near, "SizeMax", h)
        f.setNumber(near, "DistMin", 0.0)
        f.setNumber(near, "DistMax", 0.15)
        size = near
        if wake_ref > 1.0:
            wake = f.add("Box")
            f.setNumber(wake, "VIn", h / wake_ref)
            f.setNumber(wake, "VOut", h)
            f.setNumber(wake, "XMin", xc + D / 2)
            f.setNumber(wake, "XMax", 1.0)
            f.setNumber(wake, "YMin", 0.0)
            f.setNumber(wake, "YMax", H)
            size = f.add("Min")
            f.setNumbers(size, "FieldsList", [near, wake])
        f.setAsBackgroundMesh(size)
        if boundary_layer:
            layer = f.add("BoundaryLayer")
            f.setNumbers(layer, "CurvesList", groups["cylinder"])
            f.setNumber(layer, "Size", 0.5 * h / ref)
            f.setNumber(layer, "Ratio", 1.1)
            f.setNumber(layer, "Thickness", 4 * h / ref)
            f.setNumber(layer, "Quads", 1)
            f.setAsBoundaryLayer(layer)
        gmsh.option.setNumber("Mesh.MeshSizeExtendFromBoundary", 0)
        gmsh.option.setNumber("Mesh.MeshSizeFromPoints", 0)
        gmsh.option.setNumber("Mesh.MeshSizeFromCurvature", 0)
        gmsh.option.setNumber("Mesh.Algorithm", 6)  # Frontal-Delaunay
        gmsh.option.setNumber("Mesh.RandomSeed", 1.0)
        if quads:
            gmsh.option.setNumber("Mesh.RecombineAll", 1)
            gmsh.option.setNumber("Mesh.RecombinationAlgorithm", 1)
        gmsh.model.mesh.generate(2)
        if mirror:
            half = _gmsh_cells(gmsh, groups)
        else:
            for name, tags in groups.items():
                gmsh.model.setPhysicalName(1, gmsh.model.addPhysicalGroup(1, tags), name)
            gmsh.model.addPhysicalGroup(2, surfaces)
            gmsh.option.setNumber("Mesh.MshFileVersion", 4.1)
            fd, path = tempfile.mkstemp(suffix=".msh")
            os.close(fd)
            gmsh.write(path)
    finally:
        if initialised:
            gmsh.model.remove()
        else:
            gmsh.finalize()
    if mirror:
        return _mirrored(*half, band=yc + max(D, ring_radius if ring else 0.0))
    try:
        return read_mesh(path)
    finally:
        os.remove(path)


def _gmsh_cells(gmsh, groups):
    """The current Gmsh model's mesh: node coordinates (n, 2), triangles (n, 3), quadrilaterals
    (n, 4) (node indices) and per group its boundary edges (n, 2)."""
    tags, xyz, _ = gmsh.model.mesh.getNodes()
    order = np.argsort(tags)
    tags = tags[order]
    pts = xyz.reshape(-1, 3)[order, :2]

    def index(t):
        return np.searchsorted(tags, np.asarray(t))

    cells = {3: [], 4: []}
    types, _, nodes = gmsh.model.mesh.getElements(2)
    for t, nd in zip(types, nodes):
        k = {2: 3, 3: 4}[int(t)]
        cells[k].append(index(nd).reshape(-1, k))
    edges = {}
    for name, curves in groups.items():
        e = []
        for c in curves:
            types, _, nodes = gmsh.model.mesh.getElements(1, c)
            e += [index(nd).reshape(-1, 2) for nd in nodes]
        edges[name] = np.concatenate(e)
    tri = np.concatenate(cells[3]) if cells[3] else np.zeros((0, 3), int)
    quad = np.concatenate(cells[4]) if cells[4] else np.zeros((0, 4), int)
    return pts, tri, quad, edges


def _mirrored(pts, tri, quad, edges, band):
    """The mesh of the lower half channel (0 <= y <= 0.2) reflected about the cylinder's centre
    line y = 0.2, the reflected nodes above y = ``band`` then stretched in y, linearly, to
    reach the channel's top wall at 0.41 instead of 0.4 (the cells there 1 + 0.01 / (0.4 -
    band) times taller): a Mesh through read_mesh's path."""
    import meshio

    from .mesh import _mesh_of

    g = DFG_2D1_GEOMETRY
    H, yc = g["height"], g["centre"][1]
    n = len(pts)
    on = np.abs(pts[:, 1] - yc) < 1e-9
    image = np.where(on, np.arange(n), 0)
    image[~on] = n + np.arange(np.count_nonzero(~on))
    up = pts[~on] * [1.0, -1.0] + [0.0, 2 * yc]
    y = up[:, 1]
    up[:, 1] = np.where(y > band, band + (y - band) * (H - band) / (2 * yc - band), y)
    nodes = np.concatenate([pts, up])
    # counter-clockwise: the reflection reverses the orientation
    tris = np.concatenate([tri, image[tri][:, ::-1]])
    quads = np.concatenate([quad, image[quad][:, ::-1]])
    blocks, phys, field = [], [], {}
    for t, v in (("triangle", tris), ("quad", quads)):
        if len(v):
            blocks.append((t, v))
            phys.append(np.zeros(len(v), np.int64))
    for k, (name, e) in enumerate(edges.items()):
        blocks.append(("line", np.concatenate([e, image[e]])))
        phys.append(np.full(2 * len(e), k + 1))
        field[name] = np.array([k + 1, 1])
    m = meshio.Mesh(np.column_stack([nodes, np.zeros(len(nodes))]), blocks,
                    cell_data={"gmsh:physical": phys}, field_data=field)
    return _mesh_of(m, 0.95)


def _ring_geometry(gmsh, spacing, radius, recombine, half):
    """The channel in Gmsh's built-in kernel with a structured ring D/2 <= r <= ``radius``
    round the cylinder: transfinite quarter sectors of n_theta / 4 cells along the wall (the
    wall spacing about ``spacing``) and n_r layers whose thickness grows in proportion to r
    (geometric ratio exp(2 pi / n_theta): square cells, dr = r dtheta), quadrilaterals if
    ``recombine``, else each split into two triangles (alternating diagonals); ``half``: only
    the channel below the centre line y = 0.2 (two sectors). Returns the surfaces and the
    boundary groups' curves."""
    g = DFG_2D1_GEOMETRY
    L, H, (xc, yc), r0 = g["length"], g["height"], g["centre"], g["diameter"] / 2
    geo = gmsh.model.geo
    quarter = max(2, round(2 * np.pi * r0 / spacing / 4))
    dtheta = 2 * np.pi / (4 * quarter)
    layers = max(1, round(np.log(radius / r0) / dtheta))
    growth = (radius / r0) ** (1.0 / layers)
    angles = np.pi * (np.array([1.0, 1.5, 2.0]) if half else np.arange(4) / 2)
    n_sectors = 2 if half else 4
    centre = geo.addPoint(xc, yc, 0.0)
    inner = [geo.addPoint(xc + r0 * np.cos(a), yc + r0 * np.sin(a), 0.0) for a in angles]
    outer = [geo.addPoint(xc + radius * np.cos(a), yc + radius * np.sin(a), 0.0) for a in angles]
    n = len(angles)
    arcs_in = [geo.addCircleArc(inner[i], centre, inner[(i + 1) % n]) for i in range(n_sectors)]
    arcs_out = [geo.addCircleArc(outer[i], centre, outer[(i + 1) % n]) for i in range(n_sectors)]
    spokes = [geo.addLine(inner[i], outer[i]) for i in range(n)]
    sectors = []
    for i in range(n_sectors):
        loop = geo.addCurveLoop([spokes[i], arcs_out[i], -spokes[(i + 1) % n], -arcs_in[i]])
        sectors.append(geo.addPlaneSurface([loop]))
    if half:
        corners = [geo.addPoint(0.0, 0.0, 0.0), geo.addPoint(L, 0.0, 0.0),
                   geo.addPoint(L, yc, 0.0), geo.addPoint(0.0, yc, 0.0)]
        bottom = geo.addLine(corners[0], corners[1])
        outlet = geo.addLine(corners[1], corners[2])
        right = geo.addLine(corners[2], outer[2])
        left = geo.addLine(outer[0], corners[3])
        inlet = geo.addLine(corners[3], corners[0])
        loop = geo.addCurveLoop([bottom, outlet, right, -arcs_out[1], -arcs_out[0], left, inlet])
        channel = geo.addPlaneSurface([loop])
        walls = [bottom]
    else:
        corners = [geo.addPoint(0.0, 0.0, 0.0), geo.addPoint(L, 0.0, 0.0),
                   geo.addPoint(L, H, 0.0), geo.addPoint(0.0, H, 0.0)]
        bottom, outlet, top, inlet = (geo.addLine(corners[i], corners[(i + 1) % 4])
                                      for i in range(4))
        box = geo.addCurveLoop([bottom, outlet, top, inlet])
        channel = geo.addPlaneSurface([box, geo.addCurveLoop(arcs_out)])
        walls = [bottom, top]
    for c in arcs_in + arcs_out:
        geo.mesh.setTransfiniteCurve(c, quarter + 1)
    for c in spokes:
        geo.mesh.setTransfiniteCurve(c, layers + 1, "Progression", growth)
    for s in sectors:
        geo.mesh.setTransfiniteSurface(s, "Left" if recombine else "AlternateLeft")
        if recombine:
            geo.mesh.setRecombine(2, s)
    geo.synchronize()
    return sectors + [channel], {"inlet": [inlet], "outlet": [outlet], "walls": walls,
                                 "cylinder": arcs_in}


def dfg_inlet_profile(mesh: Mesh) -> np.ndarray:
    """The parabolic inflow velocity (u, v) on the faces of the mesh's "inlet" group."""
    g = DFG_2D1_GEOMETRY
    y = mesh.face_geometry("inlet")["centre"][:, 1]
    H = g["height"]
    u = 4.0 * g["u_max"] * y * (H - y) / H**2
    return np.column_stack([u, np.zeros_like(u)])


def dfg_solver(mesh: Mesh, mach: float = 0.01):
    """The benchmark's flow on a mesh of :func:`dfg_mesh`: a ``FlowSolver`` at Re 20 (mean
    inflow 0.2 m/s, D = 0.1 m, the coefficients' scales), Mach number ``mach`` (default 0.01:
    incompressible to O(M^2)), the parabolic inflow on "inlet", a pressure outlet, no slip on
    "walls" and "cylinder", the loads on the cylinder. Not yet solved."""
    from .conditions import FlowConditions
    from .solver import FlowSolver

    g = DFG_2D1_GEOMETRY
    cond = FlowConditions(reynolds=20, velocity=g["u_mean"], chord=g["diameter"],
                          alpha_deg=0.0, mach=mach)
    s = FlowSolver(mesh, cond, {"inlet": "velocity_inlet", "outlet": "pressure_outlet",
                                "walls": "wall", "cylinder": "wall"}, load_walls=["cylinder"])
    s.set_inlet_velocity("inlet", dfg_inlet_profile(mesh))
    return s


def dfg_pressure_difference(solver, group: str = "cylinder") -> float:
    """The benchmark's third quantity, p(0.15, 0.2) - p(0.25, 0.2) (Pa): the pressure at the
    cylinder's front point minus that at its back point.

    The wall pressures of the faces of ``group`` (``FlowSolver.surface``: the interior state
    reconstructed to each face centre), interpolated linearly in the polar angle about the
    cylinder's centre to the angles pi and 0. ``DFG_2D1_REFERENCE["delta_p"]`` is for
    rho = 1 kg/m^3: compare the result divided by the free-stream density.
    """
    g = DFG_2D1_GEOMETRY
    xc, yc = g["centre"]
    surf = solver.surface(group)
    theta = np.arctan2(surf.centre[:, 1] - yc, surf.centre[:, 0] - xc)
    order = np.argsort(theta)
    theta, p = theta[order], surf.pressure[order]

    def at(angle):
        return np.interp(angle, theta, p, period=2 * np.pi)

    return float(at(np.pi) - at(0.0))
