"""Verification of the flow solver against published results and mathematics (dewing.fv)."""

import math

import numpy as np
import pytest

import dewing
from dewing.analysis import periodic_statistics
from dewing import fv


@pytest.fixture(scope="module")
def cylinder_re40():
    """Steady cylinder at Re = 40 on 64 x 48 O-grids to 15 D and 30 D, at four Mach numbers,
    with the characteristic far field and with the free-stream (upwind-flux) condition:
    {(kind, far-field diameters, mach): (solver, result)} (about 7 s in all)."""
    out = {}
    for far in (15.0, 30.0):
        mesh = fv.cylinder_mesh(diameter=1.0, n_around=64, n_radial=48, far_field_diameters=far)
        for kind in ("far_field", "free_stream"):
            for mach in (0.1, 0.05, 0.01, 0.001):
                cond = dewing.FlowConditions(reynolds=40, velocity=1.0, chord=1.0, alpha_deg=0.0,
                                             mach=mach)
                # k = 1: the preconditioned waves, whose transparency to the steady flow the
                # distance test below measures (the default k = 2 moves cd at 15 D by +1.2 %).
                s = dewing.FlowSolver(mesh, cond, {"wall": "wall", "far_field": kind},
                                      far_field_speed_ratio=1.0)
                out[kind, far, mach] = (s, s.solve_steady(tolerance=1e-8))
    return out


@pytest.mark.parametrize("kind", ["far_field", "free_stream"])
@pytest.mark.parametrize("far", [15.0, 30.0])
def test_cylinder_re40_drag_is_mach_independent(cylinder_re40, kind, far):
    cd = {m: r.cd for (k, f, m), (_, r) in cylinder_re40.items() if (k, f) == (kind, far)}
    print(f"Re 40, {kind}, {far} D: cd " + ", ".join(f"M {m}: {v:.5f}" for m, v in cd.items()))
    # Published steady Re = 40 drag: 1.50 (Fornberg 1980) to 1.60 (Tritton 1959); this coarse
    # mesh and a 15-30 D domain add a few percent (1.53-1.58 measured).
    for m, v in cd.items():
        assert 1.45 < v < 1.65, (m, v)
    lo = [cd[0.05], cd[0.01], cd[0.001]]
    # Mach independence at the low-Mach end: 0.5 % (measured 0.15-0.25 %, of which ~0.1 % is
    # the real compressibility at M = 0.05).
    assert (max(lo) - min(lo)) / cd[0.001] < 5e-3
    assert abs(cd[0.01] - cd[0.001]) / cd[0.001] < 1e-3  # incompressible limit reached


@pytest.mark.parametrize("kind", ["far_field", "free_stream"])
@pytest.mark.parametrize("far", [15.0, 30.0])
def test_cylinder_re40_iterations_do_not_grow_at_low_mach(cylinder_re40, kind, far):
    res = {m: r for (k, f, m), (_, r) in cylinder_re40.items() if (k, f) == (kind, far)}
    its = {m: r.iterations for m, r in res.items()}
    lin = {m: r.linear_iterations for m, r in res.items()}
    print(f"Re 40, {kind}, {far} D: Newton iterations {its}, GMRES iterations {lin}")
    assert all(r.converged for r in res.values())
    # The bound: no more than 1.5x from M = 0.1 to 0.001 (13-14 measured at every M),
    # for the Newton iterations and for the inner (GMRES) iterations they took.
    assert its[0.001] <= 1.5 * its[0.1], its
    assert its[0.01] <= 1.5 * its[0.1], its
    assert lin[0.001] <= 1.5 * lin[0.1], lin


def test_cylinder_re40_characteristic_far_field_is_less_sensitive_to_distance(cylinder_re40):
    """Drag at 15 D against 30 D (M = 0.001): the characteristic far field lets the wake and
    the displacement flow through, so the domain's blockage changes cd less."""
    cd = {(k, f): r.cd for (k, f, m), (_, r) in cylinder_re40.items() if m == 0.001}
    change = {k: abs(cd[k, 15.0] - cd[k, 30.0]) / cd[k, 30.0] for k in ("far_field", "free_stream")}
    print(f"Re 40, M 0.001: cd 15 D / 30 D: far_field {cd['far_field', 15.0]:.5f} / "
          f"{cd['far_field', 30.0]:.5f} ({100 * change['far_field']:.2f} %), free_stream "
          f"{cd['free_stream', 15.0]:.5f} / {cd['free_stream', 30.0]:.5f} "
          f"({100 * change['free_stream']:.2f} %)")
    # Measured 0.97 % against 2.36 % (both include the coarser radial spacing of the 30 D
    # mesh, the same for both conditions): bounds with ~50 % margin.
    assert change["far_field"] < 1.5e-2
    assert change["far_field"] < 0.6 * change["free_stream"]
    # Both approach the same large-domain drag: at 30 D they agree to 1 % (0.95 % measured).
    assert abs(cd["far_field", 30.0] - cd["free_stream", 30.0]) / cd["far_field", 30.0] < 1.5e-2


def test_cylinder_re40_surface_outputs_integrate_to_the_coefficients(cylinder_re40):
    s, r = cylinder_re40["far_field", 30.0, 0.01]
    surf = s.surface("wall")
    q = s.conditions.dynamic_pressure
    # Force on the body: p n_fluid_out + shear traction (n points into the body).
    f = ((surf.pressure[:, None] * surf.normal + surf.shear) * surf.length[:, None]).sum(axis=0)
    assert f[0] / q == pytest.approx(r.cd, rel=1e-12)
    assert abs(r.cl) < 1e-6  # symmetric flow: zero to the solver tolerance (1e-8 relative)
    # Front stagnation point: cp = 1 + O(1/Re) viscous correction (1.2-1.3 at Re = 40).
    front = np.argmin(surf.centre[:, 0])
    assert 1.0 < surf.cp[front] < 1.4


def test_bdf2_is_second_order_in_time():
    """Self-convergence in time of a vortex convected through a box (fixed mesh)."""
    n = 16
    x = np.array([[i / n, j / n] for j in range(n + 1) for i in range(n + 1)])

    def nid(i, j):
        return j * (n + 1) + i

    cells = [[nid(i, j), nid(i + 1, j), nid(i + 1, j + 1), nid(i, j + 1)]
             for j in range(n) for i in range(n)]
    b = {"edges": [(nid(i, 0), nid(i + 1, 0)) for i in range(n)]
         + [(nid(n, j), nid(n, j + 1)) for j in range(n)]
         + [(nid(i + 1, n), nid(i, n)) for i in range(n)]
         + [(nid(0, j + 1), nid(0, j)) for j in range(n)]}
    mesh = fv.Mesh(x, cells, b)
    cond = dewing.FlowConditions(reynolds=200, velocity=1.0, chord=1.0, alpha_deg=0.0, mach=0.05)
    xc = mesh.centroids
    r2 = ((xc[:, 0] - 0.4) ** 2 + (xc[:, 1] - 0.5) ** 2) / 0.1**2
    w0 = np.tile(cond.free_stream_state(), (mesh.n_cells, 1))
    g = 0.3 * np.exp(-0.5 * r2)
    w0[:, 1] += -g * (xc[:, 1] - 0.5) / 0.1
    w0[:, 2] += g * (xc[:, 0] - 0.4) / 0.1
    t_end = 0.2

    def solve(dt):
        s = dewing.FlowSolver(mesh, cond, {"edges": "far_field"})
        s.state = w0
        s.run(t_end, dt, tolerance=1e-10, absolute_tolerance=1e-14, max_iterations=100)
        return s.state[:, 1:3]

    ref = solve(t_end / 64)
    err = [np.sqrt(np.mean((solve(t_end / k) - ref) ** 2)) for k in (4, 8, 16)]
    # Richardson: with the reference at dt/4 of the finest, the error estimate is biased by
    # (1/4)^2 ~ 6 % for a second-order scheme, so the observed order from the two finest is
    # within ~0.1 of the true one.
    order = math.log2(err[1] / err[2])
    print(f"BDF2 self-convergence: errors {err}, orders {math.log2(err[0] / err[1]):.3f} {order:.3f}")
    assert order > 1.8, (err, order)


@pytest.mark.slow
def test_cylinder_re100_shedding_strouhal_and_mean_drag():
    """Vortex shedding behind a cylinder at Re = 100 (about 4 min on one core).

    Published: St = 0.164-0.166, mean cd = 1.33-1.35 (Williamson 1996; Park et al. 1998).
    Measured on this 96 x 64, 30 D mesh at dt* = 0.1 with the characteristic far field:
    St 0.1588, cd 1.307, cl amplitude 0.322 (with "free_stream": St 0.160, cd 1.318; on
    64 x 48 at dt* = 0.2: St 0.153, cd 1.297, so both converge towards the published values;
    benchmarks/bench_fv_cylinder.py gives the tight numbers on a finer mesh). The bounds,
    St 0.155-0.175 and cd 1.28-1.42, allow for this mesh's ~3-4 % discretisation error.
    """
    mesh = fv.cylinder_mesh(diameter=1.0, n_around=96, n_radial=64, far_field_diameters=30.0)
    cond = dewing.FlowConditions(reynolds=100, velocity=1.0, chord=1.0, alpha_deg=0.0, mach=0.05)
    s = dewing.FlowSolver(mesh, cond, {"wall": "wall", "far_field": "far_field"})
    dt = 0.1
    # A brief incidence pulse breaks the symmetry so shedding starts early.
    h = s.run(200.0, dt, alpha_deg=lambda t: 5.0 if t < 5.0 else 0.0)
    keep = h.time_convective > 120.0
    stats = periodic_statistics(h.time_convective[keep], h.cl[keep], h.cd[keep])
    st, cd_mean, amp = stats["frequency"], stats["other_mean"], stats["amplitude"]
    print(f"Re=100: St {st:.4f}, mean cd {cd_mean:.4f}, cl amplitude {amp:.3f}, "
          f"iterations/step {np.mean(h.iterations[keep]):.1f}")
    assert 0.155 < st < 0.175
    assert 1.28 < cd_mean < 1.42
    assert amp > 0.25  # shedding developed (amplitude 0.33 published)


# Richardson-extrapolated St and mean cd of the Re 100 cylinder (M 0.05, far field 40 D,
# dt* = 0.1, shedding over t* 65-100) from the study family's three finest levels (5 760 to
# 29 160 cells; observed orders 2.36 and 2.43, GCI 0.72 % and 0.26 %) of
# benchmarks/study_mesh_refinement.py --part cylinder (docs/fluid.md, "Mesh presets").
CYLINDER_ST_EXTRAPOLATED = 0.16405
CYLINDER_CD_EXTRAPOLATED = 1.3252


@pytest.mark.slow
@pytest.mark.parametrize("preset, bound", [("quick", 0.02), ("paper", 0.005)])
def test_cylinder_presets_against_the_extrapolated_strouhal_number_and_drag(preset, bound):
    """The issue's targets for the cylinder meshes: quick within 2 %, paper within 0.5 % of
    the extrapolated St and mean cd, as the study runs them (measured: quick St -1.48 %, cd
    -0.56 %; paper St -0.38 %, cd -0.13 %; about 3 and 9 min on one core)."""
    mesh = fv.cylinder_mesh(1.0, preset=preset)
    cond = dewing.FlowConditions(reynolds=100, velocity=1.0, chord=1.0, alpha_deg=0.0, mach=0.05)
    s = dewing.FlowSolver(mesh, cond, {"wall": "wall", "far_field": "far_field"})
    h = s.run(100.0, 0.1, alpha_deg=lambda t: 5.0 if t < 5.0 else 0.0)
    keep = h.time_convective > 65.0
    stats = periodic_statistics(h.time_convective[keep], h.cl[keep], h.cd[keep])
    st, cd_mean = stats["frequency"], stats["other_mean"]
    print(f"cylinder {preset}: {mesh.n_cells} cells, St {st:.5f}, mean cd {cd_mean:.5f}")
    assert abs(st / CYLINDER_ST_EXTRAPOLATED - 1) < bound
    assert abs(cd_mean / CYLINDER_CD_EXTRAPOLATED - 1) < bound


def _rigid_membrane(preset, far_field_speed_ratio=2.0, **mesh_options):
    """The paper's conditions (Re 2500, V 1.445 m/s, M 0.004) on the rigid membrane."""
    mesh = fv.membrane_mesh(preset, **mesh_options)
    cond = dewing.FlowConditions(reynolds=2500, velocity=1.445, chord=0.03, alpha_deg=4.0)
    bcs = {g: "wall" for g in mesh.groups}
    bcs["far_field"] = "far_field"
    solver = dewing.FlowSolver(mesh, cond, bcs, far_field_speed_ratio=far_field_speed_ratio)
    return mesh, solver.solve_steady(tolerance=1e-6)


def test_rigid_membrane_re2500_alpha4_coarse():
    _, r = _rigid_membrane("coarse")
    # Thin-aerofoil theory gives 2 pi sin(4 deg) = 0.44; viscous decambering at Re = 2500
    # lowers it (the measured values on each preset are in docs/fluid.md). The paper's
    # cl = 0.47 is the deformed membrane's.
    assert 0.35 < r.cl < 0.44
    assert 0.05 < r.cd < 0.08
    assert r.iterations < 40


def test_rigid_membrane_o_and_c_grids_agree():
    """The O-grid and the C-grid (wake cut) of the quick preset give the same flow to 5 % in cl
    and 3 % in cd (measured 2.0 % and 0.5 %); the gap closes with the resolution (the measured
    values are in docs/fluid.md; about 25 s)."""
    res = {}
    for topology in ("o", "c"):
        # support_length 0, the coupled model's supports (as the refinement study; with the
        # default 2 % supports the quick C-grid's steady solve takes 20 iterations, and did not
        # converge before the C-grid's cells were numbered across the cut: docs/fluid.md).
        # k = 1: the C-grid's steady solve takes 26 iterations (22, with 3 621 Krylov
        # iterations against 3 095, before the continuation followed the linear solve; 28
        # with the cells numbered row by row along the C).
        mesh, r = _rigid_membrane("quick", 1.0, topology=topology, support_length=0.0)
        res[topology] = r
        assert 0.35 < r.cl < 0.44 and 0.05 < r.cd < 0.08, (topology, r.cl, r.cd)
        assert r.iterations < 40
        # The continuation's record: one entry per iteration; after an iteration whose GMRES
        # failed (residual not halved) the CFL never exceeds half of that iteration's.
        assert len(r.cfl_history) == len(r.linear_history) == r.iterations
        assert r.linear_history.sum() == r.linear_iterations
        for i in np.flatnonzero(r.linear_residual_history > 0.5):
            assert r.cfl_history[i + 1:].max(initial=0) <= 0.5 * r.cfl_history[i]
    o, c = res["o"], res["c"]
    assert abs(o.cl - c.cl) / o.cl < 0.05
    assert abs(o.cd - c.cd) / o.cd < 0.03
    # The difference product's step (1e-7 sqrt(p_abs / rho V^2)): 492 / 3 095 Krylov
    # iterations (13 / 26 Newton); 1 463 / 3 621 with 1e-7 of p_abs, whose rounding stalled
    # GMRES at ~1e-2 (benchmarks/README.md, "the C family's level-3 stall").
    assert o.linear_iterations < 800 and c.linear_iterations < 3400, (o.linear_iterations,
                                                                       c.linear_iterations)


@pytest.mark.parametrize("preset, n_wake, second_order, bound", [
    ("coarse", 40, False, 6.0), ("quick", None, True, 30.0)])
def test_c_grid_time_steps_need_few_krylov_iterations(preset, n_wake, second_order, bound):
    """Krylov iterations per Newton iteration of C-grid time steps (dt* = 0.01 after a step of
    the flow angle 4 -> 5 deg, from a steady start to 1e-2) against a bound set by the O-grid's
    (benchmarks/README.md, "why the C-grid converges badly"). First order with 40 wake cells
    isolates the preconditioner: the O-grid needs 3, the C-grid 3.5, and 20 when its cells were
    numbered row by row along the C (the cut's cells before the layers on both sides of it).
    Second order on quick: O-grid 6, C-grid about 20 (45 with the old numbering)."""
    mesh = fv.membrane_mesh(preset, topology="c", **({} if n_wake is None else {"n_wake": n_wake}))
    cond = dewing.FlowConditions(reynolds=2500, velocity=1.445, chord=0.03, alpha_deg=4.0)
    bcs = {g: "wall" for g in mesh.groups}
    bcs["far_field"] = "far_field"
    solver = dewing.FlowSolver(mesh, cond, bcs, second_order=second_order)
    solver.solve_steady(tolerance=1e-2)
    reps = [solver.step(0.01 * cond.convective_time, alpha_deg=5.0) for _ in range(3)]
    per_newton = sum(r.linear_iterations for r in reps) / sum(r.iterations for r in reps)
    print(f"C-grid {preset}, n_wake {n_wake}, second order {second_order}: "
          f"{per_newton:.1f} Krylov per Newton")
    assert per_newton < bound


# Richardson-extrapolated cl and cd of the rigid membrane (Re 2500, alpha 4 deg,
# characteristic far field at 100 chords, support_length 0) from the three finest O-grids of
# benchmarks/study_mesh_refinement.py --part membrane-o (docs/fluid.md, "Mesh presets"):
# with the far field's k = 1 (38 880 to 87 480 cells; observed orders 0.63 and 1.08, GCI 0.37 %
# and 0.25 %), and with the default k = 2 (38 880 to 349 920 cells, ratios 1.5 and 2; orders
# 3.0 and 3.0, GCI 0.006 % and 0.007 %; the C family agrees to 0.04 % and 0.12 %).
MEMBRANE_CL_EXTRAPOLATED = 0.38931
MEMBRANE_CD_EXTRAPOLATED = 0.064148
MEMBRANE_CL_REFERENCE = 0.39102
MEMBRANE_CD_REFERENCE = 0.064018


@pytest.mark.slow
@pytest.mark.parametrize("preset, bound", [("quick", 0.02), ("paper", 0.005)])
def test_rigid_membrane_presets_against_the_extrapolated_lift_and_drag(preset, bound):
    """The issue's targets: quick within 2 %, paper within 0.5 % of the extrapolated cl and cd
    (measured +0.78 % / -0.11 % and +0.33 % / -0.15 %; about 5 s and 1 min). The paper bound
    is as tight as the extrapolation's own GCI (0.37 % in cl): it checks that the preset stays
    where the study put it. The study's far field had k = 1 (the preconditioned waves), as
    here; the default k = 2 raises cl by 0.16-0.32 % (docs/fluid.md)."""
    mesh, r = _rigid_membrane(preset, 1.0, support_length=0.0)
    print(f"membrane {preset}: {mesh.n_cells} cells, cl {r.cl:.5f}, cd {r.cd:.6f}, "
          f"{r.iterations} iterations")
    assert abs(r.cl / MEMBRANE_CL_EXTRAPOLATED - 1) < bound
    assert abs(r.cd / MEMBRANE_CD_EXTRAPOLATED - 1) < bound


@pytest.mark.slow
@pytest.mark.parametrize("preset, topology, bound", [
    ("quick", "o", 0.01), ("paper", "o", 0.005), ("quick", "c", 0.02), ("paper", "c", 0.005)])
def test_rigid_membrane_presets_with_the_default_far_field_against_the_reference(
        preset, topology, bound):
    """The presets at the default far field (k = 2) against the k = 2 family's extrapolation,
    whose finest level has 349 920 cells: measured O +0.50 % / +0.07 % (quick), +0.07 % /
    +0.03 % (paper); C -1.58 % / -0.44 % and -0.08 % / -0.04 %. The quick O-grid's 1 % bound is
    the one of the step's timing target (issue 11: the preset within 1 % in cl)."""
    mesh, r = _rigid_membrane(preset, topology=topology, support_length=0.0)
    print(f"membrane {preset} {topology}: {mesh.n_cells} cells, cl {r.cl:.5f}, cd {r.cd:.6f}, "
          f"{r.iterations} iterations")
    assert abs(r.cl / MEMBRANE_CL_REFERENCE - 1) < bound
    assert abs(r.cd / MEMBRANE_CD_REFERENCE - 1) < bound


def _poiseuille(nx, ny):
    """Inlet (parabolic profile), pressure outlet and two no-slip walls: the exact solution
    u = 4 U y (h - y) / h^2, dp/dx = -8 mu U / h^2 (incompressible; O(M^2) = 1e-4 here).
    Returns the max velocity error (/U) in a column of cells and the relative dp/dx error."""
    length, h = 2.0, 1.0
    x = np.array([[length * i / nx, h * j / ny] for j in range(ny + 1) for i in range(nx + 1)])

    def nid(i, j):
        return j * (nx + 1) + i

    cells = [[nid(i, j), nid(i + 1, j), nid(i + 1, j + 1), nid(i, j + 1)]
             for j in range(ny) for i in range(nx)]
    b = {"inlet": [(nid(0, j + 1), nid(0, j)) for j in range(ny)],
         "outlet": [(nid(nx, j), nid(nx, j + 1)) for j in range(ny)],
         "walls": [(nid(i, 0), nid(i + 1, 0)) for i in range(nx)]
         + [(nid(i + 1, ny), nid(i, ny)) for i in range(nx)]}
    mesh = fv.Mesh(x, cells, b)
    u_max = 1.0
    cond = dewing.FlowConditions(reynolds=20, velocity=u_max, chord=h, alpha_deg=0.0, mach=0.01)
    s = dewing.FlowSolver(mesh, cond, {"inlet": "velocity_inlet", "outlet": "pressure_outlet",
                                       "walls": "wall"})
    yf = mesh.face_geometry("inlet")["centre"][:, 1]
    dy = h / ny
    y0, y1 = yf - dy / 2, yf + dy / 2
    # The inlet faces carry the profile's mean over each face.
    mean = 4 * u_max / h**2 * ((h * (y1**2 - y0**2) / 2 - (y1**3 - y0**3) / 3) / dy)
    s.set_inlet_velocity("inlet", np.stack([mean, 0 * mean], axis=1))
    s.solve_steady(tolerance=1e-9)
    w, xc = s.state, mesh.centroids
    dx = length / nx

    def col(x0):
        return np.abs(xc[:, 0] - x0) < 1e-9

    mid = col(1.0 + dx / 2)
    y = xc[mid, 1]
    err_u = np.max(np.abs(w[mid, 1] - 4 * u_max * y * (h - y) / h**2)) / u_max
    assert np.max(np.abs(w[mid, 2])) < 1e-3 * u_max
    xa, xb = 0.75 + dx / 2, 1.25 + dx / 2  # the developed middle of the channel
    dpdx = (w[col(xb), 0].mean() - w[col(xa), 0].mean()) / (xb - xa)
    exact = -8 * cond.viscosity * u_max / h**2
    return err_u, abs(dpdx / exact - 1)


def test_plane_poiseuille_flow_is_second_order():
    e1, p1 = _poiseuille(24, 12)
    e2, p2 = _poiseuille(48, 24)
    print(f"Poiseuille: velocity errors {e1:.2e} {e2:.2e} (order {math.log2(e1 / e2):.2f}), "
          f"dp/dx errors {p1:.2e} {p2:.2e} (order {math.log2(p1 / p2):.2f})")
    assert e1 < 1e-2 and p1 < 2e-2  # 12 cells across: 0.8 % and 1.5 % measured
    assert math.log2(e1 / e2) > 1.7  # second order (1.88 measured)
    assert math.log2(p1 / p2) > 1.7


def _box_mesh(nx, ny, x0, y0, h):
    """nx x ny square cells of side h from (x0, y0), one boundary group "edges"."""
    x = np.array([[x0 + h * i, y0 + h * j] for j in range(ny + 1) for i in range(nx + 1)])

    def nid(i, j):
        return j * (nx + 1) + i

    cells = [[nid(i, j), nid(i + 1, j), nid(i + 1, j + 1), nid(i, j + 1)]
             for j in range(ny) for i in range(nx)]
    b = {"edges": [(nid(i, 0), nid(i + 1, 0)) for i in range(nx)]
         + [(nid(nx, j), nid(nx, j + 1)) for j in range(ny)]
         + [(nid(i + 1, ny), nid(i, ny)) for i in range(nx)]
         + [(nid(0, j + 1), nid(0, j)) for j in range(ny)]}
    return fv.Mesh(x, cells, b)


def test_vortex_leaving_through_the_far_field_reflects_less_than_with_free_stream():
    """A vortex (peak swirl g = 0.3 V, core 0.1 L) convected out of the unit box at M = 0.001.

    The reflection is the difference from the same computation on a 3x larger box (the same
    cells where they overlap, its boundary far away): RMS over the unit box of the velocity
    difference / g and of the pressure difference / (rho V g), when the vortex centre crosses
    the outflow (t V / L = 0.5) and after it (0.75).
    """
    n, h, g, rc, dt = 16, 1.0 / 16, 0.3, 0.1, 0.02
    cond = dewing.FlowConditions(reynolds=200, velocity=1.0, chord=1.0, alpha_deg=0.0,
                                 mach=0.001)

    def start(mesh, kind):
        # k = 1: the preconditioned waves (with the default k = 2 the far field reflects the
        # vortex more: velocity 2.9e-2 g at t* 0.5, against 1.7e-2).
        s = dewing.FlowSolver(mesh, cond, {"edges": kind}, far_field_speed_ratio=1.0)
        xc = mesh.centroids
        r2 = ((xc[:, 0] - 0.5) ** 2 + (xc[:, 1] - 0.5) ** 2) / rc**2
        w = np.tile(cond.free_stream_state(), (mesh.n_cells, 1))
        e = g * np.exp(-0.5 * r2)
        w[:, 1] -= e * (xc[:, 1] - 0.5) / rc
        w[:, 2] += e * (xc[:, 0] - 0.5) / rc
        w[:, 0] -= 0.5 * cond.density * g**2 * np.exp(-r2)  # cyclostrophic balance
        s.state = w
        return s

    big = _box_mesh(3 * n, 3 * n, -1.0, -1.0, h)
    xb = big.centroids
    inside = np.all((xb > 0) & (xb < 1), axis=1)
    # Both meshes number their cells row by row, so the overlap keeps the small box's order.
    assert np.allclose(xb[inside], _box_mesh(n, n, 0.0, 0.0, h).centroids, atol=1e-12)
    times = (0.5, 0.75)
    ref = start(big, "free_stream")
    w_ref = {}
    for t in times:
        ref.run(t, dt)
        w_ref[t] = ref.state[inside]
    reflection = {}
    for kind in ("far_field", "free_stream"):
        small = start(_box_mesh(n, n, 0.0, 0.0, h), kind)
        for t in times:
            small.run(t, dt)
            d = small.state - w_ref[t]
            reflection[kind, t] = (np.sqrt(np.mean(d[:, 1] ** 2 + d[:, 2] ** 2)) / g,
                                   np.sqrt(np.mean(d[:, 0] ** 2)) / (cond.density * g))
    for (kind, t), (du, dp) in reflection.items():
        print(f"vortex exit, {kind}, t* {t}: reflected velocity {du:.2e} g, pressure "
              f"{dp:.2e} rho V g")
    # Measured at t* = 0.5: velocity 1.7e-2 against 3.9e-2 (0.43x), pressure 1.6e-2 against
    # 4.5e-2 (0.35x); the same at M = 0.05 and on a 32-cell box, so the ratios are the
    # conditions', not the mesh's or the Mach number's. At t* = 0.75 (the vortex gone, what
    # is left): 0.63x and 0.71x. Bounds with 15-40 % margin.
    (du, dp), (du0, dp0) = reflection["far_field", 0.5], reflection["free_stream", 0.5]
    assert du < 0.6 * du0 and dp < 0.6 * dp0, reflection
    assert du < 0.025, reflection
    (du, dp), (du0, dp0) = reflection["far_field", 0.75], reflection["free_stream", 0.75]
    assert du < 0.85 * du0 and dp < 0.85 * dp0, reflection


@pytest.mark.slow
@pytest.mark.parametrize("mode, tolerance", [("boundary", 0.002), ("convected", 0.01)])
def test_a_slow_gust_gives_the_quasi_steady_lift_of_the_rigid_wing(mode, tolerance):
    """A 1 degree gust raised over 60 c/V (a half cosine) and held, on the rigid membrane
    (coarse mesh, far field at 20 c): the lift settles on the steady cl at alpha + 1 degree.
    Measured (dt* = 0.05): boundary 0.4858 against the steady 0.4860 (the far field then is the
    steady problem's); convected 0.4875 (+0.3 %: the flow upstream of the entry line, two chords
    ahead, keeps alpha). Both overshoot to 0.492 at the end of the ramp before settling: a slow,
    lightly damped mode of the separated flow (period ~15 c/V), not of the gust model. The
    mesh is the old coarse preset (300 um first cell): on the refined presets that mode grows
    in long runs (docs/fluid.md, open)."""
    mesh = fv.membrane_mesh(None, n_around=96, n_across=40, first_cell_height=300e-6,
                            far_field_chords=20.0)
    bcs = {g: "wall" for g in mesh.groups}
    bcs["far_field"] = "far_field"

    def flow(alpha):
        cond = dewing.FlowConditions(reynolds=2500, velocity=1.445, chord=0.03, alpha_deg=alpha)
        s = dewing.FlowSolver(mesh, cond, bcs)
        s.solve_steady(tolerance=1e-6)
        return s

    target = flow(5.0).coefficients()["cl"]
    s = flow(4.0)
    tc = s.conditions.convective_time
    ramp = 60 * tc
    h = s.run(110 * tc, 0.1 * tc, gust=lambda t: 0.5 * (1 - np.cos(np.pi * min(t / ramp, 1.0))),
              gust_mode=mode)
    assert h.cl[-1] == pytest.approx(target, rel=tolerance)
    assert abs(h.cl[-1] - h.cl[-50]) < 2e-3  # settled over the last 5 c/V


#: dfg_mesh's options of the whole channel triangulated at once (no mirror symmetry), as the
#: meshes of sessions 8 and before: the general unstructured case for the solver's tests.
UNMIRRORED = {"mirror": False, "cylinder_refinement": 5.0, "wake_refinement": 1.5}


def _dfg_solve(h, quads=False, mesh_options=None, **options):
    """DFG 2D-1 (Re 20, channel with a cylinder) on a Gmsh mesh: (mesh, steady result)."""
    mesh = fv.dfg_mesh(h, quads=quads, **(mesh_options or {}))
    return mesh, fv.dfg_solver(mesh).solve_steady(**options)


def test_dfg_steady_multigrid_converges_on_triangles_and_quads():
    """The steady path on an unstructured triangle mesh (~4 200 cells): converged to a 1e-8
    residual drop by the multigrid-preconditioned Newton-Krylov iteration, in fewer than
    half the Krylov iterations of plain ILU(0), to the same flow; and on quadrilaterals."""
    mesh, r = _dfg_solve(0.03, mesh_options=UNMIRRORED)
    _, r1 = _dfg_solve(0.03, mesh_options=UNMIRRORED, multigrid_levels=1)
    _, rq = _dfg_solve(0.04, quads=True, mesh_options=UNMIRRORED, multigrid_levels=8)
    ref = fv.DFG_2D1_REFERENCE
    print(f"DFG 2D-1, {mesh.n_cells} triangles: multigrid {r.iterations} Newton / "
          f"{r.linear_iterations} Krylov, ILU(0) {r1.iterations} / {r1.linear_iterations}; "
          f"cD {r.cd:.5f} ({100 * (r.cd / ref['cd'] - 1):+.2f} %), cL {r.cl:.5f}; quads: "
          f"{rq.iterations} / {rq.linear_iterations}, cD {rq.cd:.4f}")
    assert r.converged and r1.converged and rq.converged
    assert r.iterations <= 20 and rq.iterations <= 20  # 15 and 14 measured
    assert r.linear_iterations < 0.6 * r1.linear_iterations  # 364 against 822 measured
    assert abs(r.cd - r1.cd) < 1e-5 * r.cd  # the same steady state
    # A coarse mesh (h/5 = 6 mm on the cylinder): cD within 1.5 % (-0.8 % measured).
    assert abs(r.cd / ref["cd"] - 1) < 0.015
    assert abs(rq.cd / ref["cd"] - 1) < 0.03  # 1 181 quadrilaterals: -2.1 % measured


def test_dfg_mesh_mirrored_about_the_cylinder_centre_line():
    """dfg_mesh's default mesh (h = 0.04, triangles only) and the mirrored ring of
    quadrilaterals: every centroid of 0.15 < y < 0.2 reflected about y = 0.2 is another cell's
    centroid (to rounding; above y = 0.3 the band stretched to the top wall at 0.41); the
    cylinder's faces are symmetric and add up to its circumference; the fluid's area is the
    channel's minus the cylinder's polygon. Bad arguments raise ValueError naming them."""
    from scipy.spatial import cKDTree

    g = fv.DFG_2D1_GEOMETRY
    yc, r0 = g["centre"][1], g["diameter"] / 2
    for options in ({}, {"ring": "quads"}):
        mesh = fv.dfg_mesh(0.04, **options)
        c = mesh.centroids
        low = c[c[:, 1] < yc]
        high = c[(c[:, 1] > yc) & (c[:, 1] < 0.3)]
        # (cells reaching above y = 0.3, into the stretched band, excepted)
        d, _ = cKDTree(high).query(low[low[:, 1] > 0.15] * [1.0, -1.0] + [0.0, 2 * yc])
        assert d.max() < 1e-12
        assert abs(mesh.nodes[:, 1].max() - g["height"]) < 1e-15
        cyl = mesh.face_geometry("cylinder")
        n = len(cyl["length"])
        assert n % 2 == 0 and abs(cyl["length"].sum() / (2 * np.pi * r0) - 1) < 1e-3
        wall = np.sort(cyl["centre"][:, 1] - yc)
        assert np.allclose(wall, -wall[::-1], atol=1e-14)
        polygon = 0.5 * n * r0**2 * np.sin(2 * np.pi / n)  # equal faces: a regular polygon
        assert abs(mesh.volumes.sum() - (g["length"] * g["height"] - polygon)) < 1e-12
    assert {len(c) for c in fv.dfg_mesh(0.04).cells} == {3}  # the default: triangles only
    with pytest.raises(ValueError, match="ring"):
        fv.dfg_mesh(0.04, ring="hexagons")
    with pytest.raises(ValueError, match="ring_radius"):
        fv.dfg_mesh(0.04, ring="quads", ring_radius=0.2)
    with pytest.raises(ValueError, match="mirror"):
        fv.dfg_mesh(0.04, boundary_layer=True)
    with pytest.raises(ValueError, match="wake_refinement"):
        fv.dfg_mesh(0.04, wake_refinement=0.5)


def test_dfg_pressure_difference_interpolates_the_wall_pressure_at_the_front_and_back():
    """dfg_pressure_difference on a wall pressure p = cos(theta) + 0.3 sin(theta) given at
    the centres of 37 faces of a polygon with no face centre at 0 or pi (a stub of
    FlowSolver.surface): p(front) - p(back) = -2 to the linear interpolation's error
    (1 - cos(dtheta / 2) at the worst, 3.6e-3 for dtheta = 2 pi / 37)."""
    xc, yc = fv.DFG_2D1_GEOMETRY["centre"]
    theta = 0.1 + 2 * np.pi * np.arange(37) / 37
    centre = np.column_stack([xc + 0.05 * np.cos(theta), yc + 0.05 * np.sin(theta)])
    p = np.cos(theta) + 0.3 * np.sin(theta)
    surf = fv.SurfaceData(centre, -centre, np.ones(37), p, p, np.zeros((37, 2)), p)

    class Stub:
        def surface(self, group):
            assert group == "cylinder"
            return surf

    dp = fv.dfg_pressure_difference(Stub())
    assert abs(dp - (-2.0)) < 2 * (1 - np.cos(np.pi / 37))


@pytest.mark.slow
def test_dfg_2d1_drag_and_lift_on_gmsh_triangles():
    """DFG 2D-1 (Schäfer and Turek 1996) on dfg_mesh's default Gmsh triangle meshes (the half
    channel triangulated and reflected about the cylinder's centre line) of ~10 000 cells and
    five triangulations each of ~45 000 and ~100 000 (h = 0.0085 and 0.0057 times (1 + s),
    s = -2 ... +2 %): every single mesh's cL within 1 % of the reference at both resolutions
    (docs/fluid.md, "DFG 2D-1 on Gmsh triangles"; the triangulations of the whole channel at
    once scatter with a standard deviation of 1.9 % at 45 000 cells), cD within 0.1 % at
    45 000 and 0.03 % at 100 000 cells; the Newton and Krylov counts of the steady solve
    independent of the mesh (within 1.5x). About 8 minutes on one idle thread."""
    ref = fv.DFG_2D1_REFERENCE

    def solve(h):
        mesh, r = _dfg_solve(h)
        print(f"DFG 2D-1, {mesh.n_cells} triangles: cD {r.cd:.5f} "
              f"({100 * (r.cd / ref['cd'] - 1):+.3f} %), cL {r.cl:.6f} "
              f"({100 * (r.cl / ref['cl'] - 1):+.2f} %), {r.iterations} Newton, "
              f"{r.linear_iterations} Krylov")
        assert r.converged
        return r

    coarse = solve(0.018)
    spread = np.linspace(-0.02, 0.02, 5)
    medium = [solve(0.0085 * (1 + s)) for s in spread]
    fine = [solve(0.0057 * (1 + s)) for s in spread]
    for r in medium:
        assert r.iterations <= 1.5 * coarse.iterations
        assert r.linear_iterations <= 1.5 * coarse.linear_iterations
    for runs, cd_bound in ((medium, 1e-3), (fine, 3e-4)):
        cd = np.array([r.cd for r in runs])
        cl = np.array([r.cl for r in runs])
        # cD: -0.070 ... -0.060 % (45 000 cells) and -0.011 ... -0.009 % (100 000) measured
        assert np.all(np.abs(cd / ref["cd"] - 1) < cd_bound)
        # cL: -0.62 ... -0.34 % (45 000 cells) and -0.50 ... -0.37 % (100 000) measured; the
        # unmirrored meshes: -4.7 ... +0.3 % and -1.23 ... +0.92 %
        assert np.all(np.abs(cl / ref["cl"] - 1) < 0.01)


def test_rigid_membrane_stays_steady_in_a_long_run_with_the_default_far_field():
    """The steady rigid membrane (coarse preset, Re 2500, M 0.004) marched 16 c/V at dt* 0.02.
    With the preconditioned far-field waves (k = 1) the boundary reflects an outgoing acoustic
    wave with the coefficient -(1 - 2M): the domain's acoustic mode (nearly uniform pressure,
    period ~0.5 c/V) grows from round-off to a cl range of ~1e-3 by t* 16 and a failed step at
    t* ~ 18. With the default k = 2 it decays: cl stays constant to 1e-9 (docs/fluid.md; about
    60 s)."""
    mesh = fv.membrane_mesh("coarse", support_length=0.0)
    cond = dewing.FlowConditions(reynolds=2500, velocity=1.445, chord=0.03, alpha_deg=4.0)
    bcs = {g: "wall" for g in mesh.groups}
    bcs["far_field"] = "far_field"
    tc, spread, swing = cond.convective_time, {}, {}
    for k in (1.0, 2.0):
        s = dewing.FlowSolver(mesh, cond, bcs, far_field_speed_ratio=k)
        s.solve_steady(tolerance=1e-6)
        s.run(12 * tc, 0.02 * tc)
        h = s.run(16 * tc, 0.02 * tc)
        spread[k] = float(h.cl.max() - h.cl.min())
        p = s.state[:, 0] @ mesh.volumes / mesh.volumes.sum()
        swing[k] = abs(p) / cond.dynamic_pressure
    print(f"cl range over t* 12-16: k = 1: {spread[1.0]:.2e}, k = 2: {spread[2.0]:.2e}; "
          f"mean gauge pressure at t* 16: {swing[1.0]:.2e} / {swing[2.0]:.2e} q")
    assert spread[2.0] < 1e-7
    assert spread[1.0] > 1e3 * spread[2.0] and spread[1.0] > 1e-5
