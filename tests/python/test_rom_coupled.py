"""ROMs identified from a short coupled full-order run (issue 9): the coupled model on the
coarse mesh with few elements, a 250 V pulse from the quasi-steady state at 0 V and the free
response after it, recorded every 0.02 c/V; the structure-based ROM identified from it must
reproduce its own training data and find the coupled first mode that the free response shows;
the study script (benchmarks/rom_from_coupled_data.py) runs on the same file.

COARSE-mesh data (docs/rom.md): these check the pipeline on full-order data, not the paper's
numbers."""

import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest
import scipy.optimize as so
from scipy.integrate import trapezoid

import dewing
import dewing.case
from dewing import rom

ROOT = Path(__file__).resolve().parents[2]
T_PULSE, T_END, DT = 0.3, 6.0, 0.02  # convective times


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    case = dewing.case.validate_case({
        "membrane": {"n_chord": 20}, "mesh": {"preset": "coarse"},
        "coupling": {"tolerance": 1e-5},
        "run": {"duration": T_END, "dt": DT, "record_every": DT, "checkpoint_every": 10**6},
        "voltage": {"kind": "constant", "value": 0.0}})
    structure = dewing.case.structure_from_case(case)
    fl = case["flow"]
    cond = dewing.FlowConditions(reynolds=fl["reynolds"], velocity=fl["velocity"], chord=0.03,
                                 alpha_deg=fl["alpha_deg"])
    mesh = dewing.fsi.coupled_mesh(structure, "coarse")
    bcs = {g: "wall" for g in mesh.groups}
    bcs["far_field"] = "far_field"
    model = dewing.CoupledModel(structure, dewing.FlowSolver(mesh, cond, bcs), tolerance=1e-5)
    model.solve_quasi_steady(voltage=0.0)
    tc = cond.convective_time
    hist = model.run(T_END * tc, DT * tc, voltage=dewing.signals.step(0.0, T_PULSE * tc, 250.0),
                     record_every=DT)
    out = tmp_path_factory.mktemp("coupled")
    hist.write(out / "chirp_V0250_coarse.h5", case=case)
    return hist, structure, out


def test_the_history_holds_the_rom_data(run):
    hist, structure, _ = run
    string = rom.string_from_structure(structure)
    d = rom.history_arrays(hist, string)
    m, n = len(structure.x), round(T_END / DT) + 1
    assert d["displacement"].shape == (m, n) and d["pressure_jump"].shape == (m, n)
    assert d["dt"] == pytest.approx(DT * 0.03 / 1.445, rel=1e-9)
    # The nodal pressure jump's consistent load is the recorded force: its integral over the
    # chord is the sum of the station forces exactly, and the lift per span cl q c to the
    # viscous, drag (sin alpha) and cap parts (measured +0.38 %).
    lift = trapezoid(d["pressure_jump"], structure.x, axis=0)
    np.testing.assert_allclose(lift, hist.station_force.sum(axis=1), rtol=1e-10)
    q = 0.5 * 1.225 * 1.445**2
    np.testing.assert_allclose(lift, d["cl"] * q * 0.03, rtol=0.01)


def _damped(t, a, zeta, omega, phi, c):
    return c + a * np.exp(-zeta * omega * t) * np.cos(omega * math.sqrt(1 - zeta**2) * t + phi)


def test_structure_based_rom_reproduces_its_data_and_the_free_response(run):
    # Measured (n_chord 20, the 2 400-cell coarse preset): after the pulse the ROM's Cl is
    # within 18 % of the record's range (max) and 45 % (rms of the after-pulse fluctuation,
    # which is small: the ROM misses part of the impulsive Cl at the voltage drop, outside a
    # second-order model). The free response: St 0.410, xi 0.080; the ROM's first mode St
    # 0.414 (+1.0 %), xi 0.079 (two POD modes).
    hist, structure, _ = run
    d = rom.history_arrays(hist)
    r = rom.StructureBasedROM.identify(d["displacement"], d["velocity"], d["acceleration"],
                                       d["v2"], d["cl"], n_modes=2, chord=0.03, velocity_inf=1.445)
    cl = r.simulate(d["time"], d["v2"])[:, 0]
    ts = hist.time_convective
    after = ts >= T_PULSE + 0.7
    err_max = np.max(np.abs(cl[after] - d["cl"][after])) / np.ptp(d["cl"])
    err_rms = rom.baselines.prediction_error(cl[after], d["cl"][after], "rms")
    # The free response after the pulse: a damped sinusoid fitted to the mid-chord deflection.
    keep = ts > T_PULSE + 0.5
    w = hist.deflection[keep, len(structure.x) // 2]
    p0 = [w[0] - w[-1], 0.05, 2 * math.pi * 0.4, 0.0, w[-1]]
    (a, zeta, omega, phi, c), _ = so.curve_fit(_damped, ts[keep] - ts[keep][0], w, p0=p0,
                                               maxfev=20000)
    st_free = abs(omega) / (2 * math.pi)
    mode = r.modal_table().oscillatory()
    print(f"free response St {st_free:.4f} xi {zeta:.4f}; ROM St {mode.strouhal[0]:.4f} xi "
          f"{mode.damping_ratio[0]:.4f}; Cl error after the pulse {err_max:.3g} (max), "
          f"{err_rms:.3g} (rms)")
    assert err_max < 0.25 and err_rms < 0.55
    assert mode.strouhal[0] == pytest.approx(st_free, rel=0.03)
    assert mode.damping_ratio[0] == pytest.approx(abs(zeta), abs=0.01)


def test_the_study_script_runs_on_a_short_file(run, monkeypatch):
    _, _, out = run
    monkeypatch.setenv("DEWING_QUICK", "1")
    spec = importlib.util.spec_from_file_location("rom_study",
                                                  ROOT / "benchmarks" / "rom_from_coupled_data.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    res = mod.study(out, out, quick=True, log=lambda *a: None)
    row = res["amplitude_study"]["250"]
    assert row["n_modes"] >= 1 and row["cumulative_energy"][row["n_modes"] - 1] >= 0.9995
    assert (out / "rom_from_coupled_data.json").exists()
    assert set(res["aeroelastic"]) <= {"criterion", "n2", "criterion_intercept",
                                       "criterion_added_mass", "n2_added_mass", "n3_added_mass",
                                       "n3_added_mass_fit", "n3_added_mass_literal",
                                       "criterion_added_mass_literal"}
