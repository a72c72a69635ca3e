"""A short demonstration run of the core model (what ``make reproduce`` does until the paper
scenario exists).

Four I-AUVs hold the object with a constant feed-forward thrust that carries its weight in
water; no feedback control yet. Writes under ``reports/demo/``: the time series (CSV), the
initial configuration and the motion (PNG, PDF), and prints a one-screen summary.
"""
from __future__ import annotations

import time

import numpy as np
import pandas as pd
import exudyn as exu

from mbs_models import build_system
from mbs_models.system import rotation_to_rpy
from study.bench import hold_thrust
from study.parameters import load_parameters
from study.paths import DEMO_DIR


def run(duration: float = 20.0, sample: float = 0.1, folder="params") -> pd.DataFrame:
    """Simulate ``duration`` seconds and write the demo outputs; returns the time series."""
    p = load_parameters(folder)
    model = build_system(p)
    hold_thrust(model)
    rows = []
    next_t = [0.0]

    def record(mbs, t):
        if t + 1e-9 < next_t[0]:
            return
        next_t[0] += sample
        row = {"t": t}
        for i in range(len(model.vehicles)):
            T = model.vehicle_pose(i)
            row.update({f"v{i+1}_x": T[0, 3], f"v{i+1}_y": T[1, 3], f"v{i+1}_z": T[2, 3]})
            r, pch, y = rotation_to_rpy(T[:3, :3])
            row.update({f"v{i+1}_roll": r, f"v{i+1}_pitch": pch, f"v{i+1}_yaw": y})
        T = model.body_pose(model.object_body)
        row.update({"obj_x": T[0, 3], "obj_y": T[1, 3], "obj_z": T[2, 3]})
        rows.append(row)

    model.add_prestep(record)
    settings = model.simulation_settings(duration)
    t0 = time.perf_counter()
    exu.SolveDynamic(model.mbs, settings)
    wall = time.perf_counter() - t0
    df = pd.DataFrame(rows)
    DEMO_DIR.mkdir(parents=True, exist_ok=True)
    df.to_csv(DEMO_DIR / "timeseries.csv", index=False)
    from study import demo_figures
    figs = demo_figures.draw(model, df)
    viol = model.constraint_violation()
    print("make reproduce: the paper scenario is not implemented yet; this is a demonstration of the model.")
    print(f"  {len(model.vehicles)} I-AUVs, 28 links, 1 object; {model.mbs.ComputeSystemDegreeOfFreedom()['degreeOfFreedom']} DOF")
    print(f"  simulated {duration:.1f} s in {wall:.1f} s wall ({duration / wall:.1f}x real time)")
    print(f"  object displacement {np.linalg.norm(df[['obj_x','obj_y','obj_z']].iloc[-1] - df[['obj_x','obj_y','obj_z']].iloc[0]):.3f} m")
    print(f"  constraint violation at end: grasp {viol['grasp_position']:.2e} m, joints {viol['joint_position']:.2e} m")
    print(f"  files: {DEMO_DIR / 'timeseries.csv'}, " + ", ".join(str(f) for f in figs))
    return df
