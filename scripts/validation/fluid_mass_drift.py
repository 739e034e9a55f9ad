#!/usr/bin/python3
"""Fluid mass of a coupled run, per breathing period (issue 4: "report the global fluid mass
every step; its drift must be documented and small").

The fluid node set of a small-amplitude breathing run is fixed (no node is created or
destroyed), while the cavity's volume oscillates. The moving bounce-back term of Eq. (12),
-2 rho_0 a_i e_i.v_b / c_f^2, changes the mass of that fixed node set exactly as the volume it
stands for changes (the balance is tested to 1e-14 per step in tests/fluid), so the mass
oscillates with the shell. The drift that matters is that of the period-averaged mass.

  scripts/validation/fluid_mass_drift.py runs/breathing_filled [--period STEPS]
"""
import argparse
import os

import h5py
import numpy as np


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("run", help="output directory of a run with a fluid (observables_every: 1)")
    p.add_argument("--period", type=float, help="breathing period in steps (default: from summary.json)")
    args = p.parse_args()
    with h5py.File(os.path.join(args.run, "observables.h5"), "r") as f:
        o = f["observables"]
        step = np.array(o["step"])
        mass = np.array(o["fluid_mass"])
        created = np.nansum(np.array(o["created_mass"]))
        destroyed = np.nansum(np.array(o["destroyed_mass"]))
        nodes = np.array(o["fluid_nodes"])
    period = args.period
    if period is None:
        import json
        with open(os.path.join(args.run, "summary.json")) as f:
            period = 2 * np.pi / json.load(f)["frequency_measured"]
    m0 = mass[0]
    print(f"run: {args.run}; {len(step)} rows, steps {step[0]}..{step[-1]}; fluid nodes "
          f"{nodes.min()}..{nodes.max()}; created mass {created:.6g}, destroyed mass {destroyed:.6g}")
    print(f"initial mass {m0:.10g}; period {period:.1f} steps")
    print("| period | mean mass / M(0) − 1 | half peak-to-peak / M(0) |")
    print("|---|---|---|")
    means = []
    k = 0
    while (k + 1) * period <= step[-1]:
        sel = (step >= k * period) & (step < (k + 1) * period)
        means.append(mass[sel].mean() / m0 - 1)
        print(f"| {k + 1} | {means[-1]:+.3e} | {(mass[sel].max() - mass[sel].min()) / 2 / m0:.3e} |")
        k += 1
    if len(means) >= 2:
        print(f"drift of the period mean, first to last period: {means[-1] - means[0]:+.2e} of M(0) "
              f"over {len(means) - 1} periods ({(means[-1] - means[0]) / (len(means) - 1):+.2e} per period)")


if __name__ == "__main__":
    main()
