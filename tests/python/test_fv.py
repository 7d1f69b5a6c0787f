"""dewing.fv: the user API of the flow solver (validation, meshes, outputs, time stepping)."""

import math
import time

import numpy as np
import pytest

import dewing
from dewing import fv


def square_mesh(n=4, distortion=0.0, seed=0):
    """n x n unit square of quads with groups left/right/bottom/top."""
    rng = np.random.default_rng(seed)
    x = np.array([[i / n, j / n] for j in range(n + 1) for i in range(n + 1)])
    interior = (x[:, 0] > 0) & (x[:, 0] < 1) & (x[:, 1] > 0) & (x[:, 1] < 1)
    x[interior] += distortion / n * rng.uniform(-1, 1, (interior.sum(), 2))

    def nid(i, j):
        return j * (n + 1) + i

    cells = [[nid(i, j), nid(i + 1, j), nid(i + 1, j + 1), nid(i, j + 1)]
             for j in range(n) for i in range(n)]
    b = {"bottom": [(nid(i, 0), nid(i + 1, 0)) for i in range(n)],
         "top": [(nid(i, n), nid(i + 1, n)) for i in range(n)],
         "left": [(nid(0, j), nid(0, j + 1)) for j in range(n)],
         "right": [(nid(n, j), nid(n, j + 1)) for j in range(n)]}
    return fv.Mesh(x, cells, b)


def test_flow_conditions_derived_quantities():
    c = dewing.FlowConditions(reynolds=2500, velocity=1.445, chord=0.03, alpha_deg=4.0)
    assert c.viscosity == pytest.approx(1.225 * 1.445 * 0.03 / 2500, rel=1e-15)
    assert c.mach_number == pytest.approx(1.445 / math.sqrt(1.4 * 287.05 * 288.15), rel=1e-15)
    assert c.mach_number == pytest.approx(0.0042, abs=1e-4)  # the paper's M ~ 0.004
    m = dewing.FlowConditions(reynolds=40, velocity=2.0, chord=1.0, alpha_deg=0.0, mach=0.01)
    assert m.speed_of_sound == pytest.approx(200.0, rel=1e-14)
    assert m.mach_number == pytest.approx(0.01, rel=1e-14)


@pytest.mark.parametrize("kw, word", [
    (dict(reynolds=0.0), "reynolds"), (dict(reynolds=-5.0), "reynolds"),
    (dict(velocity=float("nan")), "velocity"), (dict(alpha_deg=float("nan")), "alpha_deg"),
    (dict(mach=1.5), "mach"),
])
def test_flow_conditions_reject_bad_input(kw, word):
    args = dict(reynolds=40.0, velocity=1.0, chord=1.0, alpha_deg=0.0)
    args.update(kw)
    with pytest.raises(ValueError, match=word):
        dewing.FlowConditions(**args)


def test_mesh_rejects_inverted_cell_and_nan():
    x = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=float)
    b = {"all": [(0, 1), (1, 2), (2, 3), (3, 0)]}
    fv.Mesh(x, [[0, 1, 2, 3]], b)
    with pytest.raises(ValueError, match="inverted"):
        fv.Mesh(x, [[0, 3, 2, 1]], b)
    x[2, 0] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        fv.Mesh(x, [[0, 1, 2, 3]], b)


def test_solver_rejects_unknown_and_missing_boundary_names():
    mesh = square_mesh()
    cond = dewing.FlowConditions(reynolds=100, velocity=1.0, chord=1.0, alpha_deg=0.0)
    good = {g: "far_field" for g in mesh.groups}
    with pytest.raises(ValueError, match="wing"):
        dewing.FlowSolver(mesh, cond, {**good, "wing": "wall"})
    with pytest.raises(ValueError, match="left"):
        dewing.FlowSolver(mesh, cond, {g: "far_field" for g in mesh.groups if g != "left"})
    with pytest.raises(ValueError, match="slip"):
        dewing.FlowSolver(mesh, cond, {**good, "top": "slip"})
    s = dewing.FlowSolver(mesh, cond, good)
    with pytest.raises(ValueError, match="NaN"):
        s.state = np.full((mesh.n_cells, 4), np.nan)


def test_uniform_flow_stays_uniform_on_moving_mesh_through_python():
    """GCL through the user API: BDF2 steps with the mesh moved arbitrarily."""
    mesh = square_mesh(8, distortion=0.3, seed=2)
    cond = dewing.FlowConditions(reynolds=50, velocity=3.0, chord=1.0, alpha_deg=20.0, mach=0.05)
    s = dewing.FlowSolver(mesh, cond, {g: "far_field" for g in mesh.groups})
    x0 = mesh.nodes
    bump = (x0[:, 0] * (1 - x0[:, 0]) * x0[:, 1] * (1 - x0[:, 1]))[:, None]

    def nodes(t):
        return x0 + 2.0 * bump * np.stack([np.sin(7 * t + x0[:, 1]), np.cos(5 * t + x0[:, 0])], axis=1)

    h = s.run(0.05, 0.01, nodes=nodes)
    w = s.state
    assert len(h.time) == 5
    w0 = cond.free_stream_state()
    # Round-off relative to the dynamic pressure and the speed.
    assert np.max(np.abs(w[:, 0])) / cond.dynamic_pressure < 1e-9
    assert np.max(np.abs(w[:, 1:3] - w0[1:3])) / cond.velocity < 1e-10
    assert not np.allclose(s.mesh.nodes, x0)


def _manufactured_in_time_error(dt, moving):
    """Max error (scaled by q, V, V^2/c_p) at t = 0.8 of a spatially uniform manufactured
    solution W(t) driven by the source S = V dQ/dt, with the outer states held at W(t): the
    fluxes cancel (free-stream preservation, GCL on the moving mesh) and what remains is the
    time integration of the full discrete system, against the exact W."""
    mesh = square_mesh(6, distortion=0.3, seed=4)
    cond = dewing.FlowConditions(reynolds=50, velocity=1.0, chord=1.0, alpha_deg=0.0, mach=0.05)
    s = dewing.FlowSolver(mesh, cond, {g: "free_stream" for g in mesh.groups})
    w_inf, q, v = cond.free_stream_state(), cond.dynamic_pressure, cond.velocity
    om = 2 * np.pi / 0.8
    cp = s.gas.cp()

    def exact(t):
        return w_inf + np.array([0.3 * q * np.sin(om * t), 0.2 * v * np.sin(om * t),
                                 0.1 * v * (np.cos(om * t) - 1), 5 * v * v / cp * np.sin(om * t)])

    conservative = s.gas.conservative

    x0 = mesh.nodes
    bump = (x0[:, 0] * (1 - x0[:, 0]) * x0[:, 1] * (1 - x0[:, 1]))[:, None]

    def nodes(t):
        return x0 + (1.5 * bump * np.array([[np.sin(3 * t), np.cos(2 * t) - 1]])
                     if moving else 0.0)

    def volumes(x):
        c = np.array(mesh.cells)
        px, py = x[c, 0], x[c, 1]
        return 0.5 * np.sum(px * np.roll(py, -1, 1) - np.roll(px, -1, 1) * py, axis=1)

    s.state = np.tile(exact(0.0), (mesh.n_cells, 1))
    for k in range(int(round(0.8 / dt))):
        t1 = (k + 1) * dt
        h = 1e-5 / om
        dq = (conservative(exact(t1 + h)) - conservative(exact(t1 - h))) / (2 * h)
        s.set_source(np.outer(volumes(nodes(t1)), dq))
        for g in mesh.groups:
            s.set_boundary_state(g, exact(t1))
        s.step(dt, nodes=nodes(t1) if moving else None, tolerance=1e-11,
                  residual_tolerance=1e-14, absolute_tolerance=1e-30)
    scale = np.array([q, v, v, v * v / cp])
    return np.max(np.abs(s.state - exact(0.8)) / scale)


@pytest.mark.parametrize("moving", [False, True])
def test_bdf2_order_against_a_manufactured_solution_in_time(moving):
    """BDF2 (BDF1 first step) is second order in time against an exact solution, on a fixed
    and on a moving mesh. Errors at dt = 0.1, 0.05, 0.025 (8 to 32 steps a period); the
    observed orders are asserted > 1.8 (measured: 1.95, 2.14 fixed; 1.93, 2.12 moving)."""
    e = [_manufactured_in_time_error(dt, moving) for dt in (0.1, 0.05, 0.025)]
    orders = np.log2(np.array(e[:-1]) / np.array(e[1:]))
    print(f"moving={moving}: errors {e}, orders {orders}")
    assert np.all(orders > 1.8), (e, orders)
    # 32 steps a period: BDF2's error is a few % of the amplitudes (5 V^2/c_p in T, the largest).
    assert e[-1] < 0.1


def test_divergence_raises_convergence_error_with_step_and_residual():
    mesh = fv.cylinder_mesh(1.0, 16, 8, 10.0)
    cond = dewing.FlowConditions(reynolds=40, velocity=1.0, chord=1.0, alpha_deg=0.0, mach=0.1)
    s = dewing.FlowSolver(mesh, cond, {"wall": "wall", "far_field": "far_field"})
    with pytest.raises(dewing.ConvergenceError, match=r"step 0.*residual"):
        s.solve_steady(max_iterations=2)


@pytest.mark.parametrize("kw, word", [
    ({"multigrid_cycle": "F"}, "multigrid_cycle"),
    ({"multigrid_strength": 1.0}, "multigrid_strength"),
    ({"multigrid_strength": -0.1}, "multigrid_strength"),
    ({"cfl_growth": 1.0}, "cfl_growth"),
    ({"multigrid_levels": 0}, "multigrid_levels"),
    ({"jacobian_product": "exact"}, "jacobian_product"),
    ({"linear_restart": 0}, "linear_restart"),
    ({"linear_max_iterations": 2.5}, "linear_max_iterations"),
])
def test_solver_options_are_checked_and_named(kw, word):
    mesh = fv.cylinder_mesh(1.0, 16, 8, 10.0)
    cond = dewing.FlowConditions(reynolds=40, velocity=1.0, chord=1.0, alpha_deg=0.0, mach=0.1)
    s = dewing.FlowSolver(mesh, cond, {"wall": "wall", "far_field": "far_field"})
    with pytest.raises(ValueError, match=word):
        s.solve_steady(**kw)
    if word not in ("cfl_growth", "linear_restart", "linear_max_iterations"):  # steady only
        with pytest.raises(ValueError, match=word):
            s.step(0.1, **kw)
    assert s.time == 0.0


def _stadium_distance(p, chord=0.03, thickness=0.05e-3):
    """Distance (m) of points (n, 2) from the stadium body (outside it)."""
    xs = np.clip(p[:, 0], 0.0, chord)
    return np.hypot(p[:, 0] - xs, p[:, 1]) - 0.5 * thickness


def _wall_cells(mesh, group):
    """For each face of a group, in order: its two nodes and the two other nodes of its cell."""
    from scipy.spatial import cKDTree

    x = mesh.nodes
    cells = [c for c in mesh.cells]
    pairs, others = [], []
    for c in cells:
        for k in range(4):
            a, b = c[k], c[(k + 1) % 4]
            pairs.append((a, b))
            others.append((c[(k + 2) % 4], c[(k + 3) % 4]))
    pairs, others = np.array(pairs), np.array(others)
    mid = 0.5 * (x[pairs[:, 0]] + x[pairs[:, 1]])
    dist, idx = cKDTree(mid).query(mesh.face_geometry(group)["centre"])
    assert np.all(dist < 1e-12)
    return pairs[idx], others[idx]


MEMBRANE = dict(chord=0.03, thickness=0.05e-3)


@pytest.mark.parametrize("topology", ["o", "c"])
def test_membrane_mesh_geometry(topology):
    """The paper's body (flat membrane between semicircular supports) and its grid, measured."""
    c, t = MEMBRANE["chord"], MEMBRANE["thickness"]
    r = t / 2
    # 96 faces round the body, so that the polygon's segments stay small against the area
    # (the presets are checked in test_membrane_mesh_presets_have_the_documented_cells_...).
    preset = dict(n_around=96, cap_cells=6, n_across=40, first_cell_height=300e-6,
                  far_field_chords=20.0, n_wake=32)
    m = fv.membrane_mesh(None, topology=topology, **preset)
    n_around, n_across, h1 = preset["n_around"], preset["n_across"], preset["first_cell_height"]
    far = preset["far_field_chords"] * c
    cap_cells = preset["cap_cells"]
    n_wake = preset["n_wake"] if topology == "c" else 0
    assert m.groups == ["upper", "lower", "leading_edge", "trailing_edge", "far_field"]
    assert m.n_cells == (n_around + 2 * n_wake) * n_across
    walls = ["upper", "lower", "leading_edge", "trailing_edge"]
    geo = {g: m.face_geometry(g) for g in m.groups}
    assert sum(len(geo[g]["length"]) for g in walls) == n_around

    # Counter-clockwise, valid cells: positive signed areas summing to the exact area between
    # body and far field, up to the polygon's cut-off circular segments (chord L of a circle
    # of radius rho: L^3 / (12 rho)) on the caps and the round parts of the far field.
    assert np.all(m.volumes > 0)
    cap = np.concatenate([geo[g]["length"][np.abs(geo[g]["centre"][:, 1]) < r * (1 - 1e-9)]
                          for g in ("leading_edge", "trailing_edge")])
    assert len(cap) == 2 * cap_cells  # several faces on each semicircular support
    R = r + far
    if topology == "o":
        exact = (2 * c * R + np.pi * R**2) - (2 * c * r + np.pi * r**2)
    else:  # the body's offset joined to the strip |y| <= D along the wake, up to the exit
        overlap = far * np.sqrt(R**2 - far**2) + R**2 * np.arcsin(far / R)
        exact = (2 * c * R + np.pi * R**2) + 2 * far * R - overlap - (2 * c * r + np.pi * r**2)
    segments = np.sum(cap**3) / (12 * r) + np.sum(geo["far_field"]["length"] ** 3) / (12 * R)
    assert abs(m.volumes.sum() - exact) <= segments + 1e-12 * exact
    assert segments < 5e-3 * exact  # so the area is checked to 0.5 % (0.4 % O, 0.1 % C)

    # Perimeter 2 c + pi t of the stadium, short by the caps' polygon: each cap face, a chord L
    # of the radius-r circle, cuts off its arc 2 r asin(L / 2r) (about L^3 / (24 r^2) longer).
    perimeter = sum(geo[g]["length"].sum() for g in walls)
    arcs = np.sum(2 * r * np.arcsin(cap / (2 * r)) - cap)
    assert 2 * c + np.pi * t - perimeter == pytest.approx(arcs, rel=1e-6)
    assert arcs / (2 * c + np.pi * t) < 1e-4

    # Quality: the measured worst skewness is 0.43 (O) and 0.70 (C, the two cells at the
    # trailing-edge tip, where the wake cut meets the cap at 90 degrees); every cell convex.
    assert m.skewness.max() < (0.45 if topology == "o" else 0.75)
    x = m.nodes
    quad = x[np.array(m.cells)]
    e = np.roll(quad, -1, axis=1) - quad
    turn = e[..., 0] * np.roll(e[..., 1], -1, axis=1) - e[..., 1] * np.roll(e[..., 0], -1, axis=1)
    assert np.all(turn > 0)

    # First cells: exactly first_cell_height tall and orthogonal to the wall (round-off only),
    # on the membrane and on the leading-edge support; all wall nodes on the body.
    for g in ("upper", "lower", "leading_edge") + (("trailing_edge",) if topology == "o" else ()):
        on, off = _wall_cells(m, g)
        assert np.all(np.abs(_stadium_distance(x[on.ravel()])) < 1e-12)
        assert np.allclose(_stadium_distance(x[off.ravel()]), h1, rtol=1e-9, atol=0)
        w = x[on[:, 0]]
        line = x[off[:, 1]] - w                     # from a wall node to its node across
        n = w - np.stack([np.clip(w[:, 0], 0, c), 0 * w[:, 0]], axis=1)  # the wall normal, r long
        cosine = np.einsum("ij,ij->i", line, n) / np.linalg.norm(line, axis=1) / r
        assert np.all(cosine > 1 - 1e-9), (g, cosine.min())

    # Far field at far_field_chords chords from the body (and the cut, for the C-grid).
    dist = _stadium_distance(x)
    if topology == "c":  # distance from body and cut together
        cut_x = np.clip(x[:, 0], c + r, c + r + far)
        dist = np.minimum(dist, np.hypot(x[:, 0] - cut_x, x[:, 1]))
    assert dist.max() == pytest.approx(far, rel=1e-12)
    if topology == "o":
        assert np.sum(dist > far * (1 - 1e-9)) == n_around
    else:
        # Exit plane at c + r + D; outer C at distance D from body and cut; the cut conformal:
        # its nodes are shared by the cells above and below (Mesh rejects hanging edges).
        assert x[:, 0].max() == pytest.approx(c + r + far, rel=1e-12)
        assert len(geo["far_field"]["length"]) == n_around + 2 * n_wake + 2 * n_across
        cut = np.where((np.abs(x[:, 1]) < 1e-15) & (x[:, 0] > c + r * (1 + 1e-9)))[0]
        assert len(cut) == n_wake
        above = {n for cell in m.cells for n in cell if x[cell, 1].max() > 0} & set(cut)
        below = {n for cell in m.cells for n in cell if x[cell, 1].min() < 0} & set(cut)
        assert above == below == set(cut)

    # Groups: membrane faces ordered from leading to trailing edge along the chord (the
    # coupling relies on it); normals into the body; supports cover 2 % of the chord a side.
    for g, side in (("upper", 1), ("lower", -1)):
        xc = geo[g]["centre"][:, 0]
        assert np.all(np.diff(xc) > 0)
        assert np.all(np.sign(geo[g]["centre"][:, 1]) == side)
        assert np.all(geo[g]["normal"][:, 1] * side < -0.999999)
        assert geo[g]["length"].sum() == pytest.approx(c - 2 * 0.02 * c, rel=1e-12)
    for g in ("leading_edge", "trailing_edge"):
        flat = np.abs(geo[g]["centre"][:, 1]) > r * (1 - 1e-9)
        assert geo[g]["length"][flat].sum() == pytest.approx(2 * 0.02 * c, rel=1e-12)


# The presets chosen by the refinement study (docs/fluid.md, "Mesh presets"): cells of the O-
# and C-grids, and the measured max skewness (O / C) each must stay below (+0.01).
PRESET_CELLS = {"paper": (25920, 36288), "quick": (3456, 5184), "coarse": (2400, 3600)}
PRESET_SKEWNESS = {"paper": (0.44, 0.58), "quick": (0.48, 0.61), "coarse": (0.48, 0.61)}


@pytest.mark.parametrize("preset", sorted(PRESET_CELLS))
def test_membrane_mesh_presets_have_the_documented_cells_and_quality(preset):
    p = fv.MEMBRANE_PRESETS[preset]
    for k, topology in enumerate(("o", "c")):
        for support_length in (None, 0.0):  # the default supports and the coupled model's
            m = fv.membrane_mesh(preset, topology=topology, support_length=support_length)
            assert m.n_cells == PRESET_CELLS[preset][k]
            assert m.skewness.max() < PRESET_SKEWNESS[preset][k]
            walls = [m.face_geometry(g) for g in ("upper", "lower", "leading_edge",
                                                  "trailing_edge")]
            assert sum(len(w["length"]) for w in walls) == p["n_around"]
            le = m.face_geometry("leading_edge")
            assert np.sum(le["centre"][:, 0] < 0) == p["cap_cells"]
    # The flat-side faces grow from the caps' face length by at most wall_growth to a uniform
    # middle, or (too few faces to reach it: quick) by one larger ratio all the way.
    m = fv.membrane_mesh(preset, support_length=0.0)
    length = m.face_geometry("upper")["length"]
    cap = np.pi * 0.025e-3 / p["cap_cells"]
    assert length[0] == pytest.approx(cap, rel=1e-9)
    half = length[: len(length) // 2]
    ratio = half[1:] / half[:-1]
    assert np.all(ratio >= 1 - 1e-9)
    if ratio.max() > p["wall_growth"] * (1 + 1e-9):
        assert np.ptp(ratio) < 1e-6 * ratio.max()


def test_membrane_mesh_presets_and_options():
    # The benchmark's ~20k-cell mesh.
    assert fv.membrane_mesh("quick", n_around=256, n_across=80).n_cells == 256 * 80
    # growth_ratio instead of n_across: the count follows, the ratio is matched to 1 %.
    m = fv.membrane_mesh(None, n_around=64, first_cell_height=1e-4, far_field_chords=10.0,
                         growth_ratio=1.3)
    d = np.unique(np.round(_stadium_distance(m.nodes), 12))
    ratio = np.diff(d)[1:] / np.diff(d)[:-1]
    assert np.allclose(ratio, 1.3, rtol=0.01)
    assert m.n_cells == 64 * (len(d) - 1)
    # Other bodies and supports.
    m = fv.membrane_mesh("coarse", chord=0.1, thickness=1e-3, support_length=5e-3, cap_cells=8,
                         topology="c", n_wake=20)
    le = m.face_geometry("leading_edge")
    assert np.sum(le["centre"][:, 0] < 0) == 8
    assert m.face_geometry("upper")["length"].sum() == pytest.approx(0.1 - 2 * 5e-3, rel=1e-12)


@pytest.mark.parametrize("kw, word", [
    (dict(preset="huge"), "preset"), (dict(topology="h"), "topology"),
    (dict(n_around=97), "n_around"), (dict(n_around=20), "n_around"),
    (dict(n_across=1), "n_across"), (dict(first_cell_height=0.0), "first_cell_height"),
    (dict(first_cell_height=0.1), "first_cell_height"),
    (dict(growth_ratio=1.0), "growth_ratio"), (dict(far_field_chords=-1.0), "far_field_chords"),
    (dict(chord=0.0), "chord"), (dict(thickness=0.05), "thickness"),
    (dict(cap_cells=5), "cap_cells"), (dict(support_length=0.02), "support_length"),
    (dict(topology="c", n_wake=1), "n_wake"),
])
def test_membrane_mesh_rejects_bad_input(kw, word):
    kw = {"preset": "coarse", **kw}
    with pytest.raises(ValueError, match=word):
        fv.membrane_mesh(kw.pop("preset"), **kw)


def test_read_gmsh_mesh(tmp_path):
    pytest.importorskip("meshio")
    msh = tmp_path / "square.msh"
    msh.write_text("""$MeshFormat
2.2 0 8
$EndMeshFormat
$PhysicalNames
3
1 1 "wall"
1 2 "outer"
2 3 "fluid"
$EndPhysicalNames
$Nodes
5
1 0 0 0
2 1 0 0
3 1 1 0
4 0 1 0
5 0.5 0.5 0
$EndNodes
$Elements
8
1 1 2 1 1 1 2
2 1 2 2 2 2 3
3 1 2 2 2 3 4
4 1 2 2 2 4 1
5 2 2 3 1 1 2 5
6 2 2 3 1 2 3 5
7 2 2 3 1 3 4 5
8 2 2 3 1 4 1 5
$EndElements
""")
    m = fv.read_mesh(str(msh))
    assert m.n_cells == 4
    assert set(m.groups) == {"wall", "outer"}
    assert np.isclose(m.volumes.sum(), 1.0, rtol=1e-14)
    cond = dewing.FlowConditions(reynolds=10, velocity=1.0, chord=1.0, alpha_deg=0.0)
    with pytest.raises(ValueError, match="fluid"):
        dewing.FlowSolver(m, cond, {"wall": "wall", "outer": "far_field", "fluid": "wall"})


def test_channel_inlet_outlet_symmetry_gives_uniform_flow_and_vtk(tmp_path):
    """Inlet, outlet and symmetry planes around a uniform flow keep it uniform (exact)."""
    mesh = square_mesh(6, distortion=0.2, seed=4)
    cond = dewing.FlowConditions(reynolds=100, velocity=2.0, chord=1.0, alpha_deg=0.0, mach=0.02)
    s = dewing.FlowSolver(mesh, cond, {"left": "velocity_inlet", "right": "pressure_outlet",
                                       "bottom": "symmetry", "top": "symmetry"})
    assert s.residual_norm() < 1e-13
    # Written and read back (meshio): the nodes, the cells and every field, per cell.
    import meshio

    w = s.state
    for suffix in (".vtk", ".vtu"):
        path = tmp_path / f"flow{suffix}"
        s.write_vtk(path)
        back = meshio.read(path)
        np.testing.assert_array_equal(back.points[:, :2], mesh.nodes)
        order = np.concatenate(back.cell_data["cell_index"]).astype(int)
        np.testing.assert_array_equal(np.sort(order), np.arange(mesh.n_cells))
        cells = np.concatenate([b.data for b in back.cells])
        np.testing.assert_array_equal(cells, np.array(mesh.cells)[order])
        field = {k: np.concatenate(v) for k, v in back.cell_data.items()}
        np.testing.assert_array_equal(field["pressure_gauge"], w[order, 0])
        np.testing.assert_array_equal(field["velocity"][:, :2], w[order, 1:3])
        np.testing.assert_array_equal(field["temperature"], w[order, 3])
        rho = (cond.pressure + w[order, 0]) / (fv.GAS_CONSTANT * w[order, 3])
        np.testing.assert_allclose(field["density"], rho, rtol=1e-14)
        np.testing.assert_allclose(field["mach"], 2.0 / cond.speed_of_sound, rtol=1e-12)
    # A failed write leaves the earlier file in place.
    good = path.read_bytes()
    with pytest.raises(ValueError, match="suffix|vtk"):
        s.write_vtk(tmp_path / "flow.txt")
    assert path.read_bytes() == good


def test_sliding_wall_at_free_stream_speed_keeps_uniform_flow_exact():
    """A no-slip wall moving with the flow exerts no shear: uniform flow is then the exact
    discrete solution (the wall-velocity data reaches the fluxes); a still wall is not."""
    mesh = square_mesh(6, distortion=0.2, seed=7)
    cond = dewing.FlowConditions(reynolds=100, velocity=2.0, chord=1.0, alpha_deg=0.0, mach=0.02)
    bcs = {"left": "velocity_inlet", "right": "pressure_outlet", "bottom": "wall",
           "top": "symmetry"}
    s = dewing.FlowSolver(mesh, cond, bcs)
    assert s.residual_norm() > 1e-3  # still wall: a boundary layer must grow
    s.set_wall_velocity("bottom", [2.0, 0.0])
    assert s.residual_norm() < 1e-13
    with pytest.raises(ValueError, match="not a wall"):
        s.set_wall_velocity("top", [1.0, 0.0])
    with pytest.raises(ValueError, match="NaN"):
        s.set_wall_velocity("bottom", [np.nan, 0.0])


def _printed_with_1_and_2_threads(code):
    """What ``code`` prints when run in a fresh interpreter with 1 and with 2 OpenMP threads."""
    import os
    import subprocess
    import sys

    out = []
    for n in ("1", "2"):
        env = dict(os.environ, OMP_NUM_THREADS=n)
        out.append(subprocess.run([sys.executable, "-c", code], env=env, check=True,
                                  capture_output=True, text=True).stdout.split())
    return out


def test_one_and_two_threads_give_the_same_flow():
    code = ("import dewing;"
            "m=dewing.fv.cylinder_mesh(1.0,32,16,15.0);"
            "c=dewing.FlowConditions(reynolds=40,velocity=1.0,chord=1.0,alpha_deg=3.0,mach=0.05);"
            "s=dewing.FlowSolver(m,c,{'wall':'wall','far_field':'far_field'});"
            "r=s.solve_steady(tolerance=1e-6);print(repr(r.cd),repr(r.cl),r.iterations)")
    out = _printed_with_1_and_2_threads(code)
    # Face fluxes are gathered per cell in a fixed order, so the sums do not depend on the
    # thread count: the results agree to the last bit.
    assert out[0] == out[1]


def test_time_steps_are_thread_independent():
    """The multigrid V-cycle of a time step (parallel smoother partitions, parallel products
    above 2000 rows) gives the same flow with 1 and 2 threads, to the last bit."""
    code = ("import dewing;"
            "m=dewing.fv.cylinder_mesh(1.0,64,40,15.0);"
            "c=dewing.FlowConditions(reynolds=100,velocity=1.0,chord=1.0,alpha_deg=3.0,mach=0.05);"
            "s=dewing.FlowSolver(m,c,{'wall':'wall','far_field':'far_field'});"
            "s.solve_steady(tolerance=1e-3);"
            "r=[s.step(0.05) for _ in range(3)];"
            "print(*[repr(x.cl) for x in r], *[x.linear_iterations for x in r])")
    out = _printed_with_1_and_2_threads(code)
    assert out[0] == out[1]


@pytest.mark.parametrize("bad", [1.0, -0.1, float("nan")])
def test_step_coarse_strength_is_checked_and_named(bad):
    mesh = fv.cylinder_mesh(1.0, 16, 8, 10.0)
    cond = dewing.FlowConditions(reynolds=40, velocity=1.0, chord=1.0, alpha_deg=0.0, mach=0.1)
    s = dewing.FlowSolver(mesh, cond, {"wall": "wall", "far_field": "far_field"})
    with pytest.raises(ValueError, match="multigrid_coarse_strength"):
        s.step(0.1, multigrid_coarse_strength=bad)
    assert s.time == 0.0
    s.step(0.1, multigrid_coarse_strength=None)  # None: the finest level's threshold
    assert s.time == pytest.approx(0.1)


@pytest.mark.parametrize("bad", [-1.0, 0.5, float("nan"), "32"])
def test_float_jacobian_aspect_is_checked_and_named(bad):
    mesh = fv.cylinder_mesh(1.0, 16, 8, 10.0)
    cond = dewing.FlowConditions(reynolds=40, velocity=1.0, chord=1.0, alpha_deg=0.0, mach=0.1)
    with pytest.raises(ValueError, match="float_jacobian_aspect"):
        dewing.FlowSolver(mesh, cond, {"wall": "wall", "far_field": "far_field"},
                          float_jacobian_aspect=bad)


def test_the_steady_state_does_not_depend_on_the_products_precision():
    """The face Jacobians' precision (float_jacobian_aspect: 0 double everywhere, 1e12 single
    everywhere, the default 32) changes the Newton path, not the converged state: cd equal
    to 1e-7 on the Re 40 cylinder solved to 1e-9 (measured 3e-15; the cells' aspect ratios 1.2-2.2, so the
    default stores every face in single precision, as 1e12 does)."""
    mesh = fv.cylinder_mesh(1.0, 32, 16, 10.0)
    cond = dewing.FlowConditions(reynolds=40, velocity=1.0, chord=1.0, alpha_deg=0.0, mach=0.1)
    cd = []
    for aspect in (0.0, 32.0, 1e12):
        s = dewing.FlowSolver(mesh, cond, {"wall": "wall", "far_field": "far_field"},
                              float_jacobian_aspect=aspect)
        cd.append(s.solve_steady(tolerance=1e-9).cd)
    assert cd[0] > 1.0  # a real drag (Re 40, coarse mesh)
    assert abs(cd[1] / cd[0] - 1) < 1e-7 and abs(cd[2] / cd[0] - 1) < 1e-7, cd


def _membrane_steps(mesh, steps, dt_star, **options):
    """Newton and Krylov iterations of each step through the gust of benchmarks/bench_fv.py
    (Re 2500, alpha 4 + 2 sin(pi t*) deg), from the steady state to 1e-6."""
    cond = dewing.FlowConditions(reynolds=2500, velocity=1.445, chord=0.03, alpha_deg=4.0)
    bcs = {g: "wall" for g in mesh.groups}
    bcs["far_field"] = "far_field"
    s = dewing.FlowSolver(mesh, cond, bcs)
    s.solve_steady(tolerance=1e-6)
    out = []
    for k in range(steps):
        rep = s.step(dt_star * cond.convective_time,
                     alpha_deg=4.0 + 2.0 * math.sin(math.pi * (k + 1) * dt_star), **options)
        out.append((rep.iterations, rep.linear_iterations))
    return out


def test_step_iterations_do_not_grow_with_the_mesh():
    """From a converged start, the steps of the membrane gust at dt* = 0.01 take the same
    Newton and Krylov iterations on a mesh of 2.25x the cells (benchmarks/README.md, branch
    krylov11: 8.3 / 7.6 / 6.3 / 5.7 Krylov a step on 3 456 / 7 680 / 25 920 / 87 480 cells).
    Measured: 2 Newton on every step; Krylov 3, 5, 8, 8, 8, 8 and 3, 5, 7, 7, 8, 8 (7 776 cells)."""
    coarse = _membrane_steps(fv.membrane_mesh("quick"), 6, 0.01)
    fine = _membrane_steps(fv.membrane_mesh("quick", n_around=144, cap_cells=14, n_across=54),
                           6, 0.01)
    assert [n for n, _ in coarse[1:]] == [2] * 5
    assert [n for n, _ in fine[1:]] == [2] * 5
    k_coarse = sum(k for _, k in coarse[2:])
    k_fine = sum(k for _, k in fine[2:])
    assert k_fine <= 1.1 * k_coarse, (coarse, fine)
    assert 4 * 3 <= k_fine, fine  # the count is not trivially small: GMRES works on every step


def test_c_grid_time_steps_are_thread_independent():
    """The same on the coarse membrane C-grid, whose linearised product keeps the face
    Jacobians of its long wake cells in double precision and the others' in single
    (FlowOptions::float_jacobian_aspect): the state after a step, to the last bit (~1 s on
    one thread)."""
    code = ("import dewing, hashlib;"
            "m=dewing.fv.membrane_mesh('coarse',topology='c');"
            "c=dewing.FlowConditions(reynolds=2500,velocity=1.445,chord=0.03,alpha_deg=4.0);"
            "b={g:'wall' for g in m.groups}; b['far_field']='far_field';"
            "s=dewing.FlowSolver(m,c,b);"
            "s.solve_steady(tolerance=1e-2);"
            "r=s.step(0.01*c.convective_time,alpha_deg=5.0);"
            "print(hashlib.sha1(s.state.tobytes()).hexdigest(), r.linear_iterations)")
    out = _printed_with_1_and_2_threads(code)
    assert out[0] == out[1]


def test_module_docstring_example_runs():
    """The example at the top of dewing.fv runs as written (STYLE: examples are tests)."""
    doc = fv.__doc__
    code = doc[doc.index("Example::") + len("Example::"):]
    code = "\n".join(line[4:] for line in code.strip("\n").splitlines() if line.strip())
    ns = {}
    exec(code.replace("print(result.cd)", "cd = result.cd"), ns)
    assert 1.45 < ns["cd"] < 1.65  # Re = 40 cylinder


def test_failed_step_leaves_solver_unchanged():
    mesh = fv.cylinder_mesh(1.0, 16, 8, 10.0)
    cond = dewing.FlowConditions(reynolds=40, velocity=1.0, chord=1.0, alpha_deg=0.0, mach=0.1)
    s = dewing.FlowSolver(mesh, cond, {"wall": "wall", "far_field": "far_field"})
    w0, x0 = s.state, s.mesh.nodes
    with pytest.raises(dewing.ConvergenceError, match="step 0"):
        s.step(0.1, nodes=1.01 * x0, max_iterations=1, tolerance=1e-12)
    assert np.array_equal(s.state, w0)
    assert np.array_equal(s.mesh.nodes, x0)  # the solver's mesh (a view of the C++ one)
    assert s.time == 0.0
    s.step(0.1, nodes=1.01 * x0)  # the retry works
    assert s.time == pytest.approx(0.1)


def test_boundary_velocity_setters_name_their_errors():
    cond = dewing.FlowConditions(reynolds=40, velocity=1.0, chord=1.0, alpha_deg=0, mach=0.05)
    mesh = dewing.fv.cylinder_mesh(diameter=1.0, n_around=16, n_radial=8)
    s = dewing.FlowSolver(mesh, cond, boundaries={"wall": "wall", "far_field": "far_field"})
    s.set_wall_velocity("wall", (0.1, 0.0))
    with pytest.raises(ValueError, match="wall velocity of 'wall' must have shape"):
        s.set_wall_velocity("wall", np.ones(3))
    with pytest.raises(ValueError, match="NaN"):
        s.set_wall_velocity("wall", (np.nan, 0.0))
    with pytest.raises(ValueError, match="not a velocity inlet"):
        s.set_inlet_velocity("wall", (1.0, 0.0))


def test_run_resumes_from_checkpoint_exactly(tmp_path):
    """A run interrupted after 3 steps and resumed from its checkpoint (a new solver object)
    ends in the same state as the uninterrupted run with the same checkpoints, to the last bit:
    a checkpoint drops the kept preconditioner in both (the file cannot hold it)."""
    mesh = fv.cylinder_mesh(1.0, 32, 16, 15.0)
    cond = dewing.FlowConditions(reynolds=100, velocity=1.0, chord=1.0, alpha_deg=0.0, mach=0.05)
    bcs = {"wall": "wall", "far_field": "far_field"}
    dt = 0.1

    def gust(t):
        return 2.0 * np.sin(2.0 * t)

    def solver():
        s = dewing.FlowSolver(mesh, cond, bcs)
        s.solve_steady(tolerance=1e-4)
        return s

    full = solver()
    h_full = full.run(6 * dt, dt, alpha_deg=gust, checkpoint=tmp_path / "full", checkpoint_every=3)
    ckpt = tmp_path / "flow.ckpt"
    first = solver()
    first.run(3 * dt, dt, alpha_deg=gust, checkpoint=ckpt, checkpoint_every=3)
    resumed = solver()  # a fresh process would start here
    h = resumed.run(6 * dt, dt, alpha_deg=gust, checkpoint=ckpt, checkpoint_every=3)
    assert len(h.cl) == 6 and np.array_equal(h.time, h_full.time)
    assert np.array_equal(h.cl, h_full.cl)
    assert np.array_equal(resumed.state, full.state)
    with pytest.raises(ValueError, match="dt"):
        solver().run(8 * dt, 2 * dt, checkpoint=ckpt)


def test_save_restore_redoes_a_moving_step_bitwise():
    """A step on a moving mesh, redone after restore, is the same to the last bit: the snapshot
    holds the geometry, the boundary data, the grid fluxes and the kept preconditioner (a
    rebuild while a snapshot holds it goes into a new object)."""
    mesh = fv.cylinder_mesh(1.0, 32, 12, 15.0)
    cond = dewing.FlowConditions(reynolds=100, velocity=1.0, chord=1.0, alpha_deg=0.0, mach=0.05)
    s = dewing.FlowSolver(mesh, cond, {"wall": "wall", "far_field": "far_field"})
    s.solve_steady(tolerance=1e-4)
    x0 = s.mesh.nodes
    r = np.hypot(x0[:, 0], x0[:, 1])
    bump = np.exp(-((r - 0.5) / 0.5) ** 2)[:, None]

    def nodes(t):
        return x0 + bump * np.array([0.0, 0.01 * np.sin(5.0 * t)])

    for k in range(1, 4):  # a few steps, so that a preconditioner is kept
        s.step(0.05, nodes=nodes(0.05 * k), alpha_deg=0.5 * k)
    for rebuild in (False, True):
        snap = s.save()
        steps = 8 if rebuild else 1  # 8: the kept preconditioner expires inside the redo
        first = [s.step(0.05, nodes=nodes(0.2 + 0.05 * j), alpha_deg=2.0) for j in range(steps)]
        w1, x1 = s.state, s.mesh.nodes
        s.restore(snap)
        assert s.alpha_deg == 1.5
        np.testing.assert_array_equal(s.mesh.nodes, nodes(0.05 * 3))
        again = [s.step(0.05, nodes=nodes(0.2 + 0.05 * j), alpha_deg=2.0) for j in range(steps)]
        np.testing.assert_array_equal(s.state, w1)
        np.testing.assert_array_equal(s.mesh.nodes, x1)
        assert [a.cl for a in again] == [f.cl for f in first]
        assert [a.iterations for a in again] == [f.iterations for f in first]
        s.restore(snap)
    other = dewing.FlowSolver(fv.cylinder_mesh(1.0, 32, 12, 20.0), cond,
                              {"wall": "wall", "far_field": "far_field"})
    other.step(0.05)
    with pytest.raises(ValueError, match="another flow solver"):
        other.restore(snap)


def test_write_vtk_that_fails_midway_leaves_the_earlier_file(tmp_path, monkeypatch):
    import meshio

    mesh = square_mesh(4, distortion=0.1, seed=1)
    cond = dewing.FlowConditions(reynolds=100, velocity=2.0, chord=1.0, alpha_deg=0.0, mach=0.02)
    s = dewing.FlowSolver(mesh, cond, {g: "free_stream" for g in mesh.groups})
    path = tmp_path / "flow.vtu"
    s.write_vtk(path)
    good = path.read_bytes()

    def disk_full(tmp, *args, **kwargs):
        with open(tmp, "wb") as f:
            f.write(good[: len(good) // 3])
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(meshio, "write", disk_full)
    with pytest.raises(OSError, match="space"):
        s.write_vtk(path)
    assert path.read_bytes() == good
    assert [p.name for p in tmp_path.iterdir()] == ["flow.vtu"]  # no temporary left behind


# -- the convected gust (field-velocity method) ---------------------------------------------
def _cylinder_flow():
    """A steady (stable) cylinder flow at Re 20 on a small mesh."""
    mesh = fv.cylinder_mesh(1.0, 32, 16, 15.0)
    cond = dewing.FlowConditions(reynolds=20, velocity=1.0, chord=1.0, alpha_deg=3.0, mach=0.05)
    s = dewing.FlowSolver(mesh, cond, {"wall": "wall", "far_field": "far_field"})
    s.solve_steady(tolerance=1e-4)
    return s


def test_convected_gust_keeps_a_uniform_free_stream_exactly():
    """The gust's face grid fluxes come from a stream function at the nodes: every cell's sum is
    zero, so a uniform flow stays uniform (the gust acts only through the walls)."""
    mesh = square_mesh(8, distortion=0.3, seed=2)
    cond = dewing.FlowConditions(reynolds=50, velocity=1.0, chord=1.0, alpha_deg=10.0, mach=0.05)
    s = dewing.FlowSolver(mesh, cond, {g: "far_field" for g in mesh.groups})
    w0 = s.state.copy()
    s.enable_convected_gust(entry_distance=0.3, reference_point=(0.5, 0.5))
    s.run(0.6, 0.05, gust=lambda t: 5.0 * np.sin(7.0 * t), record_every=None)
    assert np.max(np.abs(s.state[:, 0] - w0[:, 0])) / cond.dynamic_pressure < 1e-9
    assert np.max(np.abs(s.state[:, 1:3] - w0[:, 1:3])) / cond.velocity < 1e-10


def test_a_uniform_convected_gust_is_the_equivalent_plunge_to_round_off():
    """Once a steady gust covers the whole domain, the field velocity -v_g on every face is the
    grid velocity of the mesh translating at -v_g: the run equals the ALE plunge of the same
    mesh (the wall then moving with it), step for step."""
    delta = 2.0
    a = np.radians(3.0)
    w = 1.0 * np.tan(np.radians(delta)) * np.array([-np.sin(a), np.cos(a)])
    field = _cylinder_flow()
    field.enable_convected_gust(entry_distance=100.0, initial_deg=delta)  # over every node
    h_field = field.run(0.5, 0.1, gust=delta, record_every=None, tolerance=1e-9)
    plunge = _cylinder_flow()
    plunge._solver.set_wall_follows_mesh(plunge.mesh.group_index("wall"), True)
    x0 = plunge.mesh.nodes.copy()
    h_plunge = plunge.run(0.5, 0.1, nodes=lambda t: x0 - w * t, record_every=None,
                          tolerance=1e-9)
    # Two floating-point paths, each Newton-converged to 1e-9: agreement to ~1e-12.
    np.testing.assert_allclose(h_field.cl, h_plunge.cl, rtol=0, atol=1e-11)
    np.testing.assert_allclose(h_field.cd, h_plunge.cd, rtol=0, atol=1e-11)
    assert abs(h_field.cl[-1] - h_field.cl[0]) > 1e-3  # the gust did act


def test_convected_gust_reaches_the_body_after_its_delay_and_resumes_bitwise(tmp_path):
    """A gust entering 5 diameters upstream barely moves the lift until it arrives; a run with
    it resumed from a checkpoint equals the uninterrupted one bitwise (the gust's history is in
    the snapshot and the checkpoint)."""
    s, base = _cylinder_flow(), _cylinder_flow()
    s.enable_convected_gust(entry_distance=5.0)
    assert s.gust_delay == pytest.approx(5.0)
    h = s.run(6.0, 0.25, gust=lambda t: 2.0 if t > 0 else 0.0, record_every=None)
    h0 = base.run(6.0, 0.25, record_every=None)
    # The front enters at x = -5.5 at t = 0.5 (the gust at the centre shifted by 5 s) and
    # reaches the cylinder's upstream face (x = -0.5) at t = 5.5.
    effect = np.abs(h.cl - h0.cl)
    # A front (a shear layer of the gust velocity) acts on the body from a distance, as a real
    # one would, but only weakly while it is still four diameters upstream.
    early = h.time <= 1.5
    assert np.max(effect[early]) < 0.01 * effect[-1], (effect[early].max(), effect[-1])
    assert effect[-1] > 1e-2
    ckpt = tmp_path / "gust.ckpt"
    full = _cylinder_flow()
    full.enable_convected_gust(entry_distance=0.5)
    g = lambda t: 3.0 * np.sin(2.0 * t)  # noqa: E731
    hf = full.run(1.2, 0.2, gust=g, checkpoint=tmp_path / "full.ckpt", checkpoint_every=3,
                  record_every=None)
    first = _cylinder_flow()
    first.enable_convected_gust(entry_distance=0.5)
    first.run(0.6, 0.2, gust=g, checkpoint=ckpt, checkpoint_every=3, record_every=None)
    again = _cylinder_flow()
    again.enable_convected_gust(entry_distance=0.5)
    hr = again.run(1.2, 0.2, gust=g, checkpoint=ckpt, checkpoint_every=3, record_every=None)
    assert np.array_equal(hr.cl, hf.cl) and np.array_equal(again.state, full.state)
    assert abs(hf.cl[-1] - hf.cl[0]) > 1e-3


def test_convected_gust_input_is_refused_until_enabled_and_checked():
    s = _cylinder_flow()
    with pytest.raises(ValueError, match="gust_deg"):
        s._solver.set_input(1, 1.0)
    with pytest.raises(ValueError, match="gust_mode"):
        s.run(0.1, 0.1, gust=1.0, gust_mode="inlet")
    with pytest.raises(ValueError, match="entry_distance"):
        s.enable_convected_gust(entry_distance=-1.0)
    s.enable_convected_gust()
    with pytest.raises(ValueError, match="follow the mesh"):
        s._solver.set_wall_follows_mesh(s.mesh.group_index("wall"), False)
    with pytest.raises(ValueError, match="gust_deg"):
        s._solver.set_input(1, 95.0)


@pytest.mark.parametrize("name", sorted(fv.CYLINDER_PRESETS))
def test_cylinder_presets_are_the_study_meshes_and_arguments_override_them(name):
    p = fv.CYLINDER_PRESETS[name]
    d = 2.0
    mesh = fv.cylinder_mesh(d, preset=name)
    assert mesh.n_cells == p["n_around"] * p["n_radial"]
    r = np.linalg.norm(mesh.nodes, axis=1)
    assert r.min() == pytest.approx(d / 2, rel=1e-12)
    assert r.max() == pytest.approx(p["far_field_diameters"] * d, rel=1e-12)
    assert fv.cylinder_mesh(d, n_radial=10, preset=name).n_cells == p["n_around"] * 10


def test_cylinder_mesh_defaults_without_a_preset_and_unknown_presets_named():
    mesh = fv.cylinder_mesh()
    assert mesh.n_cells == 64 * 48
    assert np.linalg.norm(mesh.nodes, axis=1).max() == pytest.approx(30.0, rel=1e-12)
    for bad in ("fine", ["quick"]):
        with pytest.raises(ValueError, match="preset"):
            fv.cylinder_mesh(preset=bad)


def test_steady_result_reports_its_phases_wall_time():
    mesh = fv.cylinder_mesh(1.0, 16, 8, 10.0)
    cond = dewing.FlowConditions(reynolds=40, velocity=1.0, chord=1.0, alpha_deg=0.0, mach=0.1)
    s = dewing.FlowSolver(mesh, cond, {"wall": "wall", "far_field": "far_field"})
    t0 = time.perf_counter()
    r = s.solve_steady(tolerance=1e-6)
    wall = time.perf_counter() - t0
    assert set(r.seconds) == {"residual", "jacobian", "factorization", "krylov"}
    assert all(v > 0 for v in r.seconds.values())
    assert sum(r.seconds.values()) <= wall
