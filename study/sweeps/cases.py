"""Cases: the inputs of one run (base, overrides, seed, duration), their hash, and the case function.

A case is a plain JSON-able dict, so that it pickles to any worker (Exudyn objects do not pickle:
the model is built inside :func:`run_case`, in the worker). Its key is the SHA-256 of the inputs
that determine its result: the scenario (name and file digest), the parameter tables' digest, the
overrides, the seed and the duration, or the function and its arguments. Changing any table or the
scenario file changes every key, so stale results are never reused.

A case also carries what its numbers depend on beyond its inputs: ``inputs.base`` names the
parameter tables and the scenario file by digest, and ``requires`` the code (a digest of every
source file of the packages) and the versions of Exudyn and NumPy. The worker computes the same
digests from what it has installed and refuses to run a case they do not match (the case is
recorded as failed, ``refused``, with both digests; a later run retries it): a worker with other
tables, another scenario file or another code version can never store numbers under the case's
key. The code version is not part of the key (a changed docstring would otherwise rerun every
study); it is recorded with every case.

:func:`run_case` is the one function every execution mode runs (process pool, Dask), importable
from the package. It never raises for a failure of the case: a diverging run, an invalid override
or an exception are returned as ``status = "failed"`` with their cause.
"""
from __future__ import annotations

import csv
import hashlib
import inspect
import json
import math
import os
import time
import tomllib
import traceback
from pathlib import Path

from study import paths
from study.sweeps import functions
from study.sweeps.definition import StudyError, StudySpec


# ------------------------------------------------------------------------------------- metrics
def scalar(metrics: dict, name: str) -> float:
    """Scalar value of metric ``name`` (dotted path into metrics.json; lists and dicts reduced).

    The top-level name says the reduction: ``min_*`` takes the least of every leaf (the worst
    clearance over obstacles and vehicles), anything else the largest (the worst deviation,
    distance or error). Booleans count as 0/1; a missing or non-finite leaf gives NaN.
    """
    parts = name.split(".")
    node = metrics.get(parts[0])
    if isinstance(node, dict) and "value" in node and "unit" in node:
        node = node["value"]
    for part in parts[1:]:
        if not isinstance(node, dict) or part not in node:
            return float("nan")
        node = node[part]
    leaves = []

    def walk(x):
        if isinstance(x, dict):
            for v in x.values():
                walk(v)
        elif isinstance(x, (list, tuple)):
            for v in x:
                walk(v)
        elif isinstance(x, (bool, int, float)) and x is not None:
            leaves.append(float(x))
    walk(node)
    leaves = [x for x in leaves if math.isfinite(x)]
    if not leaves:
        return float("nan")
    return min(leaves) if parts[0].startswith("min_") else max(leaves)


def missing_metrics(metrics: dict, names) -> list[str]:
    """The names whose dotted path does not exist in ``metrics`` (a misspelt metric, not a NaN value);
    the path is followed as :func:`scalar` follows it."""
    out = []
    for name in names:
        parts = name.split(".")
        if parts[0] not in metrics:
            out.append(name)
            continue
        node = metrics[parts[0]]
        if isinstance(node, dict) and "value" in node and "unit" in node:
            node = node["value"]
        for part in parts[1:]:
            if not isinstance(node, dict) or part not in node:
                out.append(name)
                break
            node = node[part]
    return out


def check_metrics(rec: dict) -> None:
    """Raise :class:`StudyError` if a done case lacks a metric the study asks for: the study file names a
    metric no case produces (checked on the first case that finishes; the message lists what exists)."""
    missing = rec.get("missing_metrics") if rec.get("status") == "done" else None
    if missing:
        avail = rec.get("available_metrics") or []
        more = f", ... ({len(avail)} in all)" if len(avail) > 40 else ""
        raise StudyError(f"'metrics': {missing} not produced by the first finished case ({rec['case_id']}); "
                         f"available: {avail[:40]}{more}")


def metric_names(metrics: dict, depth: int = 2) -> list[str]:
    """Dotted names of a metrics mapping down to ``depth`` levels (what a study may ask for)."""
    out = []

    def walk(node, prefix, level):
        for k, v in node.items():
            name = f"{prefix}{k}"
            out.append(name)
            if isinstance(v, dict) and level < depth and not ("value" in v and "unit" in v):
                walk(v, name + ".", level + 1)
    walk(metrics, "", 1)
    return out


# ------------------------------------------------------------------------------------- targets
def _split(target: str):
    kind, _, rest = target.partition(":")
    return kind, rest


def _base_table_value(file: str, symbol: str, folder=None) -> float:
    path = (folder or paths.PARAMS_DIR) / file
    with open(path, newline="", encoding="utf-8-sig") as fh:
        for row in csv.DictReader(fh):
            if (row.get("symbol") or "").strip() == symbol:
                return float(row["value"])
    raise StudyError(f"{path}: no row '{symbol}'")


def _base_scenario_value(scenario: str, key: str):
    from study.world.scenario import scenario_path
    doc = tomllib.loads(scenario_path(scenario).read_text())
    node = doc
    for part in key.split("."):
        node = node[int(part)] if isinstance(node, list) else node[part]
    return node


def overrides_of(spec: StudySpec, values: dict):
    """(parameter overrides {(file, symbol): v}, scenario overrides {key: v}, function kwargs) of a point."""
    pov, sov, args = {}, {}, {}
    for f in spec.factors:
        v = values.get(f.name)
        if v is None:
            continue
        for target, coeff in f.targets():
            kind, rest = _split(target)
            if kind == "scenario":
                val = v
                if f.scale:
                    val = float(_base_scenario_value(spec.scenario, rest)) * float(v) * coeff
                elif coeff != 1.0:
                    val = float(v) * coeff
                sov[rest] = val
            elif kind == "arg":
                args[rest] = v * coeff if coeff != 1.0 else v
            else:
                file, symbol = kind, rest
                base = _base_table_value(file, symbol) if f.scale else 1.0
                pov[(file, symbol)] = float(v) * base * coeff if f.scale else float(v) * coeff
    return pov, sov, args


def _file_digest(path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


#: The keys of :func:`base_digests` that name the code, not the inputs (``requires``, outside the key).
CODE_KEYS = ("code_sha256", "exudyn_version", "numpy_version")

_CODE = {}


def code_version() -> dict:
    """Digest of the source of the packages this process runs (every ``.py`` of ``study`` and
    ``mbs_models``, by relative path and bytes: the same for a checkout and an installed wheel) and the
    versions of the numerical libraries; computed once per process (what it imported)."""
    if not _CODE:
        import mbs_models
        import numpy
        h = hashlib.sha256()
        for root in (paths.PACKAGE_DIR, Path(mbs_models.__file__).resolve().parent):
            for path in sorted(root.rglob("*.py")):
                if "__pycache__" in path.parts:
                    continue
                data = path.read_bytes()
                rel = f"{root.name}/{path.relative_to(root).as_posix()}"
                h.update(rel.encode() + b"\0" + str(len(data)).encode() + b"\0" + data)
        try:
            import exudyn
            exu = exudyn.__version__
        except ImportError:                              # pragma: no cover
            exu = None
        _CODE.update({"code_sha256": h.hexdigest(), "exudyn_version": exu, "numpy_version": numpy.__version__})
    return dict(_CODE)


def base_digests(spec: StudySpec) -> dict:
    """Digests of the base inputs (parameter tables, scenario file) and of the code, for the cases and
    the provenance."""
    if spec.function:
        return {"function": spec.function, **code_version()}
    from study.parameters import load_parameters
    from study.world.scenario import scenario_path
    return {"parameters_sha256": load_parameters().digest(),
            "scenario_sha256": _file_digest(scenario_path(spec.scenario)), **code_version()}


def refusal(case: dict) -> str | None:
    """Why this process must not run ``case`` (its tables, scenario or code differ from the driver's), or
    None. Checked in the worker before anything simulates."""
    inp, need = case["inputs"], case.get("requires") or {}
    here = code_version()
    problems = []
    labels = {"code_sha256": "code (source digest)", "exudyn_version": "Exudyn version",
              "numpy_version": "NumPy version"}
    for key in CODE_KEYS:
        if key in need and need[key] != here.get(key):
            problems.append(f"{labels[key]} {_short(here.get(key))} here, {_short(need[key])} in the case")
    base = inp.get("base") or {}
    if not inp.get("function"):
        from study.parameters import load_parameters
        from study.world.scenario import scenario_path
        tables = load_parameters().digest()
        if base.get("parameters_sha256") != tables:
            problems.append(f"parameter tables {_short(tables)} here ({paths.PARAMS_DIR}), "
                            f"{_short(base.get('parameters_sha256'))} in the case")
        try:
            scen = _file_digest(scenario_path(inp["scenario"]))
        except OSError:
            scen = "missing"
        if base.get("scenario_sha256") != scen:
            problems.append(f"scenario '{inp['scenario']}' {_short(scen)} here, "
                            f"{_short(base.get('scenario_sha256'))} in the case")
    if not problems:
        return None
    return ("refused: this worker's inputs differ from the case's: " + "; ".join(problems)
            + " (install the driver's package version on every worker)")


def _short(v) -> str:
    return str(v)[:12] if v else str(v)


def make_case(spec: StudySpec, point, seed, digests: dict) -> dict:
    """The JSON-able case of one design point and seed, with its key ``case_id``."""
    pov, sov, args = overrides_of(spec, point.values)
    sov = {**spec.fixed, **sov}
    if spec.scenario and seed is not None:
        sov = {**sov, "seed": int(seed)}
    base = {k: v for k, v in digests.items() if k not in CODE_KEYS}
    inputs = {"scenario": spec.scenario, "function": spec.function, "duration": spec.duration,
              "parameter_overrides": sorted([f, s, v] for (f, s), v in pov.items()),
              "scenario_overrides": sorted([k, v] for k, v in sov.items()),
              "arguments": sorted([k, v] for k, v in args.items()),
              "seed": seed, "base": base}
    key = hashlib.sha256(json.dumps(inputs, sort_keys=True, default=str).encode()).hexdigest()[:20]
    return {"case_id": key, "study": spec.name, "index": point.index, "seed": seed,
            "factors": dict(point.values), "unit": list(point.unit) if point.unit else None,
            "metrics": list(spec.metrics), "inputs": inputs,
            "requires": {k: digests[k] for k in CODE_KEYS if k in digests},
            "keep_timeseries": bool(getattr(spec, "keep_timeseries", False))}   # not an input: not in the key


def cases(spec: StudySpec, pts) -> list[dict]:
    digests = base_digests(spec)
    seeds = list(spec.seeds) if spec.seeds else [None]
    return [make_case(spec, p, s, digests) for p in pts for s in seeds]


# --------------------------------------------------------------------------------- validation
def check_spec(spec: StudySpec) -> None:
    """Every target exists and every corner value passes the input validation (raises StudyError)."""
    from study.parameters import ParameterError
    from study.world.scenario import ScenarioError
    from study.parameters import table_symbols
    file = spec.path
    if spec.function:
        fn = resolve_function(spec.function, file)
        sig = inspect.signature(fn).parameters
        for i, f in enumerate(spec.factors):
            for t, _ in f.targets():
                kind, rest = _split(t)
                if kind != "arg" or rest not in sig:
                    raise StudyError(f"{file}: 'factors[{i}].target' {t!r}: a function study takes 'arg:NAME' "
                                     f"with NAME one of {list(sig)}")
                _check_arg_type(i, f, rest, sig[rest].annotation, file)
        return
    from study.world.scenario import available_scenarios, scenario_path
    if not scenario_path(spec.scenario).is_file():
        raise StudyError(f"{file}: 'scenario' {spec.scenario!r} is not a scenario; available: {available_scenarios()}")
    tables = table_symbols()
    for i, f in enumerate(spec.factors):
        for t, _ in f.targets():
            kind, rest = _split(t)
            if kind == "scenario":
                if f.scale:
                    try:
                        _base_scenario_value(spec.scenario, rest)
                    except (KeyError, IndexError, ValueError, TypeError):
                        raise StudyError(f"{file}: 'factors[{i}]' scales scenario key {rest!r}, which the scenario "
                                         f"file does not set") from None
                continue
            if kind == "arg":
                raise StudyError(f"{file}: 'factors[{i}].target' {t!r}: 'arg:' targets belong to function studies")
            if kind not in tables:
                raise StudyError(f"{file}: 'factors[{i}].target' {t!r}: no parameter table {kind!r}; "
                                 f"expected 'scenario:key' or one of {sorted(tables)}")
            if rest not in tables[kind]:
                raise StudyError(f"{file}: 'factors[{i}].target' {t!r}: {kind} has no symbol {rest!r}; "
                                 f"expected one of {sorted(tables[kind])}")
            if not f.is_range and not all(_is_number(v) for v in f.values):
                raise StudyError(f"{file}: 'factors[{i}].values' {list(f.values)!r}: table row {t!r} takes numbers "
                                 "(not booleans or strings)")
    from study.parameters import load_parameters
    from study.world.scenario import load_scenario
    try:
        load_scenario(spec.scenario, spec.fixed)
    except ScenarioError as exc:
        raise StudyError(f"{file}: '[fixed]' is not admissible: {exc}") from None
    for i, f in enumerate(spec.factors):
        corners = [f.low, f.high] if f.is_range else list(f.values)
        for v in corners:
            pov, sov, _ = overrides_of(spec, {f.name: v})
            sov = {**spec.fixed, **sov}
            try:
                load_parameters("params", pov)
                load_scenario(spec.scenario, sov)
            except (ParameterError, ScenarioError) as exc:
                raise StudyError(f"{file}: 'factors[{i}]' ({f.name} = {v!r}) is not an admissible input: {exc}") from None


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


#: A function argument's annotation -> the test its values must pass (other annotations: anything).
_ARG_TYPES = {"float": (_is_number, "numbers"), "int": (lambda v: _is_number(v) and float(v).is_integer(), "integers"),
              "bool": (lambda v: isinstance(v, bool), "true or false"),
              "str": (lambda v: isinstance(v, str), "strings")}


def _check_arg_type(i, f, arg, annotation, file) -> None:
    text = annotation if isinstance(annotation, str) else getattr(annotation, "__name__", "")
    head = text.split("|")[0].strip()
    if head not in _ARG_TYPES:
        return
    ok, what = _ARG_TYPES[head]
    if f.is_range:
        if head in ("bool", "str"):
            raise StudyError(f"{file}: 'factors[{i}]' gives a range (low, high) for argument {arg!r}, which takes "
                             f"{what}: give 'values'")
        return
    bad = [v for v in f.values if not ok(v)]
    if bad:
        raise StudyError(f"{file}: 'factors[{i}].values' {bad!r}: argument {arg!r} takes {what} (annotated {text})")


def resolve_function(name: str, file=None):
    """The registered study function ``name`` (:mod:`study.sweeps.functions`)."""
    return functions.resolve(name, file)


# ---------------------------------------------------------------------------------- the case
def _one_thread():
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")


def run_case(case: dict) -> dict:
    """Run one case and return its record (never raises for a failure of the case itself)."""
    _one_thread()
    t0 = time.perf_counter()
    rec = {"case_id": case["case_id"], "status": "failed", "failure": None, "metrics": {},
           "simulated_time": None, "worker_pid": os.getpid()}
    inp = case["inputs"]
    try:
        why = refusal(case)
        if why:
            rec.update(failure=why, refused=True, wall_time=time.perf_counter() - t0)
            return rec
        rec["code_sha256"] = code_version()["code_sha256"]
        if inp["function"]:
            fn = resolve_function(inp["function"])
            kwargs = dict((k, v) for k, v in inp["arguments"])
            if "seed" in inspect.signature(fn).parameters and case["seed"] is not None:
                kwargs["seed"] = case["seed"]
            out = fn(**kwargs)
            full = {k: float(v) for k, v in out.items()}
            rec["metrics"] = {m: scalar({k: v for k, v in full.items()}, m) for m in case["metrics"]}
            rec["status"] = "done"
            rec["missing_metrics"] = missing_metrics(full, case["metrics"])
            if rec["missing_metrics"]:
                rec["available_metrics"] = sorted(full)
        else:
            from study.analysis import metrics as metrics_mod
            from study.world.runner import run_scenario
            from study.parameters import load_parameters
            from study.world.scenario import load_scenario
            pov = {(f, s): v for f, s, v in inp["parameter_overrides"]}
            sov = dict((k, v) for k, v in inp["scenario_overrides"])
            p = load_parameters("params", pov)
            sc = load_scenario(inp["scenario"], sov)
            res = run_scenario(sc, parameters=p, duration=inp["duration"])
            rec["simulated_time"] = res.simulated_time
            if case.get("keep_timeseries"):              # written beside the record by the storing process
                rec["timeseries"] = res.timeseries
            rec["health"] = res.health                 # the mission-health block, stored with the case
            if res.failure:
                rec["failure"] = res.failure
            else:
                m = metrics_mod.compute(res.timeseries, sc, res.parameters, res.network_log)
                rec["metrics"] = {name: scalar(m, name) for name in case["metrics"]}
                from study.analysis.claims import verdicts
                rec["claims"] = verdicts(m, res.parameters)      # the mission outcome, counted by the studies
                rec["status"] = "done"
                rec["missing_metrics"] = missing_metrics(m, case["metrics"])
                if rec["missing_metrics"]:
                    rec["available_metrics"] = metric_names(m)
            rec["parameters_sha256"] = p.digest()
    except KeyboardInterrupt:
        raise
    except BaseException as exc:                       # noqa: BLE001 - the cause is the record
        tb = traceback.extract_tb(exc.__traceback__)
        where = f" ({tb[-1].filename.rsplit('/', 1)[-1]}:{tb[-1].lineno})" if tb else ""
        rec["failure"] = f"{type(exc).__name__}: {exc}{where}"
    rec["wall_time"] = time.perf_counter() - t0
    return rec


def run_cases(batch: list) -> list:
    """Run several cheap cases in one task (function studies: less scheduling overhead per case)."""
    return [run_case(c) for c in batch]
