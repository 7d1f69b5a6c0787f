"""Baselines on the data of the structure-based ROM (synthetic 2-mode Eq. 3): ERA from the
V^2 -> Cl record and operator inference (opinf) from the POD states, compared with the
paper's ROM by St, damping ratio and the Cl error on a held-out signal (the paper's Fig. 5
input, V = 250 V sin(2 pi 0.08 t*), not in the training sweep)."""

import numpy as np
import pytest
from dewing import rom
from dewing.rom import baselines
from rom_synthetic import CHORD, DT, VELOCITY, eq3_data, eq3_truth, simulate_affine

pytest.importorskip("opinf")  # the operator-inference baseline (scripts/setup.sh installs it)


@pytest.fixture(scope="module")
def case():
    truth = eq3_truth()
    train = eq3_data(truth)
    # Held-out: T* = 30 of V = 250 sin(2 pi 0.08 t*), from rest at V = 0.
    t = np.arange(1501) * DT
    v2 = (250.0 * np.sin(2 * np.pi * 0.08 * t * VELOCITY / CHORD)) ** 2
    C, K, G, g0 = truth["C"], truth["K"], truth["G"], truth["g0"]
    A = np.block([[-C, -K], [np.eye(2), np.zeros((2, 2))]])
    q = simulate_affine(A, np.concatenate([G, [0, 0]]), np.concatenate([g0, [0, 0]]), v2,
                        np.concatenate([[0, 0], np.linalg.solve(K, g0)]))
    add = -C @ q[:2] - K @ q[2:] + np.outer(G, v2) + g0[:, None]
    cl = truth["gamma"] @ np.vstack([add, q[:2], q[2:]]) + truth["cl0"]
    f_true = np.sort(np.abs(np.linalg.eigvals(A)))[::2] / (2 * np.pi)
    return truth, train, t, v2, cl, f_true


def test_era_opinf_and_the_structure_based_rom_agree_on_exact_data(case):
    _, d, t, v2, cl, f_true = case
    paper = rom.StructureBasedROM.identify(d["displacement"], d["velocity"], d["acceleration"],
                                           d["v2"], d["cl"], n_modes=2, chord=CHORD,
                                           velocity_inf=VELOCITY)
    era = baselines.era(d["v2"], d["cl"], DT, 4)
    oi = baselines.operator_inference_on_pod(paper.modes, d["displacement"], d["velocity"],
                                             d["acceleration"], d["v2"], d["cl"])

    tables = {"paper": paper.modal_table(), "era": baselines.modal_table(era.system, CHORD, VELOCITY),
              "opinf": oi.modal_table(CHORD, VELOCITY)}
    predictions = {
        "paper": paper.simulate(t, v2)[:, 0],
        "era": baselines.simulate_era(era, t, v2),
        "opinf": oi.simulate(t, v2),
    }
    errors = {k: baselines.prediction_error(p, cl) for k, p in predictions.items()}
    print("held-out Cl error (of its range):", errors)
    for k, tab in tables.items():
        print(k, "St", tab.strouhal, "xi", tab.damping_ratio)
        # Exact data of an order-4 system: all three recover it (frequencies measured to
        # 3e-8 relative or better).
        np.testing.assert_allclose(tab.frequency, f_true, rtol=1e-6)
    # ERA's damping through the ARX fit of nearly collinear lags: measured 9e-5 relative.
    np.testing.assert_allclose(tables["era"].damping_ratio, tables["paper"].damping_ratio, rtol=1e-3)
    assert np.linalg.norm(oi.model.A - paper.A) < 1e-8 * np.linalg.norm(paper.A)
    # Held-out Cl: measured 4.5e-11 (paper), 4.8e-8 (ERA), 4.9e-10 (opinf).
    assert errors["paper"] < 1e-8
    assert errors["opinf"] < 1e-8
    assert errors["era"] < 1e-6


def test_with_one_percent_noise_era_degrades_first(case):
    # 1 % of each field's RMS on the displacements, velocities, accelerations and Cl (seed 5).
    # Measured held-out Cl errors: paper 9.2e-4, opinf 3.3e-3, ERA 5.6e-2 (its second mode
    # lost: 924 Hz); ERA sees only V^2 -> Cl, the ROMs the whole structural state.
    _, d, t, v2, cl, f_true = case
    rng = np.random.default_rng(5)

    def noisy(X):
        return X + 0.01 * np.std(X) * rng.standard_normal(X.shape)

    dn = {k: noisy(v) if k in ("displacement", "velocity", "acceleration", "cl") else v
          for k, v in d.items()}
    paper = rom.StructureBasedROM.identify(dn["displacement"], dn["velocity"], dn["acceleration"],
                                           dn["v2"], dn["cl"], n_modes=2, chord=CHORD,
                                           velocity_inf=VELOCITY)
    oi = baselines.operator_inference_on_pod(paper.modes, dn["displacement"], dn["velocity"],
                                             dn["acceleration"], dn["v2"], dn["cl"])
    era = baselines.era(dn["v2"], dn["cl"], DT, 4)
    errors = {
        "paper": baselines.prediction_error(paper.simulate(t, v2)[:, 0], cl),
        "opinf": baselines.prediction_error(
            oi.simulate(t, v2), cl),
        "era": baselines.prediction_error(baselines.simulate_era(era, t, v2), cl),
    }
    print("1 % noise, held-out Cl error:", errors)
    assert errors["paper"] < 3e-3
    assert errors["opinf"] < 1e-2
    assert errors["era"] > 10 * errors["paper"]
    assert abs(paper.modal_table().frequency[0] / f_true[0] - 1) < 1e-4


def test_era_refuses_bad_input(case):
    _, d, _, _, _, _ = case
    with pytest.raises(ValueError, match="y must have shape"):
        baselines.era(d["v2"], d["cl"][:-1], DT, 4)
    with pytest.raises(ValueError, match="hankel_size"):
        baselines.era(d["v2"], d["cl"], DT, 4, hankel_size=3)


def test_operator_inference_on_pod_names_bad_input(case):
    _, d, _, _, _, _ = case
    m = d["displacement"].shape[0]
    modes = np.linalg.qr(np.random.default_rng(1).standard_normal((m, 2)))[0]
    with pytest.raises(ValueError, match="modes"):
        baselines.operator_inference_on_pod(modes[:, 0], d["displacement"], d["velocity"],
                                            d["acceleration"], d["v2"], d["cl"])
    with pytest.raises(ValueError, match="velocity"):
        baselines.operator_inference_on_pod(modes, d["displacement"], d["velocity"][:, :-1],
                                            d["acceleration"], d["v2"], d["cl"])
    with pytest.raises(ValueError, match="cl"):
        baselines.operator_inference_on_pod(modes, d["displacement"], d["velocity"],
                                            d["acceleration"], d["v2"], d["cl"][:-1])
