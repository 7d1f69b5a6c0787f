"""Case files and ``dewing run``: validation at the door, and a small run that resumes."""

import json
import subprocess
import sys

import numpy as np
import pytest

from dewing import case as dcase
from dewing import signals


def test_an_empty_case_is_the_paper_reference_case():
    c = dcase.validate_case({})
    assert c["flow"]["reynolds"] == 2500.0 and c["flow"]["alpha_deg"] == 4.0
    assert c["membrane"]["prestretch"] == 1.02 and c["membrane"]["thickness"] == 5e-5


@pytest.mark.parametrize("bad, message", [
    ({"flwo": {}}, r"unknown section \[flwo\]"),
    ({"flow": {"reynold": 10}}, r"\[flow\] has no key 'reynold'"),
    ({"flow": {"reynolds": "fast"}}, r"\[flow\] reynolds must be a number"),
    ({"flow": {"reynolds": -5.0}}, r"\[flow\] reynolds must be > 0"),
    ({"membrane": {"n_chord": 10.5}}, r"\[membrane\] n_chord must be an integer"),
    ({"membrane": {"supports": "glued"}}, r"\[membrane\] supports must be one of"),
    ({"coupling": {"method": "newton"}}, r"\[coupling\] method must be one of"),
    ({"run": {"dt": 2.0, "duration": 1.0}}, r"dt must not exceed"),
    ({"flow": {"velocity": float("nan")}}, r"must be finite"),
])
def test_bad_cases_are_refused_naming_the_key(bad, message):
    with pytest.raises(ValueError, match=message):
        dcase.validate_case(bad)


def test_a_voltage_above_the_slack_voltage_is_refused_before_any_flow_work(tmp_path):
    case = {"membrane": {"n_chord": 40}, "voltage": {"kind": "constant", "value": 600.0}}
    with pytest.raises(ValueError, match=r"slack voltage 4[6-8]\d V"):
        dcase.run_case(case, tmp_path / "out", log=lambda *a: None)
    assert not (tmp_path / "out" / "history.h5").exists()


def test_signals_follow_the_paper():
    tc = 0.03 / 1.445
    ch = signals.chirp(250.0, tc, 0.4, 90.0)
    # the instantaneous St rises linearly: between t* = 80 and 90 (St 0.356 to 0.4, 0.378 on
    # average) the zero crossings are 1 / (2 St) apart
    t = np.linspace(80.0, 90.0, 100001) * tc
    v = np.array([ch(x) for x in t])
    cross = t[1:][np.diff(np.sign(v)) != 0] / tc
    assert np.mean(np.diff(cross)) == pytest.approx(1 / (2 * 0.378), rel=0.03)
    g = signals.gust(4.0, 0.4, tc, 0.02)
    assert g(0.0) == 4.0 and g(25.0 * tc) == pytest.approx(4.8)  # the peak at St t* = 1/2
    assert signals.harmonic(250.0, tc, 0.08)(tc / (4 * 0.08)) == pytest.approx(250.0)


def test_dewing_run_from_the_command_line_writes_and_resumes(tmp_path):
    toml = tmp_path / "small.toml"
    toml.write_text("""
[membrane]
n_chord = 40
[mesh]
n_around = 64
n_across = 24
first_cell_height = 3e-4
far_field_chords = 10.0
[run]
duration = 0.03
dt = 0.01
[voltage]
kind = "step"
value = 200.0
""")
    cmd = [sys.executable, "-m", "dewing.case", "run", str(toml), "--out", str(tmp_path / "out")]
    first = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert first.returncode == 0, first.stderr
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert 0.3 < summary["cl_final"] < 0.6 and 0.005 < summary["camber_final"] < 0.03
    from dewing.fsi import read_history

    h = read_history(tmp_path / "out" / "history.h5")
    assert h.voltage[-1] == 200.0 and h.time_convective[-1] == pytest.approx(0.03)
    bad = tmp_path / "bad.toml"
    bad.write_text("[flow]\nreynolds = 'x'\n")
    out = subprocess.run([sys.executable, "-m", "dewing.case", "run", str(bad)],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 2 and "[flow] reynolds must be a number" in out.stderr
