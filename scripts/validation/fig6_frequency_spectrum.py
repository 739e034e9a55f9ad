#!/usr/bin/python3
"""Paper Fig. 6: dimensionless breathing frequency omega R / c_f against c_s / c_f, in vacuo
(Eq. B23) and fluid-filled (Eq. B27), simulation points on the analytic curves.

c_s is varied through E = (5/6) rho_s c_s^2 (nu = 1/4), rho_s = 11.25, R = 50, h = 10,
eta = 1/6, eta_B = 1/9. For each run both measured modes nearest to the lowest two analytic
branches are reported, with their amplitudes.

  scripts/validation/fig6_frequency_spectrum.py --out runs/fig6 --png docs/figures/fig6_spectrum.png
"""
import argparse
import csv
import io
import json
import math
import os
import subprocess
import sys

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
CF = 1 / math.sqrt(3)


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", default="runs/fig6")
    p.add_argument("--ratios", type=float, nargs="+",
                   default=[0.5, 0.7071, 1.0, 1.5, 2.0, 2.45, 3.0, 3.87])
    p.add_argument("--steps", type=int, default=2000, help="minimum steps per run")
    p.add_argument("--steps-at-unit-ratio", type=float, default=2400,
                   help="steps scale as this / (c_s/c_f): ~6 in-vacuo periods at the default")
    p.add_argument("--radius", type=float, default=50)
    p.add_argument("--thickness", type=float, default=10)
    p.add_argument("--png", default=os.path.join(REPO, "docs", "figures", "fig6_spectrum.png"))
    p.add_argument("--reuse", action="store_true")
    p.add_argument("--vacuo-only", action="store_true")
    args = p.parse_args()
    rho_s = 11.25
    build = os.environ.get("LBMLSM_BUILD_DIR", os.path.join(REPO, "build"))

    rows = []
    for gamma in args.ratios:
        E = 5.0 / 6.0 * rho_s * (gamma * CF) ** 2
        # At least ~6 periods of the in-vacuo mode (omega ~ 0.0173 gamma at R = 50, h = 10).
        steps = max(args.steps, int(args.steps_at_unit_ratio / gamma * args.radius / 50))
        for kind in (["vacuo"] if args.vacuo_only else ["vacuo", "filled"]):
            out = os.path.join(args.out, f"{kind}_g{gamma:g}")
            scene = "breathing_vacuo" if kind == "vacuo" else "breathing_filled"
            if not (args.reuse and os.path.exists(os.path.join(out, "summary.json"))):
                command = [sys.executable, os.path.join(REPO, "scripts", "lbmlsm"), "run",
                           os.path.join(REPO, "scenarios", scene + ".textproto"), "--out", out, "--quiet",
                           "--set", f"steps: {steps} shell {{ middle_radius: {args.radius} "
                                    f"thickness: {args.thickness} young_modulus: {E!r} density: {rho_s} }}"]
                print("$", " ".join(command), file=sys.stderr, flush=True)
                subprocess.run(command, check=True)
            with open(os.path.join(out, "summary.json")) as f:
                s = json.load(f)
            for k, branch in enumerate(s.get("branches", [])):
                if "measured" not in branch:
                    continue
                rows.append({
                    "kind": kind, "cs_over_cf": gamma, "young_modulus": E, "branch": k + 1,
                    "omega_R_over_cf_measured": branch["measured"] * args.radius / CF,
                    "omega_R_over_cf_analytic": branch["analytic"] * args.radius / CF,
                    "error_percent": 100 * branch["relative_error"],
                    "amplitude": branch["amplitude"], "wall_seconds": s["wall_seconds"],
                })

    with open(os.path.join(args.out, "fig6.csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    print("| shell | c_s/c_f | E | branch | ωR/c_f measured | ωR/c_f analytic | error | mode amplitude | wall time |")
    print("|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['kind']} | {r['cs_over_cf']:g} | {r['young_modulus']:.4g} | {r['branch']} | "
              f"{r['omega_R_over_cf_measured']:.4f} | {r['omega_R_over_cf_analytic']:.4f} | "
              f"{r['error_percent']:+.2f} % | {r['amplitude']:.2e} | {r['wall_seconds']:.0f} s |")

    # Analytic curves from the project's own root finder (build/bin/breathing_table).
    table = subprocess.run([os.path.join(build, "bin", "breathing_table"), "--R", str(args.radius),
                            "--h", str(args.thickness), "--points", "200"],
                           capture_output=True, text=True, check=True)
    curves = list(csv.DictReader(io.StringIO(table.stdout)))
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(6, 4.5))
    x = [float(c["cs_over_cf"]) for c in curves]
    # vacuo_2, the thickness mode (proportional to R/h, omega R/c_f > 7), is off this scale; its
    # measured points are in the table.
    for key in ("vacuo_1", "filled_1", "filled_2", "rigid_cavity_1"):
        style = {"vacuo": "--", "filled": "-", "rigid": ":"}[key.split("_")[0]]
        ax.plot(x, [float(c[key]) if c[key] not in ("", "nan") else float("nan") for c in curves], style,
                lw=1, label=key)
    for kind, marker in (("vacuo", "s"), ("filled", "o")):
        pts = [r for r in rows if r["kind"] == kind and r["amplitude"] > 0.01 * max(
            q["amplitude"] for q in rows if q["kind"] == kind and q["cs_over_cf"] == r["cs_over_cf"])]
        ax.plot([r["cs_over_cf"] for r in pts], [r["omega_R_over_cf_measured"] for r in pts], marker,
                mfc="none", label=f"lbmlsm, {kind}")
    ax.set_ylim(0, 8)
    ax.set_xlabel("c_s / c_f")
    ax.set_ylabel("ω R / c_f")
    ax.set_title(f"Breathing-mode spectrum, R = {args.radius:g}, h = {args.thickness:g}")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(args.png, dpi=120)
    print(f"wrote {args.png}", file=sys.stderr)


if __name__ == "__main__":
    main()
