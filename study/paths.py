"""All filesystem locations of the project, defined once.

Every module that reads inputs or writes outputs takes its paths from here; nothing
is written to the current working directory.
"""
from __future__ import annotations

from pathlib import Path

PROJ_ROOT = Path(__file__).resolve().parents[1]
PARAMS_DIR = PROJ_ROOT / "params"
SCENARIOS_DIR = PARAMS_DIR / "scenarios"
REPORTS_DIR = PROJ_ROOT / "reports"
FIGURES_DIR = REPORTS_DIR / "figures"
BENCH_DIR = REPORTS_DIR / "bench"
