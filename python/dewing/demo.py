"""``make demo``: the paper's reference membrane (section IV) in the structural model, then the
coupled reference case.

Prints the membrane's static shape under a uniform pressure difference (C_l q at the paper's
flow) and its first three natural frequencies in vacuum at 0, 150, 250 and 500 V, or the voltage
at which it goes slack; then the coupled model's quasi-steady equilibrium at the paper's
conditions (Re 2500, alpha 4 deg, 0 V) on the quick coupled mesh, its Cl and camber beside the
paper's, and a short 250 V step response; writes ``summary.json``, ``membrane.png`` and
``coupled.png`` to the output folder.

Run ``python -m dewing.demo --help`` for the options.
"""

import argparse
import sys
import time
from pathlib import Path

import numpy as np

import dewing
from dewing.io import atomic_savefig, atomic_write_json

VOLTAGES = (0.0, 150.0, 250.0, 500.0)
VELOCITY = 1.445          # free stream (m/s), section IV
AIR_DENSITY = 1.225       # kg/m^3
LIFT_COEFFICIENT = 0.47   # the reference case's C_l


def run(output, n_chord=800, voltages=VOLTAGES, log=print, coupled=True,
        coupled_n_chord=200, coupled_mesh=None):
    """The demo; ``coupled_mesh``: options of :func:`dewing.fsi.coupled_mesh` (default the
    "quick" preset)."""
    output = Path(output)
    membrane = dewing.Membrane(n_chord=n_chord)
    model = dewing.StructuralModel(membrane)
    c = membrane.chord
    q = 0.5 * AIR_DENSITY * VELOCITY**2
    dp = LIFT_COEFFICIENT * q
    log(f"dewing {dewing.__version__}: reference membrane c = {c * 1e3:g} mm, h0 = "
        f"{membrane.thickness * 1e3:g} mm, prestretch {membrane.prestretch} ({membrane.prestretch_mode}), "
        f"{n_chord} elements")
    t0 = time.perf_counter()
    pre = model.prestressed
    log(f"  prestressed: tension {np.median(pre.tension):.4f} N/m, thickness "
        f"{np.median(pre.thickness_element) * 1e6:.2f} um  ({time.perf_counter() - t0:.2f} s)")
    slack_vacuum = model.slack_voltage()
    log(f"  in vacuum the membrane goes slack at {slack_vacuum:.1f} V")

    log(f"\nStatic shape under a uniform pressure difference {dp:.3f} Pa (= C_l q, C_l = "
        f"{LIFT_COEFFICIENT}, q = {q:.3f} Pa):")
    log(f"  {'V (V)':>6} {'max y/c':>9} {'at x/c':>7} {'tension (N/m)':>14}")
    states, summary_static = [], []
    for V in voltages:
        s = model.solve_static(pressure_jump=dp, voltage=V)
        i = int(np.argmax(s.deflection))
        states.append(s)
        summary_static.append(dict(voltage=V, max_deflection_over_chord=s.deflection[i] / c,
                                   x_over_chord=s.x[i] / c, mean_tension=float(np.mean(s.tension))))
        log(f"  {V:6.0f} {s.deflection[i] / c:9.4f} {s.x[i] / c:7.3f} {np.mean(s.tension):14.4f}")

    log("\nNatural frequencies in vacuum (Hz; St = f c / V∞ at V∞ = 1.445 m/s):")
    freqs, summary_modes = [], []
    for V in voltages:
        try:
            if V >= slack_vacuum:  # already located above; no need to bisect again
                raise dewing.InstabilityError("slack", slack_vacuum)
            f = model.modes(3, voltage=V).frequencies
            st = f * c / VELOCITY
            log(f"  {V:6.0f} V: " + ", ".join(f"{fi:7.2f} Hz (St {si:.3f})" for fi, si in zip(f, st)))
            freqs.append(f)
            summary_modes.append(dict(voltage=V, frequencies_hz=f, strouhal=st, slack=False))
        except dewing.InstabilityError as err:
            log(f"  {V:6.0f} V: slack — the tension vanishes at {err.voltage:.1f} V in vacuum")
            freqs.append(np.full(3, np.nan))
            summary_modes.append(dict(voltage=V, slack=True, slack_voltage=err.voltage))

    from dewing.plots import _pyplot, frequencies_plot, static_shapes_plot

    plt = _pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4), constrained_layout=True)
    static_shapes_plot(states, [f"{V:g} V" for V in voltages], ax=axes[0])
    axes[0].set_title(f"static shape, Δp = {dp:.2f} Pa")
    frequencies_plot(voltages, np.array(freqs), ax=axes[1], velocity=VELOCITY, chord=c)
    axes[1].axvline(slack_vacuum, color="k", ls="--", lw=1)
    axes[1].annotate("slack", (slack_vacuum, axes[1].get_ylim()[1]), ha="right", va="top",
                     textcoords="offset points", xytext=(-4, -4))
    axes[1].set_title(f"in vacuum (slack above {slack_vacuum:.0f} V)")
    png = atomic_savefig(fig, output / "membrane.png", dpi=120)
    plt.close(fig)
    result = dict(static=summary_static, modes=summary_modes, slack_voltage=slack_vacuum)
    files = [png]
    if coupled:
        result["coupled"], png2 = _coupled(output, coupled_n_chord, coupled_mesh, log)
        files.append(png2)
    js = atomic_write_json(output / "summary.json", dict(
        membrane=dict(chord=c, thickness=membrane.thickness, prestretch=membrane.prestretch,
                      prestretch_mode=membrane.prestretch_mode, n_chord=n_chord),
        pressure_jump=dp, slack_voltage_vacuum=slack_vacuum, static=summary_static,
        modes=summary_modes, coupled=result.get("coupled")))
    log(f"\nWrote {', '.join(map(str, files))} and {js}")
    log(f"Output folder: {output.resolve()}")
    return result


PAPER = {"cl": 0.47, "camber": 0.020, "x_camber": 0.43}


def _coupled(output, n_chord, mesh_options, log):
    """The coupled reference case: quasi-steady start, then a 250 V step for 0.3 c/V."""
    from dewing import fsi

    t0 = time.perf_counter()
    structure = dewing.StructuralModel(dewing.Membrane(n_chord=n_chord, supports="end_faces"))
    opts = dict(mesh_options) if mesh_options is not None else {"preset": "quick"}
    preset = opts.pop("preset", None)
    mesh = fsi.coupled_mesh(structure, preset, **opts)
    cond = dewing.FlowConditions(reynolds=2500, velocity=VELOCITY, chord=structure.membrane.chord,
                                 alpha_deg=4.0)
    bcs = {g: "wall" for g in mesh.groups}
    bcs["far_field"] = "far_field"
    flow = dewing.FlowSolver(mesh, cond, bcs)
    model = dewing.CoupledModel(structure, flow)
    log(f"\nCoupled reference case (Re 2500, alpha 4 deg, 0 V): {n_chord} elements on end-face "
        f"supports, {mesh.n_cells} fluid cells")
    state = model.solve_quasi_steady(voltage=0.0)
    c = structure.membrane.chord
    i = int(np.argmax(state.deflection))
    cl = flow.coefficients()["cl"]
    camber, x_camber = state.deflection[i] / c, state.x[i] / c
    log(f"  quasi-steady equilibrium in {model.quasi_steady_iterations} iterations "
        f"({time.perf_counter() - t0:.0f} s):")
    log(f"    Cl      {cl:7.4f}   (paper {PAPER['cl']})")
    log(f"    y/c     {camber:7.4f}   (paper {PAPER['camber']}) at x/c {x_camber:.3f} "
        f"(paper {PAPER['x_camber']})")
    tc = cond.convective_time
    t1 = time.perf_counter()
    hist = model.run(0.3 * tc, 0.01 * tc, voltage=250.0)
    log(f"  a 250 V step for 0.3 c/V: Cl {hist.cl[0]:.4f} -> {hist.cl[-1]:.4f}, "
        f"{hist.sub_iterations[1:].mean():.1f} sub-iterations a step (IQN-ILS) "
        f"({time.perf_counter() - t1:.0f} s)")
    from dewing.plots import _pyplot

    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(8, 3.5), constrained_layout=True)
    xc = flow.mesh.centroids
    q = cond.dynamic_pressure
    keep = (xc[:, 0] > -0.3 * c) & (xc[:, 0] < 1.3 * c) & (np.abs(xc[:, 1]) < 0.4 * c)
    tcf = ax.tricontourf(xc[keep, 0] / c, xc[keep, 1] / c, flow.state[keep, 0] / q, levels=30,
                         cmap="RdBu_r")
    fig.colorbar(tcf, ax=ax, label="cp")
    pos = model.stepper.state.position
    ax.plot(pos[:, 0] / c, pos[:, 1] / c, "k", lw=2, label="membrane (t* = 0.3 after 250 V)")
    ax.plot(state.position[:, 0] / c, state.position[:, 1] / c, "k--", lw=1,
            label="quasi-steady, 0 V")
    ax.set_aspect("equal")
    ax.set_xlabel("x / c")
    ax.set_ylabel("y / c")
    ax.legend(loc="lower right", fontsize=8)
    ax.set_title(f"coupled: Cl {cl:.3f} (paper 0.47), camber {camber:.4f} (paper 0.020)")
    png = atomic_savefig(fig, output / "coupled.png", dpi=120)
    plt.close(fig)
    return dict(cl=cl, camber=camber, x_camber=x_camber, paper=PAPER, cells=mesh.n_cells,
                n_chord=n_chord, quasi_steady_iterations=model.quasi_steady_iterations,
                step_response_cl=[float(hist.cl[0]), float(hist.cl[-1])],
                sub_iterations_mean=float(hist.sub_iterations[1:].mean())), png


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m dewing.demo", description=__doc__.splitlines()[0])
    ap.add_argument("--output", default="output/demo", help="output folder (default output/demo)")
    ap.add_argument("--n-chord", type=int, default=800, help="elements along the chord (default 800)")
    ap.add_argument("--no-coupled", action="store_true", help="skip the coupled reference case")
    args = ap.parse_args(argv)
    run(args.output, n_chord=args.n_chord, coupled=not args.no_coupled)
    return 0


if __name__ == "__main__":
    sys.exit(main())
