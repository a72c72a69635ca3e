"""Shared fixtures: the shipped parameters, a seeded generator, a headless matplotlib."""
from __future__ import annotations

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
