"""Command line: ``python -m study <command>``, or the same commands as the console script ``iauv-coop``.

Commands
--------
params     validate the parameter tables (and optionally a scenario) and print the derived quantities
scenarios  list the scenarios with their one-line descriptions
bench      speed benchmarks: core model and full paper scenario (reports/bench/core.json, scenario.json)
bench-sweeps  throughput of the study engine, 2 workers against 1 (reports/bench/sweeps.json)
run        run a scenario and store its time series (reports/runs/NAME/)
stepcheck  the solver step against h/2 and h/4 on a scenario (writes reports/stepcheck/summary.json)
reproduce  the main job: a scenario end to end (default 'paper'): time series, metrics.json, figures
profile    the paper scenario on a network profile of params/network_profiles/ (reports/profiles/NAME/)
sweep      run (or resume) a study of params/studies/NAME.toml -> reports/studies/NAME/
analyze    indices, figures and findings of a study from its stored results -> reports/studies/NAME/analysis/
report     the PDF report from the stored results (reports/report.pdf); never simulates
replay     the 3-D replay of a stored run (RUN_FOLDER/replay.html, still frames, --mp4 video); never simulates

Common options (one definition, :func:`add_params_option`, :func:`add_scenario_option`,
:func:`add_duration_option`, reused by every command that needs them):

--params FOLDER      parameter folder, relative to the current directory (default: the project's params/)
--scenario NAME|FILE a scenario of params/scenarios/ by name, or a .toml file (relative to the current directory)
--duration SECONDS   simulated time instead of the scenario's (0 < d <= MAX_DURATION_S); the results then
                     go to a folder named after the duration, never over the full run's

A later command adds a function ``_cmd_<name>(args) -> int`` and registers its parser in
:func:`build_parser`; :func:`main` maps the errors of :mod:`study.exits` onto the exit codes.
"""
from __future__ import annotations

import argparse
import math
import os
import sys
from pathlib import Path

from study import exits
from study.exits import EXIT_CODES_HELP


# --------------------------------------------------------------------------- common options
def _duration(text: str) -> float:
    from study.world.scenario import MAX_DURATION_S
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number: expected seconds, 0 < d <= {MAX_DURATION_S:g}")
    if not math.isfinite(value) or not 0 < value <= MAX_DURATION_S:
        raise argparse.ArgumentTypeError(f"{text!r} out of range: expected a finite number of seconds, "
                                         f"0 < d <= {MAX_DURATION_S:g}")
    return value


def add_params_option(parser: argparse.ArgumentParser) -> None:
    """``--params FOLDER``: parameter tables, relative to the current directory."""
    parser.add_argument("--params", metavar="FOLDER", default=None,
                        help="folder of parameter tables, relative to the current directory "
                             "(default: the project's params/)")


def add_scenario_option(parser: argparse.ArgumentParser, default: str | None, what: str = "") -> None:
    """``--scenario NAME|FILE``: a scenario by name (params/scenarios/NAME.toml) or a TOML file."""
    parser.add_argument("--scenario", metavar="NAME|FILE", default=default,
                        help="scenario name from params/scenarios/ (see 'python -m study scenarios') or a "
                             ".toml file relative to the current directory"
                             + (f" (default: {default})" if default else "") + (f"; {what}" if what else ""))


def add_duration_option(parser: argparse.ArgumentParser, default: float | None = None, what: str = "") -> None:
    """``--duration SECONDS``, validated: finite, > 0 and <= :data:`study.world.scenario.MAX_DURATION_S`."""
    from study.world.scenario import MAX_DURATION_S
    parser.add_argument("--duration", metavar="SECONDS", type=_duration, default=default,
                        help=(what or "simulated time instead of the scenario's; results then go to a folder "
                              "named NAME-<d>s, never over the full run's")
                        + f" (0 < d <= {MAX_DURATION_S:g} s)" + (f", default {default:g}" if default else ""))


def params_folder(args) -> Path | None:
    """The ``--params`` folder resolved against the current directory; one error if it is missing."""
    from study.parameters import ParameterError
    if getattr(args, "params", None) is None:
        return None
    folder = Path(args.params).expanduser()
    folder = folder if folder.is_absolute() else Path.cwd() / folder
    if not folder.is_dir():
        raise ParameterError(folder, None, "--params: no such folder; expected a folder holding the "
                             "parameter tables (like the project's params/)")
    return folder


def load_common(args):
    """(parameters, scenario or None) from ``--params`` and ``--scenario``, both validated; the parameters
    carry the scenario's own rows (``[parameters."FILE.csv"]``) when it has any."""
    from study.parameters import load_parameters
    from study.world.scenario import load_scenario
    folder = params_folder(args)
    p = load_parameters() if folder is None else load_parameters(folder)
    name = getattr(args, "scenario", None)
    sc = None
    if name is not None:
        path = Path(name).expanduser()
        if name.endswith(".toml") or "/" in name:
            name = path if path.is_absolute() else Path.cwd() / path
        sc = load_scenario(name)
        if sc.parameters:                    # the scenario's own rows, validated now (before anything runs)
            from study.world.runner import scenario_parameters
            p = scenario_parameters(sc, p)
    return p, sc


# --------------------------------------------------------------------------- commands
def print_derived(p, n_vehicles: int = 4) -> None:
    """Print the quantities the model derives from the tables (never typed into params/), for a model
    of ``n_vehicles`` vehicles (the scenario's, 4 without one)."""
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
    print(f"  object weight in water        {w_obj:.1f} N (mass {p.object_mass.mass:g} kg, volume {p.object_mass.volume:.4g} m^3)")
    n = int(n_vehicles)
    print(f"  heave thrust per vehicle      {up:.1f} N; swarm of {n}: {n * up:.0f} N = {n * up / w_obj:.1f} x object weight")
    from mbs_models.system import fidelity_summary
    for line in fidelity_summary(p, n):
        print("  " + line)
    from mbs_models import build_system
    from study.parameters.integrator import summary_lines
    for line in summary_lines(p, build_system(p, n_vehicles=n)):
        print("  " + line)
    from study.world.channel import channel_summary
    for line in channel_summary(p):
        print(line)


def _cmd_params(args) -> int:
    if args.folder is not None and args.params is None:
        args.params = args.folder
    p, sc = load_common(args)
    print(f"parameters in '{p.folder}' are valid ({len(p.files)} files, sha256 {p.digest()[:12]})")
    print_derived(p, 4 if sc is None else sc.vehicles)
    if sc is not None:
        print(f"scenario '{sc.name}' ({sc.path}) is valid: {sc.description}")
    return exits.EXIT_OK


def _cmd_scenarios(args) -> int:
    from study.world.scenario import ScenarioError, available_scenarios, load_scenario
    names = available_scenarios()
    width = max((len(n) for n in names), default=0)
    bad = 0
    for name in names:
        try:
            sc = load_scenario(name)
            print(f"{name:<{width}}  {sc.duration:6g} s  {sc.description}")
        except ScenarioError as exc:
            bad += 1
            print(f"{name:<{width}}  INVALID: {exc}")
    return exits.EXIT_BAD_INPUT if bad else exits.EXIT_OK


def _cmd_bench(args) -> int:
    from study.jobs import bench
    p, sc = load_common(args)
    scaling = {k: v for k, v in (("scaling_duration", args.scaling_duration),
                                 ("scaling_repeats", args.scaling_repeats)) if v is not None}
    bench.run(duration=args.duration, folder=p.folder, parameters=p, scenario=sc,
              scenario_duration=args.scenario_duration, core=args.only in (None, "core"),
              full=args.only in (None, "scenario"), **scaling)
    return exits.EXIT_OK


def _repeats(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number: expected runs >= 1")
    if value < 1:
        raise argparse.ArgumentTypeError(f"{text!r} too small: expected at least 1 run per vehicle count")
    return value


def _cmd_run(args) -> int:
    from study.world import runner
    p, sc = load_common(args)
    runner.run_and_write(sc, duration=args.duration, parameters=p)
    return exits.EXIT_OK


def _cmd_stepcheck(args) -> int:
    from study.jobs import stepcheck
    p, sc = load_common(args)
    summary = stepcheck.run(sc, step=args.step, duration=args.duration, parameters=p)
    return exits.EXIT_OK if summary["passed"] else exits.EXIT_FAILED


def _step(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number: expected a solver step in s, 0 < h <= 1")
    if not math.isfinite(value) or not 0 < value <= 1.0:
        raise argparse.ArgumentTypeError(f"{text!r} out of range: expected a finite solver step in s, 0 < h <= 1")
    return value


def _cmd_reproduce(args) -> int:
    from study.jobs import reproduce
    p, sc = load_common(args)
    reproduce.reproduce(sc, figures=not args.no_figures, animation=not args.no_figures,
                        duration=args.duration, parameters=p)
    return exits.EXIT_OK


def _cmd_profile(args) -> int:
    from study.jobs import profiles
    p, _ = load_common(args)
    profiles.run(args.name, p, args.duration)
    return exits.EXIT_OK


def _cmd_bench_sweeps(args) -> int:
    from study.jobs import bench_sweeps
    return bench_sweeps.run(args.cases, args.duration)


def _cases(text: str) -> int:
    from study.jobs.bench_sweeps import MIN_CASES
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number: expected cases >= {MIN_CASES}")
    if value < MIN_CASES:
        raise argparse.ArgumentTypeError(f"{text!r} too small: expected at least {MIN_CASES} cases (one per worker)")
    return value


def _cmd_report(args) -> int:
    from study.analysis import report
    try:
        report.build(args.output)
    except report.ReportInputError as exc:          # missing stored results: bad input, nothing written
        raise exits.InputError(str(exc)) from None
    return exits.EXIT_OK


def prog_name() -> str:
    """How the command was started: ``iauv-coop`` (the console script) or ``python -m study``."""
    return CONSOLE_SCRIPT if Path(sys.argv[0]).name == CONSOLE_SCRIPT else "python -m study"


#: The console script the package installs (``[project.scripts]`` of pyproject.toml).
CONSOLE_SCRIPT = "iauv-coop"


def _cmd_replay(args) -> int:
    from study.jobs import replay
    folder = None
    if args.folder is not None:
        folder = Path(args.folder).expanduser()
        folder = folder if folder.is_absolute() else Path.cwd() / folder
    replay.run(folder, stills=not args.no_stills, mp4=args.mp4)
    return exits.EXIT_OK


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog=prog_name(), description=__doc__.split("\n")[0],
                                     epilog=EXIT_CODES_HELP)
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    sp = sub.add_parser("params", help="validate the parameter tables and print the derived quantities",
                        epilog=EXIT_CODES_HELP)
    add_params_option(sp)
    sp.add_argument("--folder", default=None, help=argparse.SUPPRESS)   # old spelling of --params
    add_scenario_option(sp, None)
    sp.set_defaults(func=_cmd_params)

    sl = sub.add_parser("scenarios", help="list the scenarios with their one-line descriptions",
                        epilog=EXIT_CODES_HELP)
    sl.set_defaults(func=_cmd_scenarios)

    sb = sub.add_parser("bench", help="real-time factors of the core model (with and without hydrodynamics) "
                        "and of the full scenario with its wall-time split -> reports/bench/",
                        epilog=EXIT_CODES_HELP)
    add_params_option(sb)
    add_scenario_option(sb, None, "the scenario of the full-scenario benchmark (default: paper)")
    add_duration_option(sb, 60.0, "simulated seconds per core benchmark run")
    sb.add_argument("--scenario-duration", metavar="SECONDS", type=_duration, default=120.0,
                    help="simulated seconds of the full scenario and of its bare multibody twin (default 120)")
    sb.add_argument("--scaling-duration", metavar="SECONDS", type=_duration, default=None,
                    help="simulated seconds of each n-scaling run (4, 6, 8 vehicles; default "
                         "study.jobs.bench.SCALING_DURATION_S, 60)")
    sb.add_argument("--scaling-repeats", metavar="N", type=_repeats, default=None,
                    help="runs per vehicle count of the n-scaling, whose median is reported (default "
                         "study.jobs.bench.SCALING_REPEATS, 3)")
    sb.add_argument("--only", choices=("core", "scenario"), default=None,
                    help="run only the core or only the full-scenario benchmark (default: both)")
    sb.set_defaults(func=_cmd_bench)

    su = sub.add_parser("run", help="run a scenario -> reports/runs/NAME/ (time series, network log, summary)",
                        epilog=EXIT_CODES_HELP)
    add_params_option(su)
    add_scenario_option(su, "hold")
    add_duration_option(su)
    su.set_defaults(func=_cmd_run)

    sk = sub.add_parser("stepcheck", help="the solver step h against h/2 and h/4: trajectories within 1 cm, "
                        "every metric within its tolerance (exit 1 if not) -> reports/stepcheck/",
                        epilog=EXIT_CODES_HELP)
    add_params_option(sk)
    add_scenario_option(sk, "paper")
    add_duration_option(sk, None, "simulated time instead of the scenario's; anything but the full paper "
                        "scenario at the tables' step goes to reports/stepchecks/NAME[-<d>s][-h<step>s]/")
    sk.add_argument("--step", metavar="SECONDS", type=_step, default=None,
                    help="solver step h to check, in s (default: the step of params/simulation.csv); it must "
                         "divide the control period, as the table's step must")
    sk.set_defaults(func=_cmd_stepcheck)

    sr = sub.add_parser("reproduce", help="a scenario end to end: time series, metrics, figures (default: paper "
                        "-> reports/paper/, reports/figures/)", epilog=EXIT_CODES_HELP)
    add_params_option(sr)
    add_scenario_option(sr, "paper")
    add_duration_option(sr, None, "simulated time instead of the scenario's; anything but the full scenario "
                        "goes to reports/reproduce/NAME-<d>s/, never to reports/paper/")
    sr.add_argument("--no-figures", action="store_true", help="skip the figures and the animation")
    sr.set_defaults(func=_cmd_reproduce)

    spf = sub.add_parser("profile", help="the paper scenario on a network profile (params/network_profiles/NAME.csv) "
                        "-> reports/profiles/NAME[-<d>s]/", epilog=EXIT_CODES_HELP)
    spf.add_argument("name", help="network profile (params/network_profiles/NAME.csv), e.g. lowrate")
    add_params_option(spf)
    add_duration_option(spf, None, "simulated time instead of the paper scenario's; results then go to "
                        "reports/profiles/NAME-<d>s/")
    spf.set_defaults(func=_cmd_profile)

    sbs = sub.add_parser("bench-sweeps", help="throughput of smoke-sized cases on 2 workers against 1 "
                         "-> reports/bench/sweeps.json", epilog=EXIT_CODES_HELP)
    sbs.add_argument("--cases", type=_cases, default=16,
                     help="cases per run (default 16: with fewer, the one-off start of the worker processes, "
                          "about 2 s, weighs on the 2-worker run)")
    add_duration_option(sbs, None, "simulated seconds per case (default: the smoke study's)")
    sbs.set_defaults(func=_cmd_bench_sweeps)

    sw = sub.add_parser("sweep", help="run or resume a study (params/studies/NAME.toml) -> reports/studies/NAME/",
                        epilog=EXIT_CODES_HELP)
    sw.add_argument("name", help="study name (params/studies/NAME.toml) or path of a study file")
    mode = sw.add_mutually_exclusive_group()
    mode.add_argument("--workers", type=int, default=None, help="local worker processes (default: every core)")
    mode.add_argument("--dask", type=int, default=None, metavar="N", help="run on a new Dask LocalCluster of N workers")
    mode.add_argument("--scheduler", default=None, metavar="ADDRESS", help="run on an existing Dask scheduler (tcp://HOST:8786)")
    sw.add_argument("--retry-failed", action="store_true", help="run the cases recorded as failed again")
    sw.add_argument("--no-progress", action="store_true", help="no progress bar")
    sw.add_argument("--analyze", action="store_true", help="analyse the results when the sweep completes")
    sw.add_argument("--yes", action="store_true", help="run a study larger than the default caps of cases and "
                    "estimated wall time (params/studies/engine_limits.csv)")
    sw.add_argument("--max-cases", type=int, default=None, metavar="N",
                    help="cap of cases for this run instead of the default (the study runs if it has at most N)")
    sw.add_argument("--quick", action="store_true", help="run the study's quick tier (its [quick] table) "
                    "-> reports/studies/NAME_quick/")
    sw.set_defaults(func=_cmd_sweeps)
    sa = sub.add_parser("analyze", help="analyse a study from its stored results -> reports/studies/NAME/analysis/",
                        epilog=EXIT_CODES_HELP)
    sa.add_argument("name", help="study name")
    sa.add_argument("--quick", action="store_true", help="analyse the quick tier: reports/studies/NAME_quick/")
    sa.set_defaults(func=_cmd_sweeps)

    sq = sub.add_parser("report", help="the PDF report from the stored results -> reports/report.pdf (never "
                        "simulates)", epilog=EXIT_CODES_HELP)
    sq.add_argument("--output", default=None, help="PDF path (default reports/report.pdf)")
    sq.set_defaults(func=_cmd_report)

    sy = sub.add_parser("replay", help="the 3-D replay of a stored run -> RUN_FOLDER/replay.html, RUN_FOLDER/replay/ "
                        "(still frames), RUN_FOLDER/replay.mp4 with --mp4 (never simulates)", epilog=EXIT_CODES_HELP)
    sy.add_argument("folder", nargs="?", default=None, metavar="RUN_FOLDER",
                    help="a run folder (reports/paper/, reports/runs/NAME/, ...) or a kept study case "
                         "reports/studies/NAME/cases/KEY, relative to the current directory (default: reports/paper/)")
    sy.add_argument("--mp4", action="store_true", help="also write the animation as an MP4 video")
    sy.add_argument("--no-stills", action="store_true", help="skip the still frames")
    sy.set_defaults(func=_cmd_replay)
    return parser


def _cmd_sweeps(args) -> int:
    from study.sweeps.cli import main as sweeps_main
    return sweeps_main(args)


def console_main() -> None:
    """Entry point of ``python -m study`` and of the ``iauv-coop`` console script: run one command and
    end the process with its exit status."""
    code = main()
    if code == exits.EXIT_INTERRUPTED:
        # an interrupt must end the process within a second: the outputs are settled and the streams
        # are flushed, so skip the interpreter's teardown (freeing the Exudyn system takes seconds)
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)
    raise SystemExit(code)


def main(argv=None) -> int:
    """Run one command; returns its exit status (see :mod:`study.exits`)."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)               # bad arguments: argparse prints usage and exits 2
    except SystemExit as exc:
        return int(exc.code or 0)
    try:
        with exits.sigint_guard():
            return _dispatch(args)
    except KeyboardInterrupt:                         # a Ctrl-C that arrived after the guard was left
        print(f"\n{exits.interrupt_reason()}", file=sys.stderr)
        return exits.EXIT_INTERRUPTED


def _stdout_closed() -> bool:
    """True if the standard output is a pipe whose reader has gone (poll reports an error on its
    write end); it is then pointed at /dev/null so that the interpreter's final flush does not raise
    again. A broken pipe elsewhere (a cluster's socket) is a failure, not this."""
    import select
    try:
        fd = sys.stdout.fileno()
        poller = select.poll()
        poller.register(fd, select.POLLOUT)
        closed = any(ev & select.POLLERR for _fd, ev in poller.poll(0))
    except (AttributeError, OSError, ValueError):
        return False
    if closed:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, fd)
        os.close(devnull)
    return closed


def _dispatch(args) -> int:
    try:
        return args.func(args)
    except exits.InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return exits.EXIT_BAD_INPUT
    except exits.RunFailed as exc:
        print(f"error: {exc.failure}", file=sys.stderr)
        where = f"; what was computed is in {exc.folder} (marked incomplete)" if exc.folder else ""
        print(f"  earlier results untouched{where}", file=sys.stderr)
        return exits.EXIT_FAILED
    except exits.Interrupted as exc:
        print(f"\n{exc.message}: stopped.", file=sys.stderr)
        where = (f"the part that was complete is kept in {exc.folder} (marked incomplete)" if exc.folder
                 else "nothing of this job was complete")
        print(f"  earlier results untouched; {where}", file=sys.stderr)
        return exits.EXIT_INTERRUPTED
    except KeyboardInterrupt:
        print(f"\n{exits.interrupt_reason()}: stopped; earlier results untouched", file=sys.stderr)
        return exits.EXIT_INTERRUPTED
    except BrokenPipeError as exc:
        if _stdout_closed():                          # `iauv-coop scenarios | head -1`: the reader left
            return exits.EXIT_BROKEN_PIPE
        print(f"error: cannot write the outputs: {exc}; earlier results untouched", file=sys.stderr)
        return exits.EXIT_FAILED
    except OSError as exc:                            # outputs could not be written (disk full, read-only, ...)
        print(f"error: cannot write the outputs: {exc}; earlier results untouched", file=sys.stderr)
        return exits.EXIT_FAILED
    except Exception as exc:
        # Exudyn hands back what a pre-step function raised wrapped in its own exception: a Ctrl-C
        # (or SIGTERM) that arrived in any solver's hook is still one
        if exits.caused_by_interrupt(exc):
            print(f"\n{exits.interrupt_reason()}: stopped; earlier results untouched", file=sys.stderr)
            return exits.EXIT_INTERRUPTED
        raise
