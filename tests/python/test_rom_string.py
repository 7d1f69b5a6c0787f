"""The string model of Eqs. 6 and 8 against the structural model (the full hexahedral membrane,
coarse mesh n_chord = 200 so the test stays fast) and against closed forms."""

import dewing
import numpy as np
import pytest
from dewing import rom
from rom_synthetic import EPS0


@pytest.fixture(scope="module")
def structural():
    model = dewing.StructuralModel(dewing.Membrane(n_chord=200))
    model.prestressed  # noqa: B018 - solve once here
    return model


@pytest.fixture(scope="module")
def string(structural):
    s0 = structural.prestressed
    mat = structural.membrane.material
    return rom.StringModel(s0.x, s0.tension_element, s0.thickness_element, mat.density,
                           mat.permittivity)


@pytest.mark.parametrize("voltage", [0.0, 250.0])
def test_vacuum_frequencies_match_the_structural_model(structural, string, voltage):
    fe = structural.modes(3, voltage=voltage).frequencies
    st = string.modes(3, voltage=voltage).frequencies
    # Measured: 0.01 / 0.04 / 0.08 % at 0 V, 0.10 / 0.14 / 0.21 % at 250 V.
    np.testing.assert_allclose(st, fe, rtol=0.01)


def test_static_deflection_matches_the_structural_model(structural, string):
    # 0.1 Pa keeps the structural model near-linear (its tension grows with the sag squared;
    # at 0.5 Pa the string's linear deflection is 2.3 % larger). Measured 0.11 %.
    dp = 0.1
    w_fe = structural.solve_static(pressure_jump=dp).deflection
    w_st = string.static_deflection(dp)
    assert np.max(np.abs(w_st - w_fe)) < 0.02 * np.max(np.abs(w_fe))


def test_uniform_string_against_closed_forms():
    c, T, h, rho, eps = 0.03, 0.111, 4.8e-5, 960.0, 2.7 * EPS0
    x = np.linspace(0, c, 401)
    s = rom.StringModel(x, T, h, rho, eps)
    for V in (0.0, 300.0):
        tension = T - eps * V**2 / h  # Eq. (6)
        f = s.modes(3, voltage=V).frequencies
        exact = np.arange(1, 4) / (2 * c) * np.sqrt(tension / (rho * h))
        # Linear elements with a consistent mass: relative error (k pi / n)^2 / 12 from above.
        np.testing.assert_allclose(f, exact, rtol=3 * (3 * np.pi / 400) ** 2 / 12)
        assert np.all(f >= exact)
    # Uniform pressure: the parabola dp x (c - x) / (2 T), which linear elements get exactly
    # at the nodes.
    w = s.static_deflection(0.2)
    np.testing.assert_allclose(w, 0.2 * x * (c - x) / (2 * T), rtol=1e-10, atol=1e-16)
    m = s.modes(2)
    np.testing.assert_allclose(m.shapes.T @ s.mass() @ m.shapes, np.eye(2), atol=1e-12)


def test_electromechanical_load_is_eq8_and_the_stiffness_loss_at_the_reference():
    x = np.linspace(0, 0.03, 31)
    y = 1e-3 * np.sin(np.pi * x / 0.03) * (1 + x / 0.03)
    h, eps = 5e-5, 2.7 * EPS0
    s = rom.StringModel(x, 0.1, h, 960.0, eps, reference_deflection=y)
    # Eq. (8) as printed, theta = 1: Psi_e {1, 1} = eps / (h L) {y_i - y_i+1, y_i+1 - y_i}.
    L = np.diff(x)
    e = eps / (h * L) * (y[:-1] - y[1:])
    f = np.zeros_like(x)
    np.add.at(f, np.arange(30), e)
    np.add.at(f, np.arange(1, 31), -e)
    np.testing.assert_allclose(s.electromechanical_load(), f, rtol=1e-12, atol=1e-12 * np.abs(f).max())
    # Any layout: Psi theta V^2 = (K(0) - K(V)) y, the linearisation of Eq. (6).
    theta = (x <= 0.015).astype(float)
    half = s.with_electrode(theta)
    V = 200.0
    np.testing.assert_allclose(half.electromechanical_load() * V**2,
                               (half.stiffness(0.0) - half.stiffness(V)) @ y, rtol=1e-12,
                               atol=1e-12 * np.abs(f).max() * V**2)
    assert np.all(half.electromechanical_load()[x > 0.016] == 0)


def test_slack_and_bad_input():
    x = np.linspace(0, 0.03, 11)
    s = rom.StringModel(x, 0.1, 5e-5, 960.0, 2.7 * EPS0)
    v_slack = np.sqrt(0.1 * 5e-5 / (2.7 * EPS0))
    with pytest.raises(ValueError, match="slack"):
        s.modes(1, voltage=1.01 * v_slack)
    with pytest.raises(ValueError, match="tension"):
        rom.StringModel(x, -1.0, 5e-5, 960.0, 2.7 * EPS0)
    with pytest.raises(ValueError, match="x must"):
        rom.StringModel(x[::-1], 0.1, 5e-5, 960.0, 2.7 * EPS0)
    with pytest.raises(ValueError, match="electrode"):
        rom.StringModel(x, 0.1, 5e-5, 960.0, 2.7 * EPS0, electrode=np.ones(3))
