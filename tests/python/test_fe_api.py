"""User API of the structural model: names, shapes, defaults and argument validation."""

import numpy as np
import pytest

import dewing


def test_defaults_are_the_papers_reference_membrane():
    m = dewing.Membrane()
    assert (m.chord, m.thickness, m.prestretch, m.n_chord) == (0.03, 0.05e-3, 1.02, 800)
    assert m.prestretch_mode == "equibiaxial" and m.spanwise_stretch == 1.02
    mat = m.material
    assert (mat.mu, mat.jm, mat.bulk, mat.eps_r, mat.density) == (20e3, 100.0, 3.8e8, 2.7, 960.0)
    assert mat.permittivity == pytest.approx(2.7 * 8.8541878128e-12, rel=1e-12)
    assert np.all(m.electrode_coverage == 1.0)


@pytest.mark.parametrize(
    "kwargs, name",
    [
        (dict(thickness=0.0), "thickness"),
        (dict(thickness=-1e-5), "thickness"),
        (dict(chord=0.0), "chord"),
        (dict(chord=float("nan")), "chord"),
        (dict(prestretch=0.99), "prestretch"),
        (dict(prestretch=1.0), "prestretch"),
        (dict(n_chord=0), "n_chord"),
        (dict(n_chord=2.5), "n_chord"),
        (dict(n_chord=None), "n_chord"),
        (dict(n_chord="abc"), "n_chord"),
        (dict(n_chord=float("nan")), "n_chord"),
        (dict(prestretch_mode="radial"), "prestretch_mode"),
        (dict(electrode=np.ones(5)), "electrode"),
        (dict(electrode="middle"), "electrode"),
        (dict(material="VHB"), "material"),
    ],
)
def test_bad_membrane_arguments_raise_value_error_naming_them(kwargs, name):
    with pytest.raises(ValueError, match=name):
        dewing.Membrane(**kwargs)


@pytest.mark.parametrize("name", ["mu", "jm", "bulk", "eps_r", "density"])
def test_bad_material_constants_are_named(name):
    with pytest.raises(ValueError, match=name):
        dewing.GentMaterial(**{name: -1.0})


@pytest.fixture(scope="module")
def small():
    return dewing.StructuralModel(dewing.Membrane(n_chord=40))


@pytest.mark.parametrize(
    "kwargs, name",
    [
        (dict(pressure_jump=np.ones(7)), "pressure_jump"),
        (dict(pressure_jump=np.ones((41, 2))), "pressure_jump"),
        (dict(pressure_jump=np.full(41, np.nan)), "pressure_jump"),
        (dict(pressure_jump=float("nan")), "pressure_jump"),
        (dict(upper_shear=np.r_[np.ones(40), np.inf]), "upper_shear"),
        (dict(voltage=float("nan")), "voltage"),
        (dict(voltage=-10.0), "voltage"),
    ],
)
def test_bad_loads_raise_value_error_naming_them(small, kwargs, name):
    with pytest.raises(ValueError, match=name):
        small.solve_static(**kwargs)


def test_state_arrays_have_documented_shapes(small):
    s = small.solve_static(pressure_jump=0.1)
    n = small.membrane.n_chord
    assert s.x.shape == s.deflection.shape == s.tension.shape == (n + 1,)
    assert s.position.shape == (n + 1, 2)
    assert s.x[0] == 0.0 and s.x[-1] == pytest.approx(small.membrane.chord)
    assert np.all(np.isfinite(s.deflection))
    assert s.deflection[n // 2] > 0  # positive pressure_jump pushes up


def test_loads_accept_scalar_station_element_and_callable_forms(small):
    n, p = small.membrane.n_chord, 0.1
    ref = small.solve_static(pressure_jump=p).deflection
    for form in (np.full(n + 1, p), np.full(n, p), lambda x: p + 0 * x):
        np.testing.assert_allclose(small.solve_static(pressure_jump=form).deflection, ref,
                                   rtol=1e-8, atol=1e-12)


def test_modes_api(small):
    modes = small.modes(3)
    assert modes.frequencies.shape == (3,) and np.all(np.diff(modes.frequencies) > 0)
    assert modes.shapes.shape == (3, small.membrane.n_chord + 1)
    assert np.max(np.abs(modes.shapes), axis=1) == pytest.approx(np.ones(3))
    st = modes.strouhal(1.445)
    np.testing.assert_allclose(st, modes.frequencies * 0.03 / 1.445)
    with pytest.raises(ValueError, match="n"):
        small.modes(0)
    with pytest.raises(ValueError, match="n"):
        small.modes(10_000)


def test_time_stepper_rejects_bad_arguments(small):
    with pytest.raises(ValueError, match="rho_inf"):
        small.time_stepper(rho_inf=1.5)
    with pytest.raises(ValueError, match="max_iterations"):
        small.time_stepper(max_iterations=0)
    ts = small.time_stepper()
    with pytest.raises(ValueError, match="dt"):
        ts.step(0.0)
    with pytest.raises(ValueError, match="pressure_jump"):
        ts.step(1e-4, pressure_jump=np.ones(3))
    assert ts.time == 0.0  # a rejected step leaves the state untouched


def test_initial_state_must_belong_to_the_model(small):
    other = dewing.StructuralModel(dewing.Membrane(n_chord=40))
    with pytest.raises(ValueError, match="initial"):
        small.solve_static(pressure_jump=0.1, initial=other.prestressed)


def test_run_records_history_and_resumes_from_checkpoint(tmp_path):
    model = dewing.StructuralModel(dewing.Membrane(n_chord=40))
    dt, t_end = 2e-4, 40 * 2e-4
    forcing = dict(pressure_jump=lambda t: 0.3 * min(1.0, t / 2e-3), voltage=lambda t: 100.0)
    # The uninterrupted run checkpoints as often: a checkpoint drops the cached factorisation
    # (the file cannot hold it), so both runs refactorise at the same steps.
    straight = model.time_stepper().run(t_end, dt, stations=[10, 20], checkpoint=tmp_path / "full",
                                        checkpoint_every=5, **forcing)
    assert straight.time.shape == (41,) and straight.deflection.shape == (41, 2)
    assert straight.iterations.shape == (40,) and straight.voltage[-1] == 100.0

    # Interrupt after 25 steps (a checkpoint every 5), then resume in a fresh stepper.
    ckpt = tmp_path / "run.npz"
    model.time_stepper().run(25 * dt, dt, stations=[10, 20], checkpoint=ckpt, checkpoint_every=5,
                             **forcing)
    resumed = model.time_stepper().run(t_end, dt, stations=[10, 20], checkpoint=ckpt,
                                       checkpoint_every=5, **forcing)
    np.testing.assert_array_equal(resumed.time, straight.time)
    np.testing.assert_array_equal(resumed.deflection, straight.deflection)
    np.testing.assert_array_equal(resumed.iterations, straight.iterations)
    with pytest.raises(ValueError, match="checkpoint"):
        model.time_stepper().run(t_end, 2 * dt, stations=[10, 20], checkpoint=ckpt)
    with pytest.raises(ValueError, match="stations"):
        model.time_stepper().run(t_end, dt, stations=[99])
    with pytest.raises(ValueError, match="stations"):
        model.time_stepper().run(t_end, dt, stations=[1.5])
    with pytest.raises(ValueError, match="checkpoint_every"):
        model.time_stepper().run(t_end, dt, checkpoint=tmp_path / "x.npz", checkpoint_every=0)


def test_loads_of_different_forms_combine_and_blend(small):
    n = small.membrane.n_chord
    faces, stations = np.linspace(0.1, 0.2, n), np.linspace(0.0, 0.05, n + 1)
    a = small.solve_static(pressure_jump=faces, upper_shear=stations)
    # continuing from a state loaded in one form to a load in the other form works
    b = small.solve_static(pressure_jump=stations, upper_shear=faces, initial=a)
    ts = small.time_stepper(a)
    ts.step(1e-4, pressure_jump=stations, lower_shear=faces)
    assert np.all(np.isfinite(b.deflection)) and np.all(np.isfinite(ts.state.deflection))


def test_combined_load_forms_give_the_consistent_nodal_forces_of_the_closed_form(small):
    """A pressure jump in station values (linear on each face) plus face pressures in face
    values (constant on each face), on the deformed faces of a loaded state: the external force
    equals the closed form of follower pressure with linear shape functions, face by face,
    L/6 (2 p_a + p_b) and L/6 (p_a + 2 p_b) along the inward normal, to round-off."""
    n = small.membrane.n_chord
    stations, faces = np.linspace(0.0, 0.3, n + 1), np.linspace(0.2, 0.1, n)
    state = small.solve_static(pressure_jump=0.4)
    # the jump in station values; a further jump in face values split over the two faces
    f_ext = small.external_force(state, pressure_jump=stations, lower_pressure=0.5 * faces,
                                 upper_pressure=-0.5 * faces)
    expected = np.zeros_like(f_ext)
    x = state.node_positions
    for j, half in ((0, +0.5), (1, -0.5)):  # lower face: +jump/2 on it; upper: -jump/2
        ends = half * (np.column_stack([stations[:-1], stations[1:]]) + faces[:, None])
        for e in range(n):
            t = x[e + 1, j] - x[e, j]
            length = np.linalg.norm(t)
            inward = np.array([-t[1], t[0]]) / length  # left of the lower face's direction: up
            if j == 1:
                inward = -inward  # the upper face's outward normal is up; pressure pushes down
            pa, pb = ends[e]
            a, b = 2 * (2 * e + j), 2 * (2 * (e + 1) + j)
            expected[a:a + 2] += length / 6 * (2 * pa + pb) * inward
            expected[b:b + 2] += length / 6 * (pa + 2 * pb) * inward
    free = small.free_dofs
    np.testing.assert_allclose(f_ext[free], expected[free], rtol=0,
                               atol=1e-12 * np.abs(expected).max())


def test_time_stepper_state_carries_its_loads(small):
    ts = small.time_stepper()
    ts.step(1e-4, pressure_jump=0.3)
    state = ts.state
    same = dewing.StaticState(small, state.u, small.actuation(pressure_jump=0.3))
    np.testing.assert_allclose(np.abs(small.residual(state)).max(),
                               np.abs(small.residual(same)).max())


def test_a_step_newton_cannot_reach_is_taken_in_sub_steps():
    """A cambered membrane (0.6 Pa, 100 elements) held at 300 V, then dropped to 250 V at
    dt* = 0.01: Newton diverges at the step after the drop (measured). With sub-steps (the
    default) the step is taken in 2 or more parts, and equals those parts taken one by one
    (the loads linear in V^2 in between); max_substeps=1 reports the failure and changes
    nothing."""
    m = dewing.StructuralModel(dewing.Membrane(n_chord=100, supports="end_faces"))
    s0 = m.solve_static(pressure_jump=0.6, voltage=250.0)
    dt = 0.01 * 0.03 / 1.445

    def drive(ts):
        for k in range(11):
            ts.step(dt, pressure_jump=0.6, voltage=300.0 if k < 10 else 250.0)
        return ts

    ts = drive(m.time_stepper(s0))
    snap = ts.save()
    rep = ts.step(dt, pressure_jump=0.6, voltage=250.0)
    assert rep.substeps >= 2
    ref = np.array(ts.state.u)
    ts.restore(snap)
    parts = [ts.step(dt / rep.substeps, pressure_jump=0.6, voltage=250.0).substeps
             for _ in range(rep.substeps)]
    assert parts == [1] * rep.substeps, (rep.substeps, parts)
    np.testing.assert_array_equal(np.array(ts.state.u), ref)  # the same arithmetic
    plain = drive(m.time_stepper(s0, max_substeps=1))
    before = np.array(plain.state.u)
    with pytest.raises(dewing.ConvergenceError, match="sub-steps"):
        plain.step(dt, pressure_jump=0.6, voltage=250.0)
    np.testing.assert_array_equal(np.array(plain.state.u), before)
