"""Figures of the demonstration run: the initial configuration (top and side views) and the motion.

Figures only draw: inputs are the built model (geometry at t = 0) and the stored time series.
"""
from __future__ import annotations

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from mbs_models import arm as arm_kin
from study.paths import DEMO_DIR


def _box_corners(T, sides):
    L, B, H = sides
    c = np.array([[sx * L / 2, sy * B / 2, sz * H / 2] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    return (T[:3, :3] @ c.T).T + T[:3, 3]


def _outline(ax, pts, i, j, **kw):
    from scipy.spatial import ConvexHull
    P = pts[:, [i, j]]
    h = ConvexHull(P)
    v = np.append(h.vertices, h.vertices[0])
    return ax.plot(P[v, 0], P[v, 1], **kw)[0]


def draw(model, df):
    """Draw the two demo figures; returns the written PNG paths."""
    p = model.parameters
    fig, axes = plt.subplots(1, 3, figsize=(15, 5.8), gridspec_kw={"width_ratios": [1, 1.2, 1.6]})
    views = [(0, 1, "x (north) [m]", "y (east) [m]", "top view (x-y)"),
             (0, 2, "x (north) [m]", "z (down) [m]", "side view (x-z)"),
             (1, 2, "y (east) [m]", "z (down) [m]", "end view (y-z)")]
    obj_T = model.T_world_object0
    obj_pts = _box_corners(obj_T, (p.object.length, p.object.breadth, p.object.height))
    for ax, (i, j, xl, yl, title) in zip(axes, views):
        _outline(ax, obj_pts, i, j, color="k", lw=2, label="object (Table 8 envelope)")
        for k, sol in enumerate(model.initial):
            vp = _box_corners(sol.T_world_vehicle, (p.vehicle.length, p.vehicle.breadth, p.vehicle.height))
            _outline(ax, vp, i, j, color=f"C{k}", lw=1.5, label=f"vehicle {k+1}")
            Ts = arm_kin.link_transforms(sol.q, model.dh)
            chain = np.array([(sol.T_world_vehicle @ model.base_in_vehicle @ T)[:3, 3] for T in Ts])
            ax.plot(chain[:, i], chain[:, j], "-o", color=f"C{k}", ms=3, lw=1)
            ax.plot(sol.T_world_vehicle[i, 3], sol.T_world_vehicle[j, 3], "+", color=f"C{k}", ms=10)
        ax.set_xlabel(xl)
        ax.set_ylabel(yl)
        ax.set_title(title)
        ax.set_aspect("equal")
        ax.grid(True, alpha=0.3)
    axes[1].invert_yaxis()
    axes[2].invert_yaxis()
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=5, fontsize=9)
    fig.suptitle("Demo: initial configuration from inverse kinematics (arms as joint chains, + vehicle centres)")
    DEMO_DIR.mkdir(parents=True, exist_ok=True)
    f1 = DEMO_DIR / "initial_configuration.png"
    fig.tight_layout(rect=(0, 0.07, 1, 1))
    fig.savefig(f1, dpi=120)
    fig.savefig(f1.with_suffix(".pdf"))
    plt.close(fig)

    fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    for ax, c in zip(axes, "xyz"):
        ax.plot(df["t"], df[f"obj_{c}"] - df[f"obj_{c}"].iloc[0], "k", lw=2, label="object")
        for k in range(len(model.vehicles)):
            ax.plot(df["t"], df[f"v{k+1}_{c}"] - df[f"v{k+1}_{c}"].iloc[0], color=f"C{k}", lw=1, label=f"vehicle {k+1}")
        ax.set_ylabel(f"{c} - {c}(0) [m]")
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize=8, ncol=5)
    axes[-1].set_xlabel("t [s]")
    fig.suptitle("Demo: displacement under constant feed-forward thrust (no feedback control)\nmirror-symmetric layout: some vehicle curves lie on top of each other")
    f2 = DEMO_DIR / "displacement.png"
    fig.tight_layout()
    fig.savefig(f2, dpi=120)
    fig.savefig(f2.with_suffix(".pdf"))
    plt.close(fig)
    return [f1, f2]
