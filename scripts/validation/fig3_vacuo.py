#!/usr/bin/python3
"""Paper Fig. 3: % deviation of the in-vacuo breathing frequency from Eq. (B23) against h.

Runs `scripts/lbmlsm run scenarios/breathing_vacuo.textproto` at R = 50, E = 67.5,
rho_s = 11.25 for each thickness, then writes a Markdown table (stdout and --table FILE), a CSV
and a PNG plot next to the paper's values (about 9 % at h = 2, under 2 % at h = 10).

  scripts/validation/fig3_vacuo.py --out runs/fig3 --png docs/figures/fig3_vacuo.png
"""
import argparse
import csv
import json
import os
import subprocess
import sys

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", default="runs/fig3", help="directory for the runs")
    p.add_argument("--thickness", type=float, nargs="+", default=[2, 4, 6, 8, 10])
    p.add_argument("--radius", type=float, default=50)
    p.add_argument("--steps", type=int, default=2000)
    p.add_argument("--png", default=os.path.join(REPO, "docs", "figures", "fig3_vacuo.png"))
    p.add_argument("--csv", default=None, help="CSV of the results (default OUT/fig3.csv)")
    p.add_argument("--reuse", action="store_true", help="reuse completed runs in OUT")
    args = p.parse_args()

    rows = []
    for h in args.thickness:
        out = os.path.join(args.out, f"h{h:g}")
        summary_path = os.path.join(out, "summary.json")
        if not (args.reuse and os.path.exists(summary_path)):
            command = [sys.executable, os.path.join(REPO, "scripts", "lbmlsm"), "run",
                       os.path.join(REPO, "scenarios", "breathing_vacuo.textproto"), "--out", out,
                       "--quiet", "--set",
                       f"steps: {args.steps} shell {{ middle_radius: {args.radius} thickness: {h} }}"]
            print("$", " ".join(command), file=sys.stderr, flush=True)
            subprocess.run(command, check=True)
        with open(summary_path) as f:
            s = json.load(f)
        rows.append({
            "h": h,
            "nodes": s["plan"]["solid_solver"]["node_count"],
            "substeps": s["plan"]["solid_solver"]["substeps"],
            "omega_measured": s["frequency_measured"],
            "omega_b23": s["frequency_analytic"],
            "omega_lamb": s["lamb_frequency"],
            "deviation_percent": 100 * s["relative_error"],
            "wall_seconds": s["wall_seconds"],
        })

    csv_path = args.csv or os.path.join(args.out, "fig3.csv")
    with open(csv_path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)

    print("| h | LSM nodes | substeps | ω measured | ω Eq. (B23) | deviation | wall time |")
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['h']:g} | {r['nodes']} | {r['substeps']} | {r['omega_measured']:.6f} | "
              f"{r['omega_b23']:.6f} | {r['deviation_percent']:+.2f} % | {r['wall_seconds']:.1f} s |")

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(5.5, 4))
    hs = [r["h"] for r in rows]
    ax.plot(hs, [abs(r["deviation_percent"]) for r in rows], "o-", label="lbmlsm |ω − ω(B23)| / ω(B23)")
    ax.plot([2, 10], [9, 2], "s", mfc="none", color="gray",
            label="paper Fig. 3 (≈ 9 % at h = 2, < 2 % at h = 10)")
    ax.set_xlabel("shell thickness h (Δx)")
    ax.set_ylabel("deviation from Eq. (B23) (%)")
    ax.set_title(f"Breathing mode in vacuo, R = {args.radius:g}, E = 67.5, ρs = 11.25")
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    os.makedirs(os.path.dirname(os.path.abspath(args.png)), exist_ok=True)
    fig.savefig(args.png, dpi=120)
    print(f"wrote {args.png} and {csv_path}", file=sys.stderr)


if __name__ == "__main__":
    main()
