"""Study files that cannot surprise: every inadmissible entry is refused before anything runs, with
exit status 2 and a message naming the file and the key, never a traceback.

Most cases use the engine's registered test functions (no simulator); the ones on table rows and
scenario keys only load the study (nothing simulates).
"""
from __future__ import annotations

import json

import pytest

from study import paths
from study.cli import main
from study.sweeps.spec import StudyError, load_study


@pytest.fixture
def studies_dir(tmp_path, monkeypatch):
    out = tmp_path / "studies"
    monkeypatch.setattr(paths, "STUDIES_DIR", out)
    return out


FUNCTION = '''name = "{name}"
question = "q"
function = "{function}"
metrics = {metrics}
expected_wall_time_s = 10
{extra}
[design]
{design}
{factors}
'''

X = '[[factors]]\nname = "x"\ntarget = "arg:x"\n'

SCENARIO = '''name = "{name}"
question = "q"
scenario = "paper"
duration = 4.0
metrics = ["control_effort"]
expected_wall_time_s = 10
{extra}
[design]
kind = "grid"
{factors}
'''


def function_study(tmp_path, name="f", function="linear", metrics='["f"]', design='kind = "grid"',
                   factors=X + 'values = [0.0, 1.0]\n', extra=""):
    path = tmp_path / f"{name}.toml"
    path.write_text(FUNCTION.format(name=name, function=function, metrics=metrics, design=design,
                                    factors=factors, extra=extra))
    return path


def scenario_study(tmp_path, factors, name="s", extra=""):
    path = tmp_path / f"{name}.toml"
    path.write_text(SCENARIO.format(name=name, factors=factors, extra=extra))
    return path


def refused(capsys, path, needle, *options):
    """`sweep PATH` exits 2 before running anything; its one message names the file and ``needle``."""
    code = main(["sweep", str(path), "--no-progress", *options])
    err = capsys.readouterr().err
    assert code == 2, f"{path.name}: exit status {code}, expected 2 (bad input); stderr: {err[-800:]}"
    assert "Traceback" not in err, f"{path.name}: a traceback instead of a message:\n{err[-1500:]}"
    assert needle in err, f"{path.name}: the message must name {needle!r}; got: {err[-800:]}"
    return err


def test_a_function_study_runs_only_registered_functions(tmp_path, studies_dir, capsys):
    marker = tmp_path / "ran"
    path = function_study(tmp_path, function="os:system",
                          factors=f'[[factors]]\nname = "c"\ntarget = "arg:command"\nvalues = ["touch {marker}"]\n')
    err = refused(capsys, path, "'function'")
    assert "registered" in err and "'linear'" in err, f"the message must list the registered functions: {err}"
    assert not marker.exists(), "the study file ran a shell command"
    for name in ("study.sweeps.testfunctions:linear", "builtins:print", "../linear"):
        refused(capsys, function_study(tmp_path, function=name), "'function'")
    from study.sweeps import functions
    assert {"ishigami", "linear", "toy"} <= set(functions.registered())


def test_a_study_name_is_a_plain_identifier(tmp_path, studies_dir, capsys):
    for stem, name in ((".", "."), ("a.b", "a.b"), ("x y", "x y")):
        path = tmp_path / f"{stem}.toml"
        path.write_text(FUNCTION.format(name=name, function="linear", metrics='["f"]', design='kind = "grid"',
                                        factors=X + "values = [0.0]\n", extra=""))
        refused(capsys, path, "'name'")
    assert not (studies_dir / "summary.json").exists() and not studies_dir.exists(), \
        "nothing may be written into the studies folder itself"
    assert main(["analyze", "../../x"]) == 2 and "plain identifier" in capsys.readouterr().err


@pytest.mark.parametrize("design, factors, needle", [
    ('kind = "lhs"\nn = 1000000000', X + "low = 0.0\nhigh = 1.0\n", "hard_max_cases"),
    ('kind = "saltelli"\nn = 1099511627776', X + 'low = 0.0\nhigh = 1.0\n[[factors]]\nname = "y"\ntarget = "arg:y"\n'
     'low = 0.0\nhigh = 1.0\n', "hard_max_cases"),
    ('kind = "morris"\nn = 100000000', X + 'low = 0.0\nhigh = 1.0\n[[factors]]\nname = "y"\ntarget = "arg:y"\n'
     'low = 0.0\nhigh = 1.0\n', "hard_max_cases"),
    ('kind = "grid"', X + "values = [" + ", ".join(f"{k}.0" for k in range(100)) + ']\n[[factors]]\nname = "y"\n'
     'target = "arg:y"\nvalues = [' + ", ".join(f"{k}.0" for k in range(1000)) + "]\n", "--yes"),
])
def test_a_study_too_large_is_refused_before_sampling(tmp_path, studies_dir, capsys, design, factors, needle):
    err = refused(capsys, function_study(tmp_path, design=design, factors=factors), needle)
    assert "case(s)" in err or "cases" in err, err
    assert not studies_dir.exists(), "a refused study must not leave a results folder"


def test_the_size_is_printed_and_a_stated_cap_is_honoured(tmp_path, studies_dir, capsys):
    path = function_study(tmp_path, factors=X + "values = [0.0, 1.0, 2.0, 3.0]\n")
    err = refused(capsys, path, "--max-cases N with N >= 4", "--max-cases", "3")
    assert main(["sweep", str(path), "--no-progress", "--workers", "1", "--max-cases", "4"]) == 0
    err = capsys.readouterr().err
    assert "4 case(s), estimated" in err, f"the size and the estimated wall time must be printed: {err}"
    from study.sweeps import size
    big = load_study(function_study(tmp_path, name="big", factors=X + "values = [" + ", ".join(
        f"{k}.0" for k in range(150)) + ']\n[[factors]]\nname = "y"\ntarget = "arg:y"\nvalues = [' + ", ".join(
        f"{k}.0" for k in range(200)) + "]\n"))
    with pytest.raises(StudyError, match="--yes"):
        size.check_size(big)
    assert size.check_size(big, yes=True).cases == 30000


@pytest.mark.parametrize("duration", ["1e9", "1e-9", "0.0", '"long"'])
def test_duration_is_checked(tmp_path, studies_dir, capsys, duration):
    path = scenario_study(tmp_path, 'x = 1', extra="")
    path.write_text(path.read_text().replace("duration = 4.0", f"duration = {duration}"))
    refused(capsys, path, "'duration'")


def test_a_function_study_has_no_duration(tmp_path, studies_dir, capsys):
    refused(capsys, function_study(tmp_path, extra="duration = 4.0"), "'duration'")


@pytest.mark.parametrize("values, needle", [
    ('["a", "b"]', "takes numbers"),
    ("[true, false]", "takes numbers"),
    ("[1, 1.0]", "repeated values"),
    ('[1.0, "a"]', "mixes"),
])
def test_values_on_a_table_row_are_numbers_of_one_kind(tmp_path, studies_dir, capsys, values, needle):
    path = scenario_study(tmp_path, f'[[factors]]\nname = "k"\ntarget = "table3_vehicle_environment.csv:k_O"\n'
                                    f'values = {values}\n')
    assert "factors[0]" in refused(capsys, path, needle)


def test_values_on_a_scenario_key_follow_its_type(tmp_path, studies_dir, capsys):
    refused(capsys, scenario_study(tmp_path, '[[factors]]\nname = "v"\ntarget = "scenario:trajectory.speed"\n'
                                             'values = [true, false]\n'), "factors[0]")
    refused(capsys, scenario_study(tmp_path, '[[factors]]\nname = "v"\ntarget = "scenario:noise"\n'
                                             'values = [0.0, 1.0]\n'), "factors[0]")


def test_values_on_a_function_argument_follow_its_annotation(tmp_path, studies_dir, capsys):
    refused(capsys, function_study(tmp_path, factors=X + 'values = ["a", "b"]\n'), "argument 'x' takes numbers")
    refused(capsys, function_study(tmp_path, factors=X + "values = [true, false]\n"), "argument 'x' takes numbers")
    layer = '[[factors]]\nname = "l"\ntarget = "arg:layer"\n'
    refused(capsys, function_study(tmp_path, function="toy", metrics='["effort"]', factors=layer + "values = [0.0, 1.0]\n"),
            "argument 'layer' takes true or false")
    refused(capsys, function_study(tmp_path, function="toy", metrics='["effort"]', factors=layer + "low = 0.0\nhigh = 1.0\n"),
            "give 'values'")


def test_one_target_one_factor(tmp_path, studies_dir, capsys):
    two = ('[[factors]]\nname = "a"\ntarget = "table3_vehicle_environment.csv:k_O"\nvalues = [5.0]\n'
           '[[factors]]\nname = "b"\ntarget = "table3_vehicle_environment.csv:k_O"\nvalues = [6.0]\n')
    refused(capsys, scenario_study(tmp_path, two), "sets target 'table3_vehicle_environment.csv:k_O'")
    also = ('[[factors]]\nname = "a"\ntarget = "table1_vehicle_vehicle.csv:R"\nvalues = [5.0]\n'
            'tie = {"table1_vehicle_vehicle.csv:R2" = 2.0}\n'
            '[[factors]]\nname = "b"\ntarget = "table1_vehicle_vehicle.csv:R2"\nvalues = [10.0]\n')
    refused(capsys, scenario_study(tmp_path, also), "factors[1]")
    fixed = scenario_study(tmp_path, '[fixed]\n"trajectory.speed" = 0.2\n[[factors]]\nname = "v"\n'
                                     'target = "scenario:trajectory.speed"\nvalues = [0.1]\n')
    refused(capsys, fixed, "[fixed]")


def test_seeds_and_a_seed_factor_are_not_both_given(tmp_path, studies_dir, capsys):
    refused(capsys, scenario_study(tmp_path, '[[factors]]\nname = "s"\ntarget = "scenario:seed"\nvalues = [1, 2]\n',
                                   extra="seeds = [3, 4]"), "'seeds'")
    refused(capsys, function_study(tmp_path, extra="seeds = [1, 2]",
                                   factors=X + 'values = [0.0]\n[[factors]]\nname = "s"\ntarget = "arg:seed"\nvalues = [5]\n'),
            "'seeds'")
    # without 'seeds' a seed factor is an ordinary factor
    load_study(scenario_study(tmp_path, '[[factors]]\nname = "s"\ntarget = "scenario:seed"\nvalues = [1, 2]\n'))


def test_a_misspelt_metric_stops_the_study_on_its_first_case(tmp_path, studies_dir, capsys):
    path = function_study(tmp_path, name="typo", metrics='["f", "x_sqared"]',
                          factors=X + "values = [0.0, 1.0, 2.0, 3.0]\n")
    err = refused(capsys, path, "'metrics'", "--workers", "1")
    assert "x_sqared" in err and "x_squared" in err, f"the message must name the metric and what exists: {err}"
    assert not list((studies_dir / "typo" / "cases").glob("*.json")), "no case of a misspelt study may be stored"
    summary = json.loads((studies_dir / "typo" / "summary.json").read_text())
    assert not summary["completed"] and "metrics" in summary["failure"], summary["failure"]


def test_every_shipped_study_states_a_quick_tier_smaller_than_itself():
    from study.sweeps import size
    from study.sweeps.spec import available_studies
    for name in available_studies():
        full, quick = load_study(name), load_study(name, quick=True)
        assert quick.name == f"{name}_quick", f"{name}: the quick tier must be its own study NAME_quick"
        assert size.n_cases(quick) <= size.n_cases(full), f"{name}: the quick tier has more cases than the full one"
        assert quick.expected_wall_time_s <= full.expected_wall_time_s, f"{name}: quick tier expected to take longer"
        assert quick.question == full.question and quick.metrics == full.metrics, f"{name}: the quick tier must ask the same"


def test_a_quick_table_is_validated_like_the_study(tmp_path, studies_dir, capsys):
    good = FUNCTION.format(name="q", function="linear", metrics='["f"]', design='kind = "grid"',
                           factors=X + "values = [0.0, 1.0, 2.0]\n",
                           extra='[quick]\nexpected_wall_time_s = 5\nvalues = {x = [0.0, 2.0]}\n')
    path = tmp_path / "q.toml"
    path.write_text(good)
    q = load_study(path, quick=True)
    assert [f.values for f in q.factors] == [(0.0, 2.0)]
    for bad, needle in (("[quick]\nexpected_wall_time_s = 5\nsoon = 1\n", "'quick.soon'"),
                        ("[quick]\nwall_time_note = \"x\"\n", "'quick.expected_wall_time_s'"),
                        ("[quick]\nexpected_wall_time_s = 5\nvalues = {y = [1.0]}\n", "'quick.values.y'"),
                        ("[quick]\nexpected_wall_time_s = -5\n", "'expected_wall_time_s'")):
        path.write_text(FUNCTION.format(name="q", function="linear", metrics='["f"]', design='kind = "grid"',
                                        factors=X + "values = [0.0, 1.0]\n", extra=bad))
        refused(capsys, path, needle)
    # a study without a quick tier runs in full; asking for its quick tier is bad input naming [quick]
    path.write_text(FUNCTION.format(name="q", function="linear", metrics='["f"]', design='kind = "grid"',
                                    factors=X + "values = [0.0, 1.0]\n", extra=""))
    load_study(path)
    refused(capsys, path, "[quick]", "--quick")


def test_the_quick_tier_runs_into_its_own_folder_and_says_where(tmp_path, studies_dir, capsys):
    path = tmp_path / "q.toml"
    path.write_text(FUNCTION.format(name="q", function="linear", metrics='["f"]', design='kind = "grid"',
                                    factors=X + "values = [0.0, 1.0, 2.0]\n",
                                    extra='[quick]\nexpected_wall_time_s = 5\nvalues = {x = [0.0, 2.0]}\n'))
    assert main(["sweep", str(path), "--quick", "--no-progress", "--workers", "1", "--analyze"]) == 0
    err = capsys.readouterr().err
    folder = studies_dir / "q_quick"
    assert json.loads((folder / "summary.json").read_text())["n_cases"] == 2
    last = err.strip().splitlines()[-1]
    assert f"results in {folder}/" in last, f"the last line must name the real output folder: {last}"
    assert (folder / "analysis" / "indices.csv").is_file(), "--analyze must analyse the quick tier"
