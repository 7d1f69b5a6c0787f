"""Every Python block of the README runs (STYLE.md, point 11)."""

import re
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[2] / "README.md"
BLOCKS = re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)


@pytest.mark.parametrize("index", range(len(BLOCKS)))
def test_readme_block_runs(index, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # the examples may write files (a checkpoint)
    monkeypatch.setenv("MPLBACKEND", "Agg")
    namespace = {}
    exec("import dewing", namespace)  # the blocks after the first continue its session
    exec(compile(BLOCKS[index], f"README block {index}", "exec"), namespace)


def test_readme_has_examples():
    assert len(BLOCKS) >= 2
