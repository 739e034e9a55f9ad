"""Recording and replay for the lbmlsm launcher (scripts/lbmlsm): `run --record` and `replay`.

Kept apart from scripts/lbmlsm so the launcher only holds small hooks. Standard library only,
like the launcher: the trace is read by the C++ `replay` executable, not here.
"""
import atexit
import json
import os
import shlex
import shutil
import subprocess
import sys
import tempfile
import time


def add_record_options(run):
    """--record FILE [--record-every N] [--record-steps A:B] on `lbmlsm run`."""
    run.add_argument("--record", metavar="TRACE.h5",
                     help="record every message crossing the coupler (positions, velocities, forces, "
                          "observables, timings) to this HDF5 trace; `lbmlsm replay` replays one side "
                          "of it (layout: docs/output.md)")
    run.add_argument("--record-every", type=int, metavar="N",
                     help="record only every N-th step (default 1; a trace with gaps cannot be replayed)")
    run.add_argument("--record-steps", metavar="A:B",
                     help="record only steps A..B ('A:' or ':B' leave one end open; replay needs A = 1)")
    run.add_argument("--record-compression", type=int, metavar="LEVEL",
                     help="deflate level of the trace arrays, 1 (fastest, default) .. 9; 0 = uncompressed")


def record_arguments(args):
    """The coupler options for the --record* options given to `lbmlsm run`."""
    if not getattr(args, "record", None):
        for option in ("record_every", "record_steps", "record_compression"):
            if getattr(args, option, None) is not None:
                sys.exit(f"lbmlsm: --{option.replace('_', '-')} needs --record TRACE.h5")
        return []
    out = ["--record", os.path.abspath(args.record)]
    if args.record_every is not None:
        out += ["--record-every", str(args.record_every)]
    if args.record_steps is not None:
        out += ["--record-steps", args.record_steps]
    if args.record_compression is not None:
        out += ["--record-compression", str(args.record_compression)]
    return out


def add_replay_parser(sub):
    replay = sub.add_parser(
        "replay", help="replay one side of a recorded run and compare it with the recording",
        description="Starts ONE real solver process and drives it exactly as the coupler did in the "
                    "recorded run: the recorded Setup, then each step the other side's recorded data. "
                    "Its replies are compared with the recorded ones step by step; the first step and "
                    "node (id, component) where they differ is reported with both values. Exits 0, "
                    "with a last line 'replay: matched N steps ...', only when everything matched. "
                    "The solver gets the recorded OMP_NUM_THREADS unless --threads is given: the "
                    "same build with the same thread count is deterministic for any solver without "
                    "timing-dependent arithmetic (ours match for any thread count; docs/output.md, "
                    "Determinism).")
    replay.add_argument("trace", help="trace written by `lbmlsm run --record TRACE.h5`")
    replay.add_argument("--side", choices=["solid", "fluid"], required=True,
                        help="which participant to replay")
    replay.add_argument("--command", dest="participant_command", metavar="COMMAND",
                        help="the participant command to start instead of the recorded implementation's "
                             "executable (a shell-quoted string; '--coupler ENDPOINT' is appended)")
    replay.add_argument("--tolerance", type=float, default=0.0,
                        help="accept |replayed - recorded| <= X * (largest |recorded| of the array); "
                             "default 0 = bit for bit")
    replay.add_argument("--threads", type=int,
                        help="OpenMP threads of the participant (default: as recorded)")
    replay.add_argument("--out", help="directory for the participant's own files and the logs "
                                      "(default: a temporary directory, removed afterwards)")
    replay.add_argument("--heartbeat-timeout", type=float, default=5.0,
                        help="seconds after which a silent participant is declared dead (default 5)")
    replay.add_argument("--step-timeout", type=float, default=0.0,
                        help="fail if one step takes longer than this many seconds (default: no limit)")
    replay.add_argument("--quiet", action="store_true", help="print only the verdict")
    replay.add_argument("--restart", metavar="CHECKPOINT",
                        help="for a trace recorded from step A > 1 (--record-steps A:B): start the "
                             "participant from DIR/checkpoint_{A-1}.h5 of the same run")
    return replay


def cmd_replay(args, executable, child_class, child_environment):
    """`lbmlsm replay`: the replay driver (C++, coupler family) plus one participant process."""
    driver = executable("replay")
    common = ["--trace", os.path.abspath(args.trace), "--side", args.side]
    if args.restart:
        common += ["--restart", os.path.abspath(args.restart)]
    plan = subprocess.run([driver, "--plan"] + common, capture_output=True, text=True)
    if plan.returncode != 0:
        sys.stderr.write(plan.stderr)
        return plan.returncode or 1
    plan = json.loads(plan.stdout)
    if args.participant_command:
        command = shlex.split(args.participant_command)
    else:
        command = [executable(plan["process"])]

    temporary = args.out is None
    out = tempfile.mkdtemp(prefix="lbmlsm-replay-") if temporary else os.path.abspath(args.out)
    os.makedirs(os.path.join(out, "logs"), exist_ok=True)
    socket_dir = tempfile.mkdtemp(prefix="lbmlsm-")  # short path: ipc names are length-limited
    atexit.register(shutil.rmtree, socket_dir, True)  # also on an exception before the finally
    if temporary:
        atexit.register(shutil.rmtree, out, True)
    endpoint = f"ipc://{socket_dir}/{args.side}.sock"

    env = child_environment(args)
    # Same build + same thread count = same bits for any solver whose arithmetic does not depend
    # on timing; ours do not depend on the thread count either, a replacement may.
    if not args.threads and plan.get("omp_num_threads", 0) > 0:
        env["OMP_NUM_THREADS"] = str(plan["omp_num_threads"])
    if not args.quiet:
        print(f"replay: starting {' '.join(command)} with OMP_NUM_THREADS={env.get('OMP_NUM_THREADS', '(unset)')}"
              f"{'' if args.threads else ' (as recorded)'}", flush=True)

    driver_command = [driver] + common + [
        "--endpoint", endpoint, "--tolerance", repr(args.tolerance),
        "--heartbeat-timeout", str(args.heartbeat_timeout), "--step-timeout", str(args.step_timeout)]
    if not temporary:
        driver_command += ["--out", out]
    if args.quiet:
        driver_command.append("--quiet")
    # The driver's verdict goes straight to our stdout (its last line is the result); the
    # participant's output goes to stderr and its log like in `lbmlsm run`.
    replay_process = subprocess.Popen(driver_command, env=env, start_new_session=True)
    participant = child_class(plan["process"] if not args.participant_command else "participant",
                              command + ["--coupler", endpoint],
                              os.path.join(out, "logs", "participant.log"), env)
    code = None
    try:
        deadline = None
        while True:
            code = replay_process.poll()
            if code is not None:
                break
            if participant.poll() not in (None, 0) and deadline is None:
                # The driver notices a dead participant within the heartbeat timeout.
                deadline = time.monotonic() + args.heartbeat_timeout + 5
            if deadline is not None and time.monotonic() > deadline:
                replay_process.kill()
                code = replay_process.wait()
                print("replay: FAILED: the participant died and the replay driver did not end",
                      flush=True)
                code = code or 1
                break
            time.sleep(0.05)
        for _ in range(100):  # the participant exits after Shutdown
            if participant.poll() is not None:
                break
            time.sleep(0.05)
        participant.signal(9)
        participant.process.wait()
    except (KeyboardInterrupt, SystemExit):  # Ctrl-C, SIGTERM, SIGHUP (scripts/lbmlsm)
        replay_process.kill()
        participant.signal(9)
        code = 130
    finally:
        participant.close()
        shutil.rmtree(socket_dir, ignore_errors=True)
        if temporary:
            shutil.rmtree(out, ignore_errors=True)
    if code != 0 and participant.process.returncode not in (0, None, -9):
        print(f"lbmlsm: the participant {participant.describe_exit()}", file=sys.stderr)
    return code
