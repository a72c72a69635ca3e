"""Study definitions: ``params/studies/<name>.toml``, their schema and validation.

Schema (every key is checked; an unknown key at any depth is an error)::

    name = "smoke"                  # must equal the file name
    question = "..."                # what the study answers, one sentence
    scenario = "paper"              # a scenario of params/scenarios/ ...
    # function = "ishigami"         # ... or a registered function f(**inputs) -> {metric: value}
                                    # (study.sweeps.functions: the engine's test functions or an entry point)
    duration = 20.0                 # optional, scenario studies: shortens the scenario [s] (at least one
                                    # control period, at most the scenarios' MAX_DURATION_S)
    metrics = ["min_hull_obstacle_clearance", "estimation_error.world_position.rms"]
    seeds = [1, 2, 3]               # optional: Monte Carlo seeds (scenario seed if absent; then no factor
                                    # or [fixed] key may set the seed)
    expected_wall_time_s = 90       # on this 2-core machine, with 2 workers
    wall_time_note = "..."          # optional: how the estimate was obtained
    keep_timeseries = false         # optional: store each case's time series (cases/KEY/timeseries.parquet)
                                    # for `python -m study replay`; off by default to save space

    [quick]                         # optional (every shipped study has one): the quick tier (`sweep NAME --quick`, `make all`),
    expected_wall_time_s = 120      # a small version that answers the same question roughly; on this
    wall_time_note = "..."          # 2-core machine with 2 workers; optional note as above
    duration = 60.0                 # optional: replaces 'duration' (scenario studies)
    seeds = [1]                     # optional: replaces 'seeds'
    n = 2                           # optional: replaces 'design.n'
    values = {speed = [0.1, 0.4]}   # optional: replaces the listed factors' 'values' (a factor with values)

    [fixed]                         # optional: scenario keys set in every case (dotted, quoted)
    "trajectory.end" = [20.0, 0.0, 20.0]

    [design]
    kind = "oat"                    # oat | grid | lhs | sobol | morris | saltelli | optuna | montecarlo
                                    # (montecarlo: the grid of the factors' values, none for one point,
                                    # over every seed; analysed by the claims' pass rates)
    n = 8                           # lhs/sobol: samples; morris: trajectories r; saltelli: base N;
                                    # optuna: trials; oat: levels per factor when a factor has a range
    levels = 4                      # morris only
    seed = 1                        # sampler seed
    # optuna only: objective = {"final_distance_to_gd" = 1.0, "control_effort" = 0.01} (weights, minimised)
    #              constraints = [{metric = "...", min = 0.5}, {metric = "...", max = 0.05}]

    [limit]                         # optional: from which level of factor 'along' does 'metric' fall below
    metric = "min_hull_obstacle_clearance"  # 'below'? (the other numeric factors at their paper values)
    below = 0.5
    along = "speed"

    [[factors]]                                   # a factor another study defines: its block, as written there
    from = "gains"                                # (only these two keys)
    name = "R"

    [[factors]]
    name = "k_O"                                  # column name in the results
    target = "table3_vehicle_environment.csv:k_O" # a table row "file.csv:symbol", "scenario:dotted.key"
                                                  # or, for a function study, "arg:name"
    low = 5.0                                     # a range (low, high) ...
    high = 40.0
    # values = [5.0, 10.0, 20.0]                  # ... or a list of values (numbers, booleans, strings;
                                                  # for an array-of-tables key of the scenario, such as
                                                  # "scenario:faults", arrays of tables: [[], [{kind = ...}]])
    scale = false                                 # true: values multiply the base value of every target
    also = ["table1_vehicle_vehicle.csv:R2"]      # further targets set with the same value (or scaled)
    tie = {"table1_vehicle_vehicle.csv:R2" = 2.0} # further targets set to value * coefficient
    unit = "N m^2"
    paper = 10.0                                  # the paper's value, marked on figures
    log = false                                   # sample the range uniformly in log10

The loader checks types and ranges, that every target exists (table file and symbol, or a key of
the scenario file, or an argument of the function), that no two factors (or a factor and
``[fixed]``) set the same target, that table rows get numbers (not booleans or strings) and a
function's arguments values of their annotated type, that every override it generates for the
design's corner values is accepted by the parameter and scenario validation, and that the design's
number of cases is below the engine's hard limit (:mod:`study.sweeps.size`), all before anything
is sampled or run. The name is a plain identifier: it names the results folder.
"""
from __future__ import annotations

import math
import tomllib
from pathlib import Path

import re

from study import paths
from study.sweeps import cases, functions, size
from study.sweeps.definition import DESIGNS, Design, Factor, StudyError, StudySpec  # noqa: F401 (public names)

#: A study's name: it becomes the folder reports/studies/NAME/.
NAME_PATTERN = re.compile(r"[A-Za-z][A-Za-z0-9_]*")


def study_path(name: str) -> Path:
    return paths.STUDY_DEFS_DIR / f"{name}.toml"


def available_studies() -> list[str]:
    return sorted(p.stem for p in paths.STUDY_DEFS_DIR.glob("*.toml"))


def _is_num(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _is_tables(v) -> bool:
    """An array of tables (a list of TOML tables, possibly empty): one value of an array-of-tables key."""
    return isinstance(v, list) and all(isinstance(x, dict) for x in v)


def _unknown(d: dict, known, file, where):
    bad = sorted(set(d) - set(known))
    if bad:
        raise StudyError(f"{file}: unknown key(s) {[where + k for k in bad]}; expected {sorted(known)}")


def _factor(i, d, file) -> Factor:
    where = f"factors[{i}]."
    if not isinstance(d, dict):
        raise StudyError(f"{file}: 'factors[{i}]' must be a table")
    _unknown(d, ("name", "target", "low", "high", "values", "scale", "also", "tie", "unit", "paper", "log"), file, where)
    name, target = d.get("name"), d.get("target")
    if not isinstance(name, str) or not name.isidentifier():
        raise StudyError(f"{file}: '{where}name' must be an identifier-like string, got {name!r}")
    if not isinstance(target, str) or ":" not in target:
        raise StudyError(f"{file}: '{where}target' must be 'file.csv:symbol', 'scenario:key.path' or 'arg:name', got {target!r}")
    has_range = "low" in d or "high" in d
    if has_range == ("values" in d):
        raise StudyError(f"{file}: '{where}' needs either 'low' and 'high' or 'values', not both or neither")
    low = high = values = None
    log = d.get("log", False)
    if not isinstance(log, bool):
        raise StudyError(f"{file}: '{where}log' must be true or false, got {log!r}")
    if has_range:
        low, high = d.get("low"), d.get("high")
        if not (_is_num(low) and _is_num(high)) or not low < high:
            raise StudyError(f"{file}: '{where}low' and '{where}high' must be finite numbers with low < high, got {low!r}, {high!r}")
        if log and low <= 0:
            raise StudyError(f"{file}: '{where}low' must be > 0 with log = true, got {low!r}")
        low, high = float(low), float(high)
    else:
        values = d["values"]
        tables = isinstance(values, list) and bool(values) and all(_is_tables(v) for v in values)
        if tables and not (isinstance(target, str) and target.startswith("scenario:")):
            raise StudyError(f"{file}: '{where}values' are arrays of tables, which only a scenario key of "
                             f"that kind takes (e.g. 'scenario:faults'), not {target!r}")
        if not isinstance(values, list) or not values or not (tables or all(
                _is_num(v) or isinstance(v, (bool, str)) for v in values)):
            raise StudyError(f"{file}: '{where}values' must be a non-empty list of numbers, booleans or strings "
                             f"(or of arrays of tables for a scenario key such as 'scenario:faults'), got {values!r}")
        kinds = {"bool" if isinstance(v, bool) else "str" if isinstance(v, str) else "tables" if isinstance(v, list)
                 else "number" for v in values}
        if len(kinds) > 1:
            raise StudyError(f"{file}: '{where}values' mixes {sorted(kinds)}: give values of one type, got {values!r}")
        import json
        if len({json.dumps(v, sort_keys=True) if tables else float(v) if _is_num(v) else v
                for v in values}) != len(values):
            # 1 and 1.0 are one value: the same override, the same case key
            raise StudyError(f"{file}: '{where}values' holds repeated values {values!r}")
        values = tuple(values)
    scale = d.get("scale", False)
    if not isinstance(scale, bool):
        raise StudyError(f"{file}: '{where}scale' must be true or false, got {scale!r}")
    also = d.get("also", [])
    if not isinstance(also, list) or not all(isinstance(t, str) and ":" in t for t in also):
        raise StudyError(f"{file}: '{where}also' must be a list of targets, got {also!r}")
    tie = d.get("tie", {})
    if not isinstance(tie, dict) or not all(_is_num(v) for v in tie.values()):
        raise StudyError(f"{file}: '{where}tie' must be a table target = coefficient, got {tie!r}")
    unit = d.get("unit", "")
    if not isinstance(unit, str):
        raise StudyError(f"{file}: '{where}unit' must be a string, got {unit!r}")
    paper = d.get("paper")
    if paper is not None and not (_is_num(paper) or isinstance(paper, (bool, str))):
        raise StudyError(f"{file}: '{where}paper' must be a number, boolean or string, got {paper!r}")
    return Factor(name, target, low, high, values, scale, tuple(also), tuple((k, float(v)) for k, v in tie.items()),
                  unit, paper, log)


def _design(d, file, n_factors) -> Design:
    if not isinstance(d, dict):
        raise StudyError(f"{file}: missing table [design]")
    _unknown(d, ("kind", "n", "levels", "seed", "objective", "constraints"), file, "design.")
    kind = d.get("kind")
    if kind not in DESIGNS:
        raise StudyError(f"{file}: 'design.kind' must be one of {list(DESIGNS)}, got {kind!r}")
    n = d.get("n")
    if kind in ("lhs", "sobol", "morris", "saltelli", "optuna") and n is None:
        raise StudyError(f"{file}: 'design.n' is required for design '{kind}'")
    if n is not None and (not isinstance(n, int) or isinstance(n, bool) or n < 1):
        raise StudyError(f"{file}: 'design.n' must be a positive integer, got {n!r}")
    if kind == "sobol" or kind == "saltelli":
        if n is not None and n & (n - 1):
            raise StudyError(f"{file}: 'design.n' must be a power of 2 for design '{kind}' (balance of the Sobol sequence), got {n}")
    levels = d.get("levels", 4)
    if not isinstance(levels, int) or isinstance(levels, bool) or levels < 2 or levels % 2:
        raise StudyError(f"{file}: 'design.levels' must be an even integer >= 2, got {levels!r}")
    seed = d.get("seed", 1)
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
        raise StudyError(f"{file}: 'design.seed' must be a non-negative integer, got {seed!r}")
    objective, constraints = d.get("objective", {}), d.get("constraints", [])
    if kind == "optuna":
        if not isinstance(objective, dict) or not objective or not all(_is_num(v) for v in objective.values()):
            raise StudyError(f"{file}: 'design.objective' must be a table metric = weight for design 'optuna', got {objective!r}")
        if not isinstance(constraints, list):
            raise StudyError(f"{file}: 'design.constraints' must be a list of tables, got {constraints!r}")
        cons = []
        for k, c in enumerate(constraints):
            if not isinstance(c, dict):
                raise StudyError(f"{file}: 'design.constraints[{k}]' must be a table")
            _unknown(c, ("metric", "min", "max"), file, f"design.constraints[{k}].")
            if not isinstance(c.get("metric"), str) or len(set(c) & {"min", "max"}) != 1 \
                    or not _is_num(c.get("min", c.get("max"))):
                raise StudyError(f"{file}: 'design.constraints[{k}]' needs a 'metric' and one number 'min' or 'max', got {c!r}")
            bound = "min" if "min" in c else "max"
            cons.append((c["metric"], bound, float(c[bound])))
        constraints = tuple(cons)
        objective = tuple((k, float(v)) for k, v in objective.items())
    elif objective or constraints:
        raise StudyError(f"{file}: 'design.objective' and 'design.constraints' belong to design 'optuna' only")
    else:
        objective, constraints = (), ()
    if kind in ("morris", "saltelli") and n_factors < 2:
        raise StudyError(f"{file}: design '{kind}' needs at least 2 factors with a range")
    return Design(kind, n, levels, seed, objective, constraints)


def _limit(d, file, metrics, factors) -> dict | None:
    """``[limit]``: the level of factor ``along`` from which ``metric`` falls below ``below`` (the analysis
    reports it with every other numeric factor at its paper value, one answer per value of the others)."""
    if d is None:
        return None
    if not isinstance(d, dict):
        raise StudyError(f"{file}: '[limit]' must be a table (metric, below, along), got {d!r}")
    _unknown(d, ("metric", "below", "along"), file, "limit.")
    if d.get("metric") not in metrics:
        raise StudyError(f"{file}: 'limit.metric' must be one of 'metrics' {list(metrics)}, got {d.get('metric')!r}")
    if not _is_num(d.get("below")):
        raise StudyError(f"{file}: 'limit.below' must be a number, got {d.get('below')!r}")
    along = {f.name: f for f in factors}.get(d.get("along"))
    if along is None or along.is_range or not all(_is_num(v) for v in along.values):
        raise StudyError(f"{file}: 'limit.along' must name a factor with a list of numeric values, got {d.get('along')!r}")
    return {"metric": d["metric"], "below": float(d["below"]), "along": along.name}


def _shared_factor(i: int, d, file) -> dict:
    """A factor written ``{from = "STUDY", name = "NAME"}`` is the block of factor NAME of study STUDY
    (``params/studies/STUDY.toml``), copied as written there: one definition of a factor's range, unit and
    paper value for studies that share it (e.g. the Sobol stage of a Morris screening)."""
    if not isinstance(d, dict) or "from" not in d:
        return d
    where = f"{file}: 'factors[{i}]'"
    if set(d) != {"from", "name"}:
        raise StudyError(f"{where}: a shared factor has exactly the keys 'from' (a study name) and 'name', "
                         f"got {sorted(d)}")
    src = study_path(str(d["from"])) if isinstance(d["from"], str) else None
    if src is None or not src.is_file():
        raise StudyError(f"{where}: 'from' = {d['from']!r} is not a study; available: {available_studies()}")
    try:
        other = tomllib.loads(src.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise StudyError(f"{where}: study {src} is not valid TOML ({exc})") from None
    blocks = [f for f in other.get("factors", []) if isinstance(f, dict) and f.get("name") == d["name"]]
    names = [f.get("name") for f in other.get("factors", []) if isinstance(f, dict)]
    if not blocks:
        raise StudyError(f"{where}: study {d['from']!r} has no factor {d['name']!r}; its factors: {names}")
    if "from" in blocks[0]:
        raise StudyError(f"{where}: factor {d['name']!r} of {d['from']!r} is itself shared; name its own study")
    return dict(blocks[0])


#: The keys of a study's ``[quick]`` table (the quick tier).
QUICK_KEYS = ("expected_wall_time_s", "wall_time_note", "duration", "seeds", "n", "values")
#: Suffix of the quick tier's results folder: ``reports/studies/NAME_quick/``.
QUICK_SUFFIX = "_quick"


def _quick_doc(doc: dict, path: Path) -> dict:
    """The study file with its ``[quick]`` table applied: the quick tier as a study of its own.

    The table replaces the whole-study keys it names (``duration``, ``seeds``, ``design.n``, the ``values``
    of listed factors, the expected wall time); everything else (question, metrics, design kind, factors'
    targets and units) is the full study's, so the quick tier answers the same question on fewer or shorter
    cases. The result is validated exactly as a study file is.
    """
    q = doc.get("quick")
    if not isinstance(q, dict):
        raise StudyError(f"{path}: no quick tier: add a table [quick] with at least 'expected_wall_time_s' "
                         f"(optional {list(QUICK_KEYS[1:])})")
    _unknown(q, QUICK_KEYS, path, "quick.")
    if "expected_wall_time_s" not in q:
        raise StudyError(f"{path}: 'quick.expected_wall_time_s' is required (the quick tier's wall time on this "
                         "2-core machine with 2 workers)")
    out = {k: v for k, v in doc.items() if k != "quick"}
    out["name"] = f"{doc.get('name')}{QUICK_SUFFIX}"
    for key in ("expected_wall_time_s", "wall_time_note", "duration", "seeds"):
        if key in q:
            out[key] = q[key]
    if "n" in q:
        if not isinstance(doc.get("design"), dict):
            raise StudyError(f"{path}: 'quick.n' needs a [design] table")
        out["design"] = dict(doc["design"], n=q["n"])
    if "values" in q:
        vals = q["values"]
        if not isinstance(vals, dict) or not vals:
            raise StudyError(f"{path}: 'quick.values' must be a table factor = [values], got {vals!r}")
        facs = [dict(f) for f in doc.get("factors", [])]
        by_name = {f.get("name"): f for f in facs}
        for name, v in vals.items():
            f = by_name.get(name)
            if f is None or "values" not in f:
                raise StudyError(f"{path}: 'quick.values.{name}' must name a factor given by 'values'; those are "
                                 f"{[n for n, g in by_name.items() if 'values' in g]}")
            f["values"] = v
        out["factors"] = facs
    return out


def load_study(name_or_path, check_targets: bool = True, quick: bool = False) -> StudySpec:
    """Load and validate a study by name (``params/studies/<name>.toml``) or path; raises :class:`StudyError`.

    The file's ``[quick]`` table is validated on every load (by building the quick tier as well); with
    ``quick`` true the quick tier is returned: the study named ``NAME_quick`` (its own results folder)."""
    path = Path(name_or_path)
    if path.suffix != ".toml":
        path = study_path(str(name_or_path))
    if not path.is_file():
        raise StudyError(f"{path}: no such study; available: {available_studies()}")
    try:
        doc = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise StudyError(f"{path}: not valid TOML ({exc})") from None
    _unknown(doc, ("name", "question", "scenario", "function", "duration", "metrics", "seeds",
                   "expected_wall_time_s", "wall_time_note", "design", "factors", "fixed", "limit", "keep_timeseries",
                   "quick"), path, "")
    if quick:
        return _build(_quick_doc(doc, path), path, check_targets, name_check=f"{path.stem}{QUICK_SUFFIX}")
    spec = _build(doc, path, check_targets, name_check=path.stem)
    if "quick" not in doc:
        return spec
    try:
        _build(_quick_doc(doc, path), path, check_targets, name_check=f"{path.stem}{QUICK_SUFFIX}")
    except StudyError as exc:
        msg = str(exc)
        raise StudyError(msg if "quick" in msg else f"{msg} (in the quick tier, [quick])") from None
    return spec


def _build(doc: dict, path: Path, check_targets: bool, name_check: str) -> StudySpec:
    """Validate one study document (the file, or its quick tier) and build its :class:`StudySpec`."""
    if not isinstance(doc.get("name"), str) or not NAME_PATTERN.fullmatch(doc["name"]):
        raise StudyError(f"{path}: 'name' must be a plain identifier ([A-Za-z][A-Za-z0-9_]*, it names the results "
                         f"folder), got {doc.get('name')!r}")
    if doc.get("name") != name_check:
        raise StudyError(f"{path}: 'name' must equal the file name {path.stem!r}, got {doc.get('name')!r}")
    question = doc.get("question")
    if not isinstance(question, str) or not question.strip():
        raise StudyError(f"{path}: 'question' must be a non-empty string")
    scenario, function = doc.get("scenario"), doc.get("function")
    if (scenario is None) == (function is None):
        raise StudyError(f"{path}: give exactly one of 'scenario' (a scenario name) or 'function' (a registered "
                         "study function)")
    if scenario is not None and not isinstance(scenario, str):
        raise StudyError(f"{path}: 'scenario' must be a scenario name, got {scenario!r}")
    if function is not None:
        functions.resolve(function, path)
    duration = doc.get("duration")
    if duration is not None:
        _check_duration(duration, function, path)
    metrics = doc.get("metrics")
    if not isinstance(metrics, list) or not metrics or not all(isinstance(m, str) and m for m in metrics) \
            or len(set(metrics)) != len(metrics):
        raise StudyError(f"{path}: 'metrics' must be a non-empty list of distinct metric names, got {metrics!r}")
    seeds = doc.get("seeds")
    if seeds is not None and (not isinstance(seeds, list) or not seeds or not all(
            isinstance(s, int) and not isinstance(s, bool) and s >= 0 for s in seeds) or len(set(seeds)) != len(seeds)):
        raise StudyError(f"{path}: 'seeds' must be a non-empty list of distinct non-negative integers, got {seeds!r}")
    ewt = doc.get("expected_wall_time_s")
    if not _is_num(ewt) or ewt <= 0:
        raise StudyError(f"{path}: 'expected_wall_time_s' must be a number > 0 (on this 2-core machine), got {ewt!r}")
    note = doc.get("wall_time_note", "")
    if not isinstance(note, str):
        raise StudyError(f"{path}: 'wall_time_note' must be a string")
    raw_factors = doc.get("factors")
    montecarlo = isinstance(doc.get("design"), dict) and doc["design"].get("kind") == "montecarlo"
    if montecarlo and raw_factors is None:
        raw_factors = []                  # one scenario over many seeds: a design of one point
    if not isinstance(raw_factors, list) or (not raw_factors and not montecarlo):
        raise StudyError(f"{path}: at least one [[factors]] table is required")
    raw_factors = [_shared_factor(i, f, path) for i, f in enumerate(raw_factors)]
    factors = tuple(_factor(i, f, path) for i, f in enumerate(raw_factors))
    names = [f.name for f in factors]
    if len(set(names)) != len(names):
        raise StudyError(f"{path}: factor names must be distinct, got {names}")
    design = _design(doc.get("design"), path, sum(f.is_range for f in factors))
    if design.kind in ("lhs", "sobol", "morris", "saltelli", "optuna"):
        listed = [f.name for f in factors if not f.is_range and design.kind != "optuna"]
        if listed:
            raise StudyError(f"{path}: design '{design.kind}' samples ranges; factor(s) {listed} give 'values' "
                             "(use low/high, or an 'oat'/'grid' design)")
    fixed = doc.get("fixed", {})
    if not isinstance(fixed, dict) or (fixed and function is not None):
        raise StudyError(f"{path}: '[fixed]' must be a table of scenario keys (scenario studies only), got {fixed!r}")
    for k, v in fixed.items():
        if isinstance(v, dict):
            raise StudyError(f"{path}: 'fixed.{k}': write dotted keys in quotes (\"trajectory.end\" = ...), not sub-tables")
    if design.kind == "optuna":
        need = [m for m, _ in design.objective] + [m for m, _, _ in design.constraints]
        missing = [m for m in need if m not in metrics]
        if missing:
            raise StudyError(f"{path}: 'metrics' must list the objective and constraint metrics {missing}")
    _check_targets_once(factors, fixed, seeds, path)
    limit = _limit(doc.get("limit"), path, metrics, factors)
    keep = doc.get("keep_timeseries", False)
    if not isinstance(keep, bool) or (keep and function is not None):
        raise StudyError(f"{path}: 'keep_timeseries' must be true or false (scenario studies only), got {keep!r}")
    if design.kind == "montecarlo":
        if function is not None or not seeds or len(seeds) < 2:
            raise StudyError(f"{path}: design 'montecarlo' runs a scenario over 'seeds': give a scenario and at "
                             f"least 2 seeds, got {seeds!r}")
        ranged = [f.name for f in factors if f.is_range]
        if ranged:
            raise StudyError(f"{path}: design 'montecarlo' crosses the factors' values; factor(s) {ranged} give "
                             "a range (give 'values')")
    spec = StudySpec(name_check, question.strip(), scenario, function, float(duration) if duration else None,
                     tuple(metrics), tuple(seeds) if seeds else None, float(ewt), note, design, factors, path,
                     fixed=dict(fixed), limit=limit, keep_timeseries=keep, raw=doc)
    size.check_hard(spec)
    if check_targets:
        cases.check_spec(spec)
    return spec


def _check_duration(duration, function, path) -> None:
    """``duration``: scenario studies only, at least one control period (a shorter run has no control
    step and every case fails) and at most the longest scenario the runner accepts."""
    from study.world.scenario import MAX_DURATION_S
    if function is not None:
        raise StudyError(f"{path}: 'duration' belongs to scenario studies; a function study has no simulated time")
    if not _is_num(duration):
        raise StudyError(f"{path}: 'duration' must be a number of seconds, got {duration!r}")
    from study.parameters import load_parameters
    dt = load_parameters().control.dt
    if not dt <= duration <= MAX_DURATION_S:
        raise StudyError(f"{path}: 'duration' must be between one control period ({dt:g} s, control.csv: dt) and "
                         f"{MAX_DURATION_S:g} s, got {duration!r}")


def _check_targets_once(factors, fixed, seeds, path) -> None:
    """Each target set by one factor only (or by [fixed] only), and the seed by one thing only."""
    owner = {f"scenario:{k}": "[fixed]" for k in fixed}
    for i, f in enumerate(factors):
        for t, _ in f.targets():
            if t in owner:
                raise StudyError(f"{path}: 'factors[{i}]' ({f.name}) sets target {t!r}, which {owner[t]} sets "
                                 "already: one of them would silently overwrite the other")
            owner[t] = f"factors ({f.name})"
    if seeds:
        for t in ("scenario:seed", "arg:seed"):
            if t in owner:
                raise StudyError(f"{path}: 'seeds' is given, and {owner[t]} sets {t!r} too: the seeds would "
                                 "overwrite it; give the seeds in one place")
