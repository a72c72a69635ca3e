"""Command line: ``python -m study <command>``.

Commands
--------
params     validate the parameter tables and print a summary
bench      speed benchmark of the core model (writes reports/bench/core.json)
reproduce  the main job; until the paper scenario lands, a short demonstration of the model
"""
from __future__ import annotations

import argparse
import sys


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m study", description=__doc__.split("\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    sp = sub.add_parser("params", help="validate params/ and print a summary")
    sp.add_argument("--folder", default="params")
    sb = sub.add_parser("bench", help="real-time factors with and without hydrodynamics")
    sb.add_argument("--duration", type=float, default=60.0, help="simulated seconds per run (default 60)")
    sr = sub.add_parser("reproduce", help="the main job (for now: a demonstration of the model)")
    sr.add_argument("--duration", type=float, default=20.0)
    args = parser.parse_args(argv)

    from study.parameters import ParameterError, load_parameters
    try:
        if args.command == "params":
            p = load_parameters(args.folder)
            print(f"parameters in '{args.folder}' are valid (sha256 {p.digest()[:12]})")
        elif args.command == "bench":
            from study import bench
            bench.run(duration=args.duration)
        elif args.command == "reproduce":
            from study import demo
            demo.run(duration=args.duration)
    except ParameterError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0
