"""`lbmlsm bench coupled`: the per-step split of a coupled run through the real processes.

Runs SCENE (default the paper-scale filled breathing shell) for N steps with `lbmlsm run`, reads
its summary.json and prints per-step milliseconds of the whole step and of its parts, then the
fluid nodes' memory roofline measured in the same invocation (bench_fluid --stream19, the
in-place stream over 19 padded arrays as long as the fluid's node count at step 0, run twice
right after the coupled run; the median of the two medians). Roofline time = 304 B × fluid
nodes / that bandwidth; ratio = whole step / roofline. docs/performance.md explains each figure.

Parts (per step, from summary.json):
  solid compute        timing.SOLID.compute_seconds, with its compute_parts (forces_in: the
                       fluid forces copied in with the per-step guard; lsm: the LSM substeps;
                       guards: the full check; interface_out: the reply's positions and
                       velocities; observables) and the rest (e.g. a checkpoint)
  fluid compute        timing.FLUID.compute_seconds, with its compute_parts (classification,
                       eq13, lattice, eq16) and the rest (observables, force sum, copies)
  exchange             the coupler's channels during the loop (timing.coupler.loop_exchange_
                       seconds: serialising, sending, receiving, parsing), its NaN checks
                       (check_seconds, printed apart) and the participants' own exchange_seconds
                       (receiving and checking each request, sending each reply)
  waiting              transit and wake-up: for each participant, the coupler's time blocked on
                       it (coupler_wait_seconds) minus the participant's compute and exchange.
                       Over ipc that is ZeroMQ's hand-over through both I/O threads: three thread
                       wake-ups per message, four messages per step (docs/performance.md,
                       "Exchange and waiting"). A participant preempted inside a send (its
                       exchange) while the coupler already runs makes it read low on a loaded
                       machine; the sum of the parts is unaffected
  recording            the trace hooks (timing.coupler.record_seconds; 0 without --record)
The whole step is timing.coupler.loop_seconds / steps (the step loop, without the set-up). The
parts are measured independently of it; what neither covers (observables.h5, the running
summary, progress) is the `unaccounted` line.
"""
import argparse
import json
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile

DEFAULT_SCENE = "scenarios/breathing_filled.textproto"


def parser():
    p = argparse.ArgumentParser(
        prog="lbmlsm bench coupled", description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--steps", type=int, default=50, help="coupling steps (default 50)")
    p.add_argument("--scene", default=DEFAULT_SCENE, help=f"scene file (default {DEFAULT_SCENE})")
    p.add_argument("--set", action="append", metavar="FRAGMENT",
                   help="textproto fragment merged over the scene (repeatable), e.g. "
                        "'shell { middle_radius: 10 thickness: 3 }'")
    p.add_argument("--threads", type=int, help="OpenMP threads per solver process (as lbmlsm run)")
    p.add_argument("--no-shared-arrays", action="store_true",
                   help="the step arrays as raw frames through the sockets (as lbmlsm run)")
    p.add_argument("--solid-command", metavar="CMD",
                   help="another solid participant (as lbmlsm run), e.g. an older solid_solver "
                        "binary, to compare builds in one sitting")
    p.add_argument("--fluid-command", metavar="CMD", help="as --solid-command, for the fluid")
    p.add_argument("--out", help="keep the run's outputs here (default: a temporary directory, "
                                 "removed afterwards)")
    p.add_argument("--stream-passes", type=int, default=5,
                   help="passes of the 19-array stream before and after the run (default 5)")
    p.add_argument("--json", metavar="FILE", help="also write the figures to FILE as JSON")
    return p


def load_average():
    try:
        with open("/proc/loadavg") as f:
            return " ".join(f.read().split()[:3])
    except OSError:
        return "?"


def stream19(executable, nodes, passes, threads, env):
    """Bandwidths (GB/s) of `passes` passes of bench_fluid --stream19 over `nodes` nodes."""
    command = [executable("bench_fluid"), "--stream19", str(nodes), "--repetitions", str(passes)]
    run_env = dict(env)
    if threads:
        run_env["OMP_NUM_THREADS"] = str(threads)
    result = subprocess.run(command, capture_output=True, text=True, env=run_env)
    if result.returncode != 0:
        sys.exit(f"lbmlsm bench coupled: {' '.join(command)} failed: {result.stderr.strip()}")
    m = re.search(r"bandwidth ([0-9.]+) GB/s \(min ([0-9.]+), max ([0-9.]+)", result.stdout)
    if not m:
        sys.exit(f"lbmlsm bench coupled: unexpected bench_fluid output: {result.stdout!r}")
    return float(m.group(1)), float(m.group(2)), float(m.group(3))


def split(summary):
    """The per-step parts (seconds per step) of a completed run's summary.json."""
    steps = summary["steps"] - summary.get("restart", {}).get("step", 0)
    if steps <= 0:
        sys.exit("lbmlsm bench coupled: the run did no steps")
    timing = summary["timing"]
    coupler = timing["coupler"]
    peers = [name for name in summary["processes"]]
    solid, fluid = peers[0], (peers[1] if len(peers) > 1 else None)
    per = lambda seconds: seconds / steps  # noqa: E731
    parts = {"whole": per(coupler["loop_seconds"]),
             "solid": per(timing[solid]["compute_seconds"])}
    solid_parts = {}
    reported = timing[solid].get("compute_parts", {})
    if reported:  # solid_solver's; another solid may report none
        for name in ("forces_in", "lsm", "guards", "interface_out", "observables"):
            solid_parts[name] = per(reported.get(name, 0.0))
        solid_parts["other"] = parts["solid"] - sum(solid_parts.values())
    fluid_parts = {}
    if fluid:
        t = timing[fluid]
        parts["fluid"] = per(t["compute_seconds"])
        for name in ("classification", "eq13", "lattice", "eq16"):
            fluid_parts[name] = per(t.get("compute_parts", {}).get(name, 0.0))
        fluid_parts["other"] = parts["fluid"] - sum(fluid_parts.values())
    else:
        parts["fluid"] = 0.0
    participants_exchange = sum(timing[p]["exchange_seconds"] for p in peers)
    parts["exchange_coupler"] = per(coupler["loop_exchange_seconds"] + coupler["check_seconds"])
    parts["exchange_coupler_checks"] = per(coupler["check_seconds"])
    parts["exchange_participants"] = per(participants_exchange)
    parts["exchange"] = parts["exchange_coupler"] + parts["exchange_participants"]
    parts["waiting"] = per(sum(timing[p]["coupler_wait_seconds"] - timing[p]["compute_seconds"]
                               - timing[p]["exchange_seconds"] for p in peers))
    parts["recording"] = per(coupler.get("record_seconds", 0.0))
    parts["sum"] = (parts["solid"] + parts["fluid"] + parts["exchange"] + parts["waiting"]
                    + parts["recording"])
    parts["unaccounted"] = parts["whole"] - parts["sum"]
    return steps, parts, fluid_parts, solid_parts


def fluid_node_count(out):
    """Fluid nodes of step 0 (observables.h5), the nodes the roofline counts."""
    import h5py
    with h5py.File(os.path.join(out, "observables.h5"), "r") as f:
        nodes = f["observables/fluid_nodes"][:] if "observables/fluid_nodes" in f else None
    return int(nodes[0]) if nodes is not None and len(nodes) else 0


def main(argv, executable, repo):
    args = parser().parse_args(argv)
    if args.steps < 1:
        sys.exit("lbmlsm bench coupled: --steps must be at least 1")
    scene = args.scene if os.path.isabs(args.scene) or os.path.exists(args.scene) \
        else os.path.join(repo, args.scene)
    out = args.out or tempfile.mkdtemp(prefix="lbmlsm-bench-")
    env = dict(os.environ)
    env.setdefault("OMP_WAIT_POLICY", "passive")
    try:
        load_before = load_average()
        command = [sys.executable, os.path.join(repo, "scripts", "lbmlsm"), "run", scene, "--out", out,
                   "--quiet", "--set", f"steps: {args.steps}"]
        for fragment in args.set or []:
            command += ["--set", fragment]
        if args.threads:
            command += ["--threads", str(args.threads)]
        if args.no_shared_arrays:
            command.append("--no-shared-arrays")
        if args.solid_command:
            command += ["--solid-command", args.solid_command]
        if args.fluid_command:
            command += ["--fluid-command", args.fluid_command]
        # The run first: its observables give the fluid node count the stream is sized by.
        result = subprocess.run(command, capture_output=True, text=True, env=env)
        if result.returncode != 0:
            sys.stderr.write(result.stdout + result.stderr)
            sys.exit(f"lbmlsm bench coupled: the run failed (exit code {result.returncode})")
        with open(os.path.join(out, "summary.json")) as f:
            summary = json.load(f)
        steps, parts, fluid_parts, solid_parts = split(summary)
        nodes = fluid_node_count(out)
        bandwidths = []
        if nodes > 0:
            for _ in range(2):  # after the run, twice, as close to it as possible
                bandwidths.append(stream19(executable, nodes, args.stream_passes, args.threads, env))
        load_after = load_average()
    finally:
        if not args.out:
            shutil.rmtree(out, ignore_errors=True)

    ms = lambda seconds: 1e3 * seconds  # noqa: E731
    print(f"bench coupled: {os.path.relpath(scene, repo)}, {steps} steps, processes "
          f"{', '.join(summary['processes'])}; load average before {load_before}, after {load_after}")
    print(f"whole step                 {ms(parts['whole']):9.3f} ms")
    print(f"  solid compute            {ms(parts['solid']):9.3f} ms")
    for name, label in (("forces_in", "forces in"), ("lsm", "LSM steps"), ("guards", "guards"),
                        ("interface_out", "interface out"), ("observables", "observables"),
                        ("other", "other")):
        if name in solid_parts:
            print(f"    {label:<22} {ms(solid_parts[name]):9.3f} ms")
    print(f"  fluid compute            {ms(parts['fluid']):9.3f} ms")
    for name, label in (("classification", "classification"), ("eq13", "Eq. 13"),
                        ("lattice", "lattice"), ("eq16", "Eq. 16"), ("other", "other")):
        if name in fluid_parts:
            print(f"    {label:<22} {ms(fluid_parts[name]):9.3f} ms")
    print(f"  exchange                 {ms(parts['exchange']):9.3f} ms")
    print(f"    coupler                {ms(parts['exchange_coupler']):9.3f} ms "
          f"(NaN checks {ms(parts['exchange_coupler_checks']):.3f} ms)")
    print(f"    participants           {ms(parts['exchange_participants']):9.3f} ms")
    print(f"  waiting                  {ms(parts['waiting']):9.3f} ms")
    print(f"  recording                {ms(parts['recording']):9.3f} ms")
    print(f"  sum of the parts         {ms(parts['sum']):9.3f} ms (unaccounted {ms(parts['unaccounted']):.3f} ms)")
    roofline = None
    if bandwidths:
        all_medians = [b[0] for b in bandwidths]
        bandwidth = statistics.median(all_medians)
        roofline = nodes * 19 * 2 * 8 / (bandwidth * 1e9)
        print(f"19-array in-place bandwidth {bandwidth:.2f} GB/s (medians of {len(bandwidths)} x "
              f"{args.stream_passes} passes: {', '.join(f'{b:.2f}' for b in all_medians)}); "
              f"fluid nodes {nodes}: roofline {ms(roofline):.4g} ms (304 B per node update)")
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"steps": steps, "parts_seconds": parts, "fluid_parts_seconds": fluid_parts,
                       "solid_parts_seconds": solid_parts,
                       "fluid_nodes": nodes, "bandwidths_gbs": bandwidths,
                       "roofline_seconds": roofline, "load_before": load_before,
                       "load_after": load_after}, f, indent=1)
    if roofline:
        print(f"coupled step: {ms(parts['whole']):.3f} ms per step; roofline {ms(roofline):.4g} ms; "
              f"ratio {parts['whole'] / roofline:.1f}")
    else:
        print(f"coupled step: {ms(parts['whole']):.3f} ms per step; roofline n/a ms; ratio n/a")
    return 0
