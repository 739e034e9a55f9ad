#!/usr/bin/python3
"""Error against run time: one validation scene at several resolutions (issue 11).

  scripts/lbmlsm study convergence SCENE --radii 10,15,20,30 --out DIR [--set FRAGMENT]...
                                         [--vary FIELD=V1,V2,...] [--reuse]

Runs SCENE (breathing_vacuo, breathing_filled or rigid_cavity, or any scene whose summary.json
has a `relative_error`) with its geometry scaled together: for each middle radius R in --radii,

  * the thickness h = R * (h0 / R0) and the box (the default cube around the shell, `padding`
    nodes beyond the outer radius, or an explicit box scaled by R / R0) follow R;
  * E, rho_s, rho_f and the viscosities stay in lattice units, so the sound speeds c_s and c_f,
    their ratio c_s/c_f and rho_s/rho_f stay the same, and so does the analytic answer in
    dimensionless form (omega R / c_f of Eqs. B23, B27, B30 depends only on h/R, c_s/c_f,
    rho_s/rho_f and nu);
  * lattice time scales with R (omega ~ c/R): steps = steps0 * R / R0, i.e. the same number of
    periods is fitted at every resolution;
  * the coupling cutoff D and the LSM substep rule stay in lattice units (they are properties of
    the method, not of the body); the dimensionless viscosity eta / (rho c_f R) falls like 1/R,
    which is part of what the comparison with the inviscid B27/B30 measures for filled shells.

Per run it records the lattice sizes, steps, wall seconds and the frequency error against the
analytic solution (summary.json's `relative_error`, or `rigid_cavity.relative_error`), and writes
DIR/convergence.csv, DIR/convergence.md (a markdown table and the observed order in R) and
DIR/convergence.png (|error| against wall time, log-log, one line per variant).

--vary FIELD=V1,V2 repeats the whole study for each value of one scene field (a dotted path,
e.g. coupling.cutoff=3,5,7 or shell.substeps=4,8,16), so method choices appear as separate
lines on the same error-vs-time plot. The observed order p is the least-squares slope of
log|error| against log R (error ~ R^-p).
"""
import argparse
import csv
import json
import math
import os
import re
import subprocess
import sys

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def parse_scene_numbers(path):
    """The few numbers of a textproto scene this study scales (a plain scan, no protobuf)."""
    text = open(path).read()
    text = re.sub(r"#[^\n]*", "", text)

    def block(name):
        m = re.search(r"\b" + name + r"\s*\{", text)
        if not m:
            return ""
        depth, i = 1, m.end()
        while depth and i < len(text):
            depth += {"{": 1, "}": -1}.get(text[i], 0)
            i += 1
        return text[m.end():i - 1]

    def number(src, field, default):
        m = re.search(r"\b" + field + r"\s*:\s*([-+0-9.eE]+)", src)
        return float(m.group(1)) if m else default

    shell = block("shell")
    top = re.sub(r"\{[^{}]*(\{[^{}]*\}[^{}]*)*\}", "", text)  # top-level fields only
    return {
        "middle_radius": number(shell, "middle_radius", 50.0),
        "thickness": number(shell, "thickness", 10.0),
        "steps": int(number(top, "steps", 1000)),
        "has_box": bool(re.search(r"\bbox\s*\{", text)),
    }


def fragment_for(path, value):
    """'coupling.cutoff', '3' -> 'coupling { cutoff: 3 }'."""
    parts = path.split(".")
    inner = f"{parts[-1]}: {value}"
    for p in reversed(parts[:-1]):
        inner = f"{p} {{ {inner} }}"
    return inner


def relative_error_of(summary):
    if summary.get("relative_error") is not None:
        return summary["relative_error"]
    cavity = summary.get("rigid_cavity") or {}
    return cavity.get("relative_error")


def run_one(args, scene, R, h, steps, extra_sets, out):
    summary_path = os.path.join(out, "summary.json")
    if args.reuse and os.path.exists(summary_path):
        with open(summary_path) as f:
            s = json.load(f)
        if s.get("status", "completed") == "completed" and relative_error_of(s) is not None:
            return s
    command = [sys.executable, os.path.join(REPO, "scripts", "lbmlsm"), "run", scene,
               "--out", out, "--quiet"]
    for fragment in (args.set or []):
        command += ["--set", fragment]
    command += ["--set", f"steps: {steps} shell {{ middle_radius: {R:g} thickness: {h:g} }}"]
    for fragment in extra_sets:
        command += ["--set", fragment]
    print("$", " ".join(command), file=sys.stderr, flush=True)
    result = subprocess.run(command)
    if result.returncode != 0:
        # The run printed its own reason (a refused scene names the field); name the run here.
        sys.exit(f"convergence study: the run at R = {R:g}, h = {h:g} "
                 f"({' '.join(extra_sets) or 'no variant'}) failed with exit code "
                 f"{result.returncode}; its outputs are in {out}")
    with open(summary_path) as f:
        return json.load(f)


def observed_order(rows):
    pts = [(math.log(r["middle_radius"]), math.log(abs(r["relative_error"])))
           for r in rows if r["relative_error"] not in (None, 0)]
    if len(pts) < 2:
        return float("nan")
    n = len(pts)
    mx = sum(p[0] for p in pts) / n
    my = sum(p[1] for p in pts) / n
    sxx = sum((p[0] - mx) ** 2 for p in pts)
    sxy = sum((p[0] - mx) * (p[1] - my) for p in pts)
    return -sxy / sxx


def main(argv=None):
    p = argparse.ArgumentParser(prog="lbmlsm study convergence", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("scene", help="validation scene (scenarios/*.textproto)")
    p.add_argument("--radii", required=True,
                   help="comma-separated middle radii R, e.g. 10,15,20,30")
    p.add_argument("--out", required=True, help="output directory (one sub-directory per run)")
    p.add_argument("--set", action="append", metavar="FRAGMENT",
                   help="textproto fragment merged over the scene for every run (repeatable); "
                        "R, h and steps are set by the study")
    p.add_argument("--vary", metavar="FIELD=V1,V2,...",
                   help="repeat the study for each value of one scene field (dotted path)")
    p.add_argument("--reuse", action="store_true", help="reuse completed runs in OUT")
    p.add_argument("--no-plot", action="store_true", help="write CSV and markdown only")
    args = p.parse_args(argv)

    scene = os.path.abspath(args.scene)
    base = parse_scene_numbers(scene)
    # An --set that changes R, h or steps changes the study's reference point.
    for fragment in (args.set or []):
        for key in ("middle_radius", "thickness"):
            m = re.search(r"\b" + key + r"\s*:\s*([-+0-9.eE]+)", fragment)
            if m:
                base[key] = float(m.group(1))
        m = re.search(r"(^|[\s{])steps\s*:\s*([0-9]+)", fragment)
        if m:
            base["steps"] = int(m.group(2))
    if base["has_box"]:
        sys.exit("convergence study: the scene has an explicit fluid.box; use the default box "
                 "(a cube `padding` nodes beyond the shell) so that the box scales with R")
    try:
        radii = [float(r) for r in args.radii.split(",") if r.strip()]
    except ValueError:
        sys.exit(f"convergence study: --radii {args.radii!r}: expected numbers like 10,15,20")
    if len(radii) < 2 or any(r <= 0 for r in radii):
        sys.exit("convergence study: --radii needs at least two positive radii")
    variants = [("", [])]
    if args.vary:
        field, _, values = args.vary.partition("=")
        if not field or not values:
            sys.exit(f"convergence study: --vary {args.vary!r}: expected FIELD=V1,V2,...")
        variants = [(f"{field}={v}", [fragment_for(field, v)]) for v in values.split(",")]

    ratio = base["thickness"] / base["middle_radius"]
    rows = []
    for label, sets in variants:
        for R in sorted(radii):
            h = R * ratio
            steps = max(1, int(round(base["steps"] * R / base["middle_radius"])))
            tag = f"R{R:g}" + (("_" + re.sub(r"[^A-Za-z0-9.=_-]", "_", label)) if label else "")
            s = run_one(args, scene, R, h, steps, sets, os.path.join(args.out, tag))
            plan = s.get("plan", {})
            solid = next((v for k, v in plan.items() if "solid" in k), {}) or {}
            fluid = plan.get("fluid_solver", {}) or {}
            rows.append({
                "variant": label,
                "middle_radius": R,
                "thickness": h,
                "steps": steps,
                "lsm_nodes": solid.get("node_count", ""),
                "fluid_nodes": fluid.get("active_node_count", ""),
                "lattice_nodes": fluid.get("node_count", ""),
                "wall_seconds": s["wall_seconds"],
                "relative_error": relative_error_of(s),
            })

    os.makedirs(args.out, exist_ok=True)
    csv_path = os.path.join(args.out, "convergence.csv")
    with open(csv_path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)

    orders = {}
    lines = [f"Scene `{os.path.relpath(scene, REPO) if scene.startswith(REPO) else scene}`, "
             f"h/R = {ratio:g}, steps ∝ R ({base['steps']} at R = {base['middle_radius']:g}).", "",
             "| variant | R | h | steps | LSM nodes | fluid nodes | wall s | relative error |",
             "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        err = r["relative_error"]
        lines.append(f"| {r['variant'] or 'scene'} | {r['middle_radius']:g} | {r['thickness']:g} | "
                     f"{r['steps']} | {r['lsm_nodes']} | {r['fluid_nodes'] or '–'} | "
                     f"{r['wall_seconds']:.1f} | {err:+.4e} |" if err is not None else
                     f"| {r['variant'] or 'scene'} | {r['middle_radius']:g} | ... | no frequency |")
    lines.append("")
    for label, _ in variants:
        orders[label] = observed_order([r for r in rows if r["variant"] == label])
        lines.append(f"observed order in R ({label or 'scene'}): p = {orders[label]:.3f} "
                     "(|error| ~ R^-p, least squares over the radii)")
    md = "\n".join(lines) + "\n"
    with open(os.path.join(args.out, "convergence.md"), "w") as f:
        f.write(md)
    with open(os.path.join(args.out, "convergence.json"), "w") as f:
        json.dump({"rows": rows, "observed_order": orders}, f, indent=1)
    print(md)

    if not args.no_plot:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, ax = plt.subplots(figsize=(6, 4.2))
        for label, _ in variants:
            sel = [r for r in rows if r["variant"] == label and r["relative_error"]]
            ax.loglog([r["wall_seconds"] for r in sel], [abs(r["relative_error"]) for r in sel],
                      "o-", label=f"{label or 'scene'} (p = {orders[label]:.2f})")
            for r in sel:
                ax.annotate(f"R={r['middle_radius']:g}", (r["wall_seconds"], abs(r["relative_error"])),
                            textcoords="offset points", xytext=(4, 4), fontsize=7)
        ax.set_xlabel("wall time (s)")
        ax.set_ylabel("|relative frequency error|")
        ax.set_title(os.path.basename(scene).replace(".textproto", "") +
                     f": error against run time (h/R = {ratio:g})", fontsize=10)
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=8)
        fig.tight_layout()
        png = os.path.join(args.out, "convergence.png")
        fig.savefig(png, dpi=120)
        print(f"wrote {png}, {csv_path}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
