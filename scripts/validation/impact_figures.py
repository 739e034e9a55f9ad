#!/usr/bin/python3
"""Paper Figs. 7-14: a capsule hitting a hard wall (Sec. III B) or an adhesive wall (Sec. III C).

  scripts/lbmlsm figure N --out DIR [--scale S] [--jobs J]        (N = 7 ... 14)

runs figure N's set of scenes (scenarios/impact_*.textproto with --set overrides) into
DIR/<run>/ and writes DIR/figN.png, DIR/figN.csv (mean LSM node velocity v_x / v0, or v_x / c_f
for Fig. 12, against t c_f / R) and DIR/figN_findings.json (the numbers the paper's findings are
about, with a holds/does-not-hold verdict per finding). Figs. 7 and 10 also render the shell and
fluid at the paper's times (DIR/figN_snapshots.png, scripts/render_snapshot.py). A run that
already exists in DIR with status "completed" and the same merged scene is reused, so a figure
is rebuilt cheaply (--rerun forces new runs).

--scale S scales R = 50 S, h = 10 S, the free flight before contact and the run length (time in
R/c_f), and keeps v0, rho_s, rho_f, E, eta, eta_B (so c_s/c_f and the Mach number stay) and the
wall's sigma, epsilon and range (cutoff - wall = 2 for Eq. 18, 2^(1/6) sigma for Eq. 19) in
lattice units. It cannot keep sigma / R (the contact is relatively 1/S times wider and softer),
the lattice resolution of the shell (h = 10 S nodes across; Fig. 3: the LSM shell's breathing
frequency is off by ~9 % at h = 2) or the Reynolds number v0 R / nu (S times smaller).
"""
import argparse
import concurrent.futures
import json
import math
import os
import shlex
import subprocess
import sys
from fractions import Fraction

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

CF = 1.0 / math.sqrt(3.0)  # speed of sound of the D3Q19 fluid, c_f
PAPER_R, PAPER_H, PAPER_V0 = 50.0, 10.0, 0.02
LJ_RANGE = 2.0 ** (1.0 / 6.0)  # r_{x,c} - r_{x,w} in units of sigma (Eq. 19)

# Paper geometry (R = 50, h = 10, wall at -58): the outermost LSM nodes are at x = -54 (sites
# have |r| < a = 55), 4 lattice units from the wall. A node is stopped at APPROACH from the wall:
# for Eq. (18) where sigma exp(-d/sigma) = M v0^2/2 (d = 0.2 ln(0.4/0.0045) = 0.897 at M = 11.25,
# v0 = 0.02), for Eq. (19) at the repulsive range 2^(1/6) sigma = 0.898 (sigma = 0.8). --scale S
# scales the free flight 4 - APPROACH (3.10 at R = 50) and keeps APPROACH, so that the shell
# meets the wall at the paper's t c_f/R whatever S (the wall's range stays in lattice units).
# The cutoff stays 2 above the wall for both kinds: Eq. (18)'s -56 (exp(-2/0.2) = 4.5e-5 at the
# cutoff; at S < 0.4 the outermost nodes start inside it, feeling < 3e-4 each) and, for
# Eq. (19), the cut of the attractive tail at 2.5 sigma (solid_solver wall_force.hpp: the escape
# work of a node is 1.6 % below the uncut epsilon).
WALL_CUTOFF = 2.0  # cutoff - position
NODE_MASS = 11.25  # rho_s dx^3


def approach(kind, sigma):
    """Distance from the wall at which the wall stops an incoming node (see above)."""
    if kind == "HARD":
        return sigma * math.log(sigma / (0.5 * NODE_MASS * PAPER_V0 ** 2))
    return LJ_RANGE * sigma


SCENES = {
    "hard_vacuo": {"file": "impact_hard_vacuo.textproto", "wall": "HARD", "fluid": False,
                   "E": 1.5625, "sigma": 0.2, "epsilon": None, "eta": None, "duration": 40.0},
    "hard_filled": {"file": "impact_hard_filled.textproto", "wall": "HARD", "fluid": True,
                    "E": 1.5625, "sigma": 0.2, "epsilon": None, "eta": 1 / 6, "duration": 40.0},
    "adhesive_filled": {"file": "impact_adhesive_filled.textproto", "wall": "ADHESIVE",
                        "fluid": True, "E": 6.25, "sigma": 0.8, "epsilon": 1.0, "eta": 1 / 6,
                        "duration": 50.0},
}


def frac(x):
    """A parameter as the paper writes it: 25/16, 7/6, 0.2."""
    f = Fraction(x).limit_denominator(64)
    if abs(float(f) - x) > 1e-12 * max(1.0, abs(x)):
        return f"{x:g}"
    return str(f.numerator) if f.denominator == 1 else f"{f.numerator}/{f.denominator}"


class Variant:
    """One run of a figure: the scene's defaults with E, eta, epsilon or v0 changed."""

    def __init__(self, scene, label, E=None, eta=None, epsilon=None, v0=PAPER_V0, default=False):
        base = SCENES[scene]
        self.scene = scene
        self.label = label
        self.E = base["E"] if E is None else E
        self.eta = base["eta"] if eta is None else eta
        self.epsilon = base["epsilon"] if epsilon is None else epsilon
        self.v0 = v0
        self.default = default  # the scene's own parameters (shared by Figs. 7/9, 10-13)

    def key(self):
        parts = [self.scene, f"E{frac(self.E)}", f"v{self.v0:g}"]
        if self.eta is not None:
            parts.append(f"eta{frac(self.eta)}")
        if self.epsilon is not None:
            parts.append(f"eps{self.epsilon:g}")
        return "_".join(parts).replace("/", "-")


def E_of(cs_over_cf, rho_s=11.25):
    return 5.0 / 6.0 * rho_s * (cs_over_cf * CF) ** 2


# Values the paper gives: Fig. 11 eps = 0.2 ... 1.0, Fig. 12 v0 = 0.01, 0.02, 0.03 at eps = 1,
# Fig. 14 eta = 7/6, 31/6, 127/6. Chosen here (the text gives none): Figs. 8 and 13 E = 25/16,
# 25/8, 25/4, 25/2 (c_s/c_f = 0.71, 1, 1.41, 2: the two walls' defaults and a factor 2 either
# way), Fig. 9 eta = 1/6 and Fig. 14's 7/6, 31/6, 127/6 (tau = 1, 4, 16, 64), eps = 0.2 ... 1 in
# steps of 0.2. Figs. 13 and 14 use the adhesive scene's eps = 1. Fig. 13 takes E = 25/8, 25/4
# (the scene's), 25/2: at E = 25/16 the eps = 1 wall strains a rim spring past the 50 % guard at
# paper scale (docs/validation.md, Fig. 13), so that run cannot complete.
E_SET = [25 / 16, 25 / 8, 25 / 4, 25 / 2]
E13_SET = [25 / 8, 25 / 4, 25 / 2]
ETA_SET = [1 / 6, 7 / 6, 31 / 6, 127 / 6]
FIGURES = {
    7: {"title": "fluid-filled shell on a hard wall: snapshots at t = 200, 600, 1000",
        "variants": [Variant("hard_filled", "η = 1/6", default=True)],
        "snapshots": (200, 600, 1000), "arrow_scales": (200, 1500, 200), "norm": "v0", "vary": "η"},
    8: {"title": "empty shell on a hard wall, several E",
        "variants": [Variant("hard_vacuo", f"E = {frac(E)}", E=E, default=E == 1.5625) for E in E_SET],
        "norm": "v0", "vary": "E"},
    9: {"title": "fluid-filled shell on a hard wall, several η",
        "variants": [Variant("hard_filled", f"η = {frac(e)}", eta=e, default=e == 1 / 6) for e in ETA_SET],
        "norm": "v0", "vary": "η"},
    10: {"title": "fluid-filled shell on an adhesive wall: snapshots at t = 300, 600, 900",
         "variants": [Variant("adhesive_filled", "ε = 1", default=True)],
         "snapshots": (300, 600, 900), "arrow_scales": (500, 500, 500), "norm": "v0", "vary": "ε"},
    11: {"title": "fluid-filled shell on an adhesive wall, several ε",
         "variants": [Variant("adhesive_filled", f"ε = {e:g}", epsilon=e, default=e == 1.0)
                      for e in (0.2, 0.4, 0.6, 0.8, 1.0)],
         "norm": "v0", "vary": "ε"},
    12: {"title": "fluid-filled shell on an adhesive wall (ε = 1), several v0",
         "variants": [Variant("adhesive_filled", f"v0 = {v:g}", v0=v, default=v == 0.02)
                      for v in (0.01, 0.02, 0.03)],
         "norm": "cf", "vary": "v0"},
    13: {"title": "fluid-filled shell on an adhesive wall (ε = 1), several E",
         "variants": [Variant("adhesive_filled", f"E = {frac(E)}", E=E, default=E == 6.25) for E in E13_SET],
         "norm": "v0", "vary": "E"},
    14: {"title": "fluid-filled shell on an adhesive wall (ε = 1), several η",
         "variants": [Variant("adhesive_filled", f"η = {frac(e)}", eta=e) for e in ETA_SET[1:]],
         "norm": "v0", "vary": "η"},
}


def outermost_site(a):
    """Largest integer i with i² < a² (the shell's sites are the integer points b <= |r| < a,
    solid_solver/src/shell_lattice.cpp), i.e. the x of the shell's outermost nodes is -i."""
    i = int(math.floor(a))
    while i * i >= a * a:
        i -= 1
    return i


class Geometry:
    """R, h, wall position and cutoff, steps at scale S for one scene."""

    def __init__(self, scene, scale, duration=None):
        base = SCENES[scene]
        self.R = PAPER_R * scale
        self.h = PAPER_H * scale
        x_out = -outermost_site(self.R + self.h / 2)
        x_out_paper = -outermost_site(PAPER_R + PAPER_H / 2)  # -54
        reach = approach(base["wall"], base["sigma"])
        free_flight = (x_out_paper - (-58.0)) - reach  # 3.10 at R = 50
        self.wall = x_out - reach - free_flight * scale
        self.cutoff = self.wall + WALL_CUTOFF
        self.duration = base["duration"] if duration is None else duration  # in R/c_f
        self.steps = int(round(self.duration * self.R / CF))
        self.r_over_cf = self.R / CF


def fragment(variant, scale, fields_every=0, duration=None):
    """The --set override of the scene for one run."""
    g = Geometry(variant.scene, scale, duration)
    wall = f"position: {g.wall!r} cutoff: {g.cutoff!r}"
    if variant.epsilon is not None:
        wall += f" epsilon: {variant.epsilon!r}"
    text = (f"steps: {g.steps} shell {{ middle_radius: {g.R!r} thickness: {g.h!r} "
            f"young_modulus: {variant.E!r} initial_velocity {{ x: {-variant.v0!r} }} }} "
            f"wall {{ {wall} }}")
    if variant.eta is not None:
        text += f" fluid {{ shear_viscosity: {variant.eta!r} }}"
    if fields_every:
        text += f" output {{ fields_every: {fields_every} }}"
    return text


def snapshot_plan(spec, scale):
    """(fields_every, [steps]) for a snapshot figure: the paper's times t·S, written as multiples
    of one snapshot period so that fields_every hits each of them exactly."""
    times = spec["snapshots"]
    period = math.gcd(*times)
    every = max(1, int(round(period * scale)))
    return every, [every * (t // period) for t in times]


def fields_every_for(variant, scale):
    """Field snapshots for the scene's default run: Figs. 7/10 render them, and Figs. 9 and
    11-13 share that run (the same scene text) so it is computed once."""
    if not variant.default:
        return 0
    for spec in FIGURES.values():
        if "snapshots" in spec and spec["variants"][0].scene == variant.scene:
            return snapshot_plan(spec, scale)[0]
    return 0


def lbmlsm():
    return [sys.executable, os.path.join(REPO, "scripts", "lbmlsm")]


def build_dir():
    return os.environ.get("LBMLSM_BUILD_DIR", os.path.join(REPO, "build"))


def merged_scene_text(scene_file, fragment_text):
    """The merged scene as the coupler prints it (--plan), to compare with a finished run."""
    result = subprocess.run([os.path.join(build_dir(), "bin", "coupler"), "--plan", "--scene",
                             scene_file, "--set", fragment_text], capture_output=True, text=True)
    if result.returncode != 0:
        raise SystemExit(f"lbmlsm figure: the scene {scene_file} with --set '{fragment_text}' is "
                         f"refused:\n{result.stderr}")
    return json.loads(result.stdout)["scene_text"]


def completed_with(run_dir, scene_text):
    """True when run_dir holds a completed run of exactly this scene."""
    try:
        with open(os.path.join(run_dir, "summary.json")) as f:
            summary = json.load(f)
        if summary.get("status") != "completed":
            return False
        import h5py
        with h5py.File(os.path.join(run_dir, "observables.h5"), "r") as f:
            recorded = f.attrs["scene"]
        recorded = recorded.decode() if isinstance(recorded, bytes) else str(recorded)
        return recorded == scene_text
    except (OSError, KeyError, ValueError):
        return False


class Run:
    def __init__(self, variant, scale, out, duration=None):
        self.variant = variant
        self.scale = scale
        self.fields_every = fields_every_for(variant, scale)
        suffix = ("" if scale == 1 else f"_s{scale:g}") + ("" if duration is None else f"_T{duration:g}")
        self.wall_kind = SCENES[variant.scene]["wall"]
        self.dir = os.path.join(out, variant.key() + suffix)
        self.scene_file = os.path.join(REPO, "scenarios", SCENES[variant.scene]["file"])
        self.fragment = fragment(variant, scale, self.fields_every, duration)
        self.geometry = Geometry(variant.scene, scale, duration)
        self.reused = False

    def command(self, threads=None):
        c = lbmlsm() + ["run", self.scene_file, "--out", self.dir, "--quiet", "--set", self.fragment]
        return c + (["--threads", str(threads)] if threads else [])

    def ensure(self, threads=None, rerun=False, log=sys.stderr):
        text = merged_scene_text(self.scene_file, self.fragment)
        if not rerun and completed_with(self.dir, text):
            self.reused = True
            print(f"lbmlsm figure: reusing {self.dir} (completed, same scene)", file=log, flush=True)
            return self
        os.makedirs(self.dir, exist_ok=True)
        command = self.command(threads)
        print("$ " + " ".join(shlex.quote(w) for w in command), file=log, flush=True)
        with open(os.path.join(self.dir, "figure_launcher.log"), "w") as out:
            result = subprocess.run(command, stdout=out, stderr=subprocess.STDOUT)
        if result.returncode != 0:
            with open(os.path.join(self.dir, "figure_launcher.log")) as f:
                tail = f.read().splitlines()[-15:]
            raise SystemExit(f"lbmlsm figure: run {self.dir} failed (exit {result.returncode}):\n"
                             + "\n".join(tail))
        return self

    def load(self):
        """Time series in the paper's units."""
        import h5py
        import numpy as np
        g = self.geometry
        series = {}
        with h5py.File(os.path.join(self.dir, "observables.h5"), "r") as f:
            o = f["observables"]
            series["step"] = o["step"][:]
            series["t"] = o["time"][:] / g.r_over_cf
            series["vx"] = o["mean_velocity"][:, 0]
            series["distance"] = (o["center_of_mass"][:, 0] - g.wall) / g.R
            for name in ("contact_nodes", "wall_force", "wall_energy", "substeps"):
                if name in o:
                    series[name] = np.asarray(o[name][:])
        with open(os.path.join(self.dir, "summary.json")) as f:
            series["summary"] = json.load(f)
        return series


def run_all(runs, jobs, threads, rerun):
    """Runs (or reuses) every run, `jobs` at a time; the same directory is never run twice."""
    unique = {}
    for r in runs:
        unique.setdefault(r.dir, r)
    if jobs <= 1:
        for r in unique.values():
            r.ensure(threads, rerun)
    else:
        with concurrent.futures.ThreadPoolExecutor(jobs) as pool:
            for f in [pool.submit(r.ensure, threads, rerun) for r in unique.values()]:
                f.result()
    for r in runs:
        r.reused = unique[r.dir].reused


def make_figure(number, out, scale=1.0, jobs=1, threads=None, rerun=False, duration=None):
    import impact_report  # findings, CSV, plot (numpy, matplotlib: loaded only here)
    spec = FIGURES[number]
    os.makedirs(out, exist_ok=True)
    runs = [Run(v, scale, out, duration) for v in spec["variants"]]
    run_all(runs, jobs, threads, rerun)
    all_series = [r.load() for r in runs]
    snapshot_steps = None
    if "snapshots" in spec:
        every, snapshot_steps = snapshot_plan(spec, scale)
    rows = []
    for r, s in zip(runs, all_series):
        f = impact_report.run_findings(r, s, spec["norm"])
        f["parameter"] = impact_report.parameter_of(r.variant, spec["vary"])
        if snapshot_steps:
            f["snapshot_steps"] = snapshot_steps
            f["snapshot_times"] = [k / r.geometry.r_over_cf for k in snapshot_steps]
        rows.append(f)
    checks = impact_report.figure_checks(number, spec, rows)
    snapshots = impact_report.render_snapshots(runs[0], snapshot_steps, spec["arrow_scales"], out,
                                               number) if snapshot_steps else None
    csv_path = os.path.join(out, f"fig{number}.csv")
    header = impact_report.write_csv(csv_path, spec, runs, all_series)
    png_path = os.path.join(out, f"fig{number}.png")
    impact_report.plot(png_path, number, spec, runs, all_series, scale, snapshot_steps, snapshots)
    g = runs[0].geometry
    findings = {"figure": number, "title": spec["title"], "scale": scale, "R": g.R, "h": g.h,
                "wall_position": g.wall, "wall_cutoff": g.cutoff, "steps": g.steps,
                "R_over_cf": g.r_over_cf, "normalisation": spec["norm"], "varied": spec["vary"],
                "time_unit": "R/c_f", "velocity_unit": "v0 (the run's own)",
                "csv_columns": header, "runs": rows, "checks": checks,
                "snapshots": snapshots}
    with open(os.path.join(out, f"fig{number}_findings.json"), "w") as f:
        json.dump(findings, f, indent=1, default=impact_report._json_default)
    impact_report.print_findings(number, spec, rows, checks)
    print(f"wrote {png_path}, {csv_path}, {os.path.join(out, f'fig{number}_findings.json')}",
          file=sys.stderr)
    return findings


def figure_sets():
    """One line per figure for --help: what it runs."""
    lines = []
    for n, spec in FIGURES.items():
        v = spec["variants"]
        scene = SCENES[v[0].scene]["file"]
        labels = ", ".join(x.label for x in v)
        extra = f"; snapshots at t = {', '.join(map(str, spec['snapshots']))}" if "snapshots" in spec else ""
        lines.append(f"  {n:2d}  {scene}: {labels}{extra}")
    return "\n".join(lines)


def add_arguments(p):
    p.add_argument("number", type=int, choices=sorted(FIGURES), metavar="N",
                   help="figure number, 7 ... 14")
    p.add_argument("--out", required=True, help="directory of the runs and the figure files")
    p.add_argument("--scale", type=float, default=1.0,
                   help="R = 50 S, h = 10 S, free flight and run length scaled with S; sigma, "
                        "epsilon, E, eta, rho, v0 kept (default 1: the paper's scale)")
    p.add_argument("--duration", type=float, metavar="T",
                   help="run length in R/c_f (default 40 for the hard wall, 50 for the adhesive "
                        "wall)")
    p.add_argument("--jobs", type=int, default=1, help="runs at a time (default 1)")
    p.add_argument("--threads", type=int, help="OpenMP threads per solver process")
    p.add_argument("--rerun", action="store_true", help="run again even if a completed run exists")


def epilog():
    return ("Figures (the runs of each; E, eta, epsilon in lattice units, v0 = 0.02 unless "
            "given):\n" + figure_sets() + "\n\nOutputs: DIR/figN.png, DIR/figN.csv (step, "
            "t_cf_over_R, one vx_over_v0[...] or vx_over_cf[...] column per run), "
            "DIR/figN_findings.json, DIR/<run>/ (each run's outputs); Figs. 7 and 10 also "
            "DIR/figN_snapshots.png.")


def main(argv=None):
    p = argparse.ArgumentParser(prog="lbmlsm figure", description=__doc__, epilog=epilog(),
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    add_arguments(p)
    args = p.parse_args(argv)
    return run_from_args(args)


def run_from_args(args):
    if not (0 < args.scale <= 1.5):
        raise SystemExit(f"lbmlsm figure: --scale {args.scale} must be in (0, 1.5]")
    if args.jobs < 1:
        raise SystemExit(f"lbmlsm figure: --jobs {args.jobs} must be >= 1")
    if args.duration is not None and not args.duration > 0:
        raise SystemExit(f"lbmlsm figure: --duration {args.duration} must be > 0")
    make_figure(args.number, args.out, args.scale, args.jobs, args.threads, args.rerun,
                args.duration)
    return 0


if __name__ == "__main__":
    sys.exit(main())
