"""The command line's contract: exit codes, atomic outputs, validation at load, one CLI.

Fast tests: nothing here simulates. Every CLI test writes into a temporary reports folder
(``reports_dir`` patches the folders of ``study.paths``; subprocesses get ``IAUV_REPORTS_DIR``).
The slow end-to-end runs (divergence, Ctrl-C, a shortened reproduce) are in test_run_outcomes.py.
"""
from __future__ import annotations

import errno
import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from study import cli, exits, outputs, paths
from study.world import runner
from study.parameters import ParameterError, load_parameters
from study.paths import PARAMS_DIR, PROJ_ROOT, SCENARIOS_DIR
from study.world.scenario import MAX_DURATION_S, ScenarioError, load_scenario


# --------------------------------------------------------------------------- fixtures and helpers
@pytest.fixture()
def folder(tmp_path) -> Path:
    """A private copy of the shipped parameter tables."""
    dst = tmp_path / "params"
    shutil.copytree(PARAMS_DIR, dst, ignore=shutil.ignore_patterns("scenarios", "studies"))
    return dst


def set_value(path: Path, symbol: str, value: str) -> int:
    """Replace the value cell of ``symbol``; returns its 1-based data row."""
    lines = path.read_text(encoding="utf-8").splitlines(keepends=True)
    for i, line in enumerate(lines):
        if line.split(",", 1)[0] == symbol:
            head = line.split(",", 2)
            head[1] = value
            lines[i] = ",".join(head)
            path.write_text("".join(lines), encoding="utf-8")
            return i
    raise AssertionError(f"{symbol} not in {path}")


def snapshot(root: Path) -> dict:
    """Every file under ``root`` (relative path -> bytes)."""
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


def run_cli(capsys, *argv) -> tuple[int, str, str]:
    code = cli.main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def scenario_file(tmp_path, text: str, name: str = "custom") -> Path:
    path = tmp_path / f"{name}.toml"
    path.write_text(text.replace('name = "paper"', f'name = "{name}"'), encoding="utf-8")
    return path


PAPER_TOML = (SCENARIOS_DIR / "paper.toml").read_text(encoding="utf-8")


# --------------------------------------------------------------------------- parameter rows
@pytest.mark.parametrize("file, symbol, value, expected", [
    ("table5_vehicle.csv", "mass", "1e300", r"plausible range \[1, 10000\] kg"),
    ("vehicle_mass_properties.csv", "trim_ratio", "1e6", r"plausible range \[0.5, 2\]"),
    ("network.csv", "usbl_vehicle", "9", r"plausible range \[1, 4\]"),
    ("simulation.csv", "spectral_radius", "5", r"plausible range \[0, 1\]"),
    ("simulation.csv", "step", "100", r"plausible range \[1e-05, 1\] s"),
    ("environment.csv", "current_x", "1e9", r"plausible range \[-3, 3\] m/s"),
    ("environment.csv", "rho_w", "1", r"plausible range \[990, 1100\] kg/m\^3"),
    ("table5_vehicle.csv", "mass", "nan", "NaN: expected a finite number"),
    ("control.csv", "setpoint_weight", "1.5", r"plausible range \[0, 1\]"),
    ("sensors.csv", "usbl_sigma_range_rel", "1e6", r"plausible range \[0, 0.1\]"),
    ("sensors.csv", "clock_drift_sigma", "0.5", r"plausible range \[0, 0.001\]"),
    ("sensors.csv", "W_11", "-1", r"plausible range \[0.5, 2\]"),
    ("network.csv", "header_bytes", "100000", r"plausible range \[1, 1024\] byte"),
    ("network.csv", "half_duplex", "3", r"plausible range \[0, 1\]"),
])
def test_parameter_row_out_of_bounds_names_file_row_and_range(folder, capsys, file, symbol, value, expected):
    row = set_value(folder / file, symbol, value)
    with pytest.raises(ParameterError, match=re.escape(f"{file}, row {row} (symbol '{symbol}')") + ".*" + expected):
        load_parameters(folder)
    code, out, err = run_cli(capsys, "params", "--params", str(folder))
    assert code == exits.EXIT_BAD_INPUT, f"params on a bad {file}:{symbol} exited {code}"
    assert f"{file}, row {row}" in err and symbol in err, err
    assert "valid" not in out


@pytest.mark.parametrize("file, symbol, value, expected", [
    # derived: displaced volume beyond the hull box (the bound alone would accept 1.5)
    ("vehicle_mass_properties.csv", "trim_ratio", "1.5", r"derived vehicle displaced volume.*0.263 < trim_ratio <= 1.16"),
    # the step must divide the control period of control.csv
    ("simulation.csv", "step", "0.03", r"must be at most the control period dt = 0.1 s of control.csv and divide it"),
    # derived: a heavy object that the swarm's heave thrust cannot hold
    ("object_mass_properties.csv", "frame_member_wall", "0.01156", r"thrust margin 0.33\d"),
])
def test_derived_quantities_checked_at_load(folder, capsys, file, symbol, value, expected):
    row = set_value(folder / file, symbol, value)
    with pytest.raises(ParameterError, match=re.escape(f"{file}, row {row}") + ".*" + expected):
        load_parameters(folder)
    code, _out, err = run_cli(capsys, "params", "--params", str(folder))
    assert code == exits.EXIT_BAD_INPUT and f"{file}, row {row}" in err, err


def test_parameter_overrides_validated_like_rows():
    base = load_parameters(PARAMS_DIR)
    p = load_parameters(PARAMS_DIR, overrides={("table5_vehicle.csv", "mass"): np.float64(160.0)})
    assert p.vehicle.mass == 160.0 and base.vehicle.mass == 150.0
    assert p.overrides == {("table5_vehicle.csv", "mass"): 160.0}
    assert p.digest() != base.digest(), "an override must change the parameter digest (provenance)"
    for ovr, where in [({("table5_vehicle.csv", "mass"): 1e300}, "table5_vehicle.csv, symbol 'mass': override value"),
                       ({("simulation.csv", "step"): 0.03}, "simulation.csv, symbol 'step': override"),
                       ({("table5_vehicle.csv", "mass"): "heavy"}, "table5_vehicle.csv, symbol 'mass': override value"),
                       ({("table5_vehicle.csv", "masss"): 1.0}, "table5_vehicle.csv, symbol 'masss': override of an unknown symbol"),
                       ({("table55.csv", "mass"): 1.0}, "table55.csv, symbol 'mass': override of an unknown table")]:
        with pytest.raises(ParameterError) as info:
            load_parameters(PARAMS_DIR, overrides=ovr)
        assert where in str(info.value), f"{ovr}: {info.value}"


def test_missing_params_folder_is_one_error(tmp_path, capsys):
    code, _out, err = run_cli(capsys, "params", "--params", str(tmp_path / "nowhere"))
    assert code == exits.EXIT_BAD_INPUT
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and "nowhere" in lines[0] and "no such folder" in lines[0], err


def test_params_folder_is_relative_to_the_current_directory(folder, monkeypatch, capsys):
    monkeypatch.chdir(folder.parent)
    code, out, _ = run_cli(capsys, "params", "--params", "params")
    assert code == 0 and str(folder) in out
    set_value(folder / "table5_vehicle.csv", "mass", "-1")
    code, _, err = run_cli(capsys, "params", "--params", "params")
    assert code == exits.EXIT_BAD_INPUT and str(folder / "table5_vehicle.csv") in err


# --------------------------------------------------------------------------- scenario TOML
def assert_scenario_rejected(capsys, path, where, expected):
    """Loading ``path`` fails naming the file, the key ``where`` and ``expected``; the CLI exits 2 naming the key."""
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    msg = str(info.value)
    assert str(path) in msg and f"'{where}'" in msg and expected in msg, msg
    code, _out, err = run_cli(capsys, "params", "--scenario", str(path))
    assert code == exits.EXIT_BAD_INPUT and f"'{where}'" in err, err


@pytest.mark.parametrize("old, new, where, expected", [
    ("yaw = 0.0 ", "yaww = 0.0 ", "object.yaww", "unknown key"),                       # depth 1, table
    ("t_start = 10.0", "t_strat = 10.0", "trajectory.t_strat", "unknown key"),
    ("radius = 2.0 ", "radiuss = 2.0 ", "obstacles[0].radiuss", "unknown key"),        # array of tables
    ('estimation = "decentralized"', 'estimation = "decentralized"\nnoize = true', "noize", "unknown key"),  # top
    ("speed = 0.1 ", 'speed = "fast" ', "trajectory.speed", "expected a finite number"),
    ("noise = true", "noise = 1", "noise", "expected true or false"),
    ("duration = 520.0", "duration = inf", "duration", "expected a finite number"),
    ("duration = 520.0", "duration = nan", "duration", "expected a finite number"),
    ("duration = 520.0", "duration = 1e12", "duration", f"<= {MAX_DURATION_S:g}"),
    ("duration = 520.0", "duration = 0", "duration", "0 < value"),
    ("seed = 2015", "seed = -1", "seed", "0 <= value"),
    ("position = [0.0, 0.0, 20.0]", "position = [0.0, 20.0]", "object.position", "list of 3 finite numbers"),
    ("position = [0.0, 0.0, 20.0]", "position = [0.0, 0.0, -1.0]", "object.position", "at or above the surface"),
    ("end = [40.0, 0.0, 20.0]", "end = [40.0, 0.0, 0.0]", "trajectory.end", "at or above the surface"),
    ("speed = 0.1 ", "speed = 50.0 ", "trajectory.speed", "<= 2"),
    ("centre = [12.0, 4.7, 20.0]", "centre = [0.5, 0.0, 20.0]", "obstacles[0]", "encloses object.position"),
    ("centre = [28.0, -4.7, 20.0]", "centre = [40.0, 1.0, 20.0]", "obstacles[1]", "encloses trajectory.end"),
    ("centre = [28.0, -4.7, 20.0]", "centre = [13.0, 4.0, 20.0]", "obstacles[1]", "overlaps obstacles[0]"),
    ("offset = [0.0, 0.0, -20.0]", "offset = [0.0, 0.0, -30.0]", "surface_vehicle.offset", "above the surface"),
])
def test_scenario_bad_key_names_file_and_key_path(tmp_path, capsys, old, new, where, expected):
    assert old in PAPER_TOML
    path = scenario_file(tmp_path, PAPER_TOML.replace(old, new, 1))
    assert_scenario_rejected(capsys, path, where, expected)



@pytest.mark.parametrize("rows, where, expected", [
    ('[parameters."sensor.csv"]\necho_scan_period = 0.0\n', 'parameters."sensor.csv"', "unknown parameter table"),
    ('[parameters."sensors.csv"]\necho_scan_perod = 0.0\n', 'parameters."sensors.csv".echo_scan_perod',
     "unknown symbol of sensors.csv"),
    ('[parameters."sensors.csv"]\necho_scan_period = "none"\n', 'parameters."sensors.csv".echo_scan_period',
     "expected a finite number"),
    ('[parameters]\necho_scan_period = 0.0\n', 'parameters."echo_scan_period"', "unknown parameter table"),
])
def test_scenario_parameter_rows_name_file_table_and_symbol(tmp_path, capsys, rows, where, expected):
    path = scenario_file(tmp_path, PAPER_TOML + "\n" + rows)
    assert_scenario_rejected(capsys, path, where, expected)


def test_scenario_parameter_row_out_of_bounds_is_bad_input_before_running(tmp_path, capsys):
    path = scenario_file(tmp_path, PAPER_TOML + '\n[parameters."sensors.csv"]\necho_scan_period = -3.0\n')
    sc = load_scenario(path)                       # the symbol exists; its bounds are the table's
    assert sc.parameters == {("sensors.csv", "echo_scan_period"): -3.0}
    code, _out, err = run_cli(capsys, "params", "--scenario", str(path))
    assert code == exits.EXIT_BAD_INPUT, (code, err)
    assert str(path) in err and "sensors.csv" in err and "echo_scan_period" in err and "out of range" in err, err


def test_scenario_parameter_rows_apply_and_a_callers_override_wins():
    from study.parameters import load_parameters
    from study.world.runner import scenario_parameters
    sc = load_scenario("boulder")
    assert scenario_parameters(sc).sensors.echo_scan_period == 0.0, "the scenario's own row was not applied"
    mine = load_parameters(overrides={("sensors.csv", "echo_scan_period"): 3.6})
    assert scenario_parameters(sc, mine).sensors.echo_scan_period == 3.6, "a caller's override must win"
    paper = load_parameters()
    assert scenario_parameters(load_scenario("paper"), paper) is paper, "a scenario without rows changes nothing"

def test_key_after_a_table_header_lands_in_that_table_and_is_reported(tmp_path):
    text = PAPER_TOML.replace("seed = 2015 ", "#") + "\nseed = 2\n"
    with pytest.raises(ScenarioError, match=r"'obstacles\[1\]\.seed': unknown key \('seed' is a top-level key: "
                                            r"written after the \[\[obstacles\]\] header"):
        load_scenario(scenario_file(tmp_path, text))
    text = PAPER_TOML.split("[[obstacles]]")[0] + "obstacles = 5\n"     # after [surface_vehicle]
    with pytest.raises(ScenarioError, match=r"'surface_vehicle\.obstacles': unknown key"):
        load_scenario(scenario_file(tmp_path, text))
    top = PAPER_TOML.split("[object]")
    text = top[0] + "obstacles = 5\n[object]" + top[1].split("[[obstacles]]")[0]
    with pytest.raises(ScenarioError, match=r"'obstacles': expected an array of tables"):
        load_scenario(scenario_file(tmp_path, text))


@pytest.mark.parametrize("name", [".", "..", "../paper", "Paper", "a b", ""])
def test_scenario_names_must_be_plain_identifiers(tmp_path, capsys, name):
    with pytest.raises(ScenarioError):
        load_scenario(name)
    code, _out, err = run_cli(capsys, "params", "--scenario", name)
    assert code == exits.EXIT_BAD_INPUT and "error:" in err
    path = scenario_file(tmp_path, PAPER_TOML, name="Bad-name")
    with pytest.raises(ScenarioError, match="'name'.*not a plain identifier"):
        load_scenario(path)


def test_scenario_overrides_validated_like_file_keys():
    sc = load_scenario("paper", {"trajectory.speed": 0.2, "obstacles[1].radius": np.float64(3.0), "seed": 7})
    assert sc.trajectory.speed == 0.2 and sc.obstacles[1].radius == 3.0 and sc.seed == 7
    assert sc.overrides == {"trajectory.speed": 0.2, "obstacles[1].radius": 3.0, "seed": 7}
    assert load_scenario("paper", {"obstacles.0.radius": 2.5}).obstacles[0].radius == 2.5
    for ovr, expected in [({"trajectory.speed": 5.0}, "'trajectory.speed' (override): 5.0 out of range"),
                          ({"trajectory.sped": 0.1}, "override 'trajectory.sped': unknown key"),
                          ({"obstacles[3].radius": 1.0}, "override 'obstacles[3].radius': index 3 out of range"),
                          ({"obstacles[0].radius": 20.0}, "'obstacles[0]' (override)"),   # now encloses the object
                          ({"duration": float("nan")}, "'duration' (override): expected a finite number")]:
        with pytest.raises(ScenarioError) as info:
            load_scenario("paper", ovr)
        assert expected in str(info.value), f"{ovr}: {info.value}"


# --------------------------------------------------------------------------- CLI arguments
@pytest.mark.parametrize("value", ["-5", "0", "nan", "inf", "1e12", "abc"])
def test_duration_argument_validated(reports_dir, capsys, value):
    code, _out, err = run_cli(capsys, "run", "--scenario", "hold", f"--duration={value}")
    assert code == exits.EXIT_BAD_INPUT, f"--duration {value} exited {code}"
    assert "--duration" in err and "Traceback" not in err, err
    assert not any(reports_dir.iterdir()), "a rejected command wrote outputs"


def test_unknown_scenario_and_command_are_bad_input(reports_dir, capsys):
    code, _out, err = run_cli(capsys, "run", "--scenario", "nosuch")
    assert code == exits.EXIT_BAD_INPUT and "nosuch" in err and "available" in err
    code, _out, err = run_cli(capsys, "frobnicate")
    assert code == exits.EXIT_BAD_INPUT and "invalid choice" in err


def test_scenarios_lists_names_with_descriptions(capsys):
    code, out, _ = run_cli(capsys, "scenarios")
    assert code == 0
    for name in ("hold", "paper"):
        sc = load_scenario(name)
        line = next(line for line in out.splitlines() if line.startswith(name + " "))
        assert sc.description in line, line


def test_every_option_has_help_and_help_documents_exit_codes():
    parser = cli.build_parser()
    assert "130" in parser.epilog and "exit status" in parser.epilog
    sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    for name, sp in sub.choices.items():
        assert sp.epilog == exits.EXIT_CODES_HELP, f"{name} --help lacks the exit codes"
        for action in sp._actions:
            if action.help is None or action.help == "":
                raise AssertionError(f"option {action.option_strings} of '{name}' has no help text")
    for name in ("run", "reproduce", "bench"):
        opts = {o for a in sub.choices[name]._actions for o in a.option_strings}
        assert {"--params", "--scenario", "--duration"} <= opts, f"{name}: {opts}"


def test_subprocess_exit_code_and_message_of_bad_input(tmp_path):
    """The real process: exit status 2, one message, no traceback, nothing written."""
    env = dict(os.environ, IAUV_REPORTS_DIR=str(tmp_path / "reports"), PYTHONPATH=str(PROJ_ROOT))
    proc = subprocess.run([sys.executable, "-m", "study", "run", "--scenario", "hold", "--duration", "-5"],
                          cwd=tmp_path, env=env, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stderr
    assert "--duration" in proc.stderr and "Traceback" not in proc.stderr
    assert not (tmp_path / "reports").exists()


# --------------------------------------------------------------------------- atomic outputs
def test_atomic_outputs_replace_only_when_complete(tmp_path):
    target = tmp_path / "runs" / "x"
    with outputs.AtomicOutputs(target, command="test") as out:
        (out.path / "a.csv").write_text("1\n")
        assert not target.exists(), "the target must not appear before commit"
        assert out.commit({"provenance": {"seed": 1}}) == []
    first = snapshot(target)
    assert json.loads(first["summary.json"])["completed"] is True
    with outputs.AtomicOutputs(target, command="test") as out:
        (out.path / "b.csv").write_text("2\n")
        assert snapshot(target) == first, "the previous folder must stay until the new one is complete"
        assert out.commit() == [target]
    assert sorted(snapshot(target)) == ["b.csv", "summary.json"]
    assert [p.name for p in target.parent.iterdir()] == ["x"], "temporary folders left behind"


def test_failed_write_leaves_previous_set_and_a_partial_marked_incomplete(tmp_path):
    target = tmp_path / "runs" / "x"
    target.mkdir(parents=True)
    (target / "timeseries.csv").write_text("old\n")
    before = snapshot(target)
    with pytest.raises(OSError):
        with outputs.AtomicOutputs({"data": target, "figures": tmp_path / "figures"}, command="test") as out:
            (out.path / "timeseries.csv").write_text("new, half")
            (out.dir("figures") / "fig1.png").write_bytes(b"png")
            raise OSError(errno.ENOSPC, "No space left on device")
    assert snapshot(target) == before
    assert not (tmp_path / "figures").exists(), "a figures folder of a failed job appeared"
    partial = [p for p in target.parent.iterdir() if p.name.startswith("x.partial-")]
    assert len(partial) == 1 and (partial[0] / "figures" / "fig1.png").is_file()
    summary = json.loads((partial[0] / "summary.json").read_text())
    assert summary["completed"] is False and "No space left" in summary["failure"]
    assert not [p for p in target.parent.iterdir() if p.name.startswith(".")], "temporary folders left behind"


def _fake_result(failure=None, rows=5):
    sc = load_scenario("hold")
    df = pd.DataFrame({"t": np.arange(rows) * 0.1, "x": np.arange(rows, dtype=float)})
    return runner.RunResult(scenario=sc, timeseries=df, network_log=pd.DataFrame({"t": [0.0]}), bandwidth={},
                            failure=failure, simulated_time=0.1 * (rows - 1), wall_time=1.0, world=None)


def test_run_outcomes_map_to_exit_codes_and_keep_previous_results(reports_dir, capsys, monkeypatch):
    """run without simulating: the runner is replaced by canned outcomes (completed, diverged, Ctrl-C)."""
    outcome = {}

    def fake_run(sc, parameters=None, duration=None, progress=False, **kw):
        if outcome.get("interrupt"):
            raise exits.Interrupted("interrupted by Ctrl-C at t = 0.40 s", result=_fake_result())
        return _fake_result(outcome.get("failure"))

    monkeypatch.setattr(runner, "run_scenario", fake_run)
    code, out, _ = run_cli(capsys, "run", "--scenario", "hold")
    target = reports_dir / "runs" / "hold"
    assert code == 0 and (target / "summary.json").is_file()
    before = snapshot(target)
    summary = json.loads(before["summary.json"])
    assert summary["completed"] is True and summary["failure"] is None
    assert summary["command"] == "python -m study run --scenario hold" or summary["command"].startswith("python -m study")
    assert {"git_commit", "parameters_sha256", "seed", "exudyn_version"} <= set(summary["provenance"])

    code, out, _ = run_cli(capsys, "run", "--scenario", "hold")
    assert code == 0 and f"replaced the previous results in {target}" in out

    before = snapshot(target)
    outcome["failure"] = "diverged at t = 0.40 s: vehicle speed 30 m/s (> 20.0 m/s)"
    code, _out, err = run_cli(capsys, "run", "--scenario", "hold")
    assert code == exits.EXIT_FAILED
    assert "error: diverged at t = 0.40 s: vehicle speed 30 m/s" in err.splitlines()[0], err
    assert snapshot(target) == before, "a diverged run changed the previous results"

    outcome["interrupt"] = True
    code, _out, err = run_cli(capsys, "run", "--scenario", "hold")
    assert code == exits.EXIT_INTERRUPTED and "Traceback" not in err
    assert snapshot(target) == before
    partials = sorted(p for p in (reports_dir / "runs").iterdir() if ".partial-" in p.name)
    assert len(partials) == 2
    states = sorted(json.loads((p / "summary.json").read_text())["failure"] for p in partials)
    assert states[0].startswith("diverged at t = 0.40 s") and states[1].startswith("interrupted by Ctrl-C")
    for p in partials:
        assert json.loads((p / "summary.json").read_text())["completed"] is False
        assert len(pd.read_csv(p / "timeseries.csv")) == 5, "the computed part must be kept"


def test_unwritable_target_exits_1_and_writes_nothing(reports_dir, capsys, monkeypatch):
    monkeypatch.setattr(runner, "run_scenario", lambda sc, **kw: _fake_result())
    (reports_dir / "runs").write_text("a file where the runs folder should be")   # mkdir below it fails
    code, _out, err = run_cli(capsys, "run", "--scenario", "hold")
    assert code == exits.EXIT_FAILED and "cannot write the outputs" in err, err
    assert (reports_dir / "runs").read_text().startswith("a file")


def test_shortened_runs_never_write_the_full_folders():
    assert paths.run_dir("hold") == paths.RUNS_DIR / "hold"
    assert paths.run_dir("hold", 5.0) == paths.RUNS_DIR / "hold-5s"
    assert paths.reproduce_dirs("paper") == (paths.PAPER_DIR, paths.FIGURES_DIR)
    data, figs = paths.reproduce_dirs("paper", 5.0)
    assert paths.PAPER_DIR not in (data, *data.parents) and paths.FIGURES_DIR not in (figs, *figs.parents)
    data, figs = paths.reproduce_dirs("hold")
    assert figs.parent == data and paths.PAPER_DIR not in data.parents


def test_interrupt_inside_solver_exception_is_recognised():
    try:
        try:
            raise exits.Interrupted()
        except KeyboardInterrupt as inner:
            raise SystemError("PreStepUserFunction failed") from inner
    except SystemError as exc:
        assert exits.caused_by_interrupt(exc)
    assert not exits.caused_by_interrupt(SystemError("Newton did not converge"))


def test_commit_of_several_folders_is_all_or_nothing(tmp_path, monkeypatch):
    data, figs = tmp_path / "paper", tmp_path / "figures"
    for d in (data, figs):
        d.mkdir()
        (d / "old.txt").write_text(d.name)
    before = {d: snapshot(d) for d in (data, figs)}
    real = outputs._exchange
    calls = []

    def failing_exchange(a, b):
        calls.append(b)
        if b == figs and len(calls) == 2:          # the second swap fails (the roll-back swap succeeds)
            raise OSError(errno.EIO, "I/O error")
        return real(a, b)

    monkeypatch.setattr(outputs, "_exchange", failing_exchange)
    with pytest.raises(OSError):
        with outputs.AtomicOutputs({"data": data, "figures": figs}, command="test") as out:
            (out.path / "new.txt").write_text("new")
            (out.dir("figures") / "fig.png").write_bytes(b"png")
            out.commit()
    assert {d: snapshot(d) for d in (data, figs)} == before, "a half-committed set was left in place"


def test_temporary_folder_of_a_killed_process_becomes_a_marked_partial(tmp_path):
    target = tmp_path / "runs" / "x"
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True,
                          text=True).stdout.strip()
    stale = tmp_path / "runs" / f".x.tmp-20260101T000000Z-{dead}"
    stale.mkdir(parents=True)
    (stale / "timeseries.csv").write_text("t\n0\n")
    with outputs.AtomicOutputs(target, command="test") as out:
        out.commit()
    partial = tmp_path / "runs" / "x.partial-20260101T000000Z"
    summary = json.loads((partial / "summary.json").read_text())
    assert summary["completed"] is False and f"process {dead} ended" in summary["failure"]
    assert not stale.exists()


def test_every_plausible_range_names_existing_rows_and_holds_the_shipped_value():
    """``study.parameters.BOUNDS``: a range whose symbol no table has any more checks nothing (a dead rule
    left by a renamed row), and a shipped value outside its own range would be rejected at load."""
    import re
    from study.parameters import BOUNDS, load_parameters, table_symbols
    import csv
    symbols = table_symbols()
    p = load_parameters()
    for fname, rules in BOUNDS.items():
        assert fname in symbols, f"BOUNDS names {fname}, which is not a parameter table"
        with open(p.folder / fname, newline="", encoding="utf-8") as fh:
            values = {row["symbol"]: float(row["value"]) for row in csv.DictReader(fh)}
        for pattern, (lo, hi, reason) in rules.items():
            hits = [s for s in symbols[fname] if re.fullmatch(pattern, s)]
            assert hits, f"BOUNDS[{fname!r}][{pattern!r}] matches no symbol of {fname}: a dead range ({reason})"
            for s in hits:
                v = values[s]
                assert lo <= v <= hi, f"{fname}:{s} = {v} is outside its own plausible range [{lo}, {hi}]"


def test_every_sensor_and_network_row_has_a_plausible_range_with_its_reason():
    """A noise or network figure without a range would take any typo (usbl_sigma_range_rel = 1e6)."""
    from study.parameters import network, sensors
    from study.parameters.bounds import bound
    for mod in (sensors, network):
        for symbol in mod.SCHEMA:
            limits = bound(mod.TABLE_FILE, symbol)
            assert limits is not None, f"{mod.TABLE_FILE}:{symbol} has no plausible range"
            lo, hi, reason = limits
            assert lo < hi or symbol == "dof", f"{mod.TABLE_FILE}:{symbol}: empty range [{lo}, {hi}]"
            assert len(reason) > 20, f"{mod.TABLE_FILE}:{symbol}: the range needs its reason, got {reason!r}"


def test_the_shipped_studies_stay_inside_the_sensor_and_network_ranges():
    """Every level a shipped study sets on a sensor or network row (scaled ones times the table value)
    is inside the row's range, so the ranges reject typos, not the studies."""
    from study.parameters import load_parameters
    from study.parameters.bounds import bound
    from study.sweeps.spec import available_studies, load_study
    p = load_parameters()
    import csv
    table = {}
    for fname in ("sensors.csv", "network.csv"):
        with open(p.folder / fname, newline="", encoding="utf-8") as fh:
            table[fname] = {row["symbol"]: float(row["value"]) for row in csv.DictReader(fh)}
    checked = 0
    for name in available_studies():
        spec = load_study(name)
        for f in spec.factors:
            for target, coefficient in f.targets():
                fname, _, symbol = target.partition(":")
                if fname not in table:
                    continue
                levels = list(f.values) if f.values is not None else [f.low, f.high]
                for level in levels:
                    value = level * coefficient * (table[fname][symbol] if f.scale else 1.0)
                    lo, hi, _ = bound(fname, symbol)
                    assert lo <= value <= hi, f"study {name}: {target} = {value} outside [{lo}, {hi}]"
                    checked += 1
    assert checked >= 20, f"only {checked} sensor/network levels found in the shipped studies"


def test_a_network_profile_row_is_held_to_the_network_ranges(tmp_path, monkeypatch):
    from study import paths
    from study.jobs import profiles
    from study.parameters import ParameterError
    folder = tmp_path / "network_profiles"
    folder.mkdir()
    text = (paths.NETWORK_PROFILES_DIR / "lowrate.csv").read_text(encoding="utf-8")
    assert "\nheader_bytes,8," in text
    (folder / "typo.csv").write_text(text.replace("\nheader_bytes,8,", "\nheader_bytes,80000,"), encoding="utf-8")
    monkeypatch.setattr(profiles, "NETWORK_PROFILES_DIR", folder)
    with pytest.raises(ParameterError) as info:
        profiles.load_profile("typo")
    assert "typo.csv" in str(info.value) and "header_bytes" in str(info.value) \
        and "plausible range [1, 1024]" in str(info.value), str(info.value)


def test_a_listing_piped_to_head_ends_quietly_with_the_sigpipe_status(tmp_path):
    """`iauv-coop scenarios | head -1`: the reader closes the pipe early; the listing ends with
    128 + SIGPIPE and no error message, as a shell tool would. The read end is closed before the
    listing is written, so the write always meets a closed pipe."""
    env = dict(os.environ, IAUV_REPORTS_DIR=str(tmp_path / "reports"), PYTHONPATH=str(PROJ_ROOT))
    proc = subprocess.Popen([sys.executable, "-m", "study", "scenarios"], cwd=PROJ_ROOT, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    proc.stdout.close()
    err = proc.stderr.read().decode()
    code = proc.wait(timeout=120)
    assert code == exits.EXIT_BROKEN_PIPE, f"exit {code}: {err}"
    assert "Traceback" not in err and "error" not in err, err


def test_a_broken_pipe_that_is_not_the_standard_output_is_a_failure(monkeypatch, capsys):
    """A broken socket (a cluster's connection) is not a closed `| head`: exit 1 with its cause."""
    def broken(_args):
        raise BrokenPipeError(32, "Broken pipe")
    parser_args = cli.build_parser().parse_args(["scenarios"])
    monkeypatch.setattr(parser_args, "func", broken)
    assert cli._dispatch(parser_args) == exits.EXIT_FAILED
    assert "Broken pipe" in capsys.readouterr().err
