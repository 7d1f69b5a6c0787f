"""Verification of the structural model against closed-form membrane mechanics (issue 2, part 4).

Every tolerance is stated with its reason. sigma0 and h below come from the closed-form
homogeneous Gent strip (conftest.analytic_strip), not from the code under test.
"""

import numpy as np
import pytest

import dewing
from dewing.analysis import zero_crossings
from dewing import InstabilityError


def _prestress(model, strip):
    m = model.membrane
    lh, sigma = strip(m.material, m.prestretch, m.spanwise_stretch)
    return sigma, lh * m.thickness  # Pa, m


def test_prestress_tension_matches_closed_form(reference_model, strip):
    """Interior tension equals the closed form at the interior stretch, to solver precision;
    the lower-edge pins shorten that stretch by less than 0.05 % of lambda_p."""
    m = reference_model.membrane
    s = reference_model.prestressed
    i = m.n_chord // 2
    lx = (s.position[i + 1, 0] - s.position[i - 1, 0]) / (2 * m.stress_free_chord / m.n_chord)
    assert lx == pytest.approx(m.prestretch, rel=1e-3)  # measured: 5.3e-4 short at n = 800
    lh, sigma = strip(m.material, lx, m.spanwise_stretch)
    np.testing.assert_allclose(s.tension[100:701], sigma * lh * m.thickness, rtol=1e-6)
    np.testing.assert_allclose(s.thickness_element[100:700], lh * m.thickness, rtol=1e-6)


def test_end_face_supports_give_the_homogeneous_prestress(strip):
    model = dewing.StructuralModel(dewing.Membrane(supports="end_faces"))
    sigma0, h = _prestress(model, strip)
    np.testing.assert_allclose(model.prestressed.tension, sigma0 * h, rtol=1e-6)
    m = model.membrane
    f = model.modes(2).frequencies
    expected = np.arange(1, 3) / (2 * m.chord) * np.sqrt(sigma0 / m.material.density)
    # Clamped ends add the bending boundary layers of a tensioned beam, f ~ f_string (1 + 2l/c)
    # with l = h sqrt(E / 12 sigma) ~ 70 um: +0.3 % here (+0.35 % measured); 1 %.
    np.testing.assert_allclose(f, expected, rtol=1e-2)


def test_string_frequencies_at_default_mesh(reference_model, strip):
    """f_n = n/(2c) sqrt(sigma/rho) for n = 1, 2, 3: within 1 % with sigma from the prestretch
    (the issue's criterion; the lower-edge pins lower sigma by 1.7 %, so f by 0.9 %), and within
    0.2 % with the model's interior stress (discretisation (pi n/N)^2/24 ~ 1e-6, the support
    boundary layers ~1e-3)."""
    sigma0, _ = _prestress(reference_model, strip)
    m = reference_model.membrane
    f = reference_model.modes(3).frequencies
    rho = m.material.density
    expected = np.arange(1, 4) / (2 * m.chord) * np.sqrt(sigma0 / rho)
    np.testing.assert_allclose(f, expected, rtol=1e-2)
    pre = reference_model.prestressed
    sigma = np.median(pre.tension_element / pre.thickness_element)
    np.testing.assert_allclose(f, np.arange(1, 4) / (2 * m.chord) * np.sqrt(sigma / rho), rtol=2e-3)


@pytest.mark.parametrize("voltage", [150.0, 250.0, 400.0])
def test_frequency_drop_with_voltage_follows_eq6(reference_model, strip, voltage):
    """sigma(V) = sigma0 - eps (V/h)^2 (Eq. 6): f(V)/f(0) = sqrt(sigma(V)/sigma0), within 1 %."""
    sigma0, h = _prestress(reference_model, strip)
    eps = reference_model.membrane.material.permittivity
    f0 = reference_model.modes(1).frequencies[0]
    fV = reference_model.modes(1, voltage=voltage).frequencies[0]
    expected = np.sqrt((sigma0 - eps * (voltage / h) ** 2) / sigma0)
    assert fV / f0 == pytest.approx(expected, rel=1e-2)


def test_small_pressure_deflection_matches_string_formula(reference_model, strip):
    """delta = p c^2 / (8 T) within 2 % for a deflection of 1e-4 c, T from the prestretch."""
    sigma0, h = _prestress(reference_model, strip)
    c, T = reference_model.membrane.chord, sigma0 * h
    p = 8 * T * 1e-4 * c / c**2
    s = reference_model.solve_static(pressure_jump=p)
    mid = reference_model.membrane.n_chord // 2
    assert s.deflection[mid] == pytest.approx(p * c**2 / (8 * T), rel=2e-2)
    # and the shape is the parabola 4 delta x (c - x) / c^2
    x = s.x
    parabola = 4 * s.deflection[mid] * x * (c - x) / c**2
    assert np.max(np.abs(s.deflection - parabola)) < 2e-2 * s.deflection[mid]


def test_step_load_matches_string_solution(reference_model):
    """A pressure on the front half only (face values, piecewise constant): T w'' = -p gives
    w(c/4) = w(c/2) = p c^2/(16 T) and w(3c/4) = p c^2/(32 T); T is the model's own prestress
    tension, verified above; 2 % as for the uniform load."""
    m = reference_model.membrane
    c, n = m.chord, m.n_chord
    T = float(np.median(reference_model.prestressed.tension))
    p = 8 * T * 1e-4 * c / c**2
    xc = (np.arange(n) + 0.5) * c / n
    s = reference_model.solve_static(pressure_jump=np.where(xc < c / 2, p, 0.0))
    w = s.deflection
    assert w[n // 4] == pytest.approx(p * c**2 / (16 * T), rel=2e-2)
    assert w[n // 2] == pytest.approx(p * c**2 / (16 * T), rel=2e-2)
    assert w[3 * n // 4] == pytest.approx(p * c**2 / (32 * T), rel=2e-2)


def test_slack_under_load_is_named_at_the_full_load():
    """Under a pressure the membrane stays in tension past the vacuum slack voltage, and the
    voltage it reports does not depend on how far the search ramps."""
    model = dewing.StructuralModel(dewing.Membrane(n_chord=100))
    v_vacuum = model.slack_voltage()
    s = model.solve_static(pressure_jump=0.6, voltage=1.1 * v_vacuum)
    assert np.min(s.tension) > 0.0
    v1 = model.slack_voltage(pressure_jump=0.02, v_max=1000.0)
    v2 = model.slack_voltage(pressure_jump=0.02, v_max=3000.0)
    assert v1 == pytest.approx(v2, abs=1.0)


def test_slack_voltage_is_detected_and_named(strip):
    model = dewing.StructuralModel(dewing.Membrane(n_chord=100))
    sigma0, h = _prestress(model, strip)
    v_slack = h * np.sqrt(sigma0 / model.membrane.material.permittivity)
    with pytest.raises(InstabilityError) as err:
        model.solve_static(voltage=1.1 * v_slack)
    # slack is declared at 1 % of the prestress tension: V = sqrt(0.99) v_slack; 1 %.
    assert err.value.voltage == pytest.approx(v_slack, rel=1e-2)
    assert "V" in str(err.value)
    assert model.slack_voltage() == pytest.approx(v_slack, rel=1e-2)


def test_chordwise_prestretch_reading(strip):
    """Chordwise-only prestretch: plane strain at spanwise stretch 1, string formula again."""
    model = dewing.StructuralModel(dewing.Membrane(n_chord=200, prestretch_mode="chordwise"))
    m = model.membrane
    lh, sigma0 = strip(m.material, m.prestretch, 1.0)
    f = model.modes(2).frequencies
    expected = np.arange(1, 3) / (2 * m.chord) * np.sqrt(sigma0 / m.material.density)
    np.testing.assert_allclose(f, expected, rtol=1e-2)
    # and it is softer than the equibiaxial reading (sigma 1.6 kPa against 2.3 kPa)
    assert sigma0 < strip(m.material, 1.02, 1.02)[1]


def test_paper_camber_under_aerodynamic_load(reference_model):
    """Section IV: y/c = 0.02 at C_l = 0.47. A uniform p = C_l q (q = rho V^2 / 2 at 1.445 m/s)
    must give a camber of that order; the real load is not uniform, hence the 15 % band."""
    q = 0.5 * 1.225 * 1.445**2
    s = reference_model.solve_static(pressure_jump=0.47 * q)
    assert s.max_deflection / 0.03 == pytest.approx(0.02, rel=0.15)


def test_half_electrode_lies_between_none_and_full():
    base = dict(n_chord=200)
    p, V = 0.5, 300.0
    full = dewing.StructuralModel(dewing.Membrane(**base)).solve_static(pressure_jump=p, voltage=V)
    half_model = dewing.StructuralModel(dewing.Membrane(electrode="first_half", **base))
    half = half_model.solve_static(pressure_jump=p, voltage=V)
    none = half_model.solve_static(pressure_jump=p)
    assert none.max_deflection < half.max_deflection < full.max_deflection


@pytest.mark.parametrize("supports", ["end_faces", "lower_edge"])
def test_mesh_convergence_of_deflection_and_frequency(supports, record_property):
    """Observed order of the mid-chord deflection and first frequency with n_chord.

    The error is dominated by the bending boundary layers at the supports, resolved by one
    trilinear element through the thickness (which locks in bending at large aspect ratios), so
    the convergence is pre-asymptotic at these meshes. Measured (docs/structure.md): with
    end-face supports the order rises from 1.1 to 1.6 between n = 50 and 1600; with the
    paper's lower-edge pins it is irregular (the pinned corner is a point load) but the
    solution changes by < 0.2 % from 800 to 1600 elements.
    """
    ns = [200, 400, 800, 1600]
    defl, freq = [], []
    for n in ns:
        model = dewing.StructuralModel(dewing.Membrane(n_chord=n, supports=supports))
        defl.append(model.solve_static(pressure_jump=0.3).deflection[n // 2])
        freq.append(model.modes(1).frequencies[0])
    defl, freq = np.array(defl), np.array(freq)

    def order(v):
        return np.log2(abs(v[-3] - v[-2]) / abs(v[-2] - v[-1]))

    p_defl, p_freq = order(defl), order(freq)
    record_property("deflection_order", p_defl)
    record_property("frequency_order", p_freq)
    print(f"{supports}: observed orders deflection {p_defl:.2f}, frequency {p_freq:.2f}")
    if supports == "end_faces":
        assert p_freq > 1.2 and p_defl > 1.2
    assert abs(freq[-1] / freq[-2] - 1) < 2e-3
    assert abs(defl[-1] / defl[-2] - 1) < 3e-3


def test_free_vibration_period_matches_first_mode():
    """Release from a static sag: the mid-chord oscillates at f1 (within 1 %).

    rho_inf = 0.9: the trapezoidal rule (rho_inf = 1) conserves energy only for linear systems
    and lets the undamped, very stiff through-thickness modes break Newton here; at
    omega dt = 2 pi / 100 the algorithmic damping of the first mode is O((omega dt)^3).
    """
    model = dewing.StructuralModel(dewing.Membrane(n_chord=200))
    f1 = model.modes(1).frequencies[0]
    sag = model.solve_static(pressure_jump=0.05)
    ts = model.time_stepper(sag, rho_inf=0.9)
    dt = 1.0 / (f1 * 100)
    mid = model.membrane.n_chord // 2
    t, w = [0.0], [sag.deflection[mid]]
    for _ in range(300):
        ts.step(dt)
        t.append(ts.time)
        w.append(ts.state.deflection[mid])
    t, w = np.array(t), np.array(w)
    crossings = zero_crossings(t, w, "both")
    period = 2 * np.mean(np.diff(crossings))
    assert 1.0 / period == pytest.approx(f1, rel=1e-2)
    # little numerical damping of the first mode: the amplitude is kept within 2 %
    assert np.max(w[-100:]) == pytest.approx(w[0], rel=2e-2)


def test_save_restore_redoes_a_step_exactly(reference_model):
    ts = reference_model.time_stepper()
    ts.step(1e-4, pressure_jump=0.3)
    snap = ts.save()
    ts.step(1e-4, pressure_jump=0.3, voltage=200.0)
    first = ts.state.u.copy()
    ts.restore(snap)
    assert ts.time == pytest.approx(1e-4)
    ts.step(1e-4, pressure_jump=0.3, voltage=200.0)
    # the snapshot keeps the factorisation it had (copy on write): the redo is bitwise
    np.testing.assert_array_equal(ts.state.u, first)
    # a snapshot of another model is refused, even of the same size
    other = dewing.StructuralModel(dewing.Membrane(n_chord=reference_model.membrane.n_chord,
                                                   thickness=0.06e-3)).time_stepper()
    with pytest.raises(ValueError, match="another structural model"):
        other.restore(snap)


def test_shear_tractions_change_the_tension_by_equilibrium():
    """Chordwise equilibrium of the flat strip: dT/dx = -(tau_upper + tau_lower) with the
    tractions positive towards the trailing edge; the pins take the difference."""
    model = dewing.StructuralModel(dewing.Membrane(n_chord=200))
    tau_u, tau_l = 0.02, 0.01
    s = model.solve_static(upper_shear=tau_u, lower_shear=tau_l)
    xc = 0.5 * (s.x[1:] + s.x[:-1])
    mid = slice(20, 180)  # away from the pinned ends
    slope = np.polyfit(xc[mid], s.tension_element[mid], 1)[0]
    # O(h/c) from the offset of the faces from the mid-surface: 1 %
    assert slope == pytest.approx(-(tau_u + tau_l), rel=1e-2)


def test_one_face_pressure_acts_like_the_jump():
    """lower_pressure = p is pressure_jump = p plus an ambient p/2 on both faces, which only
    squeezes the 48 um thickness: the same deflection to 0.1 %."""
    model = dewing.StructuralModel(dewing.Membrane(n_chord=200))
    a = model.solve_static(lower_pressure=0.2)
    b = model.solve_static(pressure_jump=0.2)
    c = model.solve_static(upper_pressure=-0.2)
    mid = model.membrane.n_chord // 2
    assert a.deflection[mid] > 0
    assert a.deflection[mid] == pytest.approx(b.deflection[mid], rel=1e-3)
    assert c.deflection[mid] == pytest.approx(b.deflection[mid], rel=1e-3)


def test_negative_eigenvalue_count_is_the_inertia():
    import scipy.sparse as sp

    from dewing import _core

    D = sp.diags([3.0, -1.0, 2.0, -0.5, 4.0]).tocsc()
    Q = sp.csc_matrix(np.linalg.qr(np.random.default_rng(1).standard_normal((5, 5)))[0])
    assert _core.fe.negative_eigenvalue_count(sp.csc_matrix(Q @ D @ Q.T)) == 2
    assert _core.fe.negative_eigenvalue_count(sp.identity(5, format="csc")) == 0
