"""Examples are tests (STYLE.md, point 11): every notebook and the demo run on a small case."""

import json
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.ipynb"))


#: The notebooks that read the reproduction pipeline's outputs (dewing.reproduce): run on the
#: session's chain of the test preset (conftest.reproduced_tiny).
PIPELINE_NOTEBOOKS = ("03_", "04_", "05_")


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.name for p in NOTEBOOKS])
def test_notebook_runs(path, monkeypatch, request):
    nbformat = pytest.importorskip("nbformat")
    nbclient = pytest.importorskip("nbclient")
    monkeypatch.setenv("DEWING_QUICK", "1")
    monkeypatch.setenv("MPLBACKEND", "Agg")
    if path.name.startswith(PIPELINE_NOTEBOOKS):
        results = request.getfixturevalue("reproduced_tiny")
        monkeypatch.setenv("DEWING_REPRODUCE_PRESET", "tiny")
        monkeypatch.setenv("DEWING_REPRODUCE_OUT", str(results.out))
    nb = nbformat.read(path, as_version=4)
    nbclient.NotebookClient(nb, timeout=600, kernel_name="python3",
                            resources={"metadata": {"path": str(path.parent)}}).execute()


def test_demo_writes_its_outputs(tmp_path):
    from dewing import demo

    lines = []
    small = dict(n_around=64, n_across=24, first_cell_height=3e-4, far_field_chords=10.0)
    result = demo.run(tmp_path, n_chord=100, log=lines.append, coupled_n_chord=60,
                      coupled_mesh=small)
    assert (tmp_path / "membrane.png").stat().st_size > 10_000
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert [m["voltage"] for m in summary["modes"]] == [0.0, 150.0, 250.0, 500.0]
    # 500 V exceeds the vacuum slack voltage (~472 V), which the demo must say
    assert summary["modes"][-1]["slack"] and 460 < summary["slack_voltage_vacuum"] < 480
    assert any("slack" in line for line in lines)
    assert any(str(tmp_path.resolve()) in line for line in lines)
    assert 0.018 < result["static"][0]["max_deflection_over_chord"] < 0.022
    # the coupled case, on a small mesh: cambered and lifting as the paper's (y/c 0.020, Cl 0.47)
    assert (tmp_path / "coupled.png").stat().st_size > 10_000
    coupled = summary["coupled"]
    assert 0.012 < coupled["camber"] < 0.025 and 0.40 < coupled["cl"] < 0.55
    assert coupled["paper"]["cl"] == 0.47
    assert any("paper 0.47" in line for line in lines)
