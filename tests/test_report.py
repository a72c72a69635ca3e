"""The PDF report (study.analysis.report): built from a small stored run in a temporary reports folder.

A session fixture runs the paper scenario for a few seconds (so that every metric, obstacle force and
figure exists) and stores it in the layout of ``make reproduce``, beside two fake study folders written
as the study engine lays them out (a Morris screening and a grid with a boolean factor and a limit) and a
benchmark file made stale on purpose (an old file time and another parameter digest). The report is
built once into that folder (the session fixture ``built``) and read back with pypdf: the summary page
(verdict, scoreboard), every claim's threshold with its unit, the departures, the stale input flagged,
each study's answer naming every factor, section titles, Table 1-8 headings, figure captions, page
count, bookmarks, and a second build giving the same text.
"""
from __future__ import annotations

import json
import types

import numpy as np
import pytest

from study import paths
from study.analysis import claims
from study.analysis import report as report_mod

RUN_SECONDS = 3.0
PAGE_BOUNDS = (25, 90)


def write_paper_run(root, params, duration=RUN_SECONDS):
    """Run the paper scenario for ``duration`` s and store it as ``make reproduce`` does, under root/paper."""
    from study.analysis import metrics as metrics_mod
    from study.jobs.reproduce import provenance
    from study.world.runner import run_scenario
    r = run_scenario("paper", parameters=params, duration=duration)
    assert r.failure is None, r.failure
    out = root / "paper"
    out.mkdir(parents=True)
    r.timeseries.to_csv(out / "timeseries.csv", index=False)
    r.network_log.to_csv(out / "network_log.csv", index=False)
    m = metrics_mod.compute(r.timeseries, r.scenario, params, r.network_log)
    m["provenance"] = provenance(params, r.scenario, r)
    m["provenance"]["date_utc"] = "2026-12-15 06:00 UTC"
    (out / "metrics.json").write_text(json.dumps(m, indent=2) + "\n")
    return m


def write_fake_study(root):
    """A study folder laid out as study.sweeps.store writes it (summary, results, analysis with indices and one figure)."""
    from matplotlib.figure import Figure
    s = root / "studies" / "fake"
    an = s / "analysis"
    an.mkdir(parents=True)
    factors = [{"name": "k_s", "target": "table1_vehicle_vehicle.csv:k_s", "low": 5.0, "high": 15.0, "values": None,
                "unit": "N/m^2"},
               {"name": "k_O", "target": "table3_vehicle_environment.csv:k_O", "low": 5.0, "high": 20.0,
                "values": None, "unit": "N m^2"}]
    summary = {"study": "fake", "question": "Which gain moves the arrival time most?", "design": "morris",
               "scenario": "paper", "duration": 5.0, "factors": factors, "metrics": ["arrival_time"],
               "seeds": [1], "n_cases": 6, "n_done": 6, "n_failed": 0, "completed": True,
               "expected_wall_time_s": 60.0, "wall_time_s": 55.0, "command": "python -m study sweep fake",
               "provenance": {"git_commit": "abc"}}
    (s / "summary.json").write_text(json.dumps(summary))
    (s / "results.csv").write_text("case_id,k_s,k_O,seed,arrival_time,status\n" +
                                   "".join(f"c{i},{5 + i},{5 + 2 * i},1,{400 + i},done\n" for i in range(6)))
    (an / "indices.csv").write_text("metric,factor,statistic,value\n"
                                    "arrival_time,k_s,mu_star,12.5\narrival_time,k_s,sigma,1.5\n"
                                    "arrival_time,k_O,mu_star,0.75\narrival_time,k_O,sigma,0.25\n")
    fig = Figure(figsize=(5, 3))
    ax = fig.add_subplot()
    ax.barh(["k_s", "k_O"], [12.5, 0.75])
    fig.savefig(an / "tornado_arrival_time.png", dpi=80)
    (an / "figures.json").write_text(json.dumps([{"stem": "tornado_arrival_time",
                                                  "caption": "Morris mu_star of the arrival time per factor."}]))


def write_grid_study(root):
    """A grid study with a numeric, a boolean factor and a limit, as the engine stores it (quick tier)."""
    s = root / "studies" / "grid_quick"
    an = s / "analysis"
    an.mkdir(parents=True)
    factors = [{"name": "speed", "target": "scenario:trajectory.speed", "low": None, "high": None,
                "values": [0.1, 0.4, 0.2], "unit": "m/s", "paper": 0.1},
               {"name": "layer", "target": "scenario:object_environment", "low": None, "high": None,
                "values": [False, True], "unit": "", "paper": False}]
    summary = {"study": "grid_quick", "question": "At which speed does the clearance fall below 0.5 m?",
               "design": "grid", "scenario": "paper", "duration": 5.0, "factors": factors,
               "metrics": ["min_hull_obstacle_clearance"], "seeds": [1], "n_cases": 6, "n_done": 6, "n_failed": 0,
               "completed": True, "expected_wall_time_s": 60.0, "wall_time_s": 42.0,
               "limit": {"metric": "min_hull_obstacle_clearance", "below": 0.5, "along": "speed"},
               "command": "python -m study sweep grid --quick", "provenance": {"git_commit": "abc"}}
    (s / "summary.json").write_text(json.dumps(summary))
    rows = [(0.1, False, 0.9), (0.2, False, 0.6), (0.4, False, 0.3), (0.1, True, 1.0), (0.2, True, 0.8),
            (0.4, True, 0.7)]
    (s / "results.csv").write_text("case_id,speed,layer,seed,min_hull_obstacle_clearance,status\n" + "".join(
        f"c{i},{v},{b},1,{m},done\n" for i, (v, b, m) in enumerate(rows)))
    (an / "indices.csv").write_text("metric,factor,statistic,value\n"
                                    "min_hull_obstacle_clearance,speed limit (layer = False),first_below,0.4\n"
                                    "min_hull_obstacle_clearance,speed limit (layer = True),first_below,nan\n")
    (an / "figures.json").write_text("[]")


def write_seeds_study(root):
    """A Monte Carlo study over seeds as the montecarlo analysis stores it (pass rates, margins)."""
    s = root / "studies" / "seeds_quick"
    an = s / "analysis"
    an.mkdir(parents=True)
    summary = {"study": "seeds_quick", "question": "How often does each claim hold over seeds?",
               "design": "montecarlo", "scenario": "paper", "duration": None, "factors": [],
               "metrics": ["final_distance_to_gd"], "seeds": [1, 2, 3, 4], "n_cases": 4, "n_done": 4, "n_failed": 0,
               "completed": True, "expected_wall_time_s": 60.0, "wall_time_s": 50.0,
               "command": "python -m study sweep seeds --quick", "provenance": {"git_commit": "abc"}}
    (s / "summary.json").write_text(json.dumps(summary))
    (s / "results.csv").write_text("case_id,seed,final_distance_to_gd,status\n"
                                   + "".join(f"c{i},{i},{4.0 + 0.1 * i},done\n" for i in range(1, 5)))
    (an / "passrates.csv").write_text("level,label,claim,n,passed,rate,low,high,failed\n"
                                      "point,nominal,mission,4,3,0.75,0.3006,0.9544,0\n"
                                      "point,nominal,final_sphere,4,4,1.0,0.5101,1.0,0\n")
    (an / "margins.csv").write_text("point,claim,unit,n,min,p05,median,p95,max\n"
                                    "nominal,final_sphere,m,4,0.25,0.26,0.4,0.5,0.52\n")
    (an / "indices.csv").write_text("metric,factor,statistic,value\n")
    (an / "figures.json").write_text("[]")


def write_stale_bench(root):
    """A benchmark file written long ago for other parameter tables: the report must flag it."""
    import os
    b = root / "bench"
    b.mkdir(parents=True, exist_ok=True)
    path = b / "scenario.json"
    path.write_text(json.dumps({"rtf_full": 30.0, "cost_ratio": 4.0, "simulated_time": 120.0, "completed": True,
                                "command": "python -m study bench --only scenario", "parameters_sha256": "0" * 64,
                                "split_seconds": {"solver": 1.0, "agents": 3.0, "recording": 0.5}}))
    os.utime(path, (946684800, 946684800))          # 2000-01-01: older than every source file
    return path


def use_reports(monkeypatch, root):
    """Point every reports path of study.paths at ``root`` (the report reads them at call time)."""
    monkeypatch.setattr(paths, "REPORTS_DIR", root)
    for name, sub in (("PAPER_DIR", "paper"), ("FIGURES_DIR", "figures"), ("BENCH_DIR", "bench"),
                      ("STUDIES_DIR", "studies"), ("STEPCHECK_DIR", "stepcheck"), ("REPORT_PDF", "report.pdf")):
        monkeypatch.setattr(paths, name, root / sub)


@pytest.fixture(scope="session")
def stored(tmp_path_factory, params):
    root = tmp_path_factory.mktemp("reports")
    metrics = write_paper_run(root, params)
    write_fake_study(root)
    write_grid_study(root)
    write_seeds_study(root)
    write_stale_bench(root)
    return root, metrics


@pytest.fixture(scope="session")
def built(stored):
    root, metrics = stored
    mp = pytest.MonkeyPatch()
    try:
        use_reports(mp, root)
        pdf = report_mod.build(verbose=False)
    finally:
        mp.undo()
    from pypdf import PdfReader
    reader = PdfReader(pdf)
    pages = [pg.extract_text() for pg in reader.pages]
    return pdf, reader, pages, metrics


def _flat(text: str) -> str:
    """The text with its line breaks as spaces; a line break at a zero-width space (where a long
    identifier may break, after '_', '.', '/' or ':') joins the two halves again."""
    import re
    text = text.replace("\u200b\n", "").replace("\u200b", "")
    text = re.sub(r"([_/])\n(?=\w)", r"\1", text)     # fpdf2 drops the zero-width space where it breaks
    return " ".join(text.split())


@pytest.mark.slow
def test_report_has_sections_tables_and_figure_captions(built):
    pdf, reader, pages, metrics = built
    assert pdf.name == "report.pdf" and pdf.is_file()
    text = _flat("\n".join(pages))
    for title in ("Verdict", "Scoreboard", "Contents", "The claims of sec. 4.1", "Departures from the paper",
                  "Scenario and model", "Figures of the paper, reproduced", "Diagnostic figures",
                  "Robustness and studies", "Limitations", "Performance", "Appendix A. Tables 1-8",
                  "Appendix B. Assumed and sourced values", "Appendix C. Provenance", "Appendix D. Index"):
        assert title in text, f"section '{title}' missing from the report text"
    for n in range(1, 9):
        assert f"Table {n}:" in text, f"heading 'Table {n}' missing"
    for n in (5, 6, 7, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27, 28):
        assert f"Fig. {n}. " in text, f"caption of Fig. {n} missing"
    # provenance: one line on page 1, in full in Appendix C, from the stored run
    pv = metrics["provenance"]
    first = _flat(pages[0])
    assert f"package {pv['package_version']}" in first and f"Exudyn {pv['exudyn_version']}" in first, first
    assert str(pv["parameters_sha256"])[:12] in first, "page 1 lacks the parameter digest"
    for key in ("package_version", "exudyn_version", "parameters_sha256"):
        assert str(pv[key]) in text, f"the report lacks {key} = {pv[key]}"
    assert "2026-12-15 06:00 UTC" in text, "the date must be the one stored with the run"
    # the fake study: its question and the answer with numbers
    assert "Which gain moves the arrival time most?" in text
    assert "For arrival_time, the factors by mu_star: k_s 12.5, k_O 0.75." in text
    # the bookmarks (outline)
    titles = []

    def walk(items):
        for it in items:
            if isinstance(it, list):
                walk(it)
            else:
                titles.append(it.title)
    walk(reader.outline)
    assert any(t.startswith("Table 4:") for t in titles) and "Fig. 28" in titles, titles
    # nothing internal printed: no issue tags, no notes files, no absolute build paths
    for word in ("issue [", "devices.md", str(root_of(pdf)), "/work/"):
        assert word not in text, f"internal word or path {word!r} in the report"
    # captions in words: no mathtext or ASCII markup ('V^swarm', '$V^{swarm}$')
    import re
    captions = re.findall(r"Fig\. \d+\. [^.]+\.", text)
    assert len(captions) >= 14, captions
    assert not [c for c in captions if "^" in c or "$" in c], [c for c in captions if "^" in c or "$" in c]


def root_of(pdf):
    return pdf.parent


@pytest.mark.slow
def test_page_one_has_the_verdict_and_the_scoreboard(built, params):
    pdf, reader, pages, metrics = built
    first = _flat(pages[0])
    assert "Verdict" in first and "Scoreboard" in first, first[:400]
    rows = claims.evaluate(metrics, params)
    n_pass = sum(r.passed is True for r in rows)
    assert f"{n_pass} of the {len(rows)} checked quantities of the sec. 4.1 claims hold" in first, first[:600]
    # every scoreboard row on page 1: its value and its threshold with the unit
    for r in rows:
        assert report_mod.claim_value_text(r) in first, f"page 1 lacks the value of '{r.metric}'"
        assert report_mod.threshold_text(r) in first, f"page 1 lacks the threshold of '{r.metric}'"
    tight = report_mod.tightest([r for r in rows if r.passed is True])
    assert tight and "tightest" in first, "the tightest rows must be flagged on page 1"
    assert "Departures from the paper that matter" in first and "Provenance:" in first
    assert "Key figure." in first


@pytest.mark.slow
def test_every_claim_threshold_is_printed_with_its_unit(built, params):
    pdf, reader, pages, metrics = built
    text = _flat("\n".join(pages))
    units = ("m", "N", "rad", "m/s²", "m or rad", "(ratio)")
    for r in claims.evaluate(metrics, params):
        cell = report_mod.threshold_text(r)
        assert any(cell.endswith(" " + u) for u in units), f"threshold of '{r.metric}' has no unit: {cell!r}"
        assert cell in text, f"threshold {cell!r} of '{r.metric}' not in the report"


@pytest.mark.slow
def test_the_departures_section_names_each_departure_with_the_tables_values(built, params):
    pdf, reader, pages, metrics = built
    text = _flat("\n".join(pages))
    k = next(i for i, pg in enumerate(pages) if "Departures from the paper" in pg and i > 0 and "Contents" not in pg)
    section = _flat("\n".join(pages[k:k + 2]))
    for d in report_mod.DEPARTURES:
        assert d.title in section, f"departure '{d.title}' missing from the departures section"
        assert _flat(report_mod.departure_package_text(d)) in text, f"the package's choice for '{d.title}'"
    # the numbers come from the tables
    assert f"h = {params.simulation.step:g} s" in section
    from study.parameters.schedule import Schedule, n_vehicles_of
    frame = Schedule(params.network, n_vehicles_of(params), params.control.dt).frame
    assert f"every {frame:.3g} s at {params.network.bit_rate:g} bit/s" in section, \
        f"the exchange departure must give the schedule's frame, {frame:.3g} s"


@pytest.mark.slow
def test_a_stale_input_is_dated_and_flagged(built):
    pdf, reader, pages, metrics = built
    text = _flat("\n".join(pages))
    assert "2000-01-01 00:00 UTC" in text, "the stale benchmark's date is not printed"
    assert "python -m study bench --only scenario" in text, "the command that made it is not printed"
    k = text.index("benchmark scenario")
    assert "STALE" in text[k:k + 600] and "parameter tables changed" in text[k:k + 600], text[k:k + 600]
    assert "stored input(s) are older than the tables or code they describe" in _flat(pages[0])


@pytest.mark.slow
def test_each_stored_study_answers_with_every_factor_named(built):
    pdf, reader, pages, metrics = built
    text = _flat("\n".join(pages))
    k = text.rindex("Study grid (quick tier)")         # the section, not its line in the contents
    part = text[k:k + 4000]
    answer = part[part.index("Answer:"):]
    # the limit for every level of the other factor, the one outside the tested range said so
    assert "layer = False: from speed = 0.4 m/s" in answer, answer
    assert "layer = True: above the tested range (not below at any speed up to 0.4 m/s)" in answer, answer
    # every factor named with the mean at each level, levels sorted by value (0.1, 0.2, 0.4)
    assert "speed: 0.95 at 0.1 m/s, 0.7 at 0.2 m/s, 0.5 at 0.4 m/s" in answer, answer
    assert "layer: 0.6 at false, 0.833 at true" in answer, answer


@pytest.mark.slow
def test_bookmarks_and_contents_point_at_their_pages_and_tables_repeat_headings(built):
    pdf, reader, pages, metrics = built
    top = [it for it in reader.outline if not isinstance(it, list)]
    assert len(top) >= 8, [it.title for it in top]
    contents = _flat(next(pg for pg in pages if "Contents" in pg))
    for it in top:
        k = reader.get_destination_page_number(it)
        # a numbered section title is on the page its bookmark points at ...
        assert _flat(it.title) in _flat(pages[k]), f"bookmark '{it.title}' points at page {k + 1}"
        # ... and the contents list it with that page number
        assert f"{_flat(it.title)} {k + 1}" in contents, f"contents entry of '{it.title}' lacks page {k + 1}"
    # a table continued on the next page repeats its heading row (thrusters.csv has 64 rows)
    heading = "symbol value unit status source or reason"
    continued = [k for k, pg in enumerate(pages) if _flat(pg).split("I-AUVs", 1)[-1].strip().startswith(heading)]
    assert continued, "no page starts with a repeated table heading"


@pytest.mark.slow
def test_claims_table_has_every_claim_with_a_value(built, params):
    pdf, reader, pages, metrics = built
    text = _flat("\n".join(pages))
    rows = claims.evaluate(metrics, params)
    assert {r.group for r in rows} == {c.group for c in claims.CLAIMS}
    for r in rows:
        assert r.value is not None, f"claim '{r.claim}' has no value on the stored run"
        assert _flat(r.claim) in text, f"claim '{r.claim}' not in the report"
        cell = report_mod.claim_value_text(r)
        assert cell in text, f"value '{cell}' of claim '{r.claim}' not in the report"
    assert "not stored" not in text
    # identifiers in table cells break only where the report lets them (after '_'), never inside a word
    assert "max over pairs of max_inter_vehicle_distance_deviation" in text, "a metric name broken in its cell"


@pytest.mark.slow
def test_page_count_within_bounds_and_a_second_build_gives_the_same_text(built, stored, monkeypatch, tmp_path):
    pdf, reader, pages, metrics = built
    assert PAGE_BOUNDS[0] <= len(pages) <= PAGE_BOUNDS[1], f"{len(pages)} pages, expected {PAGE_BOUNDS}"
    root, _ = stored
    use_reports(monkeypatch, root)
    again = report_mod.build(tmp_path / "again.pdf", verbose=False)
    from pypdf import PdfReader
    assert [pg.extract_text() for pg in PdfReader(again).pages] == pages, "same inputs, different text"


def test_missing_paper_run_exits_2_names_it_and_writes_nothing(tmp_path, monkeypatch, capsys):
    from study import cli
    use_reports(monkeypatch, tmp_path)
    assert cli.main(["report"]) == 2
    err = capsys.readouterr().err
    assert "paper/metrics.json" in err and "paper/timeseries.csv" in err, err
    assert "make reproduce" in err, err
    assert not (tmp_path / "report.pdf").exists(), "no PDF may be written from missing inputs"
    assert not list(tmp_path.glob("*.tmp")), "no temporary file left behind"


def test_unreadable_metrics_is_reported_as_missing(tmp_path, monkeypatch):
    use_reports(monkeypatch, tmp_path)
    (tmp_path / "paper").mkdir()
    (tmp_path / "paper" / "metrics.json").write_text("{not json")
    (tmp_path / "paper" / "timeseries.csv").write_text("t\n0\n")
    with pytest.raises(report_mod.ReportInputError) as e:
        report_mod.build(verbose=False)
    text = str(e.value)
    assert "metrics.json (unreadable" in text and "timeseries.csv (unreadable" in text, text


def test_model_counts_give_34_dof_for_four_vehicles(params):
    c = report_mod.model_counts(params, 4)
    # tests/test_model.py checks 34 on the assembled Exudyn system (ComputeSystemDegreeOfFreedom)
    assert c["dof"] == 34 and c["dof_check"] == 34, c
    assert c["bodies"] == 33 and c["coordinates"] == 231 and c["constraints"] == 197, c


def test_solver_description_matches_the_settings_the_model_uses(params):
    import exudyn as exu
    from mbs_models.system import Model
    stub = types.SimpleNamespace(parameters=params, step=0.0)
    s = Model.simulation_settings(stub, 1.0)
    assert s.linearSolver.solverType == exu.LinearSolverType.EigenSparse
    assert "EigenSparse" in report_mod.SOLVER["linear_solver"]
    assert s.timeIntegration.newton.useModifiedNewton is True
    assert "modified Newton" in report_mod.SOLVER["newton"]
    assert s.timeIntegration.generalizedAlpha.spectralRadius == pytest.approx(params.simulation.spectral_radius)
    assert stub.step == params.simulation.step


def test_table4_rates_and_functions_come_from_the_package(params):
    rows = report_mod.table4_rows(params)
    assert [r[0] for r in rows] == ["I", "II", "III", "IV"]
    # the rates are read from the tables, not typed: the control period and the exchange period
    assert f"dt = {params.control.dt:g} s" in rows[0][5] and "exchange_period" in rows[0][5]
    assert "usbl_period" in rows[1][5] and "gd_period" in rows[1][5]


def test_study_findings_name_most_and_least_influential_factor():
    ind = [{"metric": "m", "factor": "a", "statistic": "ST", "value": "0.1"},
           {"metric": "m", "factor": "b", "statistic": "ST", "value": "0.7"},
           {"metric": "m", "factor": "c", "statistic": "ST", "value": "nan"},
           {"metric": "m", "factor": "a", "statistic": "S1", "value": "0.9"}]
    (s,) = report_mod.study_findings(ind)
    assert s == "For m, b is the most influential factor (ST = 0.7) and a the least (ST = 0.1)."
    assert np.isnan(float(ind[2]["value"]))


@pytest.mark.slow
def test_sigterm_during_the_report_exits_130_keeps_the_earlier_pdf_and_no_temporary_folder(
        stored, tmp_path, monkeypatch, capsys):
    import os
    import signal
    import tempfile
    import time
    from study import cli
    root, _metrics = stored
    use_reports(monkeypatch, root)
    scratch = tmp_path / "tmp"
    scratch.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(scratch))       # where the report draws its figures
    out = tmp_path / "out" / "report.pdf"
    out.parent.mkdir()
    out.write_bytes(b"the earlier report\n")
    real = report_mod._studies_section

    def terminated(*args, **kwargs):                               # SIGTERM half-way through the build
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(1.0)
        return real(*args, **kwargs)

    monkeypatch.setattr(report_mod, "_studies_section", terminated)
    code = cli.main(["report", "--output", str(out)])
    err = capsys.readouterr().err
    assert code == 130, f"exit {code}: {err}"
    assert "terminated by SIGTERM" in err and "Traceback" not in err, err
    assert out.read_bytes() == b"the earlier report\n", "SIGTERM changed the earlier report"
    assert sorted(p.name for p in out.parent.iterdir()) == ["report.pdf"], "a temporary PDF was left"
    assert list(scratch.iterdir()) == [], f"temporary folders left: {list(scratch.iterdir())}"


@pytest.mark.slow
def test_the_report_pdf_follows_the_umask(built):
    """An ordinary file (0644 under umask 022), not the 0600 of the temporary file it was written as."""
    import stat
    from study.outputs import current_umask
    pdf = built[0]
    mode = stat.S_IMODE(pdf.stat().st_mode)
    assert mode == 0o666 & ~current_umask(), f"{pdf.name} has mode {mode:04o} under umask {current_umask():04o}"


def test_the_units_studies_print_are_those_the_metrics_carry(stored):
    """study.analysis.metrics.METRIC_UNITS (the units on the study figures' axes) against metrics.json, and a
    unit for every metric a shipped study asks for."""
    from study.analysis.metrics import METRIC_UNITS, metric_unit
    from study.sweeps.spec import available_studies, load_study
    _root, metrics = stored
    written = {k: v["unit"] for k, v in metrics.items() if k != "provenance"}
    wrong = {k: (written.get(k), u) for k, u in METRIC_UNITS.items() if k in written and written[k] != u}
    assert not wrong, f"METRIC_UNITS differs from the units metrics.json carries: {wrong}"
    for name in available_studies():
        spec = load_study(name, check_targets=False)
        if spec.scenario:
            missing = [m for m in spec.metrics if not metric_unit(m)]
            assert not missing, f"study {name}: no unit known for {missing} (add them to METRIC_UNITS)"


def test_a_departure_is_measured_from_the_departures_study_seed_by_seed():
    """The departures study's base row (factors left empty: one at a time) against the row with the
    sonar at the paper's side, same seed: claims passing, the failing claim named, both metric values."""
    import math
    import pandas as pd
    from pathlib import Path
    from study.analysis.claims import CLAIMS
    nan = math.nan
    groups = [c.group for c in CLAIMS]

    def row(scan, feed, clearance, failing=()):
        r = {"seed": 2015, "status": "done", "sonar_scan_period": scan, "weight_feedforward": feed,
             "min_hull_obstacle_clearance": clearance, "estimation_error.obstacle_vectors.rms": 0.9,
             "mission_passed": float(not failing)}
        r.update({f"pass_{g}": 0.0 if g in failing else 1.0 for g in groups})
        return r

    df = pd.DataFrame([row(nan, nan, 0.22), row(0.0, nan, 0.213, failing=("final_sphere",)), row(nan, 0.0, 3.9)])
    summary = {"factors": [{"name": "sonar_scan_period", "paper": 7.2}, {"name": "weight_feedforward", "paper": 1.0}]}
    study = report_mod.StudyData(name="departures_quick", folder=Path("."), summary=summary, results=df)
    data = types.SimpleNamespace(studies=[study])
    text = report_mod._departures_study_effect("sonar", data)
    n = len(groups)
    assert f"{n} of {n} claims against {n - 1} of {n} claims" in text, text
    assert report_mod.CLAIM_SHORT["final_sphere"] in text, f"the failing claim is not named: {text}"
    assert "hull clearance 0.22 against 0.213 m" in text, text
    assert "3.9" not in text, f"the feed-forward case leaked into the sonar's effect: {text}"
