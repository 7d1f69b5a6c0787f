"""The coupled model on a small case: conservative load transfer, the quasi-steady start, and
strongly coupled steps (IQN-ILS against Aitken and plain fixed point)."""

import numpy as np
import pytest

import dewing
from dewing import fsi

DT_STAR = 0.01


@pytest.fixture(scope="module")
def case(coupled_case):
    """conftest.coupled_case: the paper's conditions on a small O-grid (1 536 cells) about a
    60-element membrane at its quasi-steady equilibrium."""
    return coupled_case


def test_quasi_steady_start_cambers_the_membrane_and_raises_the_lift(case):
    m, flow, cm, state, _ = case
    camber = state.max_deflection / m.membrane.chord
    # The paper's converged case: y/c 0.020, cl 0.47 (here a coarse mesh and structure).
    assert 0.012 < camber < 0.025
    assert 0.44 < flow.coefficients()["cl"] < 0.52
    assert cm.quasi_steady_iterations <= 15


def test_load_transfer_conserves_the_fluid_force_and_moment(case):
    m, flow, cm, _, snap = case
    flow.restore(snap)
    f = cm.nodal_forces()
    loads = flow.wall_loads(["upper", "lower"])
    fx, fy = f[0::2], f[1::2]
    np.testing.assert_allclose([fx.sum(), fy.sum()], loads["force"], rtol=1e-12, atol=1e-15)
    x = cm.stepper.state.node_positions.reshape(-1, 2)
    moment = float(np.sum(x[:, 0] * fy - x[:, 1] * fx))
    assert moment == pytest.approx(loads["moment"], rel=1e-11, abs=1e-16)


def test_strong_coupling_methods_agree_and_iqn_ils_takes_fewest_sub_iterations(case):
    """A 300 V step from the equilibrium, three steps at dt* = 0.01 (mass ratio
    rho_s h / (rho_f c) = 1.5): every method reaches the same interface, IQN-ILS in the
    fewest sub-iterations (measured 4-5 for IQN-ILS, 6 Aitken, 7 fixed point)."""
    m, flow, _, state, snap = case
    dt = DT_STAR * flow.conditions.convective_time
    out = {}
    for method in ("iqn-ils", "aitken", "fixed-point"):
        flow.restore(snap)
        cm = dewing.CoupledModel(m, flow, method=method, tolerance=1e-5, state=state,
                                 relaxation=1.0 if method == "fixed-point" else 0.5)
        its = [len(cm.step(dt, voltage=300.0).history) for _ in range(3)]
        out[method] = (its, np.array(cm.stepper.state.deflection))
    its = {k: sum(v[0]) for k, v in out.items()}
    assert its["iqn-ils"] < its["aitken"] <= its["fixed-point"], its
    assert max(out["iqn-ils"][0]) <= 6
    ref = out["iqn-ils"][1]
    for method in ("aitken", "fixed-point"):
        # the interface tolerance 1e-5 thicknesses (5e-10 m) of each method, plus the flow's
        np.testing.assert_allclose(out[method][1], ref, rtol=0, atol=2e-3 * np.abs(ref).max())


def test_a_coupled_step_redone_after_restore_is_bitwise_the_same(case):
    m, flow, _, state, snap = case
    flow.restore(snap)
    cm = dewing.CoupledModel(m, flow, tolerance=1e-5, state=state)
    dt = DT_STAR * flow.conditions.convective_time
    cm.step(dt, voltage=200.0)
    s = cm.save()
    a = cm.step(dt, voltage=250.0)
    first = (np.array(cm.stepper.state.u), flow.state, flow.coefficients()["cl"])
    cm.restore(s)
    b = cm.step(dt, voltage=250.0)
    np.testing.assert_array_equal(cm.stepper.state.u, first[0])
    np.testing.assert_array_equal(flow.state, first[1])
    assert flow.coefficients()["cl"] == first[2]
    assert list(a.history) == list(b.history)


def test_run_records_the_coupled_history(case, tmp_path):
    m, flow, _, state, snap = case
    flow.restore(snap)
    cm = dewing.CoupledModel(m, flow, tolerance=1e-4, state=state)
    tc = flow.conditions.convective_time
    h = cm.run(0.04 * tc, DT_STAR * tc, voltage=lambda t: 250.0 * min(1.0, t / (0.02 * tc)),
               vtk_every=0.02, vtk_folder=tmp_path / "vtk")
    assert h.time.shape == (3,)  # the start and every 0.02 c/V
    assert h.deflection.shape == (3, 61)
    assert h.voltage[-1] == pytest.approx(250.0)
    assert np.all(h.sub_iterations[1:] >= 1) and np.all(h.interface_residual[1:] <= 1e-4)
    assert h.camber.shape == (3, 2)
    # Flow fields on request: one file per 0.02 c/V, on the moved mesh, readable by meshio.
    import meshio

    files = sorted((tmp_path / "vtk").glob("flow_*.vtk"))
    assert [f.name for f in files] == ["flow_000002.vtk", "flow_000004.vtk"]
    assert meshio.read(files[-1]).points.shape[0] == flow.mesh.n_nodes
    path = h.write(tmp_path / "run.h5", case={"voltage": "ramp to 250 V"})
    back = fsi.read_history(path)
    np.testing.assert_array_equal(back.deflection, h.deflection)
    np.testing.assert_array_equal(back.cl, h.cl)
    assert back.chord == h.chord
    from dewing.io import read_h5

    _, attrs = read_h5(path)
    assert attrs["units"]["deflection"] == "m" and attrs["case"]["voltage"] == "ramp to 250 V"


def test_a_fluid_mesh_off_the_structure_is_refused():
    m = dewing.StructuralModel(dewing.Membrane(n_chord=40, supports="end_faces"))
    mesh = dewing.fv.membrane_mesh(None, n_around=64, n_across=12, first_cell_height=3e-4,
                                   far_field_chords=5.0, support_length=0.0)  # not shifted
    cond = dewing.FlowConditions(reynolds=2500, velocity=1.445, chord=0.03, alpha_deg=4.0)
    bcs = {g: "wall" for g in mesh.groups}
    bcs["far_field"] = "far_field"
    with pytest.raises(ValueError, match="do not match the structure"):
        dewing.CoupledModel(m, dewing.FlowSolver(mesh, cond, bcs))
    with pytest.raises(ValueError, match="method"):
        dewing.CoupledModel(m, dewing.FlowSolver(mesh, cond, bcs), method="newton")


def test_a_coupled_run_resumes_from_its_checkpoint_bitwise(case, tmp_path):
    """Stopped after 3 steps and resumed by new objects (from the file alone), the run ends as
    an uninterrupted one with the same checkpoint steps, to the last bit."""
    m, flow, _, state, snap = case
    dt = DT_STAR * flow.conditions.convective_time

    def fresh():
        flow.restore(snap)
        return dewing.CoupledModel(m, flow, tolerance=1e-5, state=state)

    volts = lambda t: 300.0 * min(1.0, t / (3 * dt))  # noqa: E731
    h_full = fresh().run(6 * dt, dt, voltage=volts, record_every=None,
                         checkpoint=tmp_path / "full.ckpt", checkpoint_every=3)
    ckpt = tmp_path / "run.ckpt"
    fresh().run(3 * dt, dt, voltage=volts, record_every=None, checkpoint=ckpt, checkpoint_every=3)
    h = fresh().run(6 * dt, dt, voltage=volts, record_every=None, checkpoint=ckpt,
                    checkpoint_every=3)
    for name in ("time", "cl", "deflection", "sub_iterations", "interface_residual", "voltage"):
        np.testing.assert_array_equal(getattr(h, name), getattr(h_full, name), err_msg=name)


def test_the_coupled_step_is_second_order_in_time(case):
    """A voltage ramp (0 -> 300 V as a quarter sine over 0.16 c/V) from the equilibrium, with
    dt* = 0.04, 0.02, 0.01, 0.005, interface and flow converged tightly: the mid-chord
    displacement at the end converges with observed orders 1.96 and 2.22 (measured; BDF2 fluid,
    generalized-alpha structure). cl is not yet in its asymptotic range at these steps (its
    pressure follows the discrete wall acceleration): docs/fsi.md."""
    m, flow, _, state, snap = case
    tc = flow.conditions.convective_time
    t_end = 0.16 * tc
    volts = lambda t: 300.0 * np.sin(0.5 * np.pi * min(1.0, t / t_end))  # noqa: E731
    y = []
    for n in (4, 8, 16, 32):
        flow.restore(snap)
        c = dewing.CoupledModel(m, flow, tolerance=1e-8, state=state, max_sub_iterations=60,
                                flow_options=dict(tolerance=1e-10, residual_tolerance=1e-13,
                                                  linear_tolerance=0.01))
        h = c.run(t_end, t_end / n, voltage=volts, record_every=None)
        y.append(h.deflection[-1, 30])
    y = np.array(y)
    orders = np.log2(np.abs(np.diff(y)[:-1] / np.diff(y)[1:]))
    assert np.all(orders > 1.8), orders


def test_the_history_records_station_pressures_whose_jump_carries_the_lift(case):
    """pressure_jump = lower - upper at the stations (interpolated from the wetted faces):
    its chordwise integral is the pressure force normal to the chord, to the interpolation's
    end error (measured 1.4 % on this 64-face-a-side mesh)."""
    m, flow, _, state, snap = case
    flow.restore(snap)
    cm = dewing.CoupledModel(m, flow, tolerance=1e-4, state=state)
    h = cm.run(0.02 * flow.conditions.convective_time, DT_STAR * flow.conditions.convective_time)
    assert h.pressure_jump.shape == h.deflection.shape
    np.testing.assert_array_equal(h.pressure_jump, h.pressure_lower - h.pressure_upper)
    fy = flow.wall_loads(["upper", "lower"])["pressure_force"][1]
    assert np.trapezoid(h.pressure_jump[-1], h.x) == pytest.approx(fy, rel=0.03)
    # Suction on top, over-pressure below, strongest near the leading edge.
    assert np.mean(h.pressure_upper[-1]) < 0 < np.mean(h.pressure_lower[-1])
    assert np.argmax(h.pressure_jump[-1]) < len(h.x) // 4


def test_a_convected_gust_raises_the_lift_once_it_reaches_the_membrane(case):
    """A 1 degree gust front entering a quarter chord upstream (field velocity): the lift does
    not move before the front is near, then rises by about the rigid wing's dcl/dalpha
    (0.067 per degree on the coarse mesh, docs/fsi.md) less the membrane's own response."""
    m, flow, _, state, snap = case
    flow.restore(snap)
    cm = dewing.CoupledModel(m, flow, tolerance=1e-4, state=state)
    cm.enable_convected_gust(0.25 * m.membrane.chord)
    tc = flow.conditions.convective_time
    h = cm.run(1.5 * tc, 0.02 * tc, gust=lambda t: 1.0 if t > 0.5 * tc else 0.0)
    before = h.time_convective < 0.3
    assert np.max(np.abs(h.cl[before] - h.cl[0])) < 2e-3
    assert h.gust_deg[h.time_convective < 0.49].max() < 1e-12 and h.gust_deg[-1] == 1.0
    assert 0.02 < h.cl[-1] - h.cl[0] < 0.12
    assert np.all(h.sub_iterations[1:] <= 10)
    flow._solver.set_gust_field(dewing._core.fv.GustField())  # leave the shared flow as it was
