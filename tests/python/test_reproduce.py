"""The reproduction pipeline (dewing.reproduce, docs/reproduce.md): caching, resumption after a
SIGKILL, a Dask worker killed mid-task, bad input, the report.

The chain itself runs once per session on the test preset ``tiny`` (conftest.reproduced_tiny);
its numbers are not the paper's (ten elements, 3 c/V chirps): these tests check the machinery,
the physics is verified in the tests of each stage's module."""

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("distributed")

from dewing import reproduce as rp  # noqa: E402
from dewing.reproduce import pipeline  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]


def _results_without_cost(summary):
    """The summary's results (the comparisons, Table 1, designs, closed loop), not its timings."""
    s = {k: summary[k] for k in ("comparisons", "table1", "design", "failures")}
    s["closed_loop"] = [{k: v for k, v in r.items()} for r in (summary["closed_loop"] or {}).get("runs", [])]
    return json.loads(json.dumps(s))


def _mtimes(folder):
    return {str(p.relative_to(folder)): p.stat().st_mtime_ns for p in Path(folder).rglob("*")
            if p.is_file()}


def test_the_chain_writes_a_self_contained_report_beside_the_paper(reproduced_tiny):
    res = reproduced_tiny
    s = res.summary
    assert s["preset"] == "tiny"
    by_name = {r["quantity"]: r for r in s["comparisons"]}
    ref = by_name["Cl, reference case (quasi-steady, 0 V)"]
    assert ref["paper"] == 0.47
    # the difference is ours against the paper's, in % of the paper's
    assert ref["difference_percent"] == pytest.approx(100 * (ref["dewing"] - 0.47) / 0.47, rel=1e-12)
    # the quasi-steady start's Cl is the first sample of the 250 V training history
    assert ref["dewing"] == res.history("chirp_V0250").cl[0]
    assert 0.40 < ref["dewing"] < 0.55
    assert by_name["max camber y/c, reference case"]["paper"] == 0.020
    assert {r["paper"] for r in s["comparisons"] if r["quantity"].startswith("Table 1, 250 V")} == \
        {0.34, 0.84, 1.36}
    assert {"PID rejection bandwidth St (ROM)", "LQG rejection bandwidth St (ROM)"} <= set(by_name)
    cost = s["cost"]
    assert cost["paper_training_run_cpu_hours"] == 24 * 16
    assert cost["full_order_runs"] == 3 + 6 and cost["full_order_cpu_hours"] > 0
    html = res.html.read_text()
    assert html.count("data:image/png;base64,") == len(s["figures"]) >= 4
    # the paper's Figs. 2a, 4 and 7 beside the others
    assert {"figures/rom_fig2a.png", "figures/rom_fig4.png", "figures/rom_fig7.png"} <= \
        {f["file"] for f in s["figures"]}
    assert "src='http" not in html and "src=\"http" not in html  # self-contained
    for f in s["figures"]:
        assert res.path("report", f["file"]).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_second_call_redoes_nothing(reproduced_tiny):
    before = _mtimes(reproduced_tiny.out)
    lines = []
    rp.reproduce("tiny", reproduced_tiny.out, log=lines.append)
    assert [ln for ln in lines if ln.endswith(": cached")] == [f"{s}: cached" for s in rp.STAGES]
    assert _mtimes(reproduced_tiny.out) == before


def test_force_reruns_the_stage_and_rederives_the_later_ones_reusing_their_runs(reproduced_tiny,
                                                                                  tmp_path):
    import shutil

    out = tmp_path / "copy"
    shutil.copytree(reproduced_tiny.out, out)
    runs = _mtimes(out / "closed_loop" / "runs")
    train = _mtimes(out / "train")
    lines = []
    res = rp.reproduce("tiny", out, force="rom", log=lines.append)
    assert [ln for ln in lines if ln.endswith(": cached")] == ["train: cached"]
    assert _mtimes(out / "train") == train
    # the closed-loop full-order runs' inputs did not change: reused, not rerun
    assert {k: v for k, v in _mtimes(out / "closed_loop" / "runs").items()} == runs
    assert _results_without_cost(res.summary) == _results_without_cost(reproduced_tiny.summary)


def test_a_changed_case_changes_the_keys_of_what_depends_on_it_only():
    import dataclasses

    tiny = rp.PRESETS["tiny"]
    longer = dataclasses.replace(tiny, validation_duration=3.0)  # the held-out Fig. 5 run
    a = pipeline._Run(tiny, "unused", pipeline.base_case(tiny), {}, print, False)
    b = pipeline._Run(longer, "unused", pipeline.base_case(longer), {}, print, False)
    assert a.keys["train"] != b.keys["train"] and a.keys["rom"] != b.keys["rom"]
    assert a.keys["control"] == b.keys["control"] and a.keys["closed_loop"] == b.keys["closed_loop"]
    assert a.train_keys["fig5"] != b.train_keys["fig5"]
    assert {n: k for n, k in a.train_keys.items() if n != "fig5"} == \
        {n: k for n, k in b.train_keys.items() if n != "fig5"}
    # a changed [coupling] changes every run's key
    c = pipeline._Run(tiny, "unused", pipeline.base_case(tiny, {"coupling": {"tolerance": 2e-5}}),
                      {}, print, False)
    assert not set(c.train_keys.values()) & set(a.train_keys.values())


def test_killed_mid_stage_with_sigkill_then_rerun_gives_the_same_summary(reproduced_tiny, tmp_path):
    out = tmp_path / "killed"
    env = dict(os.environ, OMP_NUM_THREADS="1")
    cmd = [sys.executable, "-m", "dewing.case", "reproduce", "--preset", "tiny", "--out", str(out),
           "--workers", "2"]
    p = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                         start_new_session=True)
    ckpt = out / "train" / "chirp_V0150" / "run.ckpt"
    t0 = time.monotonic()
    try:
        while not ckpt.exists():  # a training run has checkpointed: the train stage is running
            assert p.poll() is None, "the pipeline ended before it was killed"
            assert time.monotonic() - t0 < 300
            time.sleep(0.05)
    finally:
        os.killpg(p.pid, signal.SIGKILL)  # the pipeline and its Dask workers
        p.wait()
    manifest = json.loads((out / "reproduce.json").read_text())
    assert "train" not in manifest["stages"]
    res = rp.reproduce("tiny", out, workers=2, log=lambda *a: None)
    assert _results_without_cost(res.summary) == _results_without_cost(reproduced_tiny.summary)


def _worker_profiling():
    import dask

    return dask.config.get("distributed.worker.profile.enabled")


def test_a_dask_worker_killed_mid_task_changes_no_result(reproduced_tiny, tmp_path):
    from distributed import Client

    from dewing.fsi import read_history
    from dewing.reproduce.campaign import Task, _local_cluster, run_tasks
    from dewing.reproduce.tasks import train_task

    run = "chirp_V0150"
    case = pipeline.training_runs(rp.PRESETS["tiny"], pipeline.base_case(rp.PRESETS["tiny"]))[run]
    key = pipeline._run_key(case)
    work = tmp_path / run
    cluster = _local_cluster(1, 1)  # the campaign's own cluster, its quiet workers
    client = Client(cluster)
    result = {}
    try:
        pid0 = next(iter(client.run(os.getpid).values()))
        assert list(client.run(_worker_profiling).values()) == [False]
        th = threading.Thread(target=lambda: result.update(run_tasks(
            [Task(run, train_task, {"case": case, "workdir": str(work), "key": key})],
            client=client, log=lambda *a: None)))
        th.start()
        t0 = time.monotonic()
        while not (work / "run.ckpt").exists():
            assert time.monotonic() - t0 < 120 and th.is_alive()
            time.sleep(0.05)
        os.kill(pid0, signal.SIGKILL)  # the worker dies mid-run; its nanny starts a new one
        th.join(timeout=300)
        assert not th.is_alive()
        pid1 = next(iter(client.run(os.getpid).values()))
        # the nanny hands the quiet configuration to the worker it restarts
        restarted = list(client.run(_worker_profiling).values())
    finally:
        client.close()
        cluster.close()
    assert pid1 != pid0
    assert restarted == [False]
    assert result[run]["status"] == "done"
    # resumed from its checkpoint: bitwise the run of the uninterrupted chain
    a = read_history(work / "history.h5")
    b = reproduced_tiny.history(run)
    for name in ("time", "cl", "deflection", "voltage", "sub_iterations"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))


@pytest.mark.parametrize("kwargs, message", [
    ({"preset": "fast"}, "preset must be one of"),
    ({"only": "design"}, "only: unknown stage 'design'"),
    ({"force": ["rom", "plots"]}, "force: unknown stage 'plots'"),
    ({"case": {"mesh": {"presett": "coarse"}}}, "[mesh] has no key 'presett'"),
    ({"case": {"voltage": {"value": 100.0}}}, "[voltage] is set by the pipeline"),
    ({"scheduler": "tcp://127.0.0.1:9"}, "cannot reach the Dask scheduler at 'tcp://127.0.0.1:9'"),
])
def test_bad_input_is_refused_before_anything_is_written(tmp_path, kwargs, message):
    out = tmp_path / "new"
    kw = {"preset": "tiny", **kwargs}
    with pytest.raises(ValueError) as e:
        rp.reproduce(kw.pop("preset"), out, log=lambda *a: None, **kw)
    assert message in str(e.value)
    assert not out.exists()


def test_a_folder_of_other_results_is_refused_and_left_unchanged(reproduced_tiny, tmp_path):
    before = _mtimes(reproduced_tiny.out)
    with pytest.raises(ValueError, match="holds the results of preset 'tiny' and case 'reference'"):
        rp.reproduce("quick", reproduced_tiny.out, log=lambda *a: None)
    with pytest.raises(ValueError, match="case 'other'"):
        rp.reproduce("tiny", reproduced_tiny.out, case_name="other", log=lambda *a: None)
    assert _mtimes(reproduced_tiny.out) == before
    other = tmp_path / "run"  # a `dewing run` folder
    other.mkdir()
    (other / "summary.json").write_text("{}")
    with pytest.raises(ValueError, match="holds no dewing reproduce results"):
        rp.reproduce("tiny", other, log=lambda *a: None)
    assert sorted(p.name for p in other.iterdir()) == ["summary.json"]


def test_only_needs_its_upstream_stages(tmp_path):
    with pytest.raises(ValueError, match="needs stage 'train'"):
        rp.reproduce("tiny", tmp_path / "x", only="rom", log=lambda *a: None)


def test_the_command_line_reports_bad_input_with_status_2(capsys, tmp_path):
    from dewing.case import main

    assert main(["reproduce", "--preset", "nope", "--out", str(tmp_path / "x")]) == 2
    assert "dewing reproduce: preset must be one of" in capsys.readouterr().err
    assert main(["reproduce", "--preset", "tiny", "--only", "plots", "--out", str(tmp_path / "x")]) == 2
    assert "unknown stage 'plots'" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


def test_the_readme_commands_run_as_written_on_the_test_preset(reproduced_tiny, tmp_path):
    """The README's "Reproduce the paper" commands, with the test preset and the session's
    folder (a copy) for the quick preset's: each exits with status 0."""
    import re
    import shlex
    import shutil

    from dewing.case import main

    text = (ROOT / "README.md").read_text()
    section = text[text.index("## Reproduce the paper"):]
    block = re.search(r"```bash\n(.*?)```", section, flags=re.S).group(1)
    commands = [ln.split("#")[0].strip() for ln in block.splitlines() if ln.strip()]
    assert len(commands) >= 2 and all(c.startswith("dewing reproduce ") for c in commands)
    out = tmp_path / "readme"
    shutil.copytree(reproduced_tiny.out, out)
    for c in commands:
        args = shlex.split(c)[1:]
        args = [a.replace("quick", "tiny") if a.startswith("output/") or a == "quick" else a for a in args]
        args = [str(out) if a.startswith("output/") else a for a in args]
        assert main(args) == 0, c
    assert json.loads((out / "report" / "summary.json").read_text())["preset"] == "tiny"


@pytest.mark.parametrize("kwargs, error, message", [
    ({"threads_per_worker": 0}, ValueError, "threads_per_worker must be an integer >= 1"),
    ({"workers": -1}, ValueError, "workers must be an integer >= 0"),
    ({"dask_config": "quiet"}, TypeError, "dask_config must be a dict"),
])
def test_the_campaign_refuses_bad_arguments_by_name(kwargs, error, message):
    from dewing.reproduce.campaign import run_tasks

    with pytest.raises(error, match=message):
        run_tasks([], **kwargs)
