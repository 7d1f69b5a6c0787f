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
