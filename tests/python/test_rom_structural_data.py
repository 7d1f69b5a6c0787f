"""The structure-based ROM identified from a run of the structural model itself (the coupled
model's data do not exist yet): the membrane in vacuum under a uniform 0.3 Pa, driven by a
voltage sweep, coarse mesh (n_chord = 100) so the run takes about 2 s. The ROM's frequencies
are compared with the structural model's modes about the loaded state at the sweep's rms
voltage."""

import dewing
import numpy as np
import pytest
from dewing import rom

V0, DP, DT, T = 150.0, 0.3, 2e-4, 0.5  # V, Pa, s, s


@pytest.fixture(scope="module")
def run():
    model = dewing.StructuralModel(dewing.Membrane(n_chord=100))
    stepper = model.time_stepper(model.solve_static(pressure_jump=DP))
    # V = V0 |sin(2 pi f(t) t)| with f rising 0 -> 25 Hz: V^2 sweeps 0 -> 100 Hz.
    history = stepper.run(T, DT, pressure_jump=DP,
                          voltage=lambda t: V0 * abs(np.sin(2 * np.pi * (25.0 * t / T) * t)))
    return model, history


def test_rom_from_a_structural_run_finds_the_symmetric_modes(run):
    model, h = run
    W = h.deflection.T  # (stations, snapshots)
    # The run records the deflection; velocity and acceleration by second-order differences.
    Wd = np.gradient(W, DT, axis=1, edge_order=2)
    Wdd = np.gradient(Wd, DT, axis=1, edge_order=2)
    mid = W[W.shape[0] // 2]  # an output standing in for Cl: the mid-chord deflection / c
    r = rom.StructureBasedROM.identify(W, Wd, Wdd, h.voltage**2, mid / 0.03, n_modes=2,
                                       chord=0.03, velocity_inf=1.445)
    table = r.modal_table()
    v_rms = V0 / np.sqrt(2)
    fe = model.modes(3, state=model.solve_static(pressure_jump=DP, voltage=v_rms)).frequencies
    print("ROM", table.frequency, "xi", table.damping_ratio, "structural at V_rms", fe,
          "POD", r.settings["pod_cumulative_energy"], r.settings["eq3_fit"])
    # Symmetric load and electrode: modes 1 and 3 respond (2 is antisymmetric). Measured 25.69
    # and 76.20 Hz against 25.63 and 76.42 Hz (0.2 %, 0.3 %); the stiffness varies with V(t),
    # 26.25 / 78.34 Hz at 0 V and about 3 % lower at V0.
    np.testing.assert_allclose(table.frequency, fe[[0, 2]], rtol=0.01)
    # Only the integrator's numerical damping (generalized-alpha, rho_inf = 0.8): measured 0.08
    # and 0.05 %.
    assert np.all((table.damping_ratio > 0) & (table.damping_ratio < 0.005))
    assert r.settings["pod_cumulative_energy"][0] > 0.999  # the mean camber dominates


def test_era_on_the_same_run(run):
    # The ERA baseline from V^2 and the mid-chord deflection alone. Measured with an ARX of the
    # realization's order (4): 25.70 and 76.74 Hz (0.2 %, 0.4 %); longer ARX models fit the
    # integrator's high-frequency content instead (8 lags: 25.5 and 175 Hz).
    from dewing.rom import baselines

    model, h = run
    mid = h.deflection[:, h.deflection.shape[1] // 2] / 0.03
    era = baselines.era(h.voltage**2, mid, DT, 4)
    table = baselines.modal_table(era.system, 0.03, 1.445)
    fe = model.modes(3, state=model.solve_static(pressure_jump=DP, voltage=V0 / np.sqrt(2))).frequencies
    print("ERA", table.frequency, "xi", table.damping_ratio, "structural", fe)
    np.testing.assert_allclose(table.frequency, fe[[0, 2]], rtol=0.01)
