#!/usr/bin/python3
"""Measures what CURVE encryption (docs/protocol.md, Security) costs the paper-scale exchange.

  bench/curve_overhead.py [--nodes 207412] [--steps 20] [--repeats 5]
  bench/curve_overhead.py --run SCENE [--set FRAGMENT]... [--repeats 3]

Transport (default): one coupler link of one coupling step at paper scale, over loopback tcp
with the sockets channel.cpp uses (ROUTER bound, DEALER connected, same libzmq): the coupler
sends a request of 3n doubles (forces or positions: 5 MB for n = 207 412 interface nodes) and
the participant answers 6n doubles (positions and velocities: 10 MB). A coupling step moves
this on both links. Plain and CURVE pairs are measured alternately (`--repeats` rounds of
`--steps` round trips each), so a noisy machine affects both alike; prints the median time per
round trip, the throughput, and the CPU seconds of both ends (process CPU time: the ZeroMQ I/O
threads included), which is what encryption adds.

--run: the whole co-simulation, `lbmlsm run SCENE --transport tcp` with CURVE (the default)
and with --insecure, alternately; prints the median coupling-loop wall time (summary.json) and
the coupler's exchange seconds.
"""
import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time

import zmq

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def socket_pair(context, curve):
    server = context.socket(zmq.ROUTER)
    client = context.socket(zmq.DEALER)
    for s in (server, client):
        s.linger = 0
    if curve:
        server_public, server_secret = zmq.curve_keypair()
        client_public, client_secret = zmq.curve_keypair()
        server.curve_server = True
        server.curve_secretkey = server_secret
        client.curve_serverkey = server_public
        client.curve_publickey = client_public
        client.curve_secretkey = client_secret
        # No ZAP handler in this context: libzmq admits any client with the server key, which
        # is all a throughput measurement needs (the handshake is not timed).
    port = server.bind_to_random_port("tcp://127.0.0.1")
    client.connect(f"tcp://127.0.0.1:{port}")
    return server, client


def round_trips(curve, request, reply, steps):
    """(wall seconds, CPU seconds) of `steps` request/reply round trips after a warm-up one."""
    context = zmq.Context()
    server, client = socket_pair(context, curve)
    client.send(b"hello")
    identity, _ = server.recv_multipart()

    def one():
        server.send_multipart([identity, request], copy=False)
        client.recv(copy=False)
        client.send(reply, copy=False)
        server.recv_multipart(copy=False)

    one()  # warm-up: buffers, TCP window
    wall, cpu = time.perf_counter(), time.process_time()
    for _ in range(steps):
        one()
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    server.close()
    client.close()
    context.term()
    return wall, cpu


def transport(args):
    n = args.nodes
    request = os.urandom(3 * n * 8)  # random bytes: like the mantissas, incompressible
    reply = os.urandom(6 * n * 8)
    moved = len(request) + len(reply)
    print(f"libzmq {zmq.zmq_version()}, CURVE {zmq.has('curve')}; n = {n} interface nodes: "
          f"request {len(request) / 1e6:.2f} MB, reply {len(reply) / 1e6:.2f} MB per round trip")
    results = {False: [], True: []}
    for _ in range(args.repeats):
        for curve in (False, True):
            results[curve].append(round_trips(curve, request, reply, args.steps))
    for curve in (False, True):
        wall = statistics.median(w / args.steps for w, _ in results[curve])
        cpu = statistics.median(c / args.steps for _, c in results[curve])
        print(f"{'CURVE' if curve else 'plain'}: {1e3 * wall:7.2f} ms per round trip "
              f"({moved / wall / 1e9:.2f} GB/s), CPU {1e3 * cpu:7.2f} ms per round trip "
              f"(both ends), medians of {args.repeats} x {args.steps}")
    plain_wall = statistics.median(w for w, _ in results[False])
    curve_wall = statistics.median(w for w, _ in results[True])
    plain_cpu = statistics.median(c for _, c in results[False])
    curve_cpu = statistics.median(c for _, c in results[True])
    print(f"CURVE adds {1e3 * (curve_wall - plain_wall) / args.steps:.2f} ms wall and "
          f"{1e3 * (curve_cpu - plain_cpu) / args.steps:.2f} ms CPU per round trip "
          f"({moved * args.steps / max(curve_cpu - plain_cpu, 1e-9) / 1e9:.2f} GB encrypted + "
          f"decrypted per extra CPU second)")


def whole_run(args):
    results = {"curve": [], "insecure": []}
    with tempfile.TemporaryDirectory(prefix="lbmlsm-curve-bench-") as tmp:
        for repeat in range(args.repeats):
            for mode in ("curve", "insecure"):
                out = os.path.join(tmp, f"{mode}-{repeat}")
                command = [sys.executable, os.path.join(REPO, "scripts", "lbmlsm"), "run", args.run,
                           "--out", out, "--quiet", "--transport", "tcp"]
                for f in args.set or []:
                    command += ["--set", f]
                if mode == "insecure":
                    command.append("--insecure")
                before = resource.getrusage(resource.RUSAGE_CHILDREN)
                r = subprocess.run(command, capture_output=True, text=True)
                after = resource.getrusage(resource.RUSAGE_CHILDREN)
                if r.returncode != 0:
                    sys.exit(f"{mode} run failed:\n{r.stderr}")
                with open(os.path.join(out, "summary.json")) as f:
                    s = json.load(f)
                # CPU seconds of the launcher and every process it waited for (coupler, solvers;
                # ZeroMQ's I/O threads, where the encryption runs, included).
                s["cpu_seconds"] = (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime)
                results[mode].append(s)
                print(f"  {mode}: wall {s['wall_seconds']:.2f} s, CPU {s['cpu_seconds']:.2f} s",
                      flush=True)
    for mode, summaries in results.items():
        wall = statistics.median(s["wall_seconds"] for s in summaries)
        cpu = statistics.median(s["cpu_seconds"] for s in summaries)
        steps = summaries[0]["steps"]
        print(f"{mode:8s}: coupling loop {wall:.2f} s for {steps} steps ({1e3 * wall / steps:.1f} ms "
              f"per step); CPU of all processes (set-up included) {cpu:.2f} s; medians of "
              f"{len(summaries)}")


def main():
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--nodes", type=int, default=207412, help="interface nodes (paper: 207 412)")
    parser.add_argument("--steps", type=int, default=20, help="round trips per measurement")
    parser.add_argument("--repeats", type=int, default=5, help="alternating rounds")
    parser.add_argument("--run", metavar="SCENE", help="time whole runs of SCENE instead")
    parser.add_argument("--set", action="append", metavar="FRAGMENT")
    args = parser.parse_args()
    if args.run:
        whole_run(args)
    else:
        transport(args)


if __name__ == "__main__":
    main()
