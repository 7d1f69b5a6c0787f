"""POD (dewing.rom.pod): rank and modes of fields of known rank, the energy criterion, the
randomized SVD, mean subtraction, and bad input."""

import numpy as np
import pytest
from dewing import rom


def known_rank_field(rank=3, m=120, n=400, seed=1):
    rng = np.random.default_rng(seed)
    x = np.linspace(0, 1, m)
    shapes = np.linalg.qr(np.column_stack([np.sin((i + 1) * np.pi * x) for i in range(rank)]))[0]
    sigma = np.array([10.0, 3.0, 1.0, 0.5, 0.2][:rank])
    amplitudes = np.linalg.qr(rng.standard_normal((n, rank)))[0].T  # orthonormal rows
    return shapes @ (sigma[:, None] * amplitudes), shapes, sigma


def subspace_distance(U, V):
    """Largest principal-angle sine between span(U) and span(V) (orthonormal columns)."""
    return np.linalg.norm(U - V @ (V.T @ U), 2)


def test_known_rank_gives_that_rank_and_its_modes():
    X, shapes, sigma = known_rank_field(3)
    basis = rom.pod(X, energy=1.0)
    assert basis.n_modes == 3
    # The modes are the shapes up to sign (distinct singular values): round-off level.
    for i in range(3):
        assert abs(abs(basis.modes[:, i] @ shapes[:, i]) - 1) < 1e-12
    np.testing.assert_allclose(basis.singular_values[:3], sigma, rtol=1e-12)
    assert basis.cumulative_energy[2] == pytest.approx(1.0, abs=1e-14)
    np.testing.assert_allclose(basis.reconstruct(basis.project(X)), X, atol=1e-12 * np.abs(X).max())


def test_energy_criterion_counts_modes():
    X, _, sigma = known_rank_field(3)
    e = sigma**2 / np.sum(sigma**2)  # 0.9083, 0.0818, 0.0091
    assert rom.pod(X, energy=0.90).n_modes == 1
    assert rom.pod(X, energy=0.95).n_modes == 2
    assert rom.pod(X).n_modes == 3  # 99.95 %, the paper's default
    np.testing.assert_allclose(rom.pod(X).energy[:3], e, rtol=1e-12)
    assert rom.pod(X, n_modes=2).n_modes == 2


def test_randomized_svd_matches_thin_svd():
    X, _shapes, sigma = known_rank_field(5, m=200, n=800)
    exact = rom.pod(X, energy=1.0)
    fast = rom.pod(X, energy=1.0, method="randomized", rank=8, seed=3)
    assert fast.n_modes == exact.n_modes == 5
    np.testing.assert_allclose(fast.singular_values[:5], sigma, rtol=1e-10)
    assert subspace_distance(fast.modes, exact.modes) < 1e-10


def test_mean_subtraction_removes_a_constant_field():
    X, _shapes, _ = known_rank_field(2)
    offset = np.linspace(1, 2, X.shape[0])
    raw = rom.pod(X + offset[:, None], energy=1.0)
    centred = rom.pod(X + offset[:, None], energy=1.0, subtract_mean=True)
    # The amplitudes of known_rank_field have zero temporal mean only approximately; the
    # centred POD sees exactly the rank-2 fluctuation plus that small mean residue.
    assert raw.n_modes == 3
    assert centred.n_modes <= 3
    np.testing.assert_allclose(centred.mean, (X + offset[:, None]).mean(axis=1), rtol=1e-14)
    rec = centred.reconstruct(centred.project(X + offset[:, None]))
    np.testing.assert_allclose(rec, X + offset[:, None], atol=1e-12)


@pytest.mark.parametrize("energy", [0.0, -0.1, 1.01, float("nan")])
def test_energy_outside_unit_interval_is_refused(energy):
    X, _, _ = known_rank_field(2)
    with pytest.raises(ValueError, match="energy"):
        rom.pod(X, energy=energy)


def test_bad_snapshots_are_refused():
    X, _, _ = known_rank_field(2)
    with pytest.raises(ValueError, match="snapshots"):
        rom.pod(X[0])  # 1-D
    Y = X.copy()
    Y[3, 4] = np.nan
    with pytest.raises(ValueError, match="snapshots holds NaN"):
        rom.pod(Y)
    with pytest.raises(ValueError, match="method"):
        rom.pod(X, method="eig")


def test_plot_draws_the_cumulative_energy():
    X, _, _ = known_rank_field(3)
    ax = rom.pod(X).plot()
    line = ax.get_lines()[0]
    np.testing.assert_allclose(line.get_ydata(), 100 * rom.pod(X).cumulative_energy)


def test_fig2a_draws_each_mode_as_its_rms_deflection_over_the_chord():
    """A rank-one record X = u(x) a(t): POD's first mode is u / |u| with sigma = |u| |a|, so
    the curve drawn is sigma phi / (sqrt(N) c) = u rms(a) / c, whatever the SVD's sign."""
    import matplotlib

    matplotlib.use("Agg")
    chord = 0.03
    x = np.linspace(0.0, chord, 21)
    u = -np.sin(np.pi * x / chord)  # drawn with its largest value positive
    t = np.linspace(0.0, 1.0, 400)
    a = 2e-4 * (1.0 + 0.5 * np.sin(2 * np.pi * 3 * t))
    basis = rom.pod(np.outer(u, a), n_modes=1)
    assert basis.n_snapshots == t.size
    axes = basis.plot_modes(x, chord, n=1, label="record")
    line = axes[0].get_lines()[0]
    np.testing.assert_allclose(line.get_xdata(), x / chord, rtol=0, atol=1e-15)
    rms = np.sqrt(np.mean(a * a))
    np.testing.assert_allclose(line.get_ydata(), -u * rms / chord, rtol=1e-12, atol=1e-15)
    with pytest.raises(ValueError, match="x: 20 stations"):
        basis.plot_modes(x[1:], chord, n=1)
