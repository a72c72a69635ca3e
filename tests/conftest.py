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
