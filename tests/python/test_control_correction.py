"""The design ROM's input-lag correction (dewing.control.correction, docs/control.md "The LQG's
step overshoot"): W(s) = 1 - k tau s / (tau s + 1) on the V^2 input keeps the DC gain, and
(k, tau) fitted to a run are recovered from a synthetic one."""

import numpy as np
import pytest

control = pytest.importorskip("control")

from dewing.control.correction import identify_input_lag, input_lag, with_input_lag
from dewing.control.disturbance import _sampled_response


def plant():
    """A lightly damped mode (2 Hz, zeta 0.1) plus a direct feedthrough, two outputs (Cl and a
    tap), two inputs (V^2 and a gust)."""
    w, z = 2 * np.pi * 2.0, 0.1
    return control.ss([[0.0, w], [-w, -2 * z * w]], [[0.0, 0.0], [w * 1e-6, w * 0.1]],
                      [[1.0, 0.0], [0.5, 0.2]], [[-3e-7, 0.0], [1e-7, 0.0]],
                      outputs=["cl", "pressure[0]"])


def test_the_lag_keeps_the_dc_gain_and_takes_k_of_a_fast_change():
    w = input_lag(0.4, 0.2)
    assert float(np.real(w.dcgain())) == pytest.approx(1.0, abs=1e-12)
    assert abs(w(1j * 1e6)) == pytest.approx(0.6, rel=1e-5)  # 1 - k at high frequency
    p = plant()
    c = with_input_lag(p, 0.4, 0.2)
    np.testing.assert_allclose(np.real(c.dcgain()), np.real(p.dcgain()), rtol=1e-12, atol=1e-18)
    assert list(c.output_labels) == ["cl", "pressure[0]"] and c.nstates == 3
    # The gust input (1) bypasses the lag.
    f = 1j * 2 * np.pi * 0.7
    np.testing.assert_allclose(c(f)[:, 1], p(f)[:, 1], rtol=1e-12)
    np.testing.assert_allclose(c(f)[:, 0], p(f)[:, 0] * w(f), rtol=1e-12)


def test_a_lag_is_recovered_from_a_synthetic_run():
    p = plant()
    dt, k, tau = 1e-3, 0.45, 0.06
    rng = np.random.default_rng(3)
    v2 = np.repeat(rng.uniform(0, 4e4, 40), 50)  # steps held 50 samples
    true = with_input_lag(p, k, tau)
    cl = _sampled_response(np.asarray(true.A), np.asarray(true.B)[:, [0]], np.asarray(true.C)[[0]],
                           np.asarray(true.D)[[0], :1], v2, dt)
    fit = identify_input_lag(p, dt, v2, cl)
    assert fit.k == pytest.approx(k, rel=1e-6) and fit.tau == pytest.approx(tau, rel=1e-6)
    assert fit.rms_after < 1e-10 * np.std(cl) and fit.rms_before > 0.01 * np.std(cl)


def test_bad_lags_are_refused():
    with pytest.raises(ValueError, match="k must be < 1"):
        input_lag(1.0, 0.1)
    with pytest.raises(ValueError, match="tau"):
        input_lag(0.3, 0.0)
    with pytest.raises(ValueError, match="v2"):
        identify_input_lag(plant(), 1e-3, np.ones(20), np.zeros(20))
