#!/usr/bin/python3
"""Paper Fig. 4 analogue: half of a fluid-filled shell and the fluid velocity in the mid-plane.

Reads DIR/fields_solid.h5 and DIR/fields_fluid.h5 (written with `output { fields_every: N }`) at
the snapshot nearest --step and draws the plane z = centre: the shell's nodes within half a
lattice spacing of the plane (red) and the fluid velocity as arrows (blue), for x >= centre.

  scripts/plot_fields.py runs/breathing_filled --step 90 --png docs/figures/fig4_filled.png
"""
import argparse
import os

import h5py
import numpy as np


def nearest_group(f, step):
    groups = sorted(f.keys())
    steps = [int(g.split("_")[1]) for g in groups]
    return groups[int(np.argmin([abs(s - step) for s in steps]))]


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("run", help="run directory with fields_solid.h5 and fields_fluid.h5")
    p.add_argument("--step", type=int, default=0, help="snapshot step (nearest is used)")
    p.add_argument("--png", required=True)
    p.add_argument("--every", type=int, default=3, help="draw every N-th fluid node")
    p.add_argument("--full", action="store_true", help="draw the whole plane, not half")
    args = p.parse_args()

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    with h5py.File(os.path.join(args.run, "fields_solid.h5"), "r") as f:
        g = nearest_group(f, args.step)
        points = f[g]["points"][:]
        step = int(g.split("_")[1])
    center = points.mean(axis=0)
    with h5py.File(os.path.join(args.run, "fields_fluid.h5"), "r") as f:
        g = nearest_group(f, step)
        velocity = f[g]["velocity"][:]
        node_type = f[g]["node_type"][:]
    import xml.etree.ElementTree as ET
    tree = ET.parse(os.path.join(args.run, "fields_fluid.xmf"))
    grid = [e for e in tree.iter("Grid") if e.get("Name") == g][0]
    nz, ny, nx = [int(v) for v in grid.find("Topology").get("Dimensions").split()]
    oz, oy, ox = [float(v) for v in grid.find("Geometry")[0].text.split()]
    velocity = velocity.reshape(nz, ny, nx, 3)
    node_type = node_type.reshape(nz, ny, nx)
    k = int(round(center[2] - oz))
    xs = ox + np.arange(nx)
    ys = oy + np.arange(ny)
    X, Y = np.meshgrid(xs, ys)
    u = velocity[k, :, :, 0]
    v = velocity[k, :, :, 1]
    fluid = node_type[k] == 0
    mask = fluid.copy()
    mask[:, :] &= (np.add.outer(np.arange(ny), np.arange(nx)) % 1 == 0)
    sub = np.zeros_like(mask)
    sub[::args.every, ::args.every] = True
    mask &= sub
    if not args.full:
        mask &= X >= center[0]
    fig, ax = plt.subplots(figsize=(6, 6))
    near = np.abs(points[:, 2] - center[2]) < 0.5
    if not args.full:
        near &= points[:, 0] >= center[0] - 0.5
    ax.scatter(points[near, 0], points[near, 1], s=2, c="tab:red", label="shell (LSM nodes, |z| < 0.5)")
    speed = np.hypot(u[mask], v[mask])
    ax.quiver(X[mask], Y[mask], u[mask], v[mask], speed, cmap="Blues", scale=None, width=0.003)
    ax.set_aspect("equal")
    ax.set_xlabel("x (Δx)")
    ax.set_ylabel("y (Δx)")
    ax.set_title(f"step {step}: fluid velocity in the plane z = {center[2]:.0f} (max |v| = {speed.max():.2e})")
    ax.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    fig.savefig(args.png, dpi=120)
    print(f"wrote {args.png} (snapshot {g})")


if __name__ == "__main__":
    main()
