"""The aeroelastic ROM (Eqs. 9-12) recovered from synthetic data of a known 2 + 2-mode system,
with and without noise; outputs, electrode layouts, the nonlinear ROM, files."""

import numpy as np
import pytest
import scipy.linalg as sla
from dewing import rom
from rom_synthetic import (
    CHORD,
    DT,
    VELOCITY,
    eq9_10_data,
    eq9_10_monolithic,
    eq9_10_truth,
    rel,
)


@pytest.fixture(scope="module")
def truth():
    return eq9_10_truth()


@pytest.fixture(scope="module")
def data(truth):
    return eq9_10_data(truth)


def identify(truth, d, **kw):
    kw.setdefault("pressure_rate", d["pressure_rate"])
    return rom.AeroelasticROM.identify(
        truth["string"], d["displacement"], d["velocity"], d["acceleration"], d["pressure_jump"],
        d["v2"], d["cl"], n_modes=2, chord=CHORD, velocity_inf=VELOCITY,
        taps=[0.25 * CHORD, 0.5 * CHORD], **kw)


@pytest.fixture(scope="module")
def identified(truth, data):
    return identify(truth, data, training_case={"synthetic": "eq9-10"})


def fluid_rotation(r, truth, exact=True):
    """a_pf(rom) = T a_pf(truth): the POD's pressure basis against the truth's (orthogonal
    when the data are exact)."""
    T = r.fluid_modes.T @ truth["Phi_f"]
    if exact:
        assert np.allclose(T @ T.T, np.eye(2), atol=1e-12)
    return sla.block_diag(np.eye(4), T), T


def test_noise_free_data_give_back_eqs_9_to_12_to_1e_8(identified, truth):
    r = identified
    Om, Sg, _s0, Ks, psi, F = eq9_10_monolithic(truth)
    TT, T = fluid_rotation(r, truth)
    np.testing.assert_allclose(r.structural_modes, truth["Phi_s"], rtol=0, atol=1e-12)
    assert rel(r.modal_stiffness, Ks) < 1e-12
    assert rel(r.electromechanical_load, psi) < 1e-12
    # The monolithic system (Eq. 12) and the parts of Eq. 10 that the data determine.
    assert rel(r.A, TT @ Om @ TT.T) < 1e-8
    assert rel(r.B[:, 0], TT @ Sg) < 1e-8
    assert rel(r.C_v, T @ truth["C_v"]) < 1e-8
    assert rel(r.fluid_constant, T @ truth["c0"]) < 1e-8
    assert rel(r.A_p + r.B_a @ r.pressure_load, T @ (truth["A_p"] + truth["B_a"] @ F) @ T.T) < 1e-8
    assert rel(r.D_d - r.B_a @ r.modal_stiffness, T @ (truth["D_d"] - truth["B_a"] @ Ks)) < 1e-8
    assert rel(r.cl_structure, truth["gamma_s"]) < 1e-8
    assert rel(r.cl_fluid, T @ truth["gamma_f"]) < 1e-8
    assert r.settings["eq10_fit"]["relative_residual"] < 1e-12


def test_outputs_reproduce_the_data(identified, data, truth):
    t = np.arange(len(data["v2"])) * DT
    y = identified.simulate(t, data["v2"])  # from the V^2 = 0 equilibrium, as the data
    x = truth["string"].x
    dp = data["pressure_jump"]
    taps = np.array([np.interp([0.25 * CHORD, 0.5 * CHORD], x, dp[:, k]) for k in range(dp.shape[1])])
    # Both exact ZOH; a lightly damped mode (0.13 %) carries the round-off of two matrix
    # exponentials (Eigen's and scipy's) over 4 500 steps. Measured 1e-8.
    assert np.max(np.abs(y[:, 0] - data["cl"])) < 1e-7 * np.ptp(data["cl"])
    assert np.max(np.abs(y[:, 1:] - taps)) < 1e-7 * np.ptp(taps)
    assert identified.output_names == ["cl", "pressure[0]", "pressure[1]"]


def test_finite_difference_pressure_rate(truth, data):
    r = identify(truth, data, pressure_rate=None, dt=DT)
    Om, _, _, _, _, _ = eq9_10_monolithic(truth)
    _TT, _ = fluid_rotation(r, truth)
    # np.gradient is second order; at 40 samples per period of the fastest structural mode its
    # eigenvalues move by 1e-5 / 1.5e-4 (measured). The two real fluid poles (-456, -338 1/s)
    # are barely excited by the sweep and are not recovered from differentiated data (they
    # become a pair near -374 +- 93j): only the oscillatory modes are asserted.
    ev, ev_true = np.linalg.eigvals(r.A), np.linalg.eigvals(Om)
    for lam in ev_true[ev_true.imag > 0]:
        assert np.min(np.abs(ev - lam)) / abs(lam) < 1e-3
    assert r.settings["pressure_rate"] == "finite difference"


def test_one_percent_noise_gives_a_bounded_error(truth, data):
    rng = np.random.default_rng(11)
    noisy = {k: (v + 0.01 * np.std(v) * rng.standard_normal(v.shape)
                 if k in ("displacement", "velocity", "acceleration", "pressure_jump", "pressure_rate", "cl")
                 else v) for k, v in data.items()}
    r = identify(truth, noisy)
    Om, _, _, _, _, _ = eq9_10_monolithic(truth)
    table = r.modal_table().oscillatory()
    import control

    wn, zeta, poles = control.damp(control.ss(Om, np.zeros((6, 1)), np.zeros((1, 6)), 0), doprint=False)
    f_true = np.sort(wn[poles.imag > 0]) / (2 * np.pi)
    err_f = np.abs(table.frequency / f_true - 1)
    osc = poles.imag > 0
    zeta_true = zeta[osc][np.argsort(wn[osc])]
    err_xi = np.abs(table.damping_ratio - zeta_true)
    t = np.arange(len(data["v2"])) * DT
    err_cl = np.max(np.abs(r.simulate(t, data["v2"])[:, 0] - data["cl"])) / np.ptp(data["cl"])
    print("1 % noise: frequency errors", err_f, "damping ratio errors", err_xi, "Cl error", err_cl)
    # The structural modes and Cl are what the data determine; the fast fluid poles are
    # barely excited (see the finite-difference test). Measured (seed 11): f 1.7e-5 / 6.8e-3,
    # xi 5e-5 / 1.9e-3 (absolute), Cl 5.7e-3 of its range. Bounds about 3x.
    assert np.all(err_f < 2e-2)
    assert np.all(err_xi < 6e-3)
    assert err_cl < 0.02


def test_half_chord_electrode_changes_only_the_input(identified, truth):
    x = truth["string"].x
    half = identified.with_electrode((x <= 0.5 * CHORD).astype(float))
    np.testing.assert_array_equal(half.A, identified.A)
    s = truth["string"].with_electrode((x <= 0.5 * CHORD).astype(float))
    psi = truth["Phi_s"].T @ s.electromechanical_load()
    assert rel(half.electromechanical_load, psi) < 1e-12
    assert rel(half.B[:, 0], half.B[:, 0]) == 0 and not np.allclose(half.B, identified.B)


def test_paper_projection_equals_galerkin_when_the_fields_lie_in_the_modes(truth, data):
    # With theta and the pressure modes replaced by fields in span(Phi_s), Phi_s^+ is exact
    # and the two projections agree (for other fields, the paper's smears them).
    r = identify(truth, data, projection="paper")
    g = identify(truth, data)
    assert r.settings["projection"] == "paper"
    assert not np.allclose(r.pressure_load, g.pressure_load)  # pressure shapes not in span
    from dewing.rom.aeroelastic import _loads

    Phi_s = truth["Phi_s"]
    field = Phi_s @ np.array([[1.0, 0.3], [-0.2, 1.0]])
    _psi_p, F_p = _loads(truth["string"], Phi_s, field, Phi_s @ [1.0, 0.5], "paper")
    _psi_g, F_g = _loads(truth["string"], Phi_s, field, Phi_s @ [1.0, 0.5], "galerkin")
    np.testing.assert_allclose(F_p, F_g, rtol=1e-10)


def test_nonlinear_rom_linearises_to_the_linear_one(identified, truth, data):
    # The bilinear model x' = A x + B u + u N x: at x = 0 (the V = 0 equilibrium) its input
    # matrix B = N x_eq is Sigma when the reference deflection is that equilibrium's, and its
    # state matrix at u = linearization_v2 (default: the record's mean V^2) is the linear ROM's.
    A, _B, N = identified.bilinear()
    v2m = identified.settings["linearization_v2"]
    assert v2m == pytest.approx(np.mean(data["v2"]), rel=1e-14) and v2m > 0
    assert rel(A + v2m * N, identified.A) < 1e-13
    n = 2
    w_eq = identified.structural_modes @ identified.state_offset[n:2 * n]
    r_eq = identified.with_reference_deflection(w_eq)
    _A2, B2, _N2 = r_eq.bilinear()
    assert rel(B2, r_eq.B[:, 0]) < 1e-10
    # The paper's literal reading (linearization_v2 = 0): Eq. 6 on the total stiffness, so the
    # stiffness at V is K_s(V) = K_s - V^2 K1 in the first block row of A + V^2 N.
    r0 = identify(truth, data, linearization_v2=0.0)
    A0, _B0, N0 = r0.bilinear()
    np.testing.assert_array_equal(A0, r0.A)
    V = 250.0
    Ks_V = truth["Phi_s"].T @ truth["string"].stiffness(V) @ truth["Phi_s"]
    assert rel(-(A0 + V**2 * N0)[:n, n:2 * n], Ks_V) < 1e-12
    # The same at any linearization V^2: K_s + V2m K1 - V^2 K1.
    assert rel(-(A + V**2 * N)[:n, n:2 * n], Ks_V + v2m * (truth["Phi_s"].T @ truth["string"].voltage_stiffness()
                                                          @ truth["Phi_s"])) < 1e-12


def test_another_electrode_keeps_the_softening_the_training_electrode_holds(identified, truth):
    # The record's mean softening was the training electrode's: with another layout the
    # deviations' stiffness is K_s + V2m K1(training) - V^2 K1(new).
    n = 2
    theta = (truth["string"].x <= 0.5 * CHORD).astype(float)
    half = identified.with_electrode(theta)
    np.testing.assert_array_equal(half.linearization_stiffness, identified.linearization_stiffness)
    A, _B, N = half.bilinear()
    Phi = truth["Phi_s"]
    K1_half = Phi.T @ truth["string"].with_electrode(theta).voltage_stiffness() @ Phi
    v2m = identified.settings["linearization_v2"]
    K1_full = Phi.T @ truth["string"].voltage_stiffness() @ Phi
    V2 = 4e4
    expect = identified.modal_stiffness + v2m * K1_full - V2 * K1_half
    assert rel(-(A + V2 * N)[:n, n:2 * n], expect) < 1e-12
    assert rel(K1_half, K1_full) > 0.1  # the layouts differ


def test_fitted_linearization_minimises_the_nonlinear_training_error(truth, data):
    # "fit": the bounded scalar search over [0, max V^2]; its optimum is no worse than the
    # mean's or the literal reading's on the training record.
    from dewing.rom.baselines import prediction_error

    fit = identify(truth, data, linearization_v2="fit", dt=DT)
    v2 = data["v2"]
    t = np.arange(v2.size) * DT
    err = {}
    for key, r in (("fit", fit), ("mean", identify(truth, data)), ("zero", identify(truth, data, linearization_v2=0.0))):
        err[key] = prediction_error(r.simulate(t, v2, nonlinear=True)[:, 0], data["cl"], "rms")
    assert 0.0 <= fit.settings["linearization_v2"] <= np.max(v2)
    assert fit.settings["linearization_fit"]["rms_error"] == pytest.approx(err["fit"], rel=1e-12)
    assert err["fit"] <= min(err["mean"], err["zero"]) * (1 + 1e-9)


def test_save_and_load_round_trip(identified, tmp_path):
    path = identified.save(tmp_path / "aero.h5")
    back = rom.AeroelasticROM.load(path)
    for k in ("A", "B", "C", "A_p", "B_a", "fluid_modes", "taps", "state_offset",
              "linearization_stiffness"):
        np.testing.assert_array_equal(getattr(back, k), getattr(identified, k))
    np.testing.assert_array_equal(back.string().reference_deflection,
                                  identified.string().reference_deflection)
    assert back.settings["training_case"] == {"synthetic": "eq9-10"}
    np.testing.assert_allclose(back.with_electrode(np.ones(41)).B, identified.B, rtol=1e-14)


def test_bad_input_names_the_argument(truth, data):
    d = data
    with pytest.raises(ValueError, match="pressure_jump must have shape"):
        rom.AeroelasticROM.identify(truth["string"], d["displacement"], d["velocity"],
                                    d["acceleration"], d["pressure_jump"][:-1], d["v2"], d["cl"])
    with pytest.raises(ValueError, match="dt"):
        rom.AeroelasticROM.identify(truth["string"], d["displacement"], d["velocity"],
                                    d["acceleration"], d["pressure_jump"], d["v2"], d["cl"], n_modes=2)
    with pytest.raises(ValueError, match="projection"):
        identify(truth, d, projection="petrov")
    with pytest.raises(ValueError, match="linearization_v2"):
        identify(truth, d, linearization_v2="median")
    with pytest.raises(ValueError, match="linearization_v2"):
        identify(truth, d, linearization_v2=-1.0)
    with pytest.raises(ValueError, match="dt"):
        rom.AeroelasticROM.identify(truth["string"], d["displacement"], d["velocity"],
                                    d["acceleration"], d["pressure_jump"], d["v2"], d["cl"],
                                    n_modes=2, pressure_rate=d["pressure_rate"], linearization_v2="fit")
    with pytest.raises(ValueError, match="taps"):
        rom.AeroelasticROM.identify(truth["string"], d["displacement"], d["velocity"],
                                    d["acceleration"], d["pressure_jump"], d["v2"], d["cl"],
                                    dt=DT, n_modes=2, taps=[2 * CHORD])
    few = slice(0, 8)  # 8 snapshots for 4 n + 1 = 9 unknowns per equation of Eq. 10
    with pytest.raises(ValueError, match="at least as many snapshots"):
        rom.AeroelasticROM.identify(truth["string"], *(d[k][:, few] for k in
                                    ("displacement", "velocity", "acceleration", "pressure_jump")),
                                    d["v2"][few], d["cl"][few], dt=DT, n_modes=2)


def test_nonlinear_stepper_is_the_exact_zoh_of_the_bilinear_model(identified, data):
    # V^2 held over each step: x_k+1 = exp((A + u_k N) dt) x_k + ... by scipy, against the C++
    # BilinearSystem run by the time layer's loop (both exact ZOH). The states' scales differ
    # by 1e5 (a_s ~ 1e-5, a_pf ~ 1), so the two matrix exponentials (Eigen's, scipy's) agree
    # to about 1e-8 of Cl's range over these 400 steps (measured 9e-9).
    A, B, N = identified.bilinear()
    v2 = data["v2"][:400]
    t = np.arange(len(v2)) * DT
    y = identified.simulate(t, v2, nonlinear=True)
    x = np.zeros(A.shape[0])
    cl = [identified.C[0] @ x]
    for k in range(len(v2) - 1):
        n = A.shape[0]
        aug = np.zeros((n + 1, n + 1))
        aug[:n, :n], aug[:n, n] = (A + v2[k] * N) * DT, B * DT
        E = sla.expm(aug)
        x = E[:n, :n] @ x + E[:n, n] * v2[k]
        cl.append(identified.C[0] @ x)
    err = np.max(np.abs(y[:, 0] - identified.output_offset[0] - cl)) / np.ptp(cl)
    assert err < 1e-6, err
    # The stiffness loss makes the nonlinear response differ from the linear one.
    y_lin = identified.simulate(t, v2)
    assert np.max(np.abs(y_lin[:, 0] - y[:, 0])) > 1e-3 * np.ptp(cl)
    stepper = identified.to_stepper(nonlinear=True, v2_limits=rom.V2_LIMITS)
    assert isinstance(stepper, rom.BilinearSystem) and stepper.set("V2", 1e6) == 2.5e5


def test_identified_about_a_reference_sample(identified, truth, data):
    # Exact data that start at rest in equilibrium: the same system as with intercepts.
    r0 = identify(truth, data, reference=0)
    assert r0.settings["reference"] == 0
    assert rel(r0.A, identified.A) < 1e-8 and rel(r0.B, identified.B) < 1e-8
    assert rel(r0.state_offset, identified.state_offset) < 1e-8
    scale = np.abs(r0.modal_stiffness @ r0.state_offset[2:4]).max()
    assert np.abs(r0.structural_constant).max() < 1e-8 * scale
    # Data the string does not balance statically (a constant deflection added): the
    # reference is still exactly the ROM's equilibrium, its Cl the ROM's Cl there.
    d = dict(data)
    bump = 2e-6 * np.sin(np.pi * truth["string"].x / CHORD)
    d["displacement"] = data["displacement"] + bump[:, None]
    r1 = identify(truth, d, reference=0)
    s = truth["string"]
    a_ref = r1.structural_modes.T @ s.mass() @ d["displacement"][:, 0]
    np.testing.assert_allclose(r1.state_offset[2:4], a_ref, rtol=1e-10)
    np.testing.assert_allclose(r1.state_offset[:2], 0.0, atol=1e-12 * np.abs(a_ref).max())
    assert r1.output_offset[0] == pytest.approx(d["cl"][0], rel=1e-12)
    with pytest.raises(ValueError, match="^reference "):
        identify(truth, data, reference=len(data["v2"]))
