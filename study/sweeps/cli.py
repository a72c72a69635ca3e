"""The ``sweep`` and ``analyze`` commands (exit status: 0 completed, 1 failed, 2 bad input, 130 interrupted)."""
from __future__ import annotations

import shlex
import sys
from pathlib import Path

from study.exits import EXIT_BAD_INPUT, EXIT_FAILED, EXIT_INTERRUPTED, EXIT_OK


def main(args, argv=None) -> int:
    from study.parameters import ParameterError
    from study.world.scenario import ScenarioError
    from study.sweeps.spec import StudyError, load_study
    for opt in ("workers", "dask"):
        v = getattr(args, opt, None)
        if v is not None and v < 1:
            print(f"error: --{opt} must be >= 1, got {v}", file=sys.stderr)
            return EXIT_BAD_INPUT
    if args.command == "analyze":
        from study.sweeps.analyze import AnalysisError
        from study.sweeps.kinds import analyze
        from study.sweeps.spec import NAME_PATTERN
        name = Path(args.name).stem if args.name.endswith(".toml") else args.name
        if getattr(args, "quick", False):
            from study.sweeps.spec import QUICK_SUFFIX
            name += QUICK_SUFFIX
        if not NAME_PATTERN.fullmatch(name):
            print(f"error: analyze: study name {args.name!r} is not a plain identifier ([A-Za-z][A-Za-z0-9_]*)",
                  file=sys.stderr)
            return EXIT_BAD_INPUT
        try:
            res = analyze(name)
        except AnalysisError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return EXIT_BAD_INPUT
        print(f"analysis of '{name}': {len(res['indices'])} indices, {len(res['figures'])} figures in {res['folder']}")
        return EXIT_OK
    from study.sweeps.common import Interrupted
    from study.sweeps.kinds import analyze as analyze_study, sweep
    from study.sweeps.runners import RunnerError
    from study.sweeps.store import StudyLocked
    try:
        spec = load_study(args.name, quick=getattr(args, "quick", False))
    except (StudyError, ParameterError, ScenarioError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    command = "python -m study " + " ".join(shlex.quote(a) for a in (argv if argv is not None else sys.argv[1:]))
    if args.command == "sweep" and args.scheduler is not None:
        from study.sweeps.runners import check_address
        try:
            check_address(args.scheduler)
        except ValueError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return EXIT_BAD_INPUT
    if args.max_cases is not None and args.max_cases < 1:
        print(f"error: --max-cases must be >= 1, got {args.max_cases}", file=sys.stderr)
        return EXIT_BAD_INPUT
    try:
        summary = sweep(spec, yes=args.yes, cap=args.max_cases, workers=args.workers, dask=args.dask,
                        scheduler=args.scheduler, retry_failed=args.retry_failed, progress=not args.no_progress,
                        command=command)
    except (StudyError, StudyLocked) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except RunnerError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_FAILED
    except Interrupted as exc:
        print(f"\ninterrupted: {exc}; stored cases are kept, rerun the same command to resume", file=sys.stderr)
        return EXIT_INTERRUPTED
    from study.sweeps.store import study_dir
    where = study_dir(spec.name)
    if args.analyze and summary["n_done"]:
        res = analyze_study(spec.name)
        print(f"analysis: {len(res['figures'])} figures in {res['folder']}", file=sys.stderr)
    # the last line names the folder the results really went to (IAUV_REPORTS_DIR honoured)
    print(f"study '{spec.name}': {summary['n_done']} done, {summary['n_failed']} failed of {summary['n_cases']} "
          f"in {summary['wall_time_s']:.0f} s (expected {spec.expected_wall_time_s:.0f} s); "
          f"results in {where}/", file=sys.stderr)
    return EXIT_OK if summary["completed"] and summary["n_failed"] == 0 else EXIT_FAILED
