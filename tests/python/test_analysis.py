"""Shared analysis of histories, and the result objects' plots (drawn from the data)."""

import numpy as np
import pytest

import dewing
from dewing.analysis import periodic_statistics, zero_crossings


def test_zero_crossings_are_interpolated_exactly_for_a_linear_signal():
    t = np.linspace(0.0, 1.0, 11)
    np.testing.assert_allclose(zero_crossings(t, t - 0.33), [0.33], rtol=1e-14)
    np.testing.assert_allclose(zero_crossings(t, 0.33 - t, "down"), [0.33], rtol=1e-14)
    assert zero_crossings(t, t - 0.33, "down").size == 0
    with pytest.raises(ValueError, match="direction"):
        zero_crossings(t, t, "sideways")


def test_periodic_statistics_of_a_sampled_sine():
    """St = 0.165 sampled at dt = 0.05 over ~20 periods: the interpolated crossings give the
    frequency to 1e-4 (the interpolation error of a sine at 120 samples a period), the mean and
    amplitude over whole periods to 1e-3."""
    t = np.arange(0.0, 120.0, 0.05)
    cl = 0.02 + 0.33 * np.sin(2 * np.pi * 0.165 * t + 0.3)
    cd = 1.32 + 0.01 * np.sin(4 * np.pi * 0.165 * t)
    s = periodic_statistics(t, cl, cd)
    assert s["frequency"] == pytest.approx(0.165, rel=1e-4)
    # the FFT check: bins 5 % of f wide on 20 periods, a parabola through the Hann-windowed
    # peak recovers it to 0.5 %
    assert s["frequency_fft"] == pytest.approx(0.165, rel=5e-3)
    assert s["mean"] == pytest.approx(0.02, abs=1e-3)
    assert s["amplitude"] == pytest.approx(0.33, rel=1e-3)
    assert s["other_mean"] == pytest.approx(1.32, abs=1e-4)
    assert s["periods"] >= 18
    with pytest.raises(ValueError, match="crossings"):
        periodic_statistics(t, t)


def test_plots_draw_the_result_data():
    model = dewing.StructuralModel(dewing.Membrane(n_chord=40))
    modes = model.modes(2)
    ax = modes.plot()
    np.testing.assert_array_equal(ax.lines[1].get_ydata(), modes.shapes[1])
    h = model.time_stepper().run(5e-4, 1e-4, pressure_jump=0.3)
    ax = h.plot(station=20)
    np.testing.assert_array_equal(ax.lines[0].get_ydata(), h.deflection[:, 20] / h.chord)
    fh = dewing.fv.FlowHistory(np.arange(3.0), np.arange(3.0), np.ones(3), 2 * np.ones(3),
                               np.zeros(3), np.ones(3, dtype=int))
    ax = fh.plot()
    np.testing.assert_array_equal(ax.lines[1].get_ydata(), fh.cd)


def test_grid_convergence_recovers_order_and_limit_of_a_power_law():
    """f = 0.4 + 0.3 h^1.7 on h = 1, 1.5, 2.25 (constant ratio) and on 1, 1.3, 2.1 (the
    fixed-point branch of Celik et al.): order and limit exact to the iteration's 1e-12, the
    GCI is Fs times the true relative error, and the asymptotic ratio is 1 (to f1 / f2)."""
    from dewing.analysis import grid_convergence
    for h in ([1.0, 1.5, 2.25], [1.0, 1.3, 2.1]):
        h = 0.01 * np.array(h)
        f = 0.4 + 0.3 * h**1.7
        g = grid_convergence(h, f)
        assert g["convergence"] == "monotone"
        assert g["order"] == pytest.approx(1.7, rel=1e-9)
        assert g["extrapolated"] == pytest.approx(0.4, rel=1e-12)
        assert g["gci_fine"] == pytest.approx(1.25 * abs(f[0] - 0.4) / f[0], rel=1e-9)
        # exactly f1 / f2 (each GCI is relative to its own fine value)
        assert g["asymptotic_ratio"] == pytest.approx(f[0] / f[1], rel=1e-9)
    # An oscillatory sequence is flagged; a converged one returns the fine value.
    assert grid_convergence([1, 2, 4], [1.0, 1.1, 0.7])["convergence"] == "oscillatory"
    g = grid_convergence([1, 2, 4], [0.5, 0.5, 0.5])
    assert g["convergence"] == "converged" and g["extrapolated"] == 0.5
    with pytest.raises(ValueError, match="spacing"):
        grid_convergence([2, 1, 4], [1, 2, 3])
