"""All filesystem locations of the project, defined once.

Every module that reads inputs or writes outputs takes its paths from here; nothing
is written to the current working directory.

``IAUV_REPORTS_DIR`` (environment variable): when set, every output goes under that folder
instead of ``<project>/reports`` (read once, at import). The tests use it so that they never
write into the real ``reports/``.
"""
from __future__ import annotations

import os
from pathlib import Path

PROJ_ROOT = Path(__file__).resolve().parents[1]
PARAMS_DIR = PROJ_ROOT / "params"
SCENARIOS_DIR = PARAMS_DIR / "scenarios"
STUDY_DEFS_DIR = PARAMS_DIR / "studies"

#: Environment variable that redirects every output folder (tests, scratch runs).
REPORTS_ENV = "IAUV_REPORTS_DIR"
REPORTS_DIR = Path(os.environ[REPORTS_ENV]).expanduser().resolve() if os.environ.get(REPORTS_ENV) \
    else PROJ_ROOT / "reports"
PAPER_DIR = REPORTS_DIR / "paper"          # the full paper scenario only
FIGURES_DIR = REPORTS_DIR / "figures"      # its figures
RUNS_DIR = REPORTS_DIR / "runs"            # `run`: one folder per scenario (and per shortened duration)
REPRODUCE_DIR = REPORTS_DIR / "reproduce"  # `reproduce` of any other scenario, or of a changed duration
BENCH_DIR = REPORTS_DIR / "bench"
STUDIES_DIR = REPORTS_DIR / "studies"
STEPCHECK_DIR = REPORTS_DIR / "stepcheck"       # the paper scenario at the project's step, full length
STEPCHECKS_DIR = REPORTS_DIR / "stepchecks"     # any other step check (scenario, duration or step)
REPORT_PDF = REPORTS_DIR / "report.pdf"
#: [channel] alternative network tables (same schema as params/network.csv), e.g. the low-rate profile.
NETWORK_PROFILES_DIR = PARAMS_DIR / "network_profiles"
PROFILES_DIR = REPORTS_DIR / "profiles"   # [channel] the paper scenario on a network profile, one folder each


def duration_tag(duration: float) -> str:
    """Folder suffix of a run whose duration differs from its scenario's: ``-5s``, ``-2.5s``."""
    return f"-{duration:g}s"


def run_dir(name: str, duration: float | None = None) -> Path:
    """Output folder of ``run``: ``runs/NAME/`` for the scenario's own duration, else ``runs/NAME-<d>s/``."""
    return RUNS_DIR / (name if duration is None else name + duration_tag(duration))


def stepcheck_dir(name: str, duration: float | None = None, step: float | None = None) -> Path:
    """Output folder of ``stepcheck``.

    Only the paper scenario over its full duration at the step of ``params/simulation.csv`` writes
    ``stepcheck/`` (the step-size evidence the report cites); any other scenario, duration or step
    writes ``stepchecks/NAME[-<d>s][-h<step>s]/``.
    """
    if name == "paper" and duration is None and step is None:
        return STEPCHECK_DIR
    return STEPCHECKS_DIR / (name + ("" if duration is None else duration_tag(duration))
                             + ("" if step is None else f"-h{step:g}s"))


def reproduce_dirs(name: str, duration: float | None = None) -> tuple[Path, Path]:
    """(data folder, figures folder) of ``reproduce``.

    Only the full paper scenario writes ``paper/`` and ``figures/``. Any other scenario, and any run
    whose duration differs from its scenario's, writes ``reproduce/NAME[-<d>s]/`` with its figures in
    a ``figures/`` sub-folder, so a short check can never be mistaken for the paper's results.
    """
    if name == "paper" and duration is None:
        return PAPER_DIR, FIGURES_DIR
    out = REPRODUCE_DIR / (name if duration is None else name + duration_tag(duration))
    return out, out / "figures"


def profile_dir(name: str, duration: float | None = None) -> Path:
    """Output folder of the paper scenario on network profile ``name``: ``profiles/NAME[-<d>s]/``.

    Never ``paper/``: a profile run cannot be mistaken for the paper's results.
    """
    return PROFILES_DIR / (name if duration is None else name + duration_tag(duration))
