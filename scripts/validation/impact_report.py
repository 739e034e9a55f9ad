"""Figure N's findings, CSV, plot and table (paper Figs. 7-14), from the runs of
impact_figures.py: the paper's findings as verdicts on measured numbers
(impact_analysis.impact_findings per run, figure_checks per figure)."""
import csv
import math
import os
import shlex
import subprocess
import sys

from impact_analysis import impact_findings, monotone

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
CF = 1.0 / math.sqrt(3.0)  # c_f
CONTACT_FORCE_FRACTION = 0.01  # hard wall: contact while the wall force is > 1 % of its peak


def parameter_of(variant, vary):
    return {"E": variant.E, "η": variant.eta, "ε": variant.epsilon, "v0": variant.v0}[vary]


def run_findings(run, series, norm):
    """impact_findings of one run, with what it ran."""
    v = series["vx"] / run.variant.v0
    contact = series.get("contact_nodes")
    if run.wall_kind == "HARD" and "wall_force" in series:
        # Eq. (18) acts below its cutoff, 2 above the wall, where it is e^-10 of its value at the
        # wall: "in contact" there says little. Contact is when the wall's total force exceeds
        # CONTACT_FORCE_FRACTION of its peak (docs/impact_figures.md).
        force = series["wall_force"]
        contact = (force > CONTACT_FORCE_FRACTION * force.max()).astype(int)
    f = impact_findings(series["t"], v, series["distance"], contact)
    s = series["summary"]
    f.update({"label": run.variant.label, "run": run.dir, "reused": run.reused,
              "wall_seconds": s.get("wall_seconds"), "steps": s.get("steps"),
              "substeps": s.get("plan", {}).get("solid_solver", {}).get("substeps"),
              "command": " ".join(shlex.quote(w) for w in run.command()),
              "contact_data": ("wall force > 1 % of its peak" if run.wall_kind == "HARD"
                               else "contact_nodes (inside the repulsive range)"),
              "max_substeps": int(series["substeps"].max()) if "substeps" in series else None})
    if norm == "cf":
        for key in ("rebound_velocity", "final_velocity", "late_mean_velocity"):
            if f.get(key) is not None:
                f[key + "_over_cf"] = f[key] * run.variant.v0 / CF
    return f


def check(claim, holds, **values):
    return {"claim": claim, "holds": bool(holds), **values}


def figure_checks(number, spec, rows):
    """The paper's findings for figure `number` as verdicts on the measured numbers."""
    vary = spec["vary"]
    xs = [r["parameter"] for r in rows]
    checks = []

    def omega(r):
        o = r.get("oscillation")
        return o["omega"] if o else None

    if number in (7, 10):
        r = rows[0]
        ts = r["snapshot_times"]
        checks.append(check("the shell stops at the wall and its mean velocity reverses",
                            r["reversal_time"] is not None, reversal_time=r["reversal_time"]))
        if number == 7:
            checks.append(check("snapshot (b) (t = 600) is near the maximum compression: the mean "
                                "velocity reverses between (a) and (c)",
                                r["reversal_time"] is not None and ts[0] <= r["reversal_time"] <= ts[2],
                                snapshot_times=ts, reversal_time=r["reversal_time"]))
            checks.append(check("the filled shell leaves the hard wall slower than v0",
                                r["rebound_velocity"] is not None and 0 < r["rebound_velocity"] < 1,
                                rebound_velocity=r["rebound_velocity"]))
        else:
            checks.append(check("at eps = 1 the shell stays bound to the adhesive wall",
                                not r["escaped"], escaped=r["escaped"]))
    if number == 8:
        reb = [r["rebound_velocity"] for r in rows]
        checks.append(check("every empty shell rebounds slightly slower than v0 (0 < v/v0 < 1: "
                            "energy left in ringing)",
                            all(v is not None and 0 < v < 1 for v in reb), rebound_velocity=reb))
        ct = [r["contact_time"] for r in rows]
        checks.append(check("the contact time falls with E", None not in ct and monotone(ct, False),
                            contact_time=ct, E=xs))
        rt = [r["reversal_time"] for r in rows]
        starts = [r["contact_start"] for r in rows]
        checks.append(check("the time from contact to reversal falls with E",
                            None not in rt and None not in starts
                            and monotone([a - b for a, b in zip(rt, starts)], False),
                            reversal_time=rt, contact_start=starts))
    if number == 9:
        reb = [r["rebound_velocity"] for r in rows]
        checks.append(check("the rebound speed falls with the shear viscosity",
                            None not in reb and monotone(reb, False), rebound_velocity=reb, eta=xs))
    if number == 11:
        esc = [r["escaped"] for r in rows]
        checks.append(check("eps = 0.2 escapes (mean v_x > 0, distance from the wall growing)",
                            esc[0], escaped=esc, epsilon=xs))
        checks.append(check("eps >= 0.4 binds the shell", not any(esc[1:]), escaped=esc))
    if number in (11, 12, 13):
        bound = [r for r in rows if not r["escaped"] and omega(r) is not None]
        w = [omega(r) for r in bound]
        name = {11: "ε", 12: "v0", 13: "E"}[number]
        checks.append(check(f"the bound shell's oscillation frequency rises with {name}",
                            len(w) >= 2 and monotone(w, True),
                            parameter=[r["parameter"] for r in bound], omega_R_over_cf=w))
        if number == 11:
            amp = [r.get("first_swing_amplitude") for r in bound]
            checks.append(check("the oscillation amplitude of the mean velocity falls with ε",
                                len(amp) >= 2 and None not in amp and monotone(amp, False),
                                parameter=[r["parameter"] for r in bound], amplitude=amp))
    if number == 14:
        # A shell that no longer oscillates (overdamped: no fit) counts as the most damped.
        g = [r["oscillation"]["gamma"] if r.get("oscillation") and r["oscillation"]["gamma"] is not None
             else math.inf for r in rows]
        checks.append(check("the oscillations damp faster with η", monotone(g, True),
                            gamma_cf_over_R=[x if math.isfinite(x) else None for x in g], eta=xs))
    return checks


def write_csv(path, spec, runs, all_series):
    norm = spec["norm"]
    t = all_series[0]["t"]
    header = ["step", "t_cf_over_R"] + [f"vx_over_{norm}[{r.variant.label.replace(' ', '')}]"
                                        for r in runs]
    columns = [all_series[0]["step"], t]
    for r, s in zip(runs, all_series):
        columns.append(s["vx"] / (r.variant.v0 if norm == "v0" else CF))
    n = min(len(c) for c in columns)
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        for i in range(n):
            w.writerow([int(columns[0][i])] + [f"{c[i]:.9g}" for c in columns[1:]])
    return header


def plot(path, number, spec, runs, all_series, scale, snapshot_steps=None, snapshots=None):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    norm = spec["norm"]
    if snapshots:
        image = plt.imread(snapshots)
        height = 4.2 + 11.0 * image.shape[0] / image.shape[1]
        fig, (top, ax) = plt.subplots(2, 1, figsize=(11, height),
                                      gridspec_kw={"height_ratios": [height - 4.2, 4.2]})
        top.imshow(image)
        top.set_axis_off()
        top.set_title(", ".join(f"({tag}) t = {step} (t c_f/R = {step / runs[0].geometry.r_over_cf:.2f})"
                                for tag, step in zip("abc", snapshot_steps)), fontsize=9)
    else:
        fig, ax = plt.subplots(figsize=(6.5, 4.2))
    for r, s in zip(runs, all_series):
        ax.plot(s["t"], s["vx"] / (r.variant.v0 if norm == "v0" else CF), lw=1.2, label=r.variant.label)
    for step in snapshot_steps or []:
        ax.axvline(step / runs[0].geometry.r_over_cf, color="gray", ls=":", lw=0.8)
    ax.axhline(0, color="gray", lw=0.5)
    ax.set_xlabel("t c_f / R")
    ax.set_ylabel("v_x / v0" if norm == "v0" else "v_x / c_f")
    g = runs[0].geometry
    ax.set_title(f"Fig. {number}: {spec['title']}\nR = {g.R:g}, h = {g.h:g}"
                 + ("" if scale == 1 else f" (scale {scale:g})"), fontsize=9)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def render_snapshots(run, steps, arrow_scales, out, number):
    """DIR/figN_snapshots.png: the shell coloured by u_eq (half cut away) and the fluid velocity
    at `steps`, one panel each, by scripts/render_snapshot.py (the paper's cone scale factors,
    times the scale S so that arrows keep their size relative to the shell). Returns the PNG,
    or None (the reason printed) when the renderer is not there."""
    renderer = os.path.join(REPO, "scripts", "render_snapshot.py")
    if not os.path.exists(renderer):
        print(f"lbmlsm figure {number}: {renderer} not found: the snapshots are not rendered "
              f"(the field files are in {run.dir})", file=sys.stderr)
        return None
    png = os.path.join(out, f"fig{number}_snapshots.png")
    command = [sys.executable, renderer, run.dir, "--step"] + [str(s) for s in steps] + \
        ["--arrow-scale"] + [f"{a * run.scale:g}" for a in arrow_scales] + ["--out", png]
    print("$ " + " ".join(shlex.quote(w) for w in command), file=sys.stderr, flush=True)
    subprocess.run(command, check=True)
    return png


def _json_default(x):
    try:
        return x.item()
    except AttributeError:
        raise TypeError(repr(x))


def _fmt(x, spec="{:.3f}"):
    if x is None:
        return "–"
    if isinstance(x, bool):
        return "yes" if x else "no"
    return spec.format(x)


def print_findings(number, spec, rows, checks):
    print(f"Fig. {number}: {spec['title']}")
    print("| run | contact from | contact time | reversal | rebound v/v0 | escaped | "
          "ω R/c_f | γ R/c_f | amplitude | max substeps | wall time |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        o = r.get("oscillation") or {}
        wall = r.get("wall_seconds")
        print(f"| {r['label']} | {_fmt(r['contact_start'], '{:.2f}')} | {_fmt(r['contact_time'], '{:.2f}')} | "
              f"{_fmt(r['reversal_time'], '{:.2f}')} | {_fmt(r['rebound_velocity'])} | {_fmt(r['escaped'])} | "
              f"{_fmt(o.get('omega'))} | {_fmt(o.get('gamma'), '{:.4f}')} | "
              f"{_fmt(r.get('first_swing_amplitude'))} | {_fmt(r.get('max_substeps') or r.get('substeps'), '{}')} | "
              f"{_fmt(wall, '{:.0f} s')}{' (reused)' if r['reused'] else ''} |")
    for c in checks:
        print(f"- {'holds' if c['holds'] else 'DOES NOT HOLD'}: {c['claim']}")


