"""Speed benchmark of the core model (``make bench``).

Runs the four-vehicle model for a stretch of simulated time at the project's step size, once
without and once with hydrodynamics, measuring wall time of the solver only (building excluded),
and prints and stores the real-time factors and their ratio in one run.
"""
from __future__ import annotations

import os
import time

import numpy as np
import exudyn as exu

from mbs_models import build_system
from study.parameters import load_parameters
from study.outputs import command_line, write_json
from study.paths import BENCH_DIR


def hold_thrust(model) -> None:
    """Constant thrust that carries the object's weight in water, shared by the vehicles.

    A feed-forward only (no feedback): it keeps the benchmark near a physical equilibrium.
    """
    p = model.parameters
    w_net = (p.object_mass.mass - p.environment.rho_w * p.object_mass.volume) * p.environment.g
    for i, sol in enumerate(model.initial):
        R = sol.T_world_vehicle[:3, :3]
        f_world = np.array([0.0, 0.0, -w_net / len(model.initial)])
        model.set_thrust(i, R.T @ f_world, np.zeros(3))


def time_run(hydrodynamics: bool, duration: float, parameters) -> dict:
    """Build the model, run ``duration`` simulated seconds, return wall time and step."""
    model = build_system(parameters, hydrodynamics=hydrodynamics)
    hold_thrust(model)
    settings = model.simulation_settings(duration)
    t0 = time.perf_counter()
    exu.SolveDynamic(model.mbs, settings)
    wall = time.perf_counter() - t0
    viol = model.constraint_violation()
    return {"wall": wall, "rtf": duration / wall, "step": duration / settings.timeIntegration.numberOfSteps,
            "max_grasp_violation": max(viol["grasp_position"], viol["grasp_rotation"])}


def run(duration: float = 60.0, folder="params", parameters=None, scenario=None) -> dict:
    """Run the benchmark and write ``reports/bench/core.json`` (replaced atomically when complete).

    ``parameters`` (already loaded) takes precedence over ``folder``. ``scenario`` is accepted for the
    common CLI options and recorded; the core benchmark itself runs no scenario.
    """
    p = load_parameters(folder) if parameters is None else parameters
    bare = time_run(False, duration, p)
    hydro = time_run(True, duration, p)
    result = {"rtf_bare": bare["rtf"], "rtf_hydro": hydro["rtf"],
              "cost_ratio": hydro["wall"] / bare["wall"], "step": bare["step"],
              "simulated_time": duration, "wall_bare": bare["wall"], "wall_hydro": hydro["wall"],
              "n_bodies_hydro": 33, "exudyn": exu.__version__,
              "parameters_sha256": p.digest(), "scenario": None if scenario is None else scenario.name,
              "completed": True, "command": command_line()}
    BENCH_DIR.mkdir(parents=True, exist_ok=True)
    tmp = BENCH_DIR / f".core.json.tmp-{os.getpid()}"
    write_json(tmp, result)
    os.replace(tmp, BENCH_DIR / "core.json")             # never a half-written core.json
    print(f"step {result['step']:.4g} s, {duration:.0f} s simulated")
    print(f"bare multibody : {bare['wall']:7.2f} s wall, real-time factor {bare['rtf']:6.1f}x")
    print(f"hydrodynamics  : {hydro['wall']:7.2f} s wall, real-time factor {hydro['rtf']:6.1f}x")
    print(f"cost ratio hydro / bare = {result['cost_ratio']:.2f}  (targets: rtf_hydro >= 10, ratio <= 1.5)")
    print(f"written {BENCH_DIR / 'core.json'}")
    return result
