"""Case inputs as overrides of the base tables and of the scenario, validated like file rows.

``load_parameters(folder, overrides)`` and ``load_scenario(name_or_path, overrides)`` are the
signatures of the [robust] branch. Until it lands on main, this module provides local equivalents
that run the overrides through the *same* validation code as the files (the table reader
``_read_table`` with its units, sources and range rules, the cross-checks, the scenario loader),
without copying the parameter folder. Once [robust] is on main, :func:`_native` finds the
``overrides`` argument and the local fall-backs are no longer used (drop them then).

Parameter overrides map ``("file.csv", "symbol") -> value`` with the value in the file's unit
(angles given in 'pi rad' stay in units of pi). Scenario overrides map dotted TOML key paths
(``"trajectory.speed"``) to values.
"""
from __future__ import annotations

import csv
import importlib
import inspect
import io
import math
import tempfile
import tomllib
from dataclasses import replace
from pathlib import Path

from study.parameters import tables as _pm
from study.world import scenario as _sc


def _native(fn) -> bool:
    return "overrides" in inspect.signature(fn).parameters


def table_files() -> dict[str, set]:
    """Every parameter table file and its symbols (the targets a factor may name)."""
    return _pm.table_symbols()


def _format(value) -> str:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise _pm.ParameterError("overrides", None, f"value {value!r} is not a number")
    if isinstance(value, int):
        return str(value)
    if not math.isfinite(value):
        return repr(value)          # rejected by the reader with its own message
    return repr(float(value))


def _patch_csv(path: Path, raw: bytes, symbol: str, value) -> bytes:
    text = raw.decode("utf-8-sig")
    rows = list(csv.reader(io.StringIO(text, newline="")))
    header = [h.strip() for h in rows[0]]
    isym, ival = header.index("symbol"), header.index("value")
    hit = False
    for r in rows[1:]:
        if len(r) > isym and r[isym].strip() == symbol:
            r[ival] = _format(value)
            hit = True
    if not hit:
        raise _pm.ParameterError(path, symbol, "override of a symbol that is not in the table")
    buf = io.StringIO(newline="")
    csv.writer(buf, lineterminator="\n").writerows(rows)
    return buf.getvalue().encode("utf-8")


def _check_targets(overrides, files) -> None:
    for (file, symbol) in overrides:
        if file not in files:
            raise _pm.ParameterError(file, None, f"override of an unknown table; expected one of {sorted(files)}")
        if symbol not in files[file]:
            raise _pm.ParameterError(file, symbol, f"override of an unknown symbol; expected one of {sorted(files[file])}")


def load_parameters(folder="params", overrides=None):
    """Base tables of ``folder`` plus ``overrides`` {(file, symbol): value}, validated like file rows."""
    if not overrides:
        return _pm.load_parameters(folder)
    if _native(_pm.load_parameters):                       # [robust] landed: use its implementation
        return _pm.load_parameters(folder, overrides=dict(overrides))
    _check_targets(overrides, table_files())
    return _load_patched(folder, dict(overrides))


def _load_patched(folder, overrides):
    """Local fall-back: the body of ``study.parameters.load_parameters`` reading patched bytes."""
    root = _pm._resolve(folder)
    by_file: dict[str, dict] = {}
    for (file, symbol), value in overrides.items():
        by_file.setdefault(file, {})[symbol] = value

    def read(path: Path) -> bytes:
        data = path.read_bytes()
        for symbol, value in by_file.get(path.name, {}).items():
            data = _patch_csv(path, data, symbol, value)
        return data

    errs = _pm._Collector()
    raw, values, rows, paths = {}, {}, {}, {}
    for name, schema in _pm.SCHEMA.items():
        path = root / schema.file
        paths[name] = path
        try:
            data = read(path)
        except FileNotFoundError:
            errs.add(path, None, "missing file")
            values[name], rows[name] = {}, {}
            continue
        raw[schema.file] = data
        values[name], rows[name] = _pm._read_table(path, data, schema, errs)
    overrides_h = ()
    opath = root / _pm.OVERRIDE_FILE
    if opath.is_file():
        data = opath.read_bytes()
        raw[_pm.OVERRIDE_FILE] = data
        overrides_h = _pm._read_overrides(opath, data, errs)
    extra_values = {}
    for name, module, _cls in _pm._EXTRA_TABLES:
        mod = importlib.import_module(module)
        schema = _pm._TableSchema(mod.TABLE_FILE, None, {k: _pm._Spec(u, r) for k, (u, r) in mod.SCHEMA.items()})
        path = root / schema.file
        try:
            data = read(path)
        except FileNotFoundError:
            errs.add(path, None, "missing file")
            continue
        raw[schema.file] = data
        extra_values[name], _ = _pm._read_table(path, data, schema, errs)
    derived = _pm._cross_check(values, rows, paths, errs)
    errs.raise_if_any()
    extra = {name: getattr(importlib.import_module(module), cls).from_values(extra_values[name])
             for name, module, cls in _pm._EXTRA_TABLES}
    tables = _pm._assemble(values, derived)
    return _pm.Parameters(**tables, **extra, hydro_overrides=overrides_h, folder=root,
                          files=tuple(sorted(raw)), _digest=_pm._digest(raw))


# ----------------------------------------------------------------------------------- scenario
def _set_dotted(doc: dict, key: str, value, file) -> None:
    parts = key.split(".")
    node = doc
    for k, part in enumerate(parts[:-1]):
        if part.isdigit() and isinstance(node, list):
            idx = int(part)
            if idx >= len(node):
                raise _sc.ScenarioError(f"{file}: override '{key}': index {idx} out of range")
            node = node[idx]
            continue
        nxt = node.get(part) if isinstance(node, dict) else None
        if not isinstance(nxt, (dict, list)):
            raise _sc.ScenarioError(f"{file}: override '{key}': '{'.'.join(parts[:k + 1])}' is not a table of the scenario")
        node = nxt
    if isinstance(node, list):
        node[int(parts[-1])] = value
    else:
        node[parts[-1]] = value


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v) if not isinstance(v, float) or math.isfinite(v) else ("nan" if math.isnan(v) else ("inf" if v > 0 else "-inf"))
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f'"{k}" = {_toml_value(x)}' for k, x in v.items()) + "}"
    raise TypeError(f"cannot write {v!r} as TOML")


def dump_toml(doc: dict) -> str:
    """Small TOML writer for scenario documents (values, tables, arrays of tables)."""
    lines, tables, arrays = [], [], []
    for k, v in doc.items():
        if isinstance(v, dict):
            tables.append((k, v))
        elif isinstance(v, list) and v and all(isinstance(x, dict) for x in v):
            arrays.append((k, v))
        else:
            lines.append(f'"{k}" = {_toml_value(v)}')
    for k, v in tables:
        lines.append(f'["{k}"]')
        lines += [f'"{kk}" = {_toml_value(vv)}' for kk, vv in v.items()]
    for k, items in arrays:
        for item in items:
            lines.append(f'[["{k}"]]')
            lines += [f'"{kk}" = {_toml_value(vv)}' for kk, vv in item.items()]
    return "\n".join(lines) + "\n"


def load_scenario(name_or_path, overrides=None):
    """Scenario ``name_or_path`` with dotted-key ``overrides``, validated by the scenario loader."""
    if not overrides:
        return _sc.load_scenario(name_or_path)
    if _native(_sc.load_scenario):
        return _sc.load_scenario(name_or_path, overrides=dict(overrides))
    base = _sc.load_scenario(name_or_path)              # the file itself is valid
    doc = tomllib.loads(base.path.read_text())
    for key, value in overrides.items():
        _set_dotted(doc, key, value, base.path)
    with tempfile.TemporaryDirectory(prefix="iauv-scenario-") as tmp:
        path = Path(tmp) / base.path.name
        path.write_text(dump_toml(doc))
        try:
            sc = _sc.load_scenario(path)
        except _sc.ScenarioError as exc:
            raise _sc.ScenarioError(str(exc).replace(str(path), f"{base.path} (with overrides {dict(overrides)})")) from None
    return replace(sc, path=base.path)
