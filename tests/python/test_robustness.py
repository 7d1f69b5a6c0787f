"""The public API off its defaults (docs/robustness.md): other materials, thicknesses, chords,
Mach numbers and cases than the paper's, each with the physics that must hold."""

import numpy as np
import pytest

import dewing
from dewing import case as dcase
from dewing import fv


def _string_deflection(model, pressure_jump):
    """The taut string's mid-chord deflection p c^2 / (8 T0) (small loads)."""
    t0 = float(np.median(model.prestressed.tension_element))
    return pressure_jump * model.membrane.chord**2 / (8.0 * t0)


def test_a_thin_membrane_under_a_large_load_converges_and_scales_with_load_over_thickness():
    # h0 = 10 um at 0.5 Pa (6 % camber) stalled the static Newton at its round-off floor
    # (eps K c / h0 above the tolerance mu h0 1e-8) and was reported as "may be slack".
    thin = dewing.StructuralModel(dewing.Membrane(n_chord=40, thickness=1e-5))
    small = thin.solve_static(pressure_jump=0.05)
    # the string limit, to its O((y/c)^2) and the hexahedra's bending (measured 0.9 %)
    assert small.max_deflection == pytest.approx(_string_deflection(thin, 0.05), rel=0.015)
    big = thin.solve_static(pressure_jump=0.5)
    assert np.linalg.norm(thin.residual(big)) <= 100 * 1e-8 * thin.membrane.material.mu * 1e-5
    # A membrane (no bending) depends on p / h0 alone: 5x thicker at 5x the load, the same shape
    # to the thicker one's bending stiffness (measured 2e-4).
    thick = dewing.StructuralModel(dewing.Membrane(n_chord=40, thickness=5e-5))
    same = thick.solve_static(pressure_jump=2.5)
    assert same.max_deflection == pytest.approx(big.max_deflection, rel=2e-3)


@pytest.mark.parametrize("mu, eps_r", [(5e3, 1.5), (80e3, 5.4)])
def test_other_gent_materials_scale_frequency_and_slack_voltage(mu, eps_r):
    ref = dewing.StructuralModel(dewing.Membrane(n_chord=40))
    mat = dewing.GentMaterial(mu=mu, jm=30.0, eps_r=eps_r)
    other = dewing.StructuralModel(dewing.Membrane(n_chord=40, material=mat))
    # prestress proportional to mu (the Gent term is within 1e-4 of neo-Hookean at 1.02):
    # f ~ sqrt(mu), V_slack ~ sqrt(mu / eps)
    f0, f1 = ref.modes(1).frequencies[0], other.modes(1).frequencies[0]
    assert f1 / f0 == pytest.approx(np.sqrt(mu / 20e3), rel=1e-3)
    v0, v1 = ref.slack_voltage(), other.slack_voltage()
    assert v1 / v0 == pytest.approx(np.sqrt(mu / 20e3 * 2.7 / eps_r), rel=2e-3)  # 0.5 V bisection


_SMALL = dict(n_around=48, cap_cells=6, n_across=16, far_field_chords=10.0)


def _steady_cl(chord, velocity, mach, mesh_options=_SMALL, steps=0):
    """cl and cd of the steady flow, or with ``steps`` > 0 the cl history of that many steps of
    dt* = 0.05 after a 1 deg step of the flow angle."""
    cond = dewing.FlowConditions(reynolds=2500, velocity=velocity, chord=chord, alpha_deg=4.0,
                                 mach=mach)
    mesh = fv.membrane_mesh("coarse", chord=chord, thickness=chord / 600, **mesh_options)
    bcs = {g: "wall" for g in mesh.groups}
    bcs["far_field"] = "far_field"
    solver = dewing.FlowSolver(mesh, cond, bcs)
    r = solver.solve_steady()
    if steps:
        tc = cond.convective_time
        return solver.run(steps * 0.05 * tc, 0.05 * tc, alpha_deg=lambda t: 4.0 + 1.0 * (t > 0)).cl
    return r.cl, r.cd


def test_a_preset_mesh_scales_with_the_chord_so_similar_flows_give_the_same_coefficients():
    # The presets' first cell was in metres for the paper's 30 mm chord: at a 1 m chord with
    # the same Re and M it was 33 times finer in chords and cl moved by 0.6 %.
    cl0, cd0 = _steady_cl(0.03, 1.445, 0.01)
    cl1, cd1 = _steady_cl(1.0, 0.2, 0.01)  # another chord and speed: the same Re, M, t/c
    # a similar mesh of a similar flow: the same discrete problem to round-off and the solver's
    # tolerance (1e-8 relative residual)
    assert cl1 == pytest.approx(cl0, rel=1e-6) and cd1 == pytest.approx(cd0, rel=1e-6)
    # and in time, at the same t* = t V / c (measured 3e-9: the dual-time tolerance)
    np.testing.assert_allclose(_steady_cl(1.0, 0.2, 0.01, steps=3),
                               _steady_cl(0.03, 1.445, 0.01, steps=3), rtol=1e-6)
    # every preset, both topologies: the mesh of a body 10x larger is the mesh scaled by 10
    for preset in fv.MEMBRANE_PRESETS:
        for topology in fv.MEMBRANE_TOPOLOGIES:
            small = fv.membrane_mesh(preset, topology=topology)
            large = fv.membrane_mesh(preset, chord=0.3, thickness=5e-4, topology=topology)
            np.testing.assert_allclose(large.nodes, 10.0 * small.nodes, rtol=0, atol=1e-12)


def test_the_incompressible_limit_is_mach_independent_and_compressibility_follows_glauert():
    # On the coarse preset (docs/robustness.md: a coarser wall adds an O(M) discretisation
    # error, 0.08 M relative on 48 wall faces)
    cl = {m: _steady_cl(0.03, 1.445, m, {})[0] for m in (0.004, 0.02, 0.3)}
    # Prandtl-Glauert 1 / sqrt(1 - M^2): +2e-4 at M 0.02; measured +0.1e-4
    assert cl[0.02] == pytest.approx(cl[0.004], rel=3e-4)
    # +4.8 % at M 0.3 (thickness, viscosity and the mesh: measured +4.4 %)
    assert cl[0.3] / cl[0.004] == pytest.approx(1 / np.sqrt(1 - 0.09), abs=0.01)


def test_a_case_takes_another_material_mach_and_electrode_intervals():
    c = dcase.validate_case({"material": {"mu": 80e3, "eps_r": 5.4}, "flow": {"mach": 0.05},
                             "membrane": {"n_chord": 40,
                                          "electrode": [[0.1, 0.4], [0.6, 0.9]]}})
    s = dcase.structure_from_case(c)
    assert s.membrane.material.mu == 80e3 and s.membrane.material.eps_r == 5.4
    xc = (np.arange(40) + 0.5) / 40
    want = ((xc >= 0.1) & (xc <= 0.4)) | ((xc >= 0.6) & (xc <= 0.9))
    np.testing.assert_array_equal(s.membrane.electrode_coverage, want.astype(float))
    for bad, message in [({"material": {"mu": -1.0}}, r"\[material\] mu must be > 0"),
                         ({"material": {"shear": 1.0}}, r"\[material\] has no key 'shear'"),
                         ({"flow": {"mach": 0.95}}, r"\[flow\] mach must"),
                         ({"membrane": {"electrode": [[0.5, 0.2]]}}, r"\[membrane\] electrode"),
                         ({"membrane": {"electrode": [["a", 1]]}}, r"\[membrane\] electrode")]:
        with pytest.raises(ValueError, match=message):
            dcase.validate_case(bad)


def test_the_case_slack_check_is_the_membranes_own():
    # 550 V: above the full electrode's slack voltage (472 V) but below a half electrode's
    # (645 V, the covered part's tension is carried through the bare part too), so only the full
    # one is refused; a permittivity 4x larger halves the slack voltage.
    base = {"membrane": {"n_chord": 40}, "voltage": {"value": 550.0}}
    with pytest.raises(ValueError, match=r"slack voltage 47\d V"):
        dcase.model_from_case(base)
    half = dcase.structure_from_case({"membrane": {"n_chord": 40, "electrode": "first_half"}})
    assert half.slack_voltage(v_max=550.0) == float("inf")
    with pytest.raises(ValueError, match=r"slack voltage 23\d V"):
        dcase.model_from_case({"membrane": {"n_chord": 40}, "material": {"eps_r": 10.8},
                               "voltage": {"value": 300.0}})


@pytest.mark.parametrize("dt", [None, 2e-4])
def test_a_loop_through_a_plant_with_a_direct_term_is_closed_exactly(dt):
    # Eq. 5's Cl reads the acceleration, so V^2 reaches Cl directly (D != 0) and a PID's K_p
    # closes an algebraic loop, which python-control's interconnect refused (RuntimeError).
    import control

    from dewing.control import PID, closed_loop

    w, z = 2 * np.pi * 20.0, 0.05
    G = control.ss([[-2 * z * w, -w * w], [1.0, 0.0]], [[1.0], [0.0]], [[2e-6, 3e-4]], [[4e-7]])
    pid = PID(2e5, 4e6)
    loop = closed_loop(G, pid, dt=dt, velocity=1.445, chord=0.03)
    K = pid.system(dt)
    Gd = G if dt is None else control.c2d(G, dt, "zoh")
    s = 1j * np.array([3.0, 40.0, 130.0, 900.0])
    z_or_s = s if dt is None else np.exp(s * dt)
    g, ky, kr = (np.array([sys(x) for x in z_or_s]).reshape(len(s), -1) for sys in
                 (Gd, K[0, 0], K[0, 1]))
    g, ky, kr = g[:, 0], ky[:, 0], kr[:, 0]
    if dt is not None:  # held, the direct term acts one sample late (as in the run loop)
        g = g - 4e-7 + 4e-7 / z_or_s
    # the loop algebra, independent of the realisation: H1 = G Kr / (1 - G Ky), H2 = 1 / (1 - G Ky)
    h1 = np.array([loop.H1(x) for x in z_or_s]).ravel()
    h2 = np.array([loop.H2(x) for x in z_or_s]).ravel()
    np.testing.assert_allclose(h1, g * kr / (1 - g * ky), rtol=1e-9)
    np.testing.assert_allclose(h2, 1 / (1 - g * ky), rtol=1e-9)


def test_a_rom_carries_its_training_scales_into_the_loop_analysis():
    import control

    from dewing import rom
    from dewing.control import PID, closed_loop

    A, B, C, D = [[-50.0]], [[1.0]], [[1e-6]], [[0.0]]
    plant = rom.StateSpaceROM(np.array(A), np.array(B), np.array(C), np.array(D), ["a"], ["cl"],
                              np.zeros(1), np.zeros(1), chord=0.06, velocity=3.0)
    loop = closed_loop(plant, PID(1e5, 1e6))
    assert (loop.velocity, loop.chord) == (3.0, 0.06)  # not the paper's 1.445 m/s and 0.03 m
    # St = f c / V of the ROM's own run
    assert loop.frequency_response([0.1]).strouhal[0] == pytest.approx(0.1)
    for bad in ({"chord": -1.0}, {"velocity": float("nan")}):
        with pytest.raises(ValueError, match=next(iter(bad))):
            rom.StateSpaceROM(np.array(A), np.array(B), np.array(C), np.array(D), ["a"], ["cl"],
                              np.zeros(1), np.zeros(1), **bad)
    assert isinstance(plant.to_statespace(), control.StateSpace)


def test_the_slack_voltage_is_found_whatever_the_search_limit():
    # A single load path from 0 to v_max could not resolve 472 V when v_max was 1e9 V (its
    # first step, 1e-6 of the path in V^2, is already 1.4 MV): ConvergenceError, not the answer.
    m = dewing.StructuralModel(dewing.Membrane(n_chord=40))
    v = m.slack_voltage()
    assert m.slack_voltage(v_max=1e9) == pytest.approx(v, abs=0.5)  # the bisection's width
    # Eq. (6) on the flat membrane: T0 (1 - 1 %) = eps V^2 / h, to the thickness change
    assert v == pytest.approx(m.flat_slack_voltage(), rel=5e-3)
    assert m.slack_voltage(v_max=0.9 * v) == float("inf")
    with pytest.raises(ValueError, match="v_max"):
        m.slack_voltage(v_max=float("nan"))
    # The membrane scaled by 100 (c 3 m, h0 5 mm): V_slack scales with h0 (a default search top
    # of 2000 V said inf)
    big = dewing.StructuralModel(dewing.Membrane(n_chord=40, chord=3.0, thickness=5e-3))
    assert big.slack_voltage() == pytest.approx(100 * v, rel=2e-3)
    with pytest.raises(ValueError, match=r"\[voltage\] reaches 1e\+09 V"):
        dcase.model_from_case({"membrane": {"n_chord": 40},
                               "voltage": {"kind": "chirp", "amplitude": 1e9}})


def test_dewing_run_reports_a_failed_solve_without_a_traceback(tmp_path):
    # 5 m/s on the paper's membrane: 12x its dynamic pressure, a camber beyond what the steady
    # flow on this small mesh converges to; the solver's error, named, exit status 1.
    import subprocess
    import sys

    toml = tmp_path / "fast.toml"
    toml.write_text("[membrane]\nn_chord = 40\nprestretch_mode = \"chordwise\"\nprestretch = 1.05\n"
                    "[flow]\nreynolds = 1000.0\nvelocity = 5.0\nmach = 0.1\nalpha_deg = 6.0\n"
                    "[mesh]\npreset = \"coarse\"\nn_around = 48\nn_across = 16\n"
                    "far_field_chords = 10.0\n[run]\nduration = 0.02\n")
    cmd = [sys.executable, "-m", "dewing.case", "run", str(toml), "--out", str(tmp_path / "o")]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert done.returncode == 1 and "ConvergenceError" in done.stderr, done.stderr
    assert "Traceback" not in done.stderr


def test_the_run_loop_takes_a_model_or_its_stepper_and_names_anything_else():
    ts = dewing.StructuralModel(dewing.Membrane(n_chord=10)).time_stepper()
    a = dewing.time.run(ts, 1e-3, 1e-4)          # the Python model: its C++ stepper
    assert len(a.time) == 11 and a.time[-1] == pytest.approx(1e-3, rel=1e-9)
    with pytest.raises(TypeError, match="core must be a stepper"):
        dewing.time.run("model", 1.0, 0.1)      # was AttributeError: 'str' ... 'input_names'


@pytest.mark.parametrize("v_max", [300.0, 700.0])
def test_a_rom_run_clips_the_command_at_the_designs_limit(v_max):
    # A thicker membrane holds more than the paper's 500 V: the ROM run clipped every design at
    # V_max = 500 V whatever its v_max (a 700 V design saturated unseen, its anti-windup off).
    import control

    from dewing.control import PID
    from dewing.control.scenarios import Scenario, run_rom

    plant = control.ss([[-20.0]], [[1e-7]], [[1.0]], [[0.0]])  # Cl = 5e-9 V^2 at DC
    step = Scenario("big", "step", 5.0, fraction=2.0)  # dCl 1.0 needs V^2 = 2e8 > v_max^2
    r = run_rom(plant, 0.5, step, PID(1e6, 1e9, v_max=v_max), velocity=1.445, chord=0.03)
    assert r.voltage_squared.max() == pytest.approx(v_max**2, rel=1e-12)
    assert r.saturated > 0


def test_a_membrane_has_a_free_station():
    with pytest.raises(ValueError, match="n_chord must be >= 2"):
        dewing.Membrane(n_chord=1)  # was accepted: no free station, a deflection of 1e-12 m
    two = dewing.StructuralModel(dewing.Membrane(n_chord=2))
    assert two.solve_static(pressure_jump=0.5).max_deflection > 1e-4
