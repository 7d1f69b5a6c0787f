"""The reproduction pipeline's control study takes its time scales from the ROM it is given,
not from the paper's case: the same dynamics in convective time (a ROM whose chord, and so
c / V_inf, is doubled, with A and B halved) give the same designs' sample time in t* and the
same open-loop step response against t*."""

import types

import numpy as np
import pytest

pytest.importorskip("control")

from dewing.control import scenarios as sc  # noqa: E402
from dewing.reproduce import control_study as cs  # noqa: E402
from dewing.rom import StateSpaceROM  # noqa: E402


def aeroelastic_like_rom(stretch=1.0):
    """A stable two-mode ROM with Cl per V^2 of the coupled model's order (5e-7), its mode at
    St ~0.36 for the paper's c / V_inf; ``stretch`` multiplies the chord (and c / V_inf) and
    divides A and B: the same system in convective time."""
    tc = cs.TC * stretch
    w = 2 * np.pi * 0.36 / cs.TC
    A = np.array([[0.0, 1.0], [-w * w, -2 * 0.1 * w]]) / stretch
    B = np.array([[0.0], [w * w * 5e-7]]) / stretch
    C = np.array([[1.0, 0.0]])
    D = np.zeros((1, 1))
    return StateSpaceROM(A=A, B=B, C=C, D=D, state_names=["a_s1", "da_s1"], output_names=["cl"],
                         state_offset=np.zeros(2), output_offset=np.array([0.47]),
                         chord=cs.CHORD * stretch, velocity=cs.VELOCITY), tc


def test_the_control_study_uses_the_roms_convective_time(tmp_path):
    (m1, tc1), (m2, tc2) = aeroelastic_like_rom(1.0), aeroelastic_like_rom(2.0)
    assert cs.convective_time(m2) == pytest.approx(2 * cs.convective_time(m1), rel=1e-14)
    dt_star = 0.02
    r1, pid1, _ = cs.design_study(m1, dt_star * tc1, log=lambda *a: None)
    r2, pid2, _ = cs.design_study(m2, dt_star * tc2, log=lambda *a: None)
    assert r1["dt_star"] == pytest.approx(dt_star, rel=1e-12)
    assert r2["dt_star"] == pytest.approx(dt_star, rel=1e-12)
    # the sweeps' frequency responses are in the ROM's St
    assert pid2.loops[0].chord == m2.chord and pid2.loops[0].velocity == m2.velocity

    # the ROM's prediction of an open-loop step, against t*: the same for both
    step = sc.Scenario("step", "step", duration=40.0, fraction=0.05)
    runs = []
    for i, m in enumerate((m1, m2)):
        fake = types.SimpleNamespace(scenario=step, controller="open")
        (tmp_path / str(i)).mkdir()
        runs.append(cs.rom_prediction(tmp_path / str(i), m, fake, None, dt_star, log=lambda *a: None))
    a, b = runs
    np.testing.assert_allclose(a.time_convective, b.time_convective, rtol=1e-12, atol=1e-12)
    # 5 % of Cl0 at the end of the open-loop step (the DC inverse), the same at every t*
    assert a.cl[-1] / a.cl0 - 1 == pytest.approx(0.05, rel=2e-3)
    np.testing.assert_allclose(a.cl, b.cl, rtol=0, atol=1e-9)


def test_a_rom_without_scales_is_refused_by_name():
    m, _ = aeroelastic_like_rom()
    m.chord = None
    with pytest.raises(ValueError, match="model: the ROM has no chord and velocity"):
        cs.convective_time(m)


def test_closed_loop_takes_the_roms_scales_unless_given():
    from dewing.control import PID, closed_loop

    m, tc = aeroelastic_like_rom(2.0)
    pid = PID(1.35e4, 5e6, v_max=450.0)
    cl = closed_loop(m, pid, dt=0.02 * tc)
    assert (cl.chord, cl.velocity) == (m.chord, m.velocity)
    # its responses at St are at f = St V / c of the ROM: the response at St 0.36 of this ROM
    # equals the paper-scaled loop's at the frequency that St means for this ROM
    r = cl.frequency_response([0.36])
    paper = closed_loop(m, pid, dt=0.02 * tc, chord=cs.CHORD, velocity=cs.VELOCITY)
    np.testing.assert_allclose(r.H1, paper.frequency_response([0.36 * cs.TC / tc]).H1, rtol=1e-10)
    given = closed_loop(m, pid, dt=0.02 * tc, chord=0.03, velocity=1.445)
    assert (given.chord, given.velocity) == (0.03, 1.445)
    bare = closed_loop(m.to_statespace(), pid, dt=0.02 * tc)  # no scales: the paper's
    assert (bare.chord, bare.velocity) == (cs.CHORD, cs.VELOCITY)
