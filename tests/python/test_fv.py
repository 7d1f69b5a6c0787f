"""dewing.fv: the user API of the flow solver (validation, meshes, outputs, time stepping)."""

import math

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


def test_divergence_raises_convergence_error_with_step_and_residual():
    mesh = fv.cylinder_mesh(1.0, 16, 8, 10.0)
    cond = dewing.FlowConditions(reynolds=40, velocity=1.0, chord=1.0, alpha_deg=0.0, mach=0.1)
    s = dewing.FlowSolver(mesh, cond, {"wall": "wall", "far_field": "far_field"})
    with pytest.raises(dewing.ConvergenceError, match=r"step 0.*residual"):
        s.solve_steady(max_iterations=2)


def test_membrane_mesh_presets():
    m = fv.membrane_mesh("coarse")
    assert set(m.groups) == {"upper", "lower", "leading_edge", "trailing_edge", "far_field"}
    walls = sum(len(m.face_geometry(g)["length"]) for g in m.groups if g != "far_field")
    assert walls == fv.MEMBRANE_PRESETS["coarse"]["n_around"]
    far = m.face_geometry("far_field")["centre"]
    r = np.hypot(far[:, 0] - 0.015, far[:, 1])
    assert r.min() > 0.99 * 20 * 0.03  # far field at 20 chords (an ellipse, nearly a circle)
    # First cell at mid-chord as asked (the elliptic grid is orthogonal there).
    up = m.face_geometry("upper")
    assert np.all(up["normal"][:, 1] < 0)  # normals point out of the fluid, into the body
    p = fv.membrane_mesh(None, n_around=400, n_across=60, first_cell_height=50e-6,
                         far_field_chords=100.0)
    assert p.n_cells == 400 * 60
    with pytest.raises(ValueError, match="preset"):
        fv.membrane_mesh("huge")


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
    path = tmp_path / "flow.vtk"
    s.write_vtk(str(path))
    text = path.read_text()
    assert f"CELLS {mesh.n_cells} {5 * mesh.n_cells}" in text
    assert "VECTORS velocity double" in text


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


def test_one_and_two_threads_give_the_same_flow():
    import os
    import subprocess
    import sys

    code = ("import dewing;"
            "m=dewing.fv.cylinder_mesh(1.0,32,16,15.0);"
            "c=dewing.FlowConditions(reynolds=40,velocity=1.0,chord=1.0,alpha_deg=3.0,mach=0.05);"
            "s=dewing.FlowSolver(m,c,{'wall':'wall','far_field':'far_field'});"
            "r=s.solve_steady(tolerance=1e-6);print(repr(r.cd),repr(r.cl),r.iterations)")
    out = []
    for n in ("1", "2"):
        env = dict(os.environ, OMP_NUM_THREADS=n)
        out.append(subprocess.run([sys.executable, "-c", code], env=env, check=True,
                                  capture_output=True, text=True).stdout.split())
    # Face fluxes are gathered per cell in a fixed order, so the sums do not depend on the
    # thread count: the results agree to the last bit.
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
        s.advance(0.1, nodes=1.01 * x0, max_iterations=1, tolerance=1e-12)
    assert np.array_equal(s.state, w0)
    assert np.array_equal(np.asarray(s._model.mesh.nodes), x0)  # the C++ mesh, not a copy
    assert s.time == 0.0
    s.advance(0.1, nodes=1.01 * x0)  # the retry works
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
