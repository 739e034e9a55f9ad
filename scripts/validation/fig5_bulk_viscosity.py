#!/usr/bin/python3
"""Paper Fig. 5: relative mean radial displacement against t/T0 of the fluid-filled shell for
several bulk viscosities (R = 50, h = 10, E = 25/16, rho_s = 11.25, eta = 1/6), with the
measured frequency and damping rate of each run, next to Eq. (B27) (inviscid).

  scripts/validation/fig5_bulk_viscosity.py --out runs/fig5 --png docs/figures/fig5_bulk_viscosity.png
"""
import argparse
import json
import math
import os
import subprocess
import sys

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", default="runs/fig5")
    p.add_argument("--bulk", nargs="+", default=["1/9", "1/3", "1", "10/6", "40/6"],
                   help="bulk viscosities (fractions allowed)")
    p.add_argument("--steps", type=int, default=2000)
    p.add_argument("--radius", type=float, default=50)
    p.add_argument("--thickness", type=float, default=10)
    p.add_argument("--png", default=os.path.join(REPO, "docs", "figures", "fig5_bulk_viscosity.png"))
    p.add_argument("--reuse", action="store_true")
    args = p.parse_args()
    import h5py
    import numpy as np

    rows, curves = [], []
    for text in args.bulk:
        num, _, den = text.partition("/")
        eta_b = float(num) / float(den or 1)
        out = os.path.join(args.out, "etaB_" + text.replace("/", "_"))
        if not (args.reuse and os.path.exists(os.path.join(out, "summary.json"))):
            command = [sys.executable, os.path.join(REPO, "scripts", "lbmlsm"), "run",
                       os.path.join(REPO, "scenarios", "breathing_filled.textproto"), "--out", out,
                       "--quiet", "--set",
                       f"steps: {args.steps} shell {{ middle_radius: {args.radius} thickness: {args.thickness} }} "
                       f"fluid {{ bulk_viscosity: {eta_b!r} }}"]
            print("$", " ".join(command), file=sys.stderr, flush=True)
            subprocess.run(command, check=True)
        with open(os.path.join(out, "summary.json")) as f:
            s = json.load(f)
        with h5py.File(os.path.join(out, "observables.h5"), "r") as f:
            t = f["observables/time"][:]
            u = f["observables/mean_radial_displacement"][:]
        rows.append((text, eta_b, s["frequency_measured"], s["damping_rate_measured"], s["frequency_analytic"],
                     100 * s["relative_error"], s["wall_seconds"]))
        curves.append((text, t, u / args.radius, s["lamb_frequency"]))

    print("| η_B | ω measured | damping rate γ | ω Eq. (B27), inviscid | deviation | wall time |")
    print("|---|---|---|---|---|---|")
    for text, eta_b, w, g, wa, dev, wall in rows:
        print(f"| {text} | {w:.6f} | {g:.2e} | {wa:.6f} | {dev:+.2f} % | {wall:.0f} s |")

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(6.5, 4))
    for text, t, u, lamb in curves:
        # In the paper's normalisation: T0 is the in-vacuo period (Lamb's value here: B23 at
        # h/R = 0.2 differs from it by 0.3 %).
        ax.plot(t * lamb / (2 * math.pi), u, label=f"η_B = {text}")
    ax.axhline(0, color="gray", lw=0.5)
    ax.set_xlabel("t / T0")
    ax.set_ylabel("mean radial displacement / R")
    ax.set_title("Fluid-filled shell, R = 50, h = 10, E = 25/16, η = 1/6")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(args.png, dpi=120)
    print(f"wrote {args.png}", file=sys.stderr)


if __name__ == "__main__":
    main()
