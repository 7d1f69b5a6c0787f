"""The amplitude study of the paper's section IV.A and the aeroelastic ROM of IV.B on coupled
full-order histories (issue 9; the numbers are in docs/rom.md). Moved here from
benchmarks/rom_from_coupled_data.py (which is now its command line) so that the reproduction
pipeline (:mod:`dewing.reproduce`) and the script run the same study."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from .. import rom
from ..case import DEFAULT_CASE, structure_from_case
from ..fsi import read_history
from ..io import atomic_write_json, read_h5
from ..rom.baselines import prediction_error

__all__ = ["TRAINING", "FIG5", "FIG6", "PAPER_TABLE1", "PAPER_AMPLITUDE", "study", "markdown",
           "load", "empirical_response", "figure_pod_modes", "figure_training_cl",
           "figure_training_signals", "CONTROL_ROM"]

#: The aeroelastic ROM variant the control study designs on (Fig. 4 draws it on the chirps).
CONTROL_ROM = "n3_added_mass"

# The paper's third amplitude, 500 V, is above this membrane's slack voltage (475 V); 450 V and
# 400 V go slack dynamically before the sweep's end, 350 V runs to it and is set beside the
# paper's 500 V row; the 450 V record to t* = 17 is kept as a fourth row (docs/rom.md).
TRAINING = {150.0: "chirp_V0150_coarse.h5", 250.0: "chirp_V0250_coarse.h5",
            350.0: "chirp_V0350_coarse.h5", 450.0: "chirp_V0450_coarse.h5"}
FIG5 = "harmonic_V250_St008_coarse.h5"
FIG6 = "harmonic_V250_St008_half_coarse.h5"
#: The paper's Table 1: St and xi (%) of modes 1-3 (its 500 V row beside the 350 V run).
PAPER_TABLE1 = {150.0: [(0.35, 5.53), (0.88, 2.03), (1.42, 1.02)],
                250.0: [(0.34, 5.15), (0.84, 2.04), (1.36, 1.15)],
                350.0: [(0.30, 3.48), (0.75, 0.07), (1.21, 1.04)]}
PAPER_AMPLITUDE = {150.0: 150.0, 250.0: 250.0, 350.0: 500.0}


def _find(data, name):
    """The file, or the record of its failed run to the last checkpoint (NAME_partial.h5)."""
    for cand in (data / name, data / name.replace(".h5", "_partial.h5")):
        if cand.exists():
            return cand
    return None


def load(path):
    """A history file as (history, arrays of the ROMs, structure, string model, case)."""
    hist = read_history(path)
    case = read_h5(path)[1]["case"]
    # A partial file's case carries a "note" beside the case's sections.
    structure = structure_from_case({k: v for k, v in case.items() if k in DEFAULT_CASE})
    # Eq. 8's reference deflection: the run's first sample, the quasi-steady state at 0 V.
    string = rom.string_from_structure(structure, reference_deflection=hist.deflection[0])
    return hist, rom.history_arrays(hist, string), structure, string, case


def errors(model, data):
    return {"max": prediction_error(model, data), "rms": prediction_error(model, data, "rms")}


def empirical_response(arrays, strouhal, chord, velocity):
    """Cl / V^2 of the full-order record at the forcing St (the ratio of the Fourier
    transforms of the fluctuations; meaningful where the sweep excites, St <= 1.6)."""
    u = arrays["v2"] - arrays["v2"].mean()
    y = arrays["cl"] - arrays["cl"].mean()
    f = np.fft.rfftfreq(u.size, arrays["dt"])
    st = f * chord / velocity
    h = np.fft.rfft(y) / np.where(np.abs(np.fft.rfft(u)) > 0, np.fft.rfft(u), np.inf)
    return np.interp(strouhal, st, np.abs(h))


#: ERA's orders on the training record (V^2 -> Cl, the Hankel matrix 200 x 200, ARX order 3x).
ERA_ORDERS = (4, 8, 16)


def _baselines(arr, sb3, chord, velocity, log=print):
    """The baselines beside the paper's ROMs on the training record ``arr`` (issue 9):
    operator inference on the three-mode structure-based ROM's POD states and ERA from the
    V^2 -> Cl record. Returns {name: {"summary": St, xi, ..., "simulate": f(t, v2) -> Cl}}."""
    from ..rom import baselines as bl

    out = {}
    if sb3 is not None:
        oi = bl.operator_inference_on_pod(sb3.modes, arr["displacement"], arr["velocity"],
                                          arr["acceleration"], arr["v2"], arr["cl"])
        t = oi.modal_table(chord, velocity).oscillatory()
        out["opinf_3_modes"] = {"summary": {"strouhal": t.strouhal.tolist(),
                                            "xi_percent": (100 * t.damping_ratio).tolist()},
                                "simulate": oi.simulate}
    for order in ERA_ORDERS:
        try:
            e = bl.era(arr["v2"], arr["cl"], arr["dt"], order, arx_order=3 * order, hankel_size=200)
        except ValueError as err:
            log(f"ERA order {order}: {err}")
            continue
        t = bl.modal_table(e.system, chord, velocity).oscillatory()
        out[f"era_{order}"] = {"summary": {"strouhal": t.strouhal.tolist(),
                                           "xi_percent": (100 * t.damping_ratio).tolist()},
                               "simulate": lambda tt, v2, e=e: bl.simulate_era(e, tt, v2)}
    return out


def study(data, out=None, quick=False, log=print, training=None, fig5=FIG5, fig6=FIG6,
          figures=None):
    """The amplitude study (structure-based ROM per training amplitude: POD, Table 1, Fig. 3),
    the aeroelastic ROM variants on the 250 V run (or the one there is) and the held-out Fig. 5
    and Fig. 6 comparisons, from the history files in ``data`` named by ``training`` (V0 ->
    file name, default :data:`TRAINING`), ``fig5`` and ``fig6`` (missing files are skipped).
    Writes ``rom_from_coupled_data.json`` and, if ``figures`` (default: not ``quick``), the
    figures to ``out``."""
    data = Path(data)
    training = TRAINING if training is None else training
    res = {"data": str(data), "quick": bool(quick)}
    t_start = time.perf_counter()
    cases = {}
    loaded = {}
    res["files"] = {}
    for v0, name in training.items():
        path = _find(data, name)
        if path is not None:
            loaded[v0] = load(path)
            cases[v0] = loaded[v0][1]
            res["files"][f"{v0:g}"] = path.name
    if not cases:
        raise ValueError(f"data: no training file ({list(training.values())}) in {data}")
    hist0, _, structure, _, case = next(iter(loaded.values()))
    chord, vel = structure.membrane.chord, case["flow"]["velocity"]
    st = np.linspace(0.0, 1.6, 81 if quick else 321)

    # -- the amplitude study (structure-based ROM per V0) -------------------------------------
    amp = rom.amplitude_study(cases, chord=chord, velocity_inf=vel, strouhal=st)
    res["amplitude_study"] = {}
    for v0 in amp.amplitudes:
        t = amp.tables[v0].oscillatory()
        r = amp.roms[v0]
        fit = r.simulate(cases[v0]["time"], cases[v0]["v2"])[:, 0]
        emp = empirical_response(cases[v0], st, chord, vel)
        res["amplitude_study"][f"{v0:g}"] = {
            "snapshots": int(cases[v0]["v2"].size), "n_modes": amp.n_modes[v0],
            "cumulative_energy": [float(e) for e in amp.cumulative_energy[v0]],
            "strouhal": [float(x) for x in t.strouhal], "xi_percent": [100 * float(x) for x in t.damping_ratio],
            "paper": PAPER_TABLE1.get(v0), "paper_amplitude": PAPER_AMPLITUDE.get(v0),
            "training_cl_error": errors(fit, cases[v0]["cl"]),
            "peak_st_rom": float(st[np.argmax(amp.responses[v0].magnitude)]),
            "peak_st_data": float(st[1:][np.argmax(emp[1:])]),
            "eq3_fit": r.settings["eq3_fit"], "eq5_fit": r.settings["eq5_fit"],
        }
        log(f"V0 = {v0:g} V: {amp.n_modes[v0]} POD modes, energies "
            f"{np.round(100 * amp.cumulative_energy[v0][:5], 4)} %, training Cl error "
            f"{res['amplitude_study'][f'{v0:g}']['training_cl_error']}")
    log(amp.table())
    # Three POD modes at every amplitude (the paper's count at 250 V): Table 1's modes 2 and 3.
    amp3 = rom.amplitude_study(cases, chord=chord, velocity_inf=vel, strouhal=st, n_modes=3)
    res["amplitude_study_three_modes"] = {}
    for v0 in amp3.amplitudes:
        t = amp3.tables[v0].oscillatory()
        fit = amp3.roms[v0].simulate(cases[v0]["time"], cases[v0]["v2"])[:, 0]
        res["amplitude_study_three_modes"][f"{v0:g}"] = {
            "strouhal": [float(x) for x in t.strouhal],
            "xi_percent": [100 * float(x) for x in t.damping_ratio],
            "largest_real_part": float(np.max(np.linalg.eigvals(amp3.roms[v0].A).real)),
            "training_cl_error": errors(fit, cases[v0]["cl"])}
    log("three POD modes:\n" + amp3.table())

    # -- the aeroelastic ROM from the 250 V sweep (or the one there is) --------------------------
    v_ae = 250.0 if 250.0 in cases else amp.amplitudes[0]
    hist, arr, structure, string, case = loaded[v_ae]
    baselines = _baselines(arr, amp3.roms.get(v_ae), chord, vel, log)
    res["baselines"] = {k: v["summary"] for k, v in baselines.items()}
    ae = {}
    # About the first sample (the quasi-steady start at 0 V, docs/rom.md), n = k by the energy
    # criterion and the paper's n = k = 2, Eq. 10 as printed and with the added mass
    # (added_mass=True, docs/rom.md); and with fitted intercepts instead, for comparison.
    variants = {"criterion": {"reference": 0}, "n2": {"n_modes": 2, "reference": 0},
                "criterion_intercept": {},
                "criterion_added_mass": {"reference": 0, "added_mass": True},
                "n2_added_mass": {"n_modes": 2, "reference": 0, "added_mass": True},
                # The control study's ROM; the nonlinear ROM's linearization V^2 (docs/rom.md):
                # the record's mean (default), fitted, and 0 (Eq. 6 read literally).
                "n3_added_mass": {"n_modes": 3, "reference": 0, "added_mass": True},
                "n3_added_mass_fit": {"n_modes": 3, "reference": 0, "added_mass": True,
                                      "linearization_v2": "fit"},
                "n3_added_mass_literal": {"n_modes": 3, "reference": 0, "added_mass": True,
                                          "linearization_v2": 0.0},
                "criterion_added_mass_literal": {"reference": 0, "added_mass": True,
                                                 "linearization_v2": 0.0}}
    for key, kw in variants.items():
        try:
            ae[key] = rom.AeroelasticROM.identify(
                string, arr["displacement"], arr["velocity"], arr["acceleration"],
                arr["pressure_jump"], arr["v2"], arr["cl"], dt=arr["dt"], chord=chord,
                velocity_inf=vel, training_case={"file": res["files"][f"{v_ae:g}"]}, **kw)
        except ValueError as e:
            log(f"aeroelastic ROM ({key}): {e}")
    res["aeroelastic"] = {}
    for key, r in ae.items():
        t = r.modal_table().oscillatory()
        lin = r.simulate(arr["time"], arr["v2"])[:, 0]
        non = r.simulate(arr["time"], arr["v2"], nonlinear=True)[:, 0]
        res["aeroelastic"][key] = {
            "n_structural_modes": r.settings["n_structural_modes"],
            "n_fluid_modes": r.settings["n_fluid_modes"],
            "largest_real_part": float(np.max(np.linalg.eigvals(r.A).real)),
            "pressure_energy": [float(e) for e in r.settings["pod_cumulative_energy"]],
            "string_frequencies_hz": [float(f) for f in r.settings["string_frequencies_hz"]],
            "strouhal": [float(x) for x in t.strouhal], "xi_percent": [100 * float(x) for x in t.damping_ratio],
            "training_cl_error_linear": errors(lin, arr["cl"]),
            "training_cl_error_nonlinear": errors(non, arr["cl"]),
            "eq10_fit": r.settings["eq10_fit"], "cl_fit": r.settings["cl_fit"],
            "linearization_v2": r.settings["linearization_v2"],
            "training_mean_v2": float(np.mean(arr["v2"])),
        }
        log(f"aeroelastic ROM ({key}, n = k = {r.settings['n_fluid_modes']}):\n{t}")

    # -- held out: Fig. 5 (integral electrode) and Fig. 6 (half chord) --------------------------
    res["validation"] = {}
    traces = {}
    for fig, name in (("fig5", fig5), ("fig6", fig6)):
        path = _find(data, name)
        if path is None:
            continue
        res["files"][fig] = path.name
        h, a, s_val, _, _ = load(path)
        tt, v2, cl = a["time"], a["v2"], a["cl"]
        row, tr = {}, {"t_star": a["time"] * vel / chord, "fom": cl}
        if fig == "fig5" and v_ae in amp.roms:
            y = amp.roms[v_ae].simulate(tt, v2)[:, 0]
            row["structure_based"], tr["structure_based"] = errors(y, cl), y
            y = amp3.roms[v_ae].simulate(tt, v2)[:, 0]
            row["structure_based_3_modes"], tr["structure_based_3_modes"] = errors(y, cl), y
            for key, b in baselines.items():
                with np.errstate(all="ignore"):
                    y = b["simulate"](tt, v2)
                row[key] = errors(y, cl)
        theta = rom.nodal_electrode(s_val.membrane.electrode_coverage)
        for key, r in ae.items():
            rv = r if fig == "fig5" else r.with_electrode(theta)
            for nl in (False, True):
                y = rv.simulate(tt, v2, nonlinear=nl)[:, 0]
                label = f"aeroelastic_{key}_{'nonlinear' if nl else 'linear'}"
                row[label], tr[label] = errors(y, cl), y
        row["fom_cl_range"] = [float(cl.min()), float(cl.max())]
        res["validation"][fig] = row
        traces[fig] = tr
        log(f"{fig}: " + ", ".join(f"{k} {v['max']:.3g} / {v['rms']:.3g}" for k, v in row.items()
                                    if isinstance(v, dict)))
    res["wall_seconds"] = time.perf_counter() - t_start

    if out is not None:
        out = Path(out)
        atomic_write_json(out / "rom_from_coupled_data.json", res)
        if (not quick) if figures is None else figures:
            _figures(amp, cases, traces, st, chord, vel, out, structure=structure,
                     control_rom=ae.get(CONTROL_ROM), v_ae=v_ae)
    return res


def markdown(res):
    """The tables of docs/rom.md from the results."""
    rows = ["| V0 (V) | snapshots | POD modes (99.95 %) | cumulative energy of modes 1-3 (%) | "
            "St, xi (%) per mode: dewing (coarse) | paper (Table 1) | training Cl error max / rms |",
            "|---|---|---|---|---|---|---|"]
    for v0, r in res["amplitude_study"].items():
        modes = "; ".join(f"{a:.3f}, {b:.2f}" for a, b in zip(r["strouhal"], r["xi_percent"]))
        paper = "; ".join(f"{a:.2f}, {b:.2f}" for a, b in (r["paper"] or []))
        if r.get("paper_amplitude") and float(r["paper_amplitude"]) != float(v0):
            paper += f" (its {r['paper_amplitude']:g} V)"
        e = r["training_cl_error"]
        rows.append(f"| {v0} | {r['snapshots']} | {r['n_modes']} | "
                    f"{', '.join(f'{100 * x:.4f}' for x in r['cumulative_energy'][:3])} | {modes} | "
                    f"{paper} | {e['max']:.3f} / {e['rms']:.3f} |")
    rows += ["", "| V0 (V), 3 POD modes | St, xi (%) per mode | largest Re(eigenvalue) (1/s) | "
             "training Cl error max / rms |", "|---|---|---|---|"]
    for v0, r in res.get("amplitude_study_three_modes", {}).items():
        modes = "; ".join(f"{a:.3f}, {b:.2f}" for a, b in zip(r["strouhal"], r["xi_percent"]))
        e = r["training_cl_error"]
        rows.append(f"| {v0} | {modes} | {r['largest_real_part']:.3g} | {e['max']:.3f} / {e['rms']:.3f} |")
    rows += ["", "| aeroelastic ROM | n = k | pressure POD energy (%) | St, xi (%) per mode | "
             "largest Re(eigenvalue) (1/s) | training Cl error, linear max / rms | nonlinear "
             "max / rms | nonlinear ROM's linearization V^2 / record mean | Eq. 10 fit residual |",
             "|---|---|---|---|---|---|---|---|---|"]
    for key, r in res["aeroelastic"].items():
        modes = "; ".join(f"{a:.3f}, {b:.2f}" for a, b in zip(r["strouhal"], r["xi_percent"]))
        lin, non = r["training_cl_error_linear"], r["training_cl_error_nonlinear"]
        rows.append(f"| {key} | {r['n_fluid_modes']} | "
                    f"{', '.join(f'{100 * x:.3f}' for x in r['pressure_energy'])} | {modes} | "
                    f"{r['largest_real_part']:.3g} | "
                    f"{lin['max']:.3g} / {lin['rms']:.3g} | {non['max']:.3g} / {non['rms']:.3g} | "
                    f"{r.get('linearization_v2', 0.0) / r.get('training_mean_v2', 1.0):.3f} | "
                    f"{r['eq10_fit']['relative_residual']:.3f} |")
    if res.get("baselines"):
        rows += ["", "| baseline (training: the 250 V sweep) | St, xi (%) per mode |", "|---|---|"]
        for key, r in res["baselines"].items():
            modes = "; ".join(f"{a:.3f}, {b:.2f}" for a, b in zip(r["strouhal"], r["xi_percent"]))
            rows.append(f"| {key} | {modes or '(no oscillatory mode)'} |")
    for fig, row in res["validation"].items():
        rows += ["", f"| {fig}: model | Cl error max (of the full-order range) | rms (of its "
                 "fluctuation) |", "|---|---|---|"]
        for k, v in row.items():
            if isinstance(v, dict):
                rows.append(f"| {k} | {v['max']:.3g} | {v['rms']:.3g} |")
        rows.append(f"| (full-order Cl range) | {row['fom_cl_range'][0]:.4f} to "
                    f"{row['fom_cl_range'][1]:.4f} | |")
    return "\n".join(rows)


def figure_pod_modes(cases, x, chord, n=4):
    """Fig. 2a: the first ``n`` POD modes of the displacement of each training record
    (``cases``: {V0: arrays of :func:`load`}) against x/c, as rms deflection over the chord
    (:func:`dewing.plots.pod_modes_plot`). Returns the figure."""
    from ..plots import pod_modes_plot

    bases = {f"{v0:g} V": rom.pod(a["displacement"], n_modes=min(n, *a["displacement"].shape))
             for v0, a in cases.items()}
    axes = pod_modes_plot(bases, x, chord, n=n)
    axes[0].figure.tight_layout()
    return axes[0].figure


def figure_training_cl(model, cases, chord, velocity, label="aeroelastic ROM"):
    """Fig. 4: the full-order Cl of each training record (``cases``: {V0: arrays}) against the
    linear ROM ``model`` (a :class:`~dewing.rom.StateSpaceROM`) driven by the same V^2, one
    panel a record, against t* = t V / c. Returns the figure."""
    from ..plots import _pyplot

    plt = _pyplot()
    fig, axes = plt.subplots(len(cases), 1, figsize=(8, 2.4 * len(cases)), squeeze=False,
                             sharex=True)
    for ax, (v0, a) in zip(axes[:, 0], cases.items()):
        t_star = a["time"] * velocity / chord
        ax.plot(t_star, a["cl"], "k", lw=1.0, label="full order")
        y = model.simulate(a["time"], a["v2"])[:, 0]
        ax.plot(t_star, y, lw=0.9, label=label)
        ax.set_ylabel("Cl")
        ax.set_title(f"V0 = {v0:g} V", fontsize=9)
    axes[-1, 0].set_xlabel("t*")
    axes[0, 0].legend(fontsize=7)
    fig.tight_layout()
    return fig


def figure_training_signals(arrays, chord, velocity, v0=None):
    """Fig. 7: the training record's input Phi = V^2 and its Cl less the mean against t*, to
    show the lag of the response behind the input. Returns the figure."""
    from ..plots import _pyplot

    plt = _pyplot()
    fig, (a1, a2) = plt.subplots(2, 1, sharex=True, figsize=(8, 4))
    t_star = arrays["time"] * velocity / chord
    a1.plot(t_star, arrays["v2"] / 1e3, lw=0.6)
    a1.set_ylabel("Phi = V^2 (10^3 V^2)")
    if v0 is not None:
        a1.set_title(f"training chirp, V0 = {v0:g} V", fontsize=9)
    a2.plot(t_star, arrays["cl"] - np.mean(arrays["cl"]), "k", lw=0.6)
    a2.set_ylabel("Cl - mean")
    a2.set_xlabel("t*")
    fig.tight_layout()
    return fig


#: The models drawn in the Fig. 5 and 6 comparisons.
FIGURE_MODELS = ("structure_based", "structure_based_3_modes", "aeroelastic_criterion_linear",
                 "aeroelastic_criterion_added_mass_linear", "aeroelastic_criterion_added_mass_nonlinear",
                 "aeroelastic_n3_added_mass_fit_nonlinear")


def _figures(amp, cases, traces, st, chord, vel, out, structure=None, control_rom=None,
             v_ae=None):
    from ..io import atomic_savefig
    from ..plots import _pyplot

    plt = _pyplot()
    figs = {}
    if structure is not None:
        figs["rom_fig2a.png"] = figure_pod_modes(cases, np.asarray(structure.x), chord)
    if control_rom is not None:
        figs["rom_fig4.png"] = figure_training_cl(control_rom, cases, chord, vel,
                                                  label=f"aeroelastic ROM ({v_ae:g} V, n = k = 3)")
    if v_ae is not None:
        figs["rom_fig7.png"] = figure_training_signals(cases[v_ae], chord, vel, v_ae)
    for name, f in figs.items():
        atomic_savefig(f, out / name, dpi=120)
        plt.close(f)
    ax_e, ax_f = amp.plot(phi="field")
    for v0 in amp.amplitudes:
        factor, _ = rom.phi_scale("field", 1e12)
        # Only where the record's sweep reached: Phi's St rises as 1.6 t* / 90 (literal chirp).
        t_star = cases[v0]["time"][-1] * vel / chord
        band = st <= 1.6 * min(t_star, 90.0) / 90.0
        ax_f.plot(st[band], factor * empirical_response(cases[v0], st, chord, vel)[band], ":",
                  lw=0.8, label=f"{v0:g} V, full order (FFT ratio, swept band)")
    ax_f.legend(fontsize=7)
    ax_f.figure.tight_layout()
    atomic_savefig(ax_f.figure, out / "rom_fig2b_fig3.png", dpi=120)
    plt.close(ax_f.figure)
    for fig, tr in traces.items():
        f, ax = plt.subplots(figsize=(8, 3.2))
        ax.plot(tr["t_star"], tr["fom"], "k", lw=1.2, label="full order (coarse)")
        for k, y in tr.items():
            if k in FIGURE_MODELS:
                span = np.ptp(tr["fom"])
                if not np.all(np.isfinite(y)) or np.max(np.abs(y - tr["fom"])) > 10 * span:
                    ax.plot([], [], lw=0.9, label=k.replace("_criterion", "") + " (diverges)")
                    continue
                ax.plot(tr["t_star"], y, lw=0.9, label=k.replace("_criterion", ""))
        ax.set_xlabel("t*")
        ax.set_ylabel("Cl")
        ax.legend(fontsize=7)
        f.tight_layout()
        atomic_savefig(f, out / f"rom_{fig}.png", dpi=120)
        plt.close(f)
