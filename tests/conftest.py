"""Shared fixtures: the shipped parameters, a seeded generator, a headless matplotlib, a scratch reports folder."""
from __future__ import annotations

import os
import tempfile

# Tests never write into the project's reports/: every output folder of study.paths goes to a
# scratch folder for the session (read by study.paths at import, so set before importing study).
os.environ.setdefault("IAUV_REPORTS_DIR", tempfile.mkdtemp(prefix="iauv-test-reports-"))

import matplotlib

matplotlib.use("Agg")

import numpy as np
import pytest

import study


@pytest.fixture(scope="session")
def params():
    return study.load_parameters()


@pytest.fixture
def rng():
    return np.random.default_rng(20150606)


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    import matplotlib.pyplot as plt
    plt.close("all")


@pytest.fixture()
def reports_dir(tmp_path, monkeypatch):
    """Point every output folder of study.paths at a temporary reports folder (a ``pathlib.Path``)."""
    from study import paths
    root = tmp_path / "reports"
    root.mkdir()
    for name, sub in (("REPORTS_DIR", ""), ("PAPER_DIR", "paper"), ("FIGURES_DIR", "figures"),
                      ("RUNS_DIR", "runs"), ("REPRODUCE_DIR", "reproduce"), ("BENCH_DIR", "bench")):
        monkeypatch.setattr(paths, name, root / sub if sub else root)
    return root
