"""Command line: ``python -m study <command>``.

Commands
--------
params     validate the parameter tables and print a summary
bench      speed benchmark of the core model (writes reports/bench/core.json)
run        run a named scenario and store its time series (reports/runs/NAME/)
reproduce  the main job: a scenario end to end (default 'paper'): time series, metrics.json, figures
"""
from __future__ import annotations

import argparse
import sys


def print_derived(p) -> None:
    """Print the quantities the model derives from the tables (never typed into params/)."""
    from mbs_models.system import displaced_volumes
    from mbs_models.thrusters import max_pure_wrench
    rho, g = p.environment.rho_w, p.environment.g
    vol = displaced_volumes(p)
    w_obj = p.object_mass.weight_in_water(rho, g)
    up = max_pure_wrench(p.thrusters.H, p.thrusters.max_thrust, [0, 0, -1, 0, 0, 0])
    print("derived:")
    print(f"  vehicle displaced volume      {vol['vehicle']:.4f} m^3 (trim ratio {p.vehicle_mass.trim_ratio:g} incl. arm)")
    print(f"  arm displaced volume          {vol['links'].sum():.4f} m^3, arm weight in water "
          f"{(7 * p.arm.m_l - rho * vol['links'].sum()) * g:.1f} N")
    print(f"  object weight in water        {w_obj:.1f} N (mass {p.object_mass.mass:g} kg, volume {p.object_mass.volume:g} m^3)")
    print(f"  heave thrust per vehicle      {up:.1f} N; swarm of 4: {4 * up:.0f} N = {4 * up / w_obj:.1f} x object weight")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m study", description=__doc__.split("\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    sp = sub.add_parser("params", help="validate params/ and print a summary")
    sp.add_argument("--folder", default="params")
    sb = sub.add_parser("bench", help="real-time factors with and without hydrodynamics")
    sb.add_argument("--duration", type=float, default=60.0, help="simulated seconds per run (default 60)")
    su = sub.add_parser("run", help="run a named scenario (params/scenarios/NAME.toml) -> reports/runs/NAME/")
    su.add_argument("--scenario", default="hold")
    su.add_argument("--duration", type=float, default=None, help="override the scenario's duration [s]")
    sr = sub.add_parser("reproduce", help="run a scenario end to end: time series, metrics, figures (default: paper)")
    sr.add_argument("--scenario", default="paper")
    sr.add_argument("--duration", type=float, default=None, help="override the scenario's duration [s]")
    sr.add_argument("--no-figures", action="store_true", help="skip figures and animation")
    args = parser.parse_args(argv)

    from study.parameters import ParameterError, load_parameters
    from study.scenario import ScenarioError
    try:
        if args.command == "params":
            p = load_parameters(args.folder)
            print(f"parameters in '{p.folder}' are valid ({len(p.files)} files, sha256 {p.digest()[:12]})")
            print_derived(p)
        elif args.command == "bench":
            from study import bench
            bench.run(duration=args.duration)
        elif args.command == "run":
            from study import runner
            runner.run_and_write(args.scenario, duration=args.duration)
        elif args.command == "reproduce":
            from study import reproduce
            reproduce.reproduce(args.scenario, figures=not args.no_figures, duration=args.duration)
    except ParameterError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except ScenarioError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0
