"""The ROM identification entry points refuse bad input naming the argument, and a refused
call changes nothing (issue 12 asked of issue 9): property tests over random corruptions of a
small synthetic data set (wrong shapes, NaN / inf, too few snapshots, an energy criterion
outside (0, 1])."""

import copy

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dewing import rom
from rom_synthetic import DT, eq3_data, eq3_truth

FAST = settings(max_examples=25, deadline=None)
M, N = 40, 400
FIELDS = ("displacement", "velocity", "acceleration")


@pytest.fixture(scope="module")
def data():
    d = eq3_data(eq3_truth(), n_samples=N)
    return {k: d[k] for k in FIELDS + ("v2", "cl")}


@pytest.fixture(scope="module")
def string():
    x = np.linspace(0.0, 0.03, M)
    return rom.StringModel(x, 0.11, 4.8e-5, 960.0, 2.4e-11,
                           reference_deflection=5e-4 * np.sin(np.pi * x / 0.03))


def _snapshot(d):
    return {k: np.array(v, copy=True) for k, v in d.items()}


def _same(a, b):
    assert a.keys() == b.keys()
    for k in a:
        np.testing.assert_array_equal(a[k], b[k])


def _corrupt(value, how, index):
    """One bad version of an array: its shape changed or one entry NaN / inf."""
    v = np.array(value, dtype=float, copy=True)
    if how == "nan":
        v.flat[index % v.size] = np.nan
    elif how == "inf":
        v.flat[index % v.size] = np.inf
    elif how == "transposed":
        v = v.T if v.ndim == 2 else v[:, None]
    elif how == "short":
        v = v[..., : v.shape[-1] - 1 - index % 5]
    elif how == "flat":
        v = v.ravel() if v.ndim == 2 else v[None, :]
    return v


def _names(field):
    """The message names the argument first, or as the one whose shape the others must have."""
    return rf"^{field}[ :]|\(that of {field}\)|snapshot of {field}\)"


BAD = st.sampled_from(["nan", "inf", "transposed", "short", "flat"])


@FAST
@given(field=st.sampled_from(FIELDS + ("v2", "cl")), how=BAD, index=st.integers(0, 10**6))
def test_structure_based_identify_names_the_bad_argument(data, field, how, index):
    before = _snapshot(data)
    kw = dict(data)
    kw[field] = _corrupt(data[field], how, index)
    with pytest.raises(ValueError, match=_names(field)):
        rom.StructureBasedROM.identify(**kw, n_modes=2)
    _same(before, data)  # the caller's arrays are untouched


@FAST
@given(field=st.sampled_from(FIELDS + ("pressure_jump", "v2", "cl")), how=BAD,
       index=st.integers(0, 10**6))
def test_aeroelastic_identify_names_the_bad_argument(data, string, field, how, index):
    kw = dict(data)
    kw["pressure_jump"] = 1e-2 * data["displacement"] / np.abs(data["displacement"]).max() + 0.3
    before, s_before = _snapshot(kw), copy.deepcopy(string.__dict__)
    kw[field] = _corrupt(kw[field], how, index)
    with pytest.raises(ValueError, match=_names(field)):
        rom.AeroelasticROM.identify(string, kw["displacement"], kw["velocity"], kw["acceleration"],
                                    kw["pressure_jump"], kw["v2"], kw["cl"], dt=DT, n_modes=2)
    for k in before:
        if k != field:
            np.testing.assert_array_equal(before[k], kw[k])
    for k, v in s_before.items():  # the string model is untouched
        np.testing.assert_array_equal(getattr(string, k), v)


@FAST
@given(energy=st.one_of(st.floats(max_value=0.0), st.floats(min_value=1.0, exclude_min=True),
                        st.just(float("nan")), st.just(float("inf"))))
def test_energy_outside_0_1_is_refused_by_every_entry_point(data, string, energy):
    with pytest.raises(ValueError, match="^energy "):
        rom.pod(data["displacement"], energy)
    with pytest.raises(ValueError, match="^energy "):
        rom.StructureBasedROM.identify(**data, energy=energy)
    with pytest.raises(ValueError, match="^energy "):
        rom.amplitude_study({250.0: data}, energy=energy, chord=0.03, velocity_inf=1.445)
    p = data["displacement"] * 1e3
    with pytest.raises(ValueError, match="^energy "):
        rom.AeroelasticROM.identify(string, data["displacement"], data["velocity"],
                                    data["acceleration"], p, data["v2"], data["cl"], dt=DT,
                                    energy=energy)


@FAST
@given(n=st.integers(1, 5), n_modes=st.integers(1, 3))
def test_fewer_snapshots_than_unknowns_is_refused(data, n, n_modes):
    # Eq. 3 has 2 n + 2 unknowns per equation (with the constant): fewer snapshots are refused.
    k = min(n, 2 * n_modes + 1)
    short = {f: np.asarray(v)[..., :k] for f, v in data.items()}
    with pytest.raises(ValueError, match="^(displacement|n_modes)[ :]"):
        rom.StructureBasedROM.identify(**short, n_modes=n_modes)


@pytest.fixture(scope="module")
def aero(data, string):
    p = 1e-2 * data["displacement"] / np.abs(data["displacement"]).max() + 0.3
    return rom.AeroelasticROM.identify(string, data["displacement"], data["velocity"],
                                       data["acceleration"], p, data["v2"], data["cl"], dt=DT,
                                       n_modes=2, chord=0.03, velocity_inf=1.445)


def _rom_state(r):
    out = {k: np.array(getattr(r, k), copy=True) for k in ("A", "B", "C", "D", "state_offset",
                                                           "output_offset")}
    out["settings"] = copy.deepcopy(r.settings)
    return out


@FAST
@given(call=st.sampled_from(["electrode_shape", "electrode_range", "electrode_nan", "strouhal",
                             "simulate_t", "simulate_v2", "reference", "output"]),
       value=st.floats(-10, 10))
def test_a_refused_call_leaves_the_rom_unchanged(aero, call, value):
    before = _rom_state(aero)
    m = aero.string().n_stations
    t = np.arange(20) * DT
    with pytest.raises(ValueError):
        if call == "electrode_shape":
            aero.with_electrode(np.ones(m + 1))
        elif call == "electrode_range":
            aero.with_electrode(np.full(m, 1.5 + abs(value)))
        elif call == "electrode_nan":
            aero.with_electrode(np.full(m, np.nan))
        elif call == "strouhal":
            aero.frequency_response([0.1, -abs(value) - 1e-3])
        elif call == "simulate_t":
            aero.simulate(np.r_[t, t[-1] + 3 * DT], np.zeros(21))
        elif call == "simulate_v2":
            aero.simulate(t, np.full(20, np.nan))
        elif call == "reference":
            aero.with_reference_deflection(np.zeros(m - 1))
        else:
            aero.frequency_response([0.1], output="drag")
    after = _rom_state(aero)
    for k in before:
        if k == "settings":
            assert after[k].keys() == before[k].keys()
        else:
            np.testing.assert_array_equal(after[k], before[k])
