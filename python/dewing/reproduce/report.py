"""The pipeline's report: one self-contained HTML page (figures embedded as base64 PNG), the
figures as PNG files and a JSON summary, each result beside the paper's with the difference."""

from __future__ import annotations

import base64
import html
import json
import math
import shutil
import time
from pathlib import Path

from ..io import _atomic, atomic_write_json

__all__ = ["PAPER", "write_report", "comparison"]

#: The paper's numbers the report sets our results beside (Buoso & Palacios; docs/reproduce.md).
PAPER = {
    "reference_cl": 0.47, "reference_camber": 0.020, "reference_camber_x": 0.43,
    "table1_st_250V": (0.34, 0.84, 1.36),
    "pid_rejection_bandwidth_st": 0.03, "lqg_rejection_bandwidth_st": 0.04,
    # Section IV.C.3: "up to 70 %" for the slowest gust, 8 % (0.1 deg) and 4 % (0.4 deg) at
    # St_alpha 0.02.
    "gust_reduction": {"gust_slow": 0.70, "gust_st0.02_0.1deg": 0.08, "gust_st0.02_0.4deg": 0.04},
    "training_run_wall_hours": 24.0, "training_run_cpus": 16,
}

#: Which of the paper's figures each of the stages' PNG files reproduces.
FIGURES = [("rom", "rom_fig2a.png", "Fig. 2a: the first four POD modes per amplitude (rms deflection / c)"),
           ("rom", "rom_fig2b_fig3.png", "Figs. 2b and 3: POD energy and Cl / Phi per amplitude"),
           ("rom", "rom_fig4.png", "Fig. 4: the aeroelastic ROM (250 V) against the full-order Cl on the training chirps"),
           ("rom", "rom_fig5.png", "Fig. 5: Cl of the held-out harmonic run, full order and ROMs"),
           ("rom", "rom_fig6.png", "Fig. 6: the same with the half-chord electrode"),
           ("rom", "rom_fig7.png", "Fig. 7: the 250 V training input Phi = V^2 and Cl less its mean"),
           ("control", "fig8_pid_ki_sweep.png", "Fig. 8: PID closed loop against K_i"),
           ("control", "fig9_lqg_qi_sweep.png", "Fig. 9: LQG closed loop against Q_i")]


def comparison(quantity, ours, paper, where, note=""):
    """A row: our value, the paper's, the difference in % of the paper's."""
    ok = ours is not None and paper not in (None, 0) and math.isfinite(float(ours))
    diff = 100.0 * (float(ours) - paper) / abs(paper) if ok else None
    return {"quantity": quantity, "dewing": None if ours is None else float(ours), "paper": paper,
            "difference_percent": diff, "where": where, "note": note}


def _load(path):
    return json.loads(Path(path).read_text()) if Path(path).exists() else None


def _cost(out, preset):
    train = _load(out / "train" / "stage.json") or {}
    closed = _load(out / "closed_loop" / "stage.json") or {}
    runs = list((train.get("runs") or {}).items()) + list((closed.get("runs") or {}).items())
    manifest = _load(out / "reproduce.json") or {}
    chirps = [r for n, r in (train.get("runs") or {}).items() if n.startswith("chirp")]
    chirp_cpu_h = [r["cpu_seconds"] / 3600 for r in chirps if r.get("status") == "done"]
    paper_cpu_h = PAPER["training_run_wall_hours"] * PAPER["training_run_cpus"]
    mean_chirp = sum(chirp_cpu_h) / len(chirp_cpu_h) if chirp_cpu_h else None
    return {
        "stages_wall_seconds": {s: v.get("wall_seconds") for s, v in manifest.get("stages", {}).items()},
        "pipeline_wall_seconds": sum(v.get("wall_seconds", 0.0) for v in manifest.get("stages", {}).values()),
        "full_order_runs": len(runs),
        "full_order_cpu_hours": sum(r.get("cpu_seconds", 0.0) for _, r in runs) / 3600,
        "full_order_wall_hours_summed": sum(r.get("wall_seconds", 0.0) for _, r in runs) / 3600,
        "training_run_cpu_hours_mean": mean_chirp,
        "training_run_wall_hours_mean": (sum(r["wall_seconds"] for r in chirps if r.get("status") == "done")
                                         / 3600 / max(1, len(chirp_cpu_h))) if chirps else None,
        "paper_training_run_cpu_hours": paper_cpu_h,
        "paper_training_run_wall_hours": PAPER["training_run_wall_hours"],
        "note": (f"preset {preset.name!r}: {preset.chirp_duration:g} c/V chirps on the "
                 f"{preset.case['mesh']['preset']} mesh, not the paper's T* = 90 on its mesh"
                 if preset.name != "paper" else "the paper preset's runs"),
        "cpu_seconds_note": "process CPU time of each run's last attempt (a run resumed from a "
                            "checkpoint counts the part after the resumption)",
    }


def write_report(out, d, preset, base):
    """Write ``d/summary.json``, ``d/report.html`` and ``d/figures/*.png`` from the stages'
    outputs in ``out``; returns the stage's record."""
    out, d = Path(out), Path(d)
    rows, failures = [], []
    train = _load(out / "train" / "stage.json") or {}
    for n, r in (train.get("runs") or {}).items():
        if r.get("status") != "done":
            failures.append({"run": f"train/{n}", "error": r.get("error")})
    # The reference case: the quasi-steady start at 0 V of the 250 V training run.
    ref = out / "train" / "chirp_V0250" / "history.h5"
    if ref.exists():
        from ..fsi import read_history

        h = read_history(ref)
        rows.append(comparison("Cl, reference case (quasi-steady, 0 V)", h.cl[0], PAPER["reference_cl"],
                               "section IV"))
        rows.append(comparison("max camber y/c, reference case", h.camber[0, 0],
                               PAPER["reference_camber"], "section IV"))
        rows.append(comparison("x/c of the max camber", h.camber[0, 1], PAPER["reference_camber_x"],
                               "section IV"))
    rom = _load(out / "rom" / "rom_from_coupled_data.json")
    table1 = {}
    if rom:
        for key in ("amplitude_study", "amplitude_study_three_modes"):
            for v0, r in rom.get(key, {}).items():
                table1.setdefault(v0, {})[key] = {"strouhal": r["strouhal"], "xi_percent": r["xi_percent"]}
        three = rom.get("amplitude_study_three_modes", {}).get("250")
        if three:
            for i, st_paper in enumerate(PAPER["table1_st_250V"]):
                st = three["strouhal"][i] if i < len(three["strouhal"]) else None
                rows.append(comparison(f"Table 1, 250 V, mode {i + 1} St (3 POD modes)", st, st_paper,
                                       "Table 1"))
    design = _load(out / "control" / "design.json")
    if design:
        for name in ("pid", "lqg"):
            r = design.get(name, {})
            rows.append(comparison(f"{name.upper()} rejection bandwidth St (ROM)",
                                   r.get("rejection_bandwidth_st"),
                                   PAPER[f"{name}_rejection_bandwidth_st"], "Figs. 8-9"))
    scen = _load(out / "closed_loop" / "scenarios.json")
    if scen:
        for r in scen["runs"]:
            if (r.get("reduction") is not None and r["controller"] != "open"
                    and r["scenario"] in PAPER["gust_reduction"]):
                rows.append(comparison(f"gust lift-oscillation reduction, {r['scenario']}, "
                                       f"{r['controller']} (full order)", r["reduction"],
                                       PAPER["gust_reduction"][r["scenario"]], "Fig. 12"))
    closed = _load(out / "closed_loop" / "stage.json") or {}
    for n, r in (closed.get("runs") or {}).items():
        if r.get("status") != "done":
            failures.append({"run": f"closed_loop/{n}", "error": r.get("error")})

    figs = []
    fig_dir = d / "figures"
    fig_dir.mkdir(parents=True, exist_ok=True)
    found = [(out / s / f, cap) for s, f, cap in FIGURES]
    for p in sorted((out / "closed_loop").glob("scenario_*.png")):
        kind = "Fig. 10" if "step" in p.name else "Fig. 11" if "sine" in p.name else "Fig. 12"
        found.append((p, f"{kind}: {p.stem[len('scenario_'):]}, full order (solid) and ROM (dashed)"))
    for p, cap in found:
        if p.exists():
            dst = fig_dir / p.name
            _atomic(dst, lambda tmp, src=p: shutil.copyfile(src, tmp))
            figs.append({"file": f"figures/{p.name}", "caption": cap})
    summary = {"preset": preset.name, "preset_settings": preset.as_dict(), "case": base,
               "generated_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
               "comparisons": rows, "table1": table1, "paper": PAPER,
               "design": {k: design.get(k) for k in ("pid", "lqg", "dc_gain_cl_per_v2")} if design else None,
               "closed_loop": scen, "cost": _cost(out, preset), "figures": figs, "failures": failures}
    atomic_write_json(d / "summary.json", summary)
    _atomic(d / "report.html", lambda tmp: Path(tmp).write_text(_html(summary, d)))
    return {"summary": "summary.json", "html": "report.html", "figures": len(figs)}


def _fmt(v, digits=4):
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:.{digits}g}"
    return html.escape(str(v))


def _html(s, d):
    e = html.escape
    parts = [f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>dewing reproduce: "
             f"{e(s['preset'])}</title><style>body{{font-family:sans-serif;max-width:1100px;"
             f"margin:auto}} table{{border-collapse:collapse}} td,th{{border:1px solid #bbb;"
             f"padding:2px 6px;font-size:13px}} .bad{{color:#a00}}</style></head><body>",
             f"<h1>Buoso &amp; Palacios reproduced: preset <code>{e(s['preset'])}</code></h1>",
             f"<p>{e(s['preset_settings']['description'])}. Generated {e(s['generated_utc'])}.</p>",
             "<h2>Results beside the paper</h2><table><tr><th>quantity</th><th>dewing</th>"
             "<th>paper</th><th>difference (%)</th><th>where</th></tr>"]
    for r in s["comparisons"]:
        parts.append(f"<tr><td>{e(r['quantity'])}</td><td>{_fmt(r['dewing'])}</td>"
                     f"<td>{_fmt(r['paper'])}</td><td>{_fmt(r['difference_percent'], 3)}</td>"
                     f"<td>{e(r['where'])}</td></tr>")
    parts.append("</table>")
    if s["table1"]:
        parts.append("<h2>Table 1: St (xi %) of the structure-based ROMs</h2><table><tr><th>V0 (V)"
                     "</th><th>energy criterion</th><th>3 POD modes</th></tr>")
        for v0, r in s["table1"].items():
            cells = []
            for key in ("amplitude_study", "amplitude_study_three_modes"):
                m = r.get(key)
                cells.append("; ".join(f"{a:.3f} ({b:.2f})" for a, b in zip(m["strouhal"], m["xi_percent"]))
                             if m else "-")
            parts.append(f"<tr><td>{e(v0)}</td><td>{e(cells[0])}</td><td>{e(cells[1])}</td></tr>")
        parts.append("</table>")
    c = s["cost"]
    parts.append("<h2>Cost</h2><table>")
    for k in ("pipeline_wall_seconds", "full_order_runs", "full_order_cpu_hours",
              "training_run_wall_hours_mean", "training_run_cpu_hours_mean",
              "paper_training_run_wall_hours", "paper_training_run_cpu_hours"):
        parts.append(f"<tr><td>{e(k)}</td><td>{_fmt(c.get(k))}</td></tr>")
    parts.append(f"</table><p>{e(c['note'])}; {e(c['cpu_seconds_note'])}.</p>")
    if s["failures"]:
        parts.append("<h2 class='bad'>Runs that failed</h2><ul>")
        parts += [f"<li>{e(f['run'])}: {e(str(f['error']))}</li>" for f in s["failures"]]
        parts.append("</ul>")
    parts.append("<h2>Figures</h2>")
    for f in s["figures"]:
        data = base64.b64encode((d / f["file"]).read_bytes()).decode()
        parts.append(f"<figure><img src='data:image/png;base64,{data}' style='max-width:100%'>"
                     f"<figcaption>{e(f['caption'])}</figcaption></figure>")
    parts.append("</body></html>")
    return "\n".join(parts)
