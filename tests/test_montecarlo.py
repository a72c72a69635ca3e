"""Monte Carlo over seeds: the claims' verdicts of a run, their pass rates with Wilson intervals, the study files."""
from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest

from study.analysis.claims import CLAIMS, margin, verdicts, wilson_interval
from study.parameters import load_parameters
from study.sweeps.definition import StudyError
from study.sweeps.montecarlo import analyze_montecarlo, kind_label, point_label
from study.sweeps.spec import load_study
from study.sweeps.store import claim_columns


def test_wilson_interval_against_hand_values():
    # 7 of 10 at 95 %: p = 0.7, z = 1.959964; centre (p + z^2/2n) / (1 + z^2/n) = 0.64455, half width
    # z sqrt(p (1 - p) / n + z^2 / 4n^2) / (1 + z^2/n) = 0.24766 -> 0.3968 .. 0.8922 (worked by hand)
    lo, hi = wilson_interval(7, 10)
    assert lo == pytest.approx(0.3968, abs=1e-4) and hi == pytest.approx(0.8922, abs=1e-4)
    # every one of 32 passes: the interval still leaves about 11 % below: z^2 / (n + z^2) = 0.1072
    lo, hi = wilson_interval(32, 32)
    assert hi == pytest.approx(1.0) and lo == pytest.approx(1 - 3.8415 / (32 + 3.8415), abs=1e-4)
    lo, hi = wilson_interval(0, 8)
    assert lo == pytest.approx(0.0, abs=1e-12) and hi == pytest.approx(3.8415 / (8 + 3.8415), abs=1e-4)
    assert all(math.isnan(x) for x in wilson_interval(0, 0))


def test_margin_is_positive_on_the_passing_side():
    assert margin(3.0, "<=", 5.0) == 2.0 and margin(6.0, "<", 5.0) == -1.0
    assert margin(0.8, ">", 0.3) == pytest.approx(0.5) and margin(0.1, ">", 0.3) == pytest.approx(-0.2)
    assert margin(0.0, "==", 0.0) == 0.0 and margin(0.2, "==", 0.0) == -0.2
    assert margin(None, "<", 1.0) is None and margin(float("nan"), "<", 1.0) == float("-inf")


def test_verdicts_count_a_claim_only_when_evaluated():
    p = load_parameters()
    R = float(p.vehicle_vehicle.R)
    m = {"final_distance_to_gd": {"value": [R - 1.0, R - 0.5], "unit": "m"}}
    v = verdicts(m, p)
    assert v["n_evaluated"] == 1 and v["n_passed"] == 1 and v["passed"] is True
    assert v["claims"]["final_sphere"]["margin"] == pytest.approx(0.5)
    assert v["claims"]["formation"]["passed"] is None
    m["final_distance_to_gd"]["value"] = [R + 0.25]
    v = verdicts(m, p)
    assert v["passed"] is False and v["claims"]["final_sphere"]["margin"] == pytest.approx(-0.25)
    cols = claim_columns(v)
    assert cols["mission_passed"] == 0.0 and cols["pass_final_sphere"] == 0.0
    assert math.isnan(cols["pass_formation"]) and cols["margin_final_sphere"] == pytest.approx(-0.25)


def test_shipped_monte_carlo_studies_and_their_quick_tiers():
    seeds = load_study("seeds")
    assert seeds.design.kind == "montecarlo" and len(seeds.seeds) >= 32 and seeds.factors == ()
    q = seeds.raw["quick"]
    assert set(q["seeds"]) < set(seeds.seeds) and q["expected_wall_time_s"] < seeds.expected_wall_time_s
    faults = load_study("faults")
    (f,) = faults.factors
    assert f.target == "scenario:faults" and len(faults.seeds) == 8 and [] in f.values
    kinds = {}
    for v in f.values:
        for x in v:
            kinds.setdefault((x["kind"], x.get("mode")), set()).add(x["start"])
    from study.world.scenario import FAULT_KINDS
    assert {k for k, _ in kinds} == set(FAULT_KINDS), "every fault kind is in the study"
    assert all(2 <= len(onsets) <= 3 for onsets in kinds.values()), kinds


def _study(tmp_path, body):
    path = tmp_path / "mc.toml"
    path.write_text('name = "mc"\nquestion = "q"\nscenario = "paper"\nmetrics = ["final_distance_to_gd"]\n'
                    'expected_wall_time_s = 10\n' + body)
    return path


def test_montecarlo_study_file_is_checked(tmp_path):
    with pytest.raises(StudyError, match="at least 2 seeds"):
        load_study(_study(tmp_path, '[design]\nkind = "montecarlo"\n'))
    with pytest.raises(StudyError, match="quick.expected_wall_time_s"):
        load_study(_study(tmp_path, 'seeds = [1, 2]\n[design]\nkind = "montecarlo"\n[quick]\nseeds = [1]\n'))
    with pytest.raises(StudyError, match="arrays of tables"):
        load_study(_study(tmp_path, 'seeds = [1, 2]\n[design]\nkind = "montecarlo"\n[[factors]]\nname = "f"\n'
                                    'target = "sensors.csv:gps_sigma"\nvalues = [[], [{kind = "usbl_outage"}]]\n'))
    with pytest.raises(StudyError, match=r"fault = .*faults\[0\]\.start"):
        load_study(_study(tmp_path, 'seeds = [1, 2]\n[design]\nkind = "montecarlo"\n[[factors]]\nname = "fault"\n'
                                    'target = "scenario:faults"\nvalues = [[], [{kind = "usbl_outage", start = -1.0}]]\n'))


def _record(kind, seed, passed: dict, margins: dict):
    row = {"index": 0 if kind is None else 1, "seed": seed, "status": "done", "case_id": f"{kind}{seed}",
           "fault": json.dumps([] if kind is None else [{"kind": kind, "vehicle": 2, "start": 150.0,
                                                          "duration": "permanent"}])}
    for c in CLAIMS:
        row[f"pass_{c.group}"] = float(passed.get(c.group, True))
        row[f"margin_{c.group}"] = margins.get(c.group, 1.0)
    row["mission_passed"] = float(all(passed.get(c.group, True) for c in CLAIMS))
    return row


def test_pass_rates_and_margins_from_stored_verdicts(tmp_path):
    rows = [_record(None, s, {}, {"final_sphere": 0.5 + 0.01 * s}) for s in range(8)]
    rows += [_record("control_stop", s, {"final_sphere": s < 3}, {"final_sphere": 0.3 - 0.1 * s}) for s in range(8)]
    df = pd.DataFrame(rows)
    summary = {"factors": [{"name": "fault", "values": None}], "metrics": [], "seeds": list(range(8))}
    out_rows, figs, notes = [], [], []
    analyze_montecarlo(df, summary, out_rows, figs, tmp_path, notes, store=None)
    rates = pd.read_csv(tmp_path / "passrates.csv")
    k = rates[(rates.level == "kind") & (rates.label == "control_stop") & (rates.claim == "final_sphere")].iloc[0]
    lo, hi = wilson_interval(3, 8)
    assert (k.n, k.passed) == (8, 3) and k.low == pytest.approx(lo) and k.high == pytest.approx(hi)
    nom = rates[(rates.label == "nominal") & (rates.claim == "mission")].iloc[0]
    assert nom.passed == 8 and nom.rate == 1.0
    marg = pd.read_csv(tmp_path / "margins.csv")
    m = marg[(marg.claim == "final_sphere") & (marg.point.str.startswith("control_stop"))].iloc[0]
    assert m["min"] == pytest.approx(-0.4) and m["max"] == pytest.approx(0.3)
    assert {f["stem"] for f in figs} >= {"passrate_mission", "passrate_claims", "margins", "passrate_table"}
    assert any("breaks 'final_sphere'" in n for n in notes), notes


def test_point_and_kind_labels_name_the_fault():
    f = [{"name": "fault"}]
    row = {"fault": json.dumps([{"kind": "thruster_loss", "vehicle": 2, "thruster": 5, "mode": "stuck",
                                 "start": 150.0, "duration": "permanent"}])}
    assert point_label(row, f) == "thruster_loss v2 T5 stuck @150 s (permanent)"
    assert kind_label(row, f) == "thruster_loss (stuck)"
    assert point_label({"fault": "[]"}, f) == "nominal" == kind_label({"fault": "[]"}, f)
    assert point_label({}, []) == "nominal"
