"""Every Python block of the README runs (STYLE.md, point 11), and the values its comments
promise for the printed results are what the code prints."""

import re
from pathlib import Path

import numpy as np
import pytest

README = Path(__file__).resolve().parents[2] / "README.md"
BLOCKS = re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)
# `print(expression)   # ... 0.42 ... 0.063`: the numbers of the comment, in order, are the
# values printed, to the digits given (5 % relative: the README rounds to two figures).
_PRINT = re.compile(r"^(\s*)print\((.*)\)\s*#(.*)$")
_NUMBER = re.compile(r"(?<![\w.])-?\d+\.\d+(?:e-?\d+)?")


def _instrument(source):
    out, promised = [], []
    for line in source.splitlines():
        m = _PRINT.match(line)
        numbers = [float(x) for x in _NUMBER.findall(m.group(3))] if m else []
        if numbers:
            promised.append(numbers)
            line = f"{m.group(1)}_promise({len(promised) - 1}, {m.group(2)})"
        out.append(line)
    return "\n".join(out), promised


@pytest.mark.parametrize("index", range(len(BLOCKS)))
def test_readme_block_runs_and_prints_what_it_promises(index, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # the examples may write files (a checkpoint)
    monkeypatch.setenv("MPLBACKEND", "Agg")
    source, promised = _instrument(BLOCKS[index])
    got = {}

    def promise(k, *values):
        got[k] = np.concatenate([np.ravel(np.asarray(v, dtype=float)) for v in values])
        print(*values)

    namespace = {"_promise": promise}
    exec("import dewing", namespace)  # the blocks after the first continue its session
    exec(compile(source, f"README block {index}", "exec"), namespace)
    for k, numbers in enumerate(promised):
        assert k in got, f"README block {index}: the print with {numbers} did not run"
        np.testing.assert_allclose(got[k][: len(numbers)], numbers, rtol=0.05,
                                   err_msg=f"README block {index}, promised {numbers}")


def test_readme_has_examples_with_promised_values():
    assert len(BLOCKS) >= 2
    assert sum(len(_instrument(b)[1]) for b in BLOCKS) >= 2
