#!/usr/bin/python3
"""Measures the cost of `lbmlsm run --record`: runs a scene alternately without and with a trace
(interleaved, so that a noisy machine affects both alike) and prints the median wall time of the
coupling loop of each, their ratio, the trace size and the coupler's own recording time.

  bench/record_overhead.py SCENE [--set FRAGMENT]... [--runs 3] [--compression 1] [--keep DIR]

Wall time is summary.json's wall_seconds (the coupling loop, set-up excluded).
"""
import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def run(scene, fragments, out, trace=None, compression=None):
    command = [sys.executable, os.path.join(REPO, "scripts", "lbmlsm"), "run", scene, "--out", out, "--quiet"]
    for f in fragments:
        command += ["--set", f]
    if trace:
        command += ["--record", trace]
        if compression is not None:
            command += ["--record-compression", str(compression)]
    result = subprocess.run(command, capture_output=True, text=True)
    if result.returncode != 0:
        sys.exit(f"run failed:\n{result.stdout}\n{result.stderr}")
    with open(os.path.join(out, "summary.json")) as f:
        return json.load(f)


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("scene")
    parser.add_argument("--set", action="append", default=[])
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--compression", default="1",
                        help="comma-separated --record-compression levels to measure (default 1)")
    parser.add_argument("--scratch", default=None, help="directory for the runs (default: a temporary one)")
    args = parser.parse_args()
    import h5py  # Debian python3-h5py
    levels = [int(x) for x in args.compression.split(",")]
    scratch = args.scratch or tempfile.mkdtemp(prefix="lbmlsm-record-bench-")
    os.makedirs(scratch, exist_ok=True)
    off = []
    on = {level: {"wall": [], "record": [], "compress": [], "size": []} for level in levels}
    steps = nodes = 0
    for i in range(args.runs):
        s = run(args.scene, args.set, os.path.join(scratch, "off"))
        off.append(s["wall_seconds"])
        line = f"run {i + 1}: off {off[-1]:.2f} s"
        for level in levels:
            trace = os.path.join(scratch, "trace.h5")
            s = run(args.scene, args.set, os.path.join(scratch, "on"), trace, level)
            m = on[level]
            m["wall"].append(s["wall_seconds"])
            with h5py.File(trace, "r") as f:
                m["record"].append(float(f["steps/record_seconds"][:].sum()))
                m["compress"].append(float(f.attrs["compress_seconds"]))
                steps = len(f["steps/step"])
                nodes = len(f["interface/node_ids"])
            m["size"].append(os.path.getsize(trace))
            os.remove(trace)
            line += (f"; level {level}: {m['wall'][-1]:.2f} s (x{m['wall'][-1] / off[-1]:.3f}), "
                     f"{m['size'][-1] / 2**20:.1f} MiB, coupler {m['record'][-1]:.2f} s, "
                     f"compressor {m['compress'][-1]:.2f} s")
        print(line, flush=True)
    raw = steps * nodes * 3 * 3 * 8
    median = statistics.median
    print(f"{steps} steps, {nodes} interface nodes, {args.runs} runs; median wall time without trace "
          f"{median(off):.2f} s")
    for level, m in on.items():
        ratios = [b / a for a, b in zip(off, m["wall"])]
        print(f"  --record-compression {level}: median {median(m['wall']):.2f} s, ratio of medians "
              f"{median(m['wall']) / median(off):.3f}, median per-run ratio {median(ratios):.3f} "
              f"({', '.join(f'{r:.3f}' for r in ratios)}); trace {median(m['size']) / 2**20:.1f} MiB "
              f"({median(m['size']) / max(raw, 1):.2f} of the raw arrays); coupler recording "
              f"{median(m['record']):.2f} s, compressor thread {median(m['compress']):.2f} s")
    if not args.scratch:
        shutil.rmtree(scratch, ignore_errors=True)


if __name__ == "__main__":
    main()
