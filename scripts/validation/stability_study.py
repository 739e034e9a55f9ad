#!/usr/bin/python3
"""Stability on stiff and extreme cases (issue 11): a suite of runs, one table.

  scripts/lbmlsm study stability --out DIR [--case NAME]... [--radius R] [--docs docs/stability.md]

Each case is a scene of scenarios/ with a few fields changed (--set fragments) to one extreme of
the parameter space the issue names: stiff shells (c_s/c_f up to 6), the thinnest shell, light
shells (rho_s/rho_f = 1 and below: the added-mass regime), low and the paper's highest
viscosities, fast impacts, strong adhesion, large initial strains, and time steps forced below
the stable one. Every case runs through the real processes (scripts/lbmlsm run) at a small
shell (default R = 12, h = 4; --radius scales R, h and the wall gap together) and is classified:

  stable      the run completed; the table gives what it measured (frequency error, rebound)
  refused     the scene was refused before any step (the message says why)
  stopped     a guard stopped the run at a step; the table names the guard and the step
  failed      the run failed some other way (a crash or a message no guard owns: a defect)

DIR/stability.md holds the table, DIR/stability.json the raw results. With --docs FILE the
table replaces the part of FILE between the lines `<!-- stability-study:begin -->` and
`<!-- stability-study:end -->` (added at the end of FILE if they are missing).
"""
import argparse
import json
import os
import re
import subprocess
import sys
import time

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
C_F = 3 ** -0.5

# Guards by the text that follows "fluid guard: " / "solid guard: " (docs/stability.md lists them),
# then refusals and other stops by words of their messages. The guard prefix is matched first: a
# guard's message also names the scene field to change, which may contain another keyword.
GUARD_PREFIXES = [
    ("fluid guard: non-finite", "fluid non-finite values"),
    ("fluid guard: negative density", "fluid negative density"),
    ("fluid guard: Mach", "fluid Mach number"),
    ("fluid guard: fluid mass drift", "fluid mass balance"),
    ("solid guard: wall speed", "solid wall speed (Mach)"),
    ("solid guard: non-finite", "solid non-finite values"),
    ("solid guard: spring strain", "spring strain"),
    ("solid guard: the shell's energy", "solid energy"),
]
GUARD_WORDS = [
    ("crossed the wall", "wall crossing"),
    ("time step unstable", "LSM stable time step"),
    ("substeps", "LSM stable time step"),
    ("leaves the fluid box", "fluid box"),
    ("Mach", "Mach limit"),
    ("wall", "wall"),
    ("box", "fluid box"),
    ("non-finite", "non-finite values"),
    ("NaN", "non-finite values"),
    ("allowed", "scene range check"),
]


def guard_of(text):
    for prefix, name in GUARD_PREFIXES:
        if prefix in text:
            return name, prefix
    for word, name in GUARD_WORDS:
        if word in text:
            return name, word
    return "", ""


IQN = "coupling { implicit { acceleration: IQN_ILS } }"
AITKEN = "coupling { implicit { acceleration: AITKEN } }"
MEAN = "coupling { wall_velocity: STEP_MEAN }"
IQN_MEAN = "coupling { wall_velocity: STEP_MEAN implicit { acceleration: IQN_ILS } }"


def cases(R, h):
    a = R + h / 2
    gap = 3.0 * R / 50 if R < 50 else 3.0
    gap = max(gap, 2.0)
    wall = -(a + gap)
    steps_breathing = max(300, int(round(2000 * R / 50)))
    steps_impact = max(400, int(round(2500 * R / 50)))
    geometry = f"shell {{ middle_radius: {R:g} thickness: {h:g} }}"
    hard = (f"steps: {steps_impact} {geometry} "
            f"wall {{ position: {wall:g} cutoff: {wall + 2:g} }}")
    adhesive = (f"steps: {steps_impact} {geometry} "
                f"wall {{ position: {wall:g} cutoff: {wall + 2:g} }}")
    filled = f"steps: {steps_breathing} {geometry}"
    return [
        # name, scene, fragments, what it probes
        ("paper_filled", "breathing_filled", [filled],
         "the paper's filled shell (E = 25/16, c_s/c_f = 0.71): the reference case"),
        # The wall speed of the breathing start scales like initial strain × c_s: at E = 100 a 1 %
        # strain drives the wall past Mach 0.4 (the fluid cannot follow), 0.1 % does not.
        ("stiff_E100", "breathing_filled",
         [filled, "shell { young_modulus: 100 initial_radial_strain: 0.001 }"],
         f"stiff shell, E = 100: c_s/c_f = {((6 * 100 / (5 * 11.25)) ** 0.5) / C_F:.2f}, "
         "initial strain 0.1 %"),
        ("stiff_E100_strain1pc", "breathing_filled",
         [filled, "shell { young_modulus: 100 }"],
         "the same stiff shell at the default 1 % initial strain (8x the paper shell's wall speed)"),
        ("stiff_E100_substeps1", "breathing_filled",
         [filled, "shell { young_modulus: 100 substeps: 1 }"],
         "stiff shell with the LSM step forced to one per coupling step"),
        ("thinnest_h2", "breathing_filled",
         [f"steps: {steps_breathing} shell {{ middle_radius: {R:g} thickness: 2 }}"],
         "the thinnest shell of Fig. 3, h = 2"),
        ("light_rho1", "breathing_filled", [filled, "shell { density: 1 }"],
         "light shell, rho_s/rho_f = 1 (added-mass regime)"),
        ("light_rho0.5", "breathing_filled", [filled, "shell { density: 0.5 }"],
         "light shell, rho_s/rho_f = 0.5"),
        ("light_rho0.1", "breathing_filled", [filled, "shell { density: 0.1 }"],
         "light shell, rho_s/rho_f = 0.1"),
        # The same light shells with implicit coupling (coupling.implicit, docs/protocol.md
        # "Sub-iterations"): the remedy of the added-mass instability.
        ("light_rho0.5_iqn", "breathing_filled", [filled, "shell { density: 0.5 }", IQN],
         "light shell, rho_s/rho_f = 0.5, implicit coupling (IQN-ILS)"),
        ("light_rho0.5_aitken", "breathing_filled", [filled, "shell { density: 0.5 }", AITKEN],
         "light shell, rho_s/rho_f = 0.5, implicit coupling (Aitken)"),
        ("light_rho0.1_iqn", "breathing_filled", [filled, "shell { density: 0.1 }", IQN],
         "light shell, rho_s/rho_f = 0.1, implicit coupling (IQN-ILS)"),
        # The converged implicit step is still unstable at 0.1 with the paper's end-of-step wall
        # velocity: the fluid's damping of the wall, evaluated at v(t+1) while the force is held
        # over the step, pumps the shell's modes above the coupling Nyquist frequency (omega_max
        # = 8.56 > pi at rho_s = 0.1). The step-mean wall velocity makes that damping dissipative.
        ("light_rho0.1_mean", "breathing_filled", [filled, "shell { density: 0.1 }", MEAN],
         "light shell, rho_s/rho_f = 0.1, explicit, step-mean wall velocity"),
        ("light_rho0.1_iqn_mean", "breathing_filled", [filled, "shell { density: 0.1 }", IQN_MEAN],
         "light shell, rho_s/rho_f = 0.1, IQN-ILS, step-mean wall velocity"),
        ("light_rho0.1_soft_iqn", "breathing_filled",
         [filled, "shell { density: 0.1 young_modulus: 0.2 }", IQN],
         "light shell, rho_s/rho_f = 0.1, IQN-ILS, E = 0.2 (omega_max = 3.06 < pi per step)"),
        ("stiff_E100_iqn", "breathing_filled", [filled, "shell { young_modulus: 100 }", IQN],
         "stiff shell, E = 100, implicit coupling (IQN-ILS): is the stop the lagged force?"),
        ("low_viscosity", "breathing_filled", [filled, "fluid { shear_viscosity: 0.0016666666666667 }"],
         "eta = 1/600: lambda = -1.98, near the -2 limit"),
        ("high_viscosity", "breathing_filled",
         [filled, "fluid { shear_viscosity: 21.166666666666668 bulk_viscosity: 6.666666666666667 }"],
         "the paper's highest viscosities, eta = 127/6, eta_B = 40/6"),
        ("large_strain_10pc", "breathing_filled", [filled, "shell { initial_radial_strain: 0.1 }"],
         "initial radial strain 10 %"),
        ("impact_hard_v0.02", "impact_hard_filled", [hard],
         f"hard wall, v0 = 0.02 (Mach {0.02 / C_F:.3f})"),
        ("impact_hard_v0.1", "impact_hard_filled", [hard, "shell { initial_velocity { x: -0.1 } }"],
         f"fast impact on the hard wall, v0 = 0.1 (Mach {0.1 / C_F:.3f})"),
        ("adhesive_eps1", "impact_adhesive_filled", [adhesive],
         "adhesive wall, epsilon = 1 (the paper's stiffest case)"),
        ("adhesive_eps5", "impact_adhesive_filled", [adhesive, "wall { epsilon: 5 }"],
         "strong adhesion, epsilon = 5"),
        ("adhesive_eps5_substeps1", "impact_adhesive_filled",
         [adhesive, "wall { epsilon: 5 } shell { substeps: 1 }"],
         "strong adhesion with the LSM step forced to one per coupling step"),
    ]


def classify(result, summary):
    text = ""
    if summary:
        text = str(summary.get("error") or "")
        if not text and summary.get("status") not in (None, "completed"):
            text = " ".join(str(m) for m in summary.get("last_messages", []))
    if not text:
        text = (result.stderr or "") + (result.stdout or "")
    status = summary.get("status") if summary else None
    if result.returncode == 0 and status in (None, "completed"):
        return "stable", "", ""
    steps = summary.get("steps", 0) if summary else 0
    guard, key = guard_of(text)
    lines = [ln.strip() for ln in text.splitlines() if ln.strip()]
    message = next((ln for ln in lines if key and key in ln), lines[-1] if lines else "")
    if not summary or steps == 0:
        return ("refused" if guard else "failed"), guard, message
    return ("stopped" if guard else "failed"), guard, message


def measured(summary):
    if not summary:
        return ""
    text = ""
    if summary.get("relative_error") is not None:
        text = f"frequency error {100 * summary['relative_error']:+.2f} %"
    implicit = summary.get("implicit_coupling")
    if implicit:
        text += (("; " if text else "") + f"{implicit['mean_iterations']:.2f} iterations per step"
                 f" (max {implicit['max_iterations_taken']}), {implicit['unconverged_steps']} unconverged")
    return text


def rebound(out):
    """Final mean x velocity of the shell over v0 for impact runs (from observables.h5)."""
    try:
        import h5py
        with h5py.File(os.path.join(out, "observables.h5"), "r") as f:
            v = f["observables/mean_velocity"][:, 0]
            return f"final mean v_x / v0 = {v[-1] / abs(v[0]):+.3f}" if v[0] != 0 else ""
    except Exception:
        return ""


def main(argv=None):
    p = argparse.ArgumentParser(prog="lbmlsm study stability", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", help="output directory (one sub-directory per case; required unless --list)")
    p.add_argument("--case", action="append", metavar="NAME", help="run only this case (repeatable)")
    p.add_argument("--radius", type=float, default=12.0, help="middle radius R (h = R/3; default 12)")
    p.add_argument("--list", action="store_true", help="list the cases and exit")
    p.add_argument("--reuse", action="store_true", help="reuse finished cases in OUT")
    p.add_argument("--docs", metavar="FILE", help="write the table into FILE between the markers")
    args = p.parse_args(argv)

    R = args.radius
    h = round(R / 3)
    all_cases = cases(R, h)
    if args.list:
        for name, scene, _, what in all_cases:
            print(f"{name:26s} {scene:24s} {what}")
        return 0
    if not args.out:
        p.error("--out is required")
    chosen = [c for c in all_cases if not args.case or c[0] in args.case]
    unknown = set(args.case or []) - {c[0] for c in all_cases}
    if unknown:
        sys.exit(f"stability study: unknown case(s) {sorted(unknown)}; --list shows them")

    os.makedirs(args.out, exist_ok=True)
    results = []
    for name, scene, sets, what in chosen:
        out = os.path.join(args.out, name)
        record = os.path.join(out, "stability_case.json")
        if args.reuse and os.path.exists(record):
            with open(record) as f:
                results.append(json.load(f))
            continue
        command = [sys.executable, os.path.join(REPO, "scripts", "lbmlsm"), "run",
                   os.path.join(REPO, "scenarios", scene + ".textproto"), "--out", out, "--quiet"]
        for fragment in sets:
            command += ["--set", fragment]
        print("$", " ".join(command), file=sys.stderr, flush=True)
        start = time.monotonic()
        result = subprocess.run(command, capture_output=True, text=True)
        seconds = time.monotonic() - start
        summary = None
        try:
            with open(os.path.join(out, "summary.json")) as f:
                summary = json.load(f)
        except (OSError, ValueError):
            pass
        outcome, guard, message = classify(result, summary)
        note = measured(summary) or (rebound(out) if "impact" in scene else "")
        row = {"case": name, "scene": scene, "set": sets, "probes": what, "outcome": outcome,
               "guard": guard, "message": message[:400], "steps": (summary or {}).get("steps", 0),
               "steps_requested": (summary or {}).get("steps_requested"),
               "measured": note, "wall_seconds": round(seconds, 1), "exit_code": result.returncode}
        os.makedirs(out, exist_ok=True)
        with open(record, "w") as f:
            json.dump(row, f, indent=1)
        results.append(row)
        print(f"{name}: {outcome} {guard} {note}", file=sys.stderr, flush=True)

    lines = [f"Stability suite at R = {R:g}, h = {h:g} (`scripts/lbmlsm study stability --out DIR"
             f"{'' if R == 12 else f' --radius {R:g}'}`).", "",
             "| case | probes | outcome | guard | at step | measured / message | wall s |",
             "|---|---|---|---|---|---|---|"]
    for r in results:
        where = "" if r["outcome"] == "stable" else str(r["steps"])
        detail = r["measured"] if r["outcome"] == "stable" else r["message"].replace("|", "/")
        lines.append(f"| `{r['case']}` | {r['probes']} | {r['outcome']} | {r['guard'] or '–'} | "
                     f"{where or '–'} | {detail or '–'} | {r['wall_seconds']} |")
    table = "\n".join(lines) + "\n"
    with open(os.path.join(args.out, "stability.md"), "w") as f:
        f.write(table)
    with open(os.path.join(args.out, "stability.json"), "w") as f:
        json.dump(results, f, indent=1)
    print(table)
    if args.docs:
        begin, end = "<!-- stability-study:begin -->", "<!-- stability-study:end -->"
        text = open(args.docs).read() if os.path.exists(args.docs) else "# Stability\n"
        block = f"{begin}\n{table}{end}"
        if begin in text and end in text:
            text = text[:text.index(begin)] + block + text[text.index(end) + len(end):]
        else:
            text = text.rstrip("\n") + "\n\n" + block + "\n"
        with open(args.docs, "w") as f:
            f.write(text)
    failed = [r["case"] for r in results if r["outcome"] == "failed"]
    if failed:
        print(f"stability study: {len(failed)} case(s) failed without a guard: {', '.join(failed)}",
              file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
