#!/usr/bin/python3
"""Runs scenes with two builds and compares their outputs bit for bit.

usage: bench/compare_builds.py OLD_BUILD NEW_BUILD [--steps N] [--scenes S1,S2,...] [--out DIR]

For each scene (default: every scenarios/*.textproto that couples a fluid and a shell, plus the
in-vacuo breathing scene) both builds run `scripts/lbmlsm run SCENE --set 'steps: N' --quiet`
(the launcher of this checkout, with LBMLSM_BUILD_DIR set to each build in turn, old first),
and every dataset of the two observables.h5 files is compared with numpy.array_equal (NaN equal
to NaN). Prints one line per scene with the wall times of both runs and the number of datasets
that differ; the exit status is 1 if any dataset differs or a run fails.

What it is for: an optimisation that claims bit-identical results (docs/performance.md) shows it
end to end, through the real processes, for every scene, in one command. The timings it prints
are whole-command wall times of single runs, not a benchmark: use `scripts/lbmlsm bench coupled`
for those.

Needs Debian's python3-h5py and python3-numpy (run with /usr/bin/python3).
"""
import argparse
import glob
import os
import shutil
import subprocess
import sys
import tempfile
import time

import h5py
import numpy as np

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DEFAULT_SCENES = [
    "breathing_vacuo",
    "breathing_filled",
    "impact_hard_filled",
    "impact_adhesive_filled",
    "translating_filled",
]


def datasets(path):
    names = []
    with h5py.File(path, "r") as f:
        f.visititems(lambda n, o: names.append(n) if isinstance(o, h5py.Dataset) else None)
    return names


def differing(a_path, b_path):
    """Names of the datasets that differ (or exist in only one file)."""
    out = []
    with h5py.File(a_path, "r") as a, h5py.File(b_path, "r") as b:
        names_a, names_b = set(datasets(a_path)), set(datasets(b_path))
        out += sorted(names_a ^ names_b)
        for name in sorted(names_a & names_b):
            x, y = a[name][()], b[name][()]
            if isinstance(x, np.ndarray) and x.dtype.kind in "fc":
                same = x.shape == y.shape and np.array_equal(x, y, equal_nan=True)
            else:
                same = np.array_equal(x, y)
            if not same:
                out.append(name)
    return out


def run(build, scene, steps, out_dir):
    env = dict(os.environ, LBMLSM_BUILD_DIR=os.path.abspath(build))
    env.setdefault("OMP_WAIT_POLICY", "passive")
    cmd = [sys.executable, os.path.join(REPO, "scripts", "lbmlsm"), "run",
           os.path.join(REPO, "scenarios", scene + ".textproto"), "--set", f"steps: {steps}",
           "--out", out_dir, "--quiet"]
    start = time.monotonic()
    done = subprocess.run(cmd, env=env, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                          text=True)
    return done.returncode, time.monotonic() - start, done.stdout


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter,
                                epilog=__doc__.split("\n\n", 1)[1])
    p.add_argument("old_build")
    p.add_argument("new_build")
    p.add_argument("--steps", type=int, default=200, help="coupling steps per run (default 200)")
    p.add_argument("--scenes", default=",".join(DEFAULT_SCENES),
                   help="comma-separated scene names from scenarios/ (default: %(default)s)")
    p.add_argument("--out", help="keep the runs in this directory (default: a temporary one)")
    args = p.parse_args()
    for build in (args.old_build, args.new_build):
        if not os.path.isdir(os.path.join(build, "bin")):
            p.error(f"{build}: no bin/ directory (a build directory is expected)")
    scenes = [s for s in args.scenes.split(",") if s]
    known = {os.path.basename(f)[:-len(".textproto")]
             for f in glob.glob(os.path.join(REPO, "scenarios", "*.textproto"))}
    unknown = [s for s in scenes if s not in known]
    if unknown:
        p.error(f"unknown scene(s) {', '.join(unknown)}; scenarios/ has {', '.join(sorted(known))}")
    root = args.out or tempfile.mkdtemp(prefix="lbmlsm-compare-")
    failed = False
    for scene in scenes:
        dirs = [os.path.join(root, scene, tag) for tag in ("old", "new")]
        results = []
        for build, d in zip((args.old_build, args.new_build), dirs):
            shutil.rmtree(d, ignore_errors=True)
            results.append(run(build, scene, args.steps, d))
        if any(rc != 0 for rc, _, _ in results):
            failed = True
            for (rc, _, text), tag in zip(results, ("old", "new")):
                if rc != 0:
                    print(f"{scene}: the {tag} run failed (exit {rc}):\n{text}")
            continue
        diff = differing(*(os.path.join(d, "observables.h5") for d in dirs))
        failed = failed or bool(diff)
        print(f"{scene:24s} {args.steps} steps: old {results[0][1]:7.1f} s, new {results[1][1]:7.1f} s; "
              f"{len(datasets(os.path.join(dirs[0], 'observables.h5')))} datasets, {len(diff)} differ"
              + (f": {', '.join(diff[:8])}" if diff else ""))
    if not args.out:
        shutil.rmtree(root, ignore_errors=True)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
