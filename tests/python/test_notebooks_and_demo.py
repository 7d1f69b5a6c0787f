"""Examples are tests (STYLE.md, point 11): every notebook and the demo run on a small case."""

import json
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.ipynb"))


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.name for p in NOTEBOOKS])
def test_notebook_runs(path, monkeypatch):
    nbformat = pytest.importorskip("nbformat")
    nbclient = pytest.importorskip("nbclient")
    monkeypatch.setenv("DEWING_QUICK", "1")
    monkeypatch.setenv("MPLBACKEND", "Agg")
    nb = nbformat.read(path, as_version=4)
    nbclient.NotebookClient(nb, timeout=600, kernel_name="python3",
                            resources={"metadata": {"path": str(path.parent)}}).execute()


def test_demo_writes_its_outputs(tmp_path):
    from dewing import demo

    lines = []
    result = demo.run(tmp_path, n_chord=100, log=lines.append)
    assert (tmp_path / "membrane.png").stat().st_size > 10_000
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert [m["voltage"] for m in summary["modes"]] == [0.0, 150.0, 250.0, 500.0]
    # 500 V exceeds the vacuum slack voltage (~472 V), which the demo must say
    assert summary["modes"][-1]["slack"] and 460 < summary["slack_voltage_vacuum"] < 480
    assert any("slack" in line for line in lines)
    assert any(str(tmp_path.resolve()) in line for line in lines)
    assert 0.018 < result["static"][0]["max_deflection_over_chord"] < 0.022
