"""Network profiles: the paper scenario on another acoustic channel (``params/network_profiles/NAME.csv``).

A profile is a complete network table (same schema as ``params/network.csv``) that replaces the
default one; everything else stays as shipped. ``lowrate`` runs the channel at 500 bit/s with the
paper's upper Delta T of 10 s and G_d every 20 s (every choice is stated in its rows).

``python -m study.analysis.profiles lowrate [--params FOLDER] [--duration S]`` prints the schedule, runs the
paper scenario on the profile and writes ``reports/profiles/NAME[-<d>s]/`` (``metrics.json``,
``timeseries.csv``, ``network_log.csv``, ``summary.json``) atomically through
:class:`study.outputs.AtomicOutputs`, never over ``reports/paper/``. Exit status as for
``python -m study`` (:mod:`study.exits`).
"""
from __future__ import annotations

import argparse
import dataclasses
import sys

from study.parameters.network import SCHEMA, NetworkParameters
from study.parameters.schedule import Schedule, n_vehicles_of
from study.world.channel import channel_summary
from study.parameters import ParameterError, load_parameters, read_symbol_table
from study.paths import NETWORK_PROFILES_DIR, profile_dir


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


def build_parser() -> argparse.ArgumentParser:
    from study.cli import add_duration_option, add_params_option
    from study.exits import EXIT_CODES_HELP
    ap = argparse.ArgumentParser(prog="python -m study.analysis.profiles", description=__doc__.split("\n")[0],
                                 epilog=EXIT_CODES_HELP)
    ap.add_argument("name", help="network profile (params/network_profiles/NAME.csv)")
    add_params_option(ap)
    add_duration_option(ap, None, "simulated time instead of the paper scenario's; results then go to "
                        "reports/profiles/NAME-<d>s/")
    ap.set_defaults(func=_cmd_profile)
    return ap


def _cmd_profile(args) -> int:
    """Run the paper scenario on profile ``args.name`` and write ``reports/profiles/NAME[-<d>s]/`` atomically."""
    from study import exits
    from study.analysis import metrics as metrics_mod
    from study.cli import load_common
    from study.outputs import AtomicOutputs, write_json
    from study.world.runner import run_into
    from study.world.scenario import load_scenario
    base, _ = load_common(args)
    p = load_profile(args.name, base)
    sc = load_scenario("paper")
    duration = args.duration
    if duration is not None and abs(float(duration) - sc.duration) < 1e-9:
        duration = None
    target = profile_dir(args.name, duration)
    print("\n".join(channel_summary(p)))
    print(f"scenario 'paper' on network profile '{args.name}'; "
          f"{sc.duration if duration is None else duration:g} s simulated -> {target}")
    with AtomicOutputs(target) as out:
        r, summary = run_into(out, sc, p, duration, lambda res: {
            "network_profile": args.name,
            "collisions": int((res.network_log.event == "collision").sum())})
        out.stage = "computing the metrics"
        m = metrics_mod.compute(r.timeseries, r.scenario, r.parameters, r.network_log)
        m["network_profile"] = args.name
        m["collisions"] = summary["collisions"]
        write_json(out.path / "metrics.json", m)
        out.commit(summary)
    print(f"  completed; collisions {summary['collisions']}; files in {target}")
    return exits.EXIT_OK


def main(argv=None) -> int:
    """Exit status as for ``python -m study`` (0 completed, 1 failed, 2 bad input, 130 interrupted)."""
    from study import exits
    from study.cli import _dispatch
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as exc:
        return int(exc.code or 0)
    try:
        with exits.sigint_guard():
            return _dispatch(args)
    except KeyboardInterrupt:
        print("\ninterrupted by Ctrl-C", file=sys.stderr)
        return exits.EXIT_INTERRUPTED


if __name__ == "__main__":
    sys.exit(main())
