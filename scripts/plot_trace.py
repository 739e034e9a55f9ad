#!/usr/bin/python3
"""Plots what one interface node exchanged in a recorded run (`lbmlsm run --record TRACE.h5`):
the fluid force on it (FluidForces.forces, Eq. 16) and/or its velocity or position (SolidState),
against the coupling step, to a PNG.

  scripts/plot_trace.py TRACE.h5 --node ID [--quantity force velocity] [--out node.png]

ID is the solid's node number (/interface/node_ids); without --node the node with the largest
force magnitude over the trace is taken. Needs Debian's python3-h5py and python3-matplotlib.
"""
import argparse
import sys

QUANTITIES = {
    "force": ("fluid_forces/forces", "fluid force on the node (Eq. 16)", "F"),
    "velocity": ("solid_state/velocities", "node velocity (SolidState)", "v"),
    "position": ("solid_state/positions", "node position (SolidState)", "x"),
}


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("trace", help="HDF5 trace written by `lbmlsm run --record`")
    parser.add_argument("--node", type=int, help="solid node id (default: the node with the largest force)")
    parser.add_argument("--quantity", nargs="+", choices=sorted(QUANTITIES), default=["force"],
                        help="what to plot, one panel each (default: force)")
    parser.add_argument("--out", default="trace_node.png", help="PNG to write (default trace_node.png)")
    args = parser.parse_args()

    import h5py
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    with h5py.File(args.trace, "r") as f:
        steps = f["steps/step"][:]
        m = len(steps)  # rows beyond /steps/step (a run killed mid-flush) are not complete
        ids = f["interface/node_ids"][:]
        if len(ids) == 0:
            sys.exit("plot_trace.py: the trace has no interface nodes (a run without a fluid)")
        if args.node is None:
            if "fluid_forces/forces" in f:
                forces = f["fluid_forces/forces"]
                largest = np.zeros(len(ids))
                for row in range(m):
                    largest = np.maximum(largest, np.linalg.norm(forces[row], axis=1))
                index = int(np.argmax(largest))
            else:
                index = 0
        else:
            where = np.nonzero(ids == args.node)[0]
            if len(where) == 0:
                sys.exit(f"plot_trace.py: node {args.node} is not an interface node of this trace "
                         f"(ids {ids.min()}..{ids.max()}, {len(ids)} nodes)")
            index = int(where[0])
        series = {}
        for q in args.quantity:
            name = QUANTITIES[q][0]
            if name not in f:
                sys.exit(f"plot_trace.py: the trace has no /{name}")
            series[q] = f[name][:m, index, :]

    fig, axes = plt.subplots(len(series), 1, figsize=(7, 2.6 * len(series) + 0.6), sharex=True, squeeze=False)
    for ax, (q, values) in zip(axes[:, 0], series.items()):
        _, label, symbol = QUANTITIES[q]
        for c, component in enumerate("xyz"):
            ax.plot(steps, values[:, c], label=f"{symbol}_{component}")
        ax.set_ylabel(f"{label}\n(lattice units)")
        ax.legend(loc="best", fontsize=8)
        ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("coupling step n")
    axes[0, 0].set_title(f"{args.trace}: node {int(ids[index])} (interface index {index})")
    fig.tight_layout()
    fig.savefig(args.out, dpi=100)
    print(f"plot_trace.py: wrote {args.out} (node {int(ids[index])}, {m} steps)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
