"""The study engine (study/sweeps): designs, execution, storage, resuming, failures, analysis.

Most tests use pure functions (study.sweeps.testfunctions) so that they check the engine without
the simulator; the ones marked slow run short multibody cases of the ``smoke`` study.
"""
from __future__ import annotations

import json
import os
import signal
import threading
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from study import paths
from study.sweeps.common import Interrupted
from study.sweeps.kinds import STUDY_KINDS, analyze, sweep
from study.sweeps.spec import StudyError, available_studies, load_study
from study.sweeps.store import Store


@pytest.fixture
def studies_dir(tmp_path, monkeypatch):
    out = tmp_path / "studies"
    monkeypatch.setattr(paths, "STUDIES_DIR", out)
    return out


def write_study(tmp_path, name, body):
    path = tmp_path / f"{name}.toml"
    path.write_text(f'name = "{name}"\n' + body)
    return path


LINEAR = '''question = "engine test"
function = "linear"
metrics = ["f"]
expected_wall_time_s = 30
[design]
kind = "grid"
[[factors]]
name = "x"
target = "arg:x"
values = {values}
{extra}
'''


def linear_study(tmp_path, name, values, extra=""):
    return load_study(write_study(tmp_path, name, LINEAR.format(values=values, extra=extra)))


def test_ishigami_sobol_indices_recovered_through_the_engine(studies_dir):
    spec = load_study("ishigami")
    summary = sweep(spec, workers=2, progress=False, batch=512)
    assert summary["completed"] and summary["n_done"] == 5120, f"Ishigami study not complete: {summary['n_done']}"
    ind = analyze("ishigami")["indices"].set_index(["factor", "statistic"]).value
    exact = {"S1": [0.3139, 0.4424, 0.0], "ST": [0.5576, 0.4424, 0.2437]}
    for stat, values in exact.items():
        for name, want in zip(["x1", "x2", "x3"], values):
            got, conf = ind[(name, stat)], ind[(name, f"{stat}_conf")]
            # the 95 % confidence interval of SALib's bootstrap must cover the analytic index
            assert abs(got - want) <= conf, f"Ishigami {stat}({name}) = {got:.3f} +- {conf:.3f}, exact {want}"
            assert conf < 0.1, f"{stat}({name}) confidence interval {conf:.3f} too wide to mean anything"
    figs = json.loads((studies_dir / "ishigami" / "analysis" / "figures.json").read_text())
    assert figs and all((studies_dir / "ishigami" / "analysis" / f"{f['stem']}.{e}").is_file()
                        for f in figs for e in ("png", "pdf")), "Sobol figure files missing"


def test_failing_case_is_recorded_and_the_study_goes_on(tmp_path, studies_dir):
    spec = linear_study(tmp_path, "failing", "[0.0, 0.25, 0.75, 1.0]",
                        '[[factors]]\nname = "fail_above"\ntarget = "arg:fail_above"\nvalues = [0.5]\n')
    summary = sweep(spec, workers=2, progress=False)
    df = Store("failing").read_table()
    assert summary["n_done"] == 2 and summary["n_failed"] == 2, summary
    failed = df[df.status == "failed"]
    assert sorted(failed.x) == [0.75, 1.0], "the two cases above the threshold must fail"
    assert failed.failure.str.contains("FloatingPointError: deliberate failure").all(), failed.failure.tolist()
    assert np.allclose(df[df.status == "done"].sort_values("x").f, [0.0, 0.5]), "the other cases must still be done"
    # a rerun does not retry deterministic failures unless asked to
    assert sweep(spec, workers=1, progress=False)["ran_this_time"] == 0
    assert sweep(spec, workers=1, progress=False, retry_failed=True)["ran_this_time"] == 2


def test_wall_time_adds_up_only_over_runs_of_the_same_plan(tmp_path, studies_dir):
    slow = '[[factors]]\nname = "sleep"\ntarget = "arg:sleep"\nvalues = [0.3]\n'
    first = sweep(linear_study(tmp_path, "clock", "[0.0, 1.0]", slow), workers=1, progress=False)
    assert first["wall_time_s"] >= 0.6, f"two cases of 0.3 s ran in {first['wall_time_s']:.2f} s"
    again = sweep(linear_study(tmp_path, "clock", "[0.0, 1.0]", slow), workers=1, progress=False)
    assert again["ran_this_time"] == 0 and again["wall_time_s"] >= first["wall_time_s"], \
        "a rerun of the same plan keeps the wall time of the run that did the work"
    t0 = time.perf_counter()
    changed = sweep(linear_study(tmp_path, "clock", "[2.0, 3.0]", slow), workers=1, progress=False)
    elapsed = time.perf_counter() - t0
    assert changed["ran_this_time"] == 2 and changed["wall_time_s"] <= elapsed, \
        f"a new plan of the same size must not inherit the old plan's {first['wall_time_s']:.2f} s: its wall " \
        f"time {changed['wall_time_s']:.2f} s exceeds the {elapsed:.2f} s its own run took"


def test_killed_worker_costs_only_its_case(tmp_path, studies_dir):
    spec = linear_study(tmp_path, "crash", "[0.0, 0.5, 2.0, 1.0]",
                        '[[factors]]\nname = "crash_above"\ntarget = "arg:crash_above"\nvalues = [1.5]\n')
    summary = sweep(spec, workers=2, progress=False, batch=1)
    df = Store("crash").read_table().set_index("x")
    assert df.loc[2.0, "status"] == "failed" and "worker process died" in df.loc[2.0, "failure"], df.loc[2.0].to_dict()
    assert (df.drop(index=2.0).status == "done").all(), df.status.to_dict()
    assert summary["n_done"] == 3 and summary["completed"]


def test_interrupted_study_resumes_without_redoing_finished_cases(tmp_path, studies_dir):
    values = [round(0.1 * k, 1) for k in range(8)]
    spec = linear_study(tmp_path, "resume", str(values),
                        '[[factors]]\nname = "sleep"\ntarget = "arg:sleep"\nvalues = [0.6]\n')
    cases_dir = studies_dir / "resume" / "cases"

    def kill_after_two():                        # SIGTERM, as `kill PID` would, once two cases are stored
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            if cases_dir.is_dir() and len(list(cases_dir.glob("*.json"))) >= 2:
                os.kill(os.getpid(), signal.SIGTERM)
                return
            time.sleep(0.05)
    killer = threading.Thread(target=kill_after_two, daemon=True)
    killer.start()
    with pytest.raises(Interrupted):
        sweep(spec, workers=1, progress=False, batch=1)
    killer.join()
    store = Store("resume")
    first = store.records(reload=True)
    summary = store.read_summary()
    assert not summary["completed"] and "interrupted" in summary["failure"], summary
    assert 0 < len(first) < 8, f"expected some but not all cases stored after the interrupt, got {len(first)}"
    table = store.read_table()
    assert (table.status == "done").sum() == len(first) and (table.status == "pending").sum() == 8 - len(first)
    before = {cid: (store.record_path(cid).stat().st_mtime_ns, rec["worker_pid"]) for cid, rec in first.items()}
    summary = sweep(spec, workers=1, progress=False, batch=1)
    assert summary["completed"] and summary["n_done"] == 8
    assert summary["ran_this_time"] == 8 - len(first), "the rerun must run exactly the cases not yet stored"
    for cid, (mtime, pid) in before.items():
        assert store.record_path(cid).stat().st_mtime_ns == mtime, f"finished case {cid} was run again"


def test_study_files_are_validated_with_file_and_key(tmp_path, studies_dir):
    good = (Path(paths.STUDY_DEFS_DIR) / "smoke.toml").read_text()
    cases = {
        "factors[0].colour": good.replace('unit = "x table"', 'unit = "x table"\ncolour = "red"'),
        "design.kind": good.replace('kind = "grid"', 'kind = "random"'),
        "sensors.csv has no symbol": good.replace("usbl_sigma_range_rel", "usbl_sigma_nonsense"),
        "no parameter table": good.replace("sensors.csv:usbl_sigma_range_min", "sensor.csv:usbl_sigma_range_min"),
        "'expected_wall_time_s'": good.replace("expected_wall_time_s = 100", 'expected_wall_time_s = "soon"'),
        "'seeds'": good.replace("seeds = [2015]", "seeds = [1, 1]"),
    }
    for needle, text in cases.items():
        path = tmp_path / "bad" / "smoke.toml"
        path.parent.mkdir(exist_ok=True)
        path.write_text(text)
        with pytest.raises(StudyError) as err:
            load_study(path)
        assert str(path) in str(err.value) and needle in str(err.value), f"{needle}: {err.value}"
    # a value that the table's own rule rejects (k_O must be > 0) is caught before anything runs
    bad = write_study(tmp_path, "negative", '''question = "q"
scenario = "paper"
metrics = ["min_hull_obstacle_clearance"]
expected_wall_time_s = 10
[design]
kind = "oat"
[[factors]]
name = "k_O"
target = "table3_vehicle_environment.csv:k_O"
values = [-1.0, 10.0]
''')
    with pytest.raises(StudyError, match=r"factors\[0\].*k_O.*out of range"):
        load_study(bad)
    # a shared factor is the other study's block as written there; a wrong reference names the entry
    head = 'question = "q"\nscenario = "paper"\nmetrics = ["min_hull_obstacle_clearance"]\nexpected_wall_time_s = 10\n' \
           '[design]\nkind = "lhs"\nn = 4\n[[factors]]\n'
    shared = load_study(write_study(tmp_path, "shared", head + 'from = "gains"\nname = "k_O"\n'))
    own = {f.name: f for f in load_study("gains").factors}["k_O"]
    assert shared.factors[0] == own, "a shared factor must be the block of the study it names"
    for body, needle in [('from = "gain"\nname = "k_O"\n', "is not a study"),
                         ('from = "gains"\nname = "k_Q"\n', "has no factor 'k_Q'"),
                         ('from = "gains"\nname = "k_O"\nlow = 1.0\n', "exactly the keys")]:
        with pytest.raises(StudyError, match=r"factors\[0\]") as err:
            load_study(write_study(tmp_path, "shared", head + body))
        assert needle in str(err.value), err.value
    from study.cli import main
    assert main(["sweep", str(bad), "--no-progress"]) == 2


def test_every_design_kind_has_its_run_and_analysis():
    from study.sweeps.definition import DESIGNS
    assert set(STUDY_KINDS) == set(DESIGNS), (f"design kinds without a registered (run, analyze): "
                                              f"{sorted(set(DESIGNS) ^ set(STUDY_KINDS))}")
    assert all(callable(run) and callable(fn) for run, fn in STUDY_KINDS.values()), "entries must be functions"


def test_every_shipped_study_is_valid():
    names = available_studies()
    for required in ("smoke", "gains", "gains_sobol", "avoidance", "sensors", "acoustics", "tuning"):
        assert required in names, f"study {required} not shipped in params/studies/"
    for name in names:
        spec = load_study(name)
        assert spec.expected_wall_time_s > 0 and spec.wall_time_note, f"{name}: state the expected wall time and how"


def test_overrides_go_through_the_table_validation():
    from study.parameters import ParameterError
    from study.parameters import load_parameters
    from study.world.scenario import load_scenario
    base = load_parameters()
    p = load_parameters("params", {("table1_vehicle_vehicle.csv", "R"): 6.0, ("table1_vehicle_vehicle.csv", "R2"): 12.0})
    assert p.vehicle_vehicle.R == 6.0 and p.vehicle_vehicle.R2 == 12.0 and p.digest() != base.digest()
    with pytest.raises(ParameterError, match="R2"):             # the cross-check R2 == 2 R still applies
        load_parameters("params", {("table1_vehicle_vehicle.csv", "R"): 6.0})
    with pytest.raises(ParameterError, match="unknown symbol"):
        load_parameters("params", {("table1_vehicle_vehicle.csv", "Q"): 6.0})
    sc = load_scenario("paper", {"trajectory.speed": 0.2, "seed": 7})
    assert sc.trajectory.speed == 0.2 and sc.seed == 7 and sc.path.name == "paper.toml"
    from study.world.scenario import ScenarioError
    with pytest.raises(ScenarioError, match="speed"):
        load_scenario("paper", {"trajectory.speed": -1.0})


@pytest.mark.slow
def test_smoke_local_pool_and_dask_cluster_give_identical_results(studies_dir, monkeypatch):
    pytest.importorskip("distributed")
    spec = replace(load_study("smoke"), duration=3.0)      # 3 s instead of 4 s: identity does not need length;
    # the first USBL fix reaches vehicle 1 at about 1.9 s (ping 0 s, reply 0.6 s, surface slot 1.4 s) and its
    # relay, in vehicle 1's first position slot after that beacon (2.2 s), the others at about 2.8 s
    local = sweep(spec, workers=2, progress=False)
    assert local["completed"] and local["n_done"] == 3, local
    a = Store("smoke").read_table()
    for rec in Store("smoke").records().values():       # the mission health is stored with each case
        assert rec["health"]["ok"] is True and rec["health"]["reasons"] == [], rec["health"]
    monkeypatch.setattr(paths, "STUDIES_DIR", studies_dir.parent / "dask")
    remote = sweep(spec, dask=2, progress=False)
    assert remote["completed"] and remote["n_done"] == 3, remote
    b = Store("smoke").read_table()
    metrics = list(spec.metrics)
    assert list(a.case_id) == list(b.case_id), "same cases, same keys"
    assert np.array_equal(a[metrics].to_numpy(), b[metrics].to_numpy()), "local pool and Dask results differ"
    assert a[metrics].notna().all().all(), "every smoke metric must be finite"
    # the analysis rebuilds from the stored results alone: simulating is made impossible
    import study.world.runner
    import study.sweeps.cases

    def no_sim(*args, **kwargs):
        raise AssertionError("the analysis must not simulate")
    monkeypatch.setattr(study.world.runner, "run_scenario", no_sim)
    monkeypatch.setattr(study.sweeps.cases, "run_case", no_sim)
    res = analyze("smoke")
    assert (studies_dir.parent / "dask" / "smoke" / "analysis" / "findings.md").is_file()
    assert set(res["indices"].metric) >= set(metrics)
    # a rerun finds every case stored
    assert sweep(spec, workers=2, progress=False)["ran_this_time"] == 0


def test_optuna_search_meets_its_constraint_and_resumes(tmp_path, studies_dir):
    spec = load_study(write_study(tmp_path, "tune", '''question = "minimise 2 x subject to x^2 >= 0.25"
function = "linear"
metrics = ["f", "x_squared"]
expected_wall_time_s = 60
wall_time_note = "test"
[design]
kind = "optuna"
n = 30
seed = 3
objective = {f = 1.0}
constraints = [{metric = "x_squared", min = 0.25}]
[[factors]]
name = "x"
target = "arg:x"
low = 0.0
high = 1.0
paper = 1.0
'''))
    with pytest.raises(Interrupted):
        sweep(spec, workers=2, progress=False, max_cases=6)
    first = len(Store("tune").records(reload=True))
    summary = sweep(spec, workers=2, progress=False)
    assert summary["completed"], summary
    stored = Store("tune").records(reload=True)
    assert first >= 6 and summary["ran_this_time"] + first >= 30 - 2, "the resumed search must keep the first trials"
    ind = analyze("tune")["indices"].set_index(["metric", "factor", "statistic"]).value
    best = ind[("gain", "x", "best")]
    assert 0.5 <= best <= 0.6, f"constrained optimum x = 0.5, found {best:.3f}"
    assert ind[("cost", "(all)", "paper")] == pytest.approx(2.0, abs=1e-12), \
        "trial 0 runs the factors' paper values (x = 1: f = 2 x = 2)"
    assert len(stored) <= 32


def test_limit_finds_the_level_where_a_metric_crosses_its_bound(tmp_path, studies_dir):
    """[limit] of a grid, for every level of the other factors: toy clearance = 1.0 - 0.5 a + 0.8 b - 0.3 layer
    (+ 0.006 noise at seed 0). With b = 0.5 it falls below 0.5 from a = 2.0 without the layer and from a = 1.5
    with it; with b = 1 it stays above 0.5 over the tested a (the limit lies beyond the range, and is said so)."""
    spec = load_study(write_study(tmp_path, "limits", '''question = "where does the toy clearance drop below 0.5?"
function = "toy"
metrics = ["clearance", "effort"]
expected_wall_time_s = 30
[design]
kind = "grid"
[limit]
metric = "clearance"
below = 0.5
along = "a"
[[factors]]
name = "a"
target = "arg:a"
values = [0.0, 0.5, 1.0, 1.5, 2.0]
[[factors]]
name = "b"
target = "arg:b"
values = [0.5, 1.0]
paper = 0.5
[[factors]]
name = "layer"
target = "arg:layer"
values = [false, true]
'''))
    assert sweep(spec, workers=1, progress=False)["completed"]
    res = analyze("limits")
    ind = res["indices"].set_index(["metric", "factor", "statistic"]).value
    assert ind[("clearance", "a limit (b = 0.5, layer = false)", "first_below")] == 2.0, ind.filter(like="limit")
    assert ind[("clearance", "a limit (b = 0.5, layer = true)", "first_below")] == 1.5, ind.filter(like="limit")
    assert np.isnan(ind[("clearance", "a limit (b = 1, layer = false)", "first_below")]), ind.filter(like="limit")
    assert any(f["stem"] == "limit_clearance" for f in res["figures"])
    findings = (res["folder"] / "findings.md").read_text()
    assert "b = 1, layer = false: above the tested range (not below 0.5 at any a up to 2)" in findings, findings
    # the boolean factor is boolean in both result files, and the levels of a sort by value
    import pandas as pd
    table = pd.read_parquet(studies_dir / "limits" / "results.parquet")
    assert pd.api.types.is_bool_dtype(table["layer"]), table.dtypes
    assert pd.api.types.is_bool_dtype(pd.read_csv(studies_dir / "limits" / "results.csv")["layer"])
    with pytest.raises(StudyError, match="limit.along"):
        load_study(write_study(tmp_path, "limits", (tmp_path / "limits.toml").read_text().split("\n", 1)[1]
                               .replace('along = "a"', 'along = "c"')))


def test_sweeps_bench_rejects_bad_arguments_before_running(capsys):
    from study.cli import main
    for argv, expected in ((["--cases", "1"], "expected at least 2 cases"),
                           (["--duration", "0"], "out of range")):
        code = main(["bench-sweeps", *argv])
        assert code == 2, f"bench-sweeps {argv}: exit status {code}, expected 2"
        assert expected in capsys.readouterr().err, f"bench-sweeps {argv}: the message must say '{expected}'"


def test_a_study_killed_outright_is_not_left_reading_running(tmp_path, studies_dir):
    """SIGKILL leaves the summary written at the start ('running'); its reader is told the process has
    gone, while a study whose process still runs keeps reading 'running'."""
    spec = linear_study(tmp_path, "killed", "[0.0, 0.5]", '[[factors]]\nname = "sleep"\ntarget = "arg:sleep"\n'
                                                           'values = [30.0]\n')
    code = ("import sys; sys.path.insert(0, sys.argv[1]);"
            "from study import paths; from pathlib import Path; paths.STUDIES_DIR = Path(sys.argv[2]);"
            "from study.sweeps.spec import load_study; from study.sweeps.kinds import sweep;"
            "sweep(load_study(sys.argv[3]), workers=1, progress=False, batch=1)")
    proc = subprocess.Popen([sys.executable, "-c", code, str(paths.PROJ_ROOT), str(studies_dir),
                             str(tmp_path / "killed.toml")], stderr=subprocess.DEVNULL)
    summary_file = studies_dir / "killed" / "summary.json"
    deadline = time.monotonic() + 120
    while not summary_file.is_file() and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.1)
    assert summary_file.is_file(), "the study wrote no summary before its first case"
    assert Store("killed").read_summary()["failure"] == "running", "a study still running must say so"
    proc.kill()
    proc.wait(timeout=30)
    summary = Store("killed").read_summary()
    assert not summary["completed"]
    assert summary["failure"].startswith(f"process {proc.pid} ended before the study completed"), summary["failure"]


def test_failure_causes_are_grouped_by_kind_with_counts():
    """Failures that differ only in a time, a value, a digest or a path are one kind of cause."""
    import pandas as pd
    from study.sweeps.analyze import failure_kinds
    msgs = pd.Series([f"run diverged at t = {t} s: Newton did not converge (runner.py:{k})" for k, t in
                      enumerate((12.5, 97.1, 130.0))] +
                     ["refused: parameter tables 68be9bfb34a2 here (/x/params), a9d7e4cff284 in the case",
                      "refused: parameter tables 0123456789ab here (/y/params), a9d7e4cff284 in the case", None])
    kinds = failure_kinds(msgs)
    assert [(k, n) for k, n, _ in kinds] == [
        ("run diverged at t = # s: Newton did not converge", 3),
        ("refused: parameter tables <digest> here (<path>), <digest> in the case", 2),
        ("no message recorded", 1)], kinds
    assert kinds[0][2].startswith("run diverged at t = 12.5 s"), "each kind keeps one real message as its example"
