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
    """The snapshot group (step_NNNNNNNNN) of an open field file nearest to step."""
    groups = sorted(f.keys())
    if not groups:
        raise SystemExit(f"{f.filename}: no snapshots")
    steps = [int(g.split("_")[1]) for g in groups]
    return groups[int(np.argmin([abs(s - step) for s in steps]))]


def snapshot_steps(run, name="fields_solid"):
    """The steps of all snapshots in RUN/NAME.h5."""
    with h5py.File(field_file(run, name), "r") as f:
        return sorted(int(g.split("_")[1]) for g in f.keys())


def field_file(run, name):
    path = os.path.join(run, name + ".h5")
    if not os.path.exists(path):
        raise SystemExit(f"{path}: no such file (the run needs output {{ fields_every: N }})")
    return path


def read_solid(run, step):
    """The solid snapshot nearest to step: dict with step, group and the per-node arrays
    points [N, 3], displacement [N, 3], velocity [N, 3] and u_eq [N] (None if not written)."""
    with h5py.File(field_file(run, "fields_solid"), "r") as f:
        g = nearest_group(f, step)
        data = {name: f[g][name][:] for name in ("points", "displacement", "velocity")}
        data["u_eq"] = f[g]["u_eq"][:] if "u_eq" in f[g] else None
    data["group"] = g
    data["step"] = int(g.split("_")[1])
    return data


def fluid_lattice(run, group):
    """(dims (nx, ny, nz), origin (ox, oy, oz)) of one fluid snapshot, from RUN/fields_fluid.xmf
    (the lattice may differ between snapshots)."""
    import xml.etree.ElementTree as ET
    tree = ET.parse(os.path.join(run, "fields_fluid.xmf"))
    grids = [e for e in tree.iter("Grid") if e.get("Name") == group]
    if not grids:
        raise SystemExit(f"{run}/fields_fluid.xmf: no snapshot {group}")
    nz, ny, nx = [int(v) for v in grids[0].find("Topology").get("Dimensions").split()]
    oz, oy, ox = [float(v) for v in grids[0].find("Geometry")[0].text.split()]
    return (nx, ny, nz), (ox, oy, oz)


def read_fluid_plane(run, step, z):
    """The fluid snapshot nearest to step, lattice plane nearest to height z: dict with step,
    group, z (the plane's height), x [nx], y [ny], velocity [ny, nx, 3] and node_type [ny, nx]
    (0 fluid, 1 solid, 2 inactive). Reads only that plane. None if the run has no fluid."""
    if not os.path.exists(os.path.join(run, "fields_fluid.h5")):
        return None
    with h5py.File(field_file(run, "fields_fluid"), "r") as f:
        g = nearest_group(f, step)
        (nx, ny, nz), (ox, oy, oz) = fluid_lattice(run, g)
        k = int(np.clip(round(z - oz), 0, nz - 1))
        rows = slice(k * nx * ny, (k + 1) * nx * ny)  # x fastest: plane k is contiguous
        velocity = f[g]["velocity"][rows].reshape(ny, nx, 3)
        node_type = f[g]["node_type"][rows].reshape(ny, nx)
    return {"group": g, "step": int(g.split("_")[1]), "z": oz + k,
            "x": ox + np.arange(nx), "y": oy + np.arange(ny),
            "velocity": velocity, "node_type": node_type}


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

    solid = read_solid(args.run, args.step)
    points, step, g = solid["points"], solid["step"], solid["group"]
    center = points.mean(axis=0)
    fluid = read_fluid_plane(args.run, step, center[2])
    if fluid is None:
        raise SystemExit(f"{args.run}: no fields_fluid.h5 (a run without fluid)")
    X, Y = np.meshgrid(fluid["x"], fluid["y"])
    u = fluid["velocity"][:, :, 0]
    v = fluid["velocity"][:, :, 1]
    mask = fluid["node_type"] == 0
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
