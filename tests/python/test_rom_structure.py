"""The structure-based ROM (Eqs. 3-5) recovered from synthetic data of a known 2-mode system,
with and without noise; its state space (Eq. 4), analysis and files."""

import control
import numpy as np
import pytest
import scipy.linalg as sla
from dewing import rom
from rom_synthetic import CHORD, DT, VELOCITY, eq3_data, eq3_truth, rel


@pytest.fixture(scope="module")
def truth():
    return eq3_truth()


@pytest.fixture(scope="module")
def data(truth):
    return eq3_data(truth)


@pytest.fixture(scope="module")
def identified(data):
    return rom.StructureBasedROM.identify(
        data["displacement"], data["velocity"], data["acceleration"], data["v2"], data["cl"],
        n_modes=2, chord=CHORD, velocity_inf=VELOCITY, training_case={"synthetic": "eq3"})


def in_rom_basis(r, truth):
    """Truth's C*, K*, G*, g0 in the ROM's POD coordinates a_rom = T a (T orthogonal)."""
    T = r.modes.T @ truth["Phi"]
    return T @ truth["C"] @ T.T, T @ truth["K"] @ T.T, T @ truth["G"], T @ truth["g0"], T


def test_noise_free_data_give_back_eq3_to_1e_8(identified, truth):
    r = identified
    C, K, G, g0, T = in_rom_basis(r, truth)
    assert np.allclose(T @ T.T, np.eye(2), atol=1e-12)  # the POD spans the two shapes
    # Exact data, an exact model: round-off amplified by the fit's conditioning (~25).
    assert rel(r.damping, C) < 1e-8
    assert rel(r.stiffness, K) < 1e-8
    assert rel(r.gain, G) < 1e-8
    assert rel(r.constant, g0) < 1e-8
    fit = r.settings["eq3_fit"]
    assert fit["method"] == "gcv" and fit["regularization"] <= 1e-10
    assert fit["relative_residual"] < 1e-12


def test_cl_output_is_recovered(identified, truth, data):
    # Gamma alone is not unique when a'' obeys Eq. 3 exactly (n - 1 combinations of a'' lie in
    # span{a', a, 1}); the output map of the state space, Eq. 5 with Eq. 3 substituted, is.
    r = identified
    _, _, _, _, T = in_rom_basis(r, truth)
    gdd, gd, ga = np.split(truth["gamma"], 3)
    C_out = np.concatenate([gd - gdd @ truth["C"], ga - gdd @ truth["K"]])
    TT = sla.block_diag(T, T)
    assert rel(r.C[0] @ TT, C_out) < 1e-8
    t = np.arange(len(data["v2"])) * DT
    x0 = np.concatenate([T @ data["ad"][:, 0], T @ data["a"][:, 0]])
    cl = r.simulate(t, data["v2"], x0=x0)[:, 0]
    assert np.max(np.abs(cl - data["cl"])) / np.ptp(data["cl"]) < 1e-8


def test_one_percent_noise_gives_a_bounded_error(truth, data):
    rng = np.random.default_rng(7)

    def noisy(X):
        return X + 0.01 * np.std(X) * rng.standard_normal(X.shape)

    r = rom.StructureBasedROM.identify(
        noisy(data["displacement"]), noisy(data["velocity"]), noisy(data["acceleration"]),
        data["v2"], noisy(data["cl"]), n_modes=2, chord=CHORD, velocity_inf=VELOCITY)
    C, K, G, _, _ = in_rom_basis(r, truth)
    errors = {"K": rel(r.stiffness, K), "C": rel(r.damping, C), "G": rel(r.gain, G)}
    table = r.modal_table()
    f_true = np.sort(np.abs(np.linalg.eigvals(np.block([[-truth["C"], -truth["K"]],
                                                        [np.eye(2), np.zeros((2, 2))]])))[::2]) / (2 * np.pi)
    print("1 % noise: relative errors", errors, "frequencies", table.frequency, "vs", f_true)
    # Noise of 1 % of each field's RMS is much larger than that for the second mode (0.03 % of
    # the energy), and noise in the regressors biases least squares (errors in variables).
    # Measured (seed 7): K 4.8e-2, C 9.5e-2, G 3.3e-2; f1 1e-5, f2 2.5e-2. Bounds about 2x.
    assert errors["K"] < 0.1
    assert errors["C"] < 0.2
    assert errors["G"] < 0.07
    assert abs(table.frequency[0] / f_true[0] - 1) < 1e-4
    assert abs(table.frequency[1] / f_true[1] - 1) < 0.05


def test_modal_table_gives_st_and_damping(identified):
    table = identified.modal_table()
    # Truth: 20 and 50 Hz, damping 5 % and 2 % (plus the small coupling terms).
    np.testing.assert_allclose(table.frequency, [20.0, 50.0], rtol=2e-3)
    np.testing.assert_allclose(table.strouhal, table.frequency * CHORD / VELOCITY, rtol=1e-14)
    np.testing.assert_allclose(table.damping_ratio, [0.05, 0.02], rtol=0.02)
    assert "xi (%)" in str(table)


def test_frequency_response_is_the_transfer_function(identified):
    r = identified
    st = np.array([0.05, 0.4, 1.2])
    fr = r.frequency_response(st)
    s = 2j * np.pi * st * VELOCITY / CHORD
    H = [(r.C @ np.linalg.solve(si * np.eye(4) - r.A, r.B) + r.D)[0, 0] for si in s]
    np.testing.assert_allclose(fr.response, H, rtol=1e-12)
    assert fr.plot(scale=1e12).get_lines()


def test_controllability_and_observability(identified):
    c = identified.controllability()
    assert c.controllable and c.observable
    assert c.controllability_rank == c.observability_rank == 4
    # Gramians solve their Lyapunov equations.
    A, B, C = identified.A, identified.B, identified.C
    Wc, Wo = c.controllability_gramian, c.observability_gramian
    assert np.linalg.norm(A @ Wc + Wc @ A.T + B @ B.T) < 1e-10 * np.linalg.norm(B @ B.T)
    assert np.linalg.norm(A.T @ Wo + Wo @ A + C.T @ C) < 1e-10 * np.linalg.norm(C.T @ C)
    assert np.isfinite(c.controllability_condition) and c.hankel_singular_values[0] > 0


def test_statespace_and_stepper_agree(identified):
    sys = identified.to_statespace()
    assert isinstance(sys, control.StateSpace) and sys.dt == 0
    sysd = identified.to_statespace(dt=DT)
    stepper = identified.to_stepper(v2_limits=rom.V2_LIMITS)
    Ad, Bd = stepper.transition(DT)
    # Eigen's and scipy's matrix exponentials, both to round-off.
    np.testing.assert_allclose(Ad, sysd.A, rtol=0, atol=1e-12 * np.abs(sysd.A).max())
    np.testing.assert_allclose(Bd, sysd.B, rtol=0, atol=1e-12 * np.abs(sysd.B).max())
    assert stepper.set("V2", 3e5) == 2.5e5 and stepper.saturated(0)


def test_save_and_load_round_trip(identified, tmp_path):
    path = identified.save(tmp_path / "structure.h5")
    back = rom.StateSpaceROM.load(path)
    assert isinstance(back, rom.StructureBasedROM)
    for k in ("A", "B", "C", "D", "stiffness", "gamma", "modes", "output_offset"):
        np.testing.assert_array_equal(getattr(back, k), getattr(identified, k))
    assert back.settings["training_case"] == {"synthetic": "eq3"}
    assert back.settings["eq3_fit"]["method"] == "gcv"
    with pytest.raises(ValueError, match="AeroelasticROM"):
        rom.AeroelasticROM.load(path)


def test_l_curve_and_fixed_regularization(data):
    args = (data["displacement"], data["velocity"], data["acceleration"], data["v2"], data["cl"])
    lc = rom.StructureBasedROM.identify(*args, n_modes=2, regularization="lcurve")
    assert lc.settings["eq3_fit"]["method"] == "lcurve"
    fixed = rom.StructureBasedROM.identify(*args, n_modes=2, regularization=1e-3)
    assert fixed.settings["eq3_fit"]["regularization"] == 1e-3
    # A large penalty biases the fit: its residual grows.
    assert fixed.settings["eq3_fit"]["relative_residual"] > 1e3 * lc.settings["eq3_fit"]["relative_residual"]


def test_bad_input_names_the_argument(data):
    d = data
    with pytest.raises(ValueError, match="velocity must have shape"):
        rom.StructureBasedROM.identify(d["displacement"], d["velocity"][:, :-1], d["acceleration"],
                                       d["v2"], d["cl"], n_modes=2)
    bad = d["acceleration"].copy()
    bad[0, 10] = np.nan
    with pytest.raises(ValueError, match="acceleration holds NaN"):
        rom.StructureBasedROM.identify(d["displacement"], d["velocity"], bad, d["v2"], d["cl"], n_modes=2)
    with pytest.raises(ValueError, match="v2 must have shape"):
        rom.StructureBasedROM.identify(d["displacement"], d["velocity"], d["acceleration"],
                                       d["v2"][:-1], d["cl"], n_modes=2)
    with pytest.raises(ValueError, match="energy"):
        rom.StructureBasedROM.identify(d["displacement"], d["velocity"], d["acceleration"],
                                       d["v2"], d["cl"], energy=1.5)
    few = slice(0, 4)  # 4 snapshots for 2 n + 2 = 6 unknowns per equation
    with pytest.raises(ValueError, match="fewer|at least as many snapshots"):
        rom.StructureBasedROM.identify(d["displacement"][:, few], d["velocity"][:, few],
                                       d["acceleration"][:, few], d["v2"][few], d["cl"][few], n_modes=2)
