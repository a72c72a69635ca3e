"""Network profiles: the paper scenario on another acoustic channel (``params/network_profiles/NAME.csv``).

A profile is a complete network table (same schema as ``params/network.csv``) that replaces the
default one; everything else stays as shipped. ``lowrate`` runs the channel at 500 bit/s with the
paper's upper Delta T of 10 s and G_d every 20 s (every choice is stated in its rows).

``python -m study.profiles lowrate [--duration S]`` prints the schedule, runs the paper scenario on
the profile and writes ``reports/paper_NAME/`` (``metrics.json``, ``timeseries.csv``,
``network_log.csv``).
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import sys

from study.network import SCHEMA, NetworkParameters, Schedule, channel_summary, n_vehicles_of
from study.parameters import ParameterError, load_parameters, read_symbol_table
from study.paths import NETWORK_PROFILES_DIR, REPORTS_DIR


def load_profile(name: str, parameters=None):
    """The shipped parameters with the network table of profile ``name`` (checked as at load)."""
    p = load_parameters() if parameters is None else parameters
    path = NETWORK_PROFILES_DIR / f"{name}.csv"
    if not path.is_file():
        available = sorted(x.stem for x in NETWORK_PROFILES_DIR.glob("*.csv"))
        raise ParameterError(path, None, f"no such network profile; available: {available}")
    try:
        net = NetworkParameters.from_values(read_symbol_table(path, SCHEMA))
        Schedule(net, n_vehicles_of(p), p.control.dt)
    except ParameterError as exc:
        raise ParameterError(path, exc.row, exc.message, symbol=exc.symbol) from None
    return dataclasses.replace(p, network=net)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m study.profiles", description=__doc__.split("\n")[0])
    ap.add_argument("name")
    ap.add_argument("--duration", type=float, default=None)
    args = ap.parse_args(argv)
    try:
        p = load_profile(args.name)
    except ParameterError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print("\n".join(channel_summary(p)))
    from study import metrics as metrics_mod
    from study.runner import run_scenario
    r = run_scenario("paper", parameters=p, duration=args.duration, progress=True)
    out = REPORTS_DIR / f"paper_{args.name}"
    tmp = out.with_name(out.name + ".partial")
    tmp.mkdir(parents=True, exist_ok=True)
    r.timeseries.to_csv(tmp / "timeseries.csv", index=False)
    r.network_log.to_csv(tmp / "network_log.csv", index=False)
    m = metrics_mod.compute(r.timeseries, r.scenario, p, r.network_log)
    m["network_profile"] = args.name
    m["collisions"] = int((r.network_log.event == "collision").sum())
    m["failure"] = r.failure
    (tmp / "metrics.json").write_text(json.dumps(m, indent=2) + "\n")
    import shutil
    if out.exists():
        shutil.rmtree(out)
    tmp.rename(out)
    print(f"{'completed' if r.failure is None else 'FAILED: ' + r.failure}; collisions {m['collisions']}; {out}")
    return 0 if r.failure is None else 1


if __name__ == "__main__":
    sys.exit(main())
