"""The aeroelastic ROM with the added mass (``added_mass=True``, beyond the paper's Eq. 10,
docs/rom.md): synthetic data of a known 2 + 2-mode system whose pressure holds a part
proportional to the structural acceleration, a_pf = E a_s'' + a~, a~ following Eq. 10."""

import numpy as np
import pytest
from dewing import rom
from rom_synthetic import CHORD, DT, VELOCITY, chirp_v2, eq9_10_truth, rel, simulate_affine

#: The added mass of the synthetic system, E = -ADDED * F_sf^T (pressure amplitude per modal
#: acceleration): F_sf E negative definite (eigenvalues -0.48, -0.81), the fluid adding 50-80 %
#: of the structural modal mass.
ADDED = 50.0


def monolithic(t, E):
    """Omega, Sigma, sigma0 with the mass (I - F E), written out independently."""
    s, Phi_s, Phi_f = t["string"], t["Phi_s"], t["Phi_f"]
    Ks = Phi_s.T @ s.stiffness(0.0) @ Phi_s
    psi = Phi_s.T @ s.electromechanical_load()
    F = Phi_s.T @ s.pressure_load() @ Phi_f
    Mi = np.linalg.inv(np.eye(2) - F @ E)
    I, Z = np.eye(2), np.zeros((2, 2))
    Om = np.block([[Z, -Mi @ Ks, Mi @ F], [I, Z, Z],
                   [t["C_v"], t["D_d"] - t["B_a"] @ Mi @ Ks, t["A_p"] + t["B_a"] @ Mi @ F]])
    Sg = np.concatenate([Mi @ psi, np.zeros(2), t["B_a"] @ Mi @ psi])
    return Om, Sg, np.concatenate([np.zeros(4), t["c0"]]), Ks, psi, F, Mi


@pytest.fixture(scope="module")
def case():
    t = eq9_10_truth()
    F0 = t["Phi_s"].T @ t["string"].pressure_load() @ t["Phi_f"]
    E = -ADDED * F0.T
    Om, Sg, s0, Ks, psi, F, Mi = monolithic(t, E)
    v2 = chirp_v2(4501)
    q_eq = -np.linalg.solve(Om, s0)
    q = simulate_affine(Om, Sg, s0, v2, q_eq)
    ad, a, at = q[:2], q[2:4], q[4:]
    add = Mi @ (-Ks @ a + F @ at + np.outer(psi, v2))
    af = E @ add + at
    cl = t["gamma_s"] @ a + t["gamma_f"] @ af + t["cl0"]
    Ps, Pf = t["Phi_s"], t["Phi_f"]
    d = {"displacement": Ps @ a, "velocity": Ps @ ad, "acceleration": Ps @ add,
         "pressure_jump": Pf @ af, "v2": v2, "cl": cl}
    return t, d, Om, E


def identify(t, d, **kw):
    return rom.AeroelasticROM.identify(
        t["string"], d["displacement"], d["velocity"], d["acceleration"], d["pressure_jump"],
        d["v2"], d["cl"], n_modes=2, dt=DT, chord=CHORD, velocity_inf=VELOCITY,
        taps=[0.25 * CHORD, 0.5 * CHORD], **kw)


def test_added_mass_recovered_and_the_rom_follows_the_data(case):
    t, d, Om, E = case
    r = identify(t, d, added_mass=True)
    ev, ev_true = np.linalg.eigvals(r.A), np.linalg.eigvals(Om)
    err_ev = max(np.min(np.abs(ev - lam)) / abs(lam) for lam in ev_true[ev_true.imag > 0])
    y = r.simulate(np.arange(d["v2"].size) * DT, d["v2"])[:, 0]
    err_cl = np.max(np.abs(y - d["cl"])) / np.ptp(d["cl"])
    T = r.fluid_modes.T @ t["Phi_f"]  # the POD's pressure basis against the truth's
    print("added mass: oscillatory eigenvalues", err_ev, "Cl", err_cl, "Eq. 10 residual",
          r.settings["eq10_fit"]["relative_residual"], "E", rel(r.added_mass, T @ E))
    # The pressure rate and the jerk are second-order finite differences of 0.02 c/V samples
    # (np.gradient): measured eigenvalues 4.2e-6, Cl 3.7e-4 of its range, residual 1.6e-6.
    # E alone is not asserted: with data that obey Eq. 9 exactly the jerk is a combination of
    # the other regressors' rates, and E is determined only with them (measured 7 %).
    assert err_ev < 2e-5
    assert err_cl < 2e-3
    assert r.settings["eq10_fit"]["relative_residual"] < 1e-5
    assert r.settings["added_mass"] is True


def test_eq10_as_printed_gives_an_unstable_rom_on_added_mass_data(case):
    t, d, Om, _ = case
    printed = identify(t, d)
    assert np.all(printed.added_mass == 0)
    r0 = printed.settings["eq10_fit"]["relative_residual"]
    lam = np.max(np.linalg.eigvals(printed.A).real)
    print("Eq. 10 as printed: residual", r0, "largest real part", lam)
    # The truth is stable (largest real part -1.14 1/s); the printed form explains the
    # pressure rate to 1 % (measured 0.011) but with a fluid pole at +2.4e4 1/s (measured):
    # the coupled data's failure (docs/rom.md).
    assert np.max(np.linalg.eigvals(Om).real) < 0
    assert r0 > 5e-3 and lam > 1e3


def test_saved_and_loaded_with_its_added_mass(case, tmp_path):
    t, d, _, _ = case
    r = identify(t, d, added_mass=True)
    r.save(tmp_path / "am.h5")
    back = rom.StateSpaceROM.load(tmp_path / "am.h5")
    np.testing.assert_array_equal(back.added_mass, r.added_mass)
    np.testing.assert_array_equal(back.A, r.A)
    np.testing.assert_array_equal(back.D, r.D)
