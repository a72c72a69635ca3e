"""Network profiles: the paper scenario on another acoustic channel (``params/network_profiles/NAME.csv``).

A profile is a complete network table (same schema as ``params/network.csv``) that replaces the
default one; everything else stays as shipped. ``lowrate`` runs the channel at 500 bit/s with the
paper's upper Delta T of 10 s and G_d every 20 s (every choice is stated in its rows).

``python -m study profile lowrate [--params FOLDER] [--duration S]`` prints the schedule, runs the
paper scenario on the profile and writes ``reports/profiles/NAME[-<d>s]/`` (``metrics.json``,
``timeseries.csv``, ``network_log.csv``, ``summary.json``) atomically through
:class:`study.outputs.AtomicOutputs`, never over ``reports/paper/``. Exit status as for
``python -m study`` (:mod:`study.exits`).
"""
from __future__ import annotations

import dataclasses

from study.parameters.network import SCHEMA, TABLE_FILE, NetworkParameters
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
        net = NetworkParameters.from_values(read_symbol_table(path, SCHEMA, ranges_of=TABLE_FILE))
        Schedule(net, n_vehicles_of(p), p.control.dt, drift_sigma=p.sensors.clock_drift_sigma)
    except ParameterError as exc:
        raise ParameterError(path, exc.row, exc.message, symbol=exc.symbol) from None
    return dataclasses.replace(p, network=net)


def run(name: str, parameters=None, duration: float | None = None) -> dict:
    """Run the paper scenario on profile ``name`` and write ``reports/profiles/NAME[-<d>s]/`` atomically;
    returns the run's summary. ``parameters``: the base tables (default the shipped ones)."""
    from study.analysis import metrics as metrics_mod
    from study.outputs import AtomicOutputs, write_json
    from study.world.runner import run_into
    from study.world.scenario import load_scenario
    p = load_profile(name, parameters)
    sc = load_scenario("paper")
    if duration is not None and abs(float(duration) - sc.duration) < 1e-9:
        duration = None
    target = profile_dir(name, duration)
    print("\n".join(channel_summary(p)))
    print(f"scenario 'paper' on network profile '{name}'; "
          f"{sc.duration if duration is None else duration:g} s simulated -> {target}")
    with AtomicOutputs(target) as out:
        r, summary = run_into(out, sc, p, duration, lambda res: {
            "network_profile": name,
            "collisions": int((res.network_log.event == "collision").sum())})
        out.stage = "computing the metrics"
        m = metrics_mod.compute(r.timeseries, r.scenario, r.parameters, r.network_log)
        from study.jobs.reproduce import claims_entry
        m["claims"] = claims_entry(m, r.parameters)
        m["network_profile"] = name
        m["collisions"] = summary["collisions"]
        write_json(out.path / "metrics.json", m)
        out.commit(summary)
    print(f"  completed; collisions {summary['collisions']}; files in {target}")
    return summary
