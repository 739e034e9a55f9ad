"""The conformance suite: a scripted coupler that runs a participant program through named cases.

    scripts/lbmlsm conformance --role solid|fluid [--scene SCENE] [--set FRAGMENT]... \\
        [--case NAME]... [--logs DIR] -- COMMAND...

Interface:
    run_suite(role, command, scene=None, fragments=(), cases=None, logs=None) -> exit code
        Runs each case against a fresh process `COMMAND --coupler ENDPOINT` (the launcher's
        contract), prints one line per case (PASS/FAIL NAME: reason) and a verdict; returns 0 only
        when every case passed.
    CASES   [(name, what it checks, function)] in the order they run

The cases (docs/protocol.md, "Conformance", is the normative list):
    handshake        Hello first, with the role, protocol_version 1 and "NAME VERSION"
    version-refusal  Hello answered with Error: the participant exits non-zero within 5 s and
                     shows the coupler's message
    setup            Setup -> Ready with a plan (solid: interface arrays of 3n finite values)
    step-order       steps 1, 2 answered in order with 3n finite values; a request for step 7
                     where 3 is due -> Error naming both steps, exit non-zero
    array-size       a request with 3(n-1) values -> Error, exit non-zero
    non-finite       a request with a NaN -> Error, exit non-zero
    shutdown         Shutdown after two steps -> Goodbye{steps: 2}, exit 0 within 5 s
    early-shutdown   Shutdown in place of Setup (the other side failed) -> Goodbye{steps: 0},
                     exit 0 within 5 s
    coupler-gone     the coupler closes its socket while the participant waits for a step ->
                     exit 3 within the heartbeat timeout (5 s) + 5 s, with a message

A participant whose Hello lists "raw_arrays" gets Welcome{raw_arrays: true}, and every case
then sends and expects the step arrays as raw frames (docs/protocol.md, "Raw array frames"): the
array-size and non-finite cases reach it in frames; malformed frames in a reply fail the case.

A case judges only what it names; getting there (e.g. the set-up before a step case) must work,
otherwise the case fails saying where it got stuck. The fluid is given the interface of a shell
at rest (the prescribed solid's node rule, lbmlsm_client.shell).
"""
import os
import re
import shlex
import shutil
import signal
import subprocess
import tempfile
import time

import numpy as np
import zmq
from google.protobuf import text_format

from .participant import HEARTBEAT_INTERVAL_MS, HEARTBEAT_TIMEOUT_MS
from .protocol import (PROTOCOL_VERSION, ROLE_FLUID, ROLE_SOLID, body_name, coupling_pb2,
                       envelope, role_name)
from .scene import SceneError, load_scene, merge_fragments
from .shell import interface_node_ids, spherical_shell_sites

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))
DEFAULT_SCENES = {"solid": os.path.join(REPO, "scenarios", "breathing_filled.textproto"),
                  "fluid": os.path.join(REPO, "scenarios", "rigid_cavity.textproto")}
# Small enough that every case's set-up takes a fraction of a second; --set overrides it.
DEFAULT_FRAGMENT = "shell { middle_radius: 8 thickness: 3 }"

# The array fields of the step messages, in raw-frame order (docs/protocol.md, Raw array frames).
ARRAY_FIELDS = {"solid_step": ["fluid_forces"], "solid_state": ["positions", "velocities"],
                "fluid_step": ["positions", "velocities"], "fluid_forces": ["forces"]}

CONNECT_SECONDS = 30    # process start -> Hello (interpreters and libraries load first)
SETUP_SECONDS = 120     # Setup -> Ready (the participant builds its model)
STEP_SECONDS = 60       # request -> reply
REACT_SECONDS = 5       # a refusal (Error) must come, and the process must exit, within this
GONE_SECONDS = HEARTBEAT_TIMEOUT_MS / 1000 + 5  # coupler gone -> exit


class CaseFailure(Exception):
    pass


class Session:
    """One case: a ROUTER bound on a fresh ipc endpoint, with the heartbeats of the real
    coupler, and the participant process started on it."""

    def __init__(self, command, role, workdir, name):
        self.role = role
        self.step_kind = "solid_step" if role == ROLE_SOLID else "fluid_step"
        self.reply_kind = "solid_state" if role == ROLE_SOLID else "fluid_forces"
        self.endpoint = f"ipc://{workdir}/{name}.sock"
        self.log_path = os.path.join(workdir, f"{name}.log")
        self.context = zmq.Context()
        self.socket = self.context.socket(zmq.ROUTER)
        self.socket.setsockopt(zmq.LINGER, 0)
        self.socket.setsockopt(zmq.ROUTER_MANDATORY, 1)
        self.socket.setsockopt(zmq.HEARTBEAT_IVL, HEARTBEAT_INTERVAL_MS)
        self.socket.setsockopt(zmq.HEARTBEAT_TIMEOUT, HEARTBEAT_TIMEOUT_MS)
        self.socket.setsockopt(zmq.HEARTBEAT_TTL, HEARTBEAT_TIMEOUT_MS)
        self.socket.bind(self.endpoint)
        self.identity = None
        self.raw = False  # raw array frames negotiated (Hello capability, Welcome.raw_arrays)
        self.raw_requested = False
        self.command = list(command) + ["--coupler", self.endpoint]
        self.log = open(self.log_path, "w")
        self.log.write("$ " + " ".join(shlex.quote(w) for w in self.command) + "\n")
        self.log.flush()
        try:
            self.process = subprocess.Popen(self.command, stdout=self.log,
                                            stderr=subprocess.STDOUT, start_new_session=True)
        except OSError as e:
            self.socket.close(linger=0)
            self.context.term()
            self.log.close()
            raise CaseFailure(f"cannot start {self.command[0]}: {e.strerror}") from None

    # --- messages ---------------------------------------------------------------------------
    def send(self, **body):
        message = envelope(**body)
        frames = []
        kind = body_name(message)
        if self.raw and kind in ARRAY_FIELDS:
            inner = getattr(message, kind)
            for field in ARRAY_FIELDS[kind]:
                values = np.asarray(getattr(inner, field), dtype="<f8")
                frames.append(values.tobytes())
                setattr(inner, field + "_values", len(values))
                inner.ClearField(field)
        try:
            self.socket.send_multipart([self.identity, message.SerializeToString()] + frames)
        except zmq.ZMQError as e:
            raise CaseFailure(f"cannot send {next(iter(body))}: the participant has "
                              f"disconnected ({e})") from None

    def receive(self, timeout, waiting_for):
        """The next Envelope; fails the case when none comes or the process ends first."""
        deadline = time.monotonic() + timeout
        while True:
            if self.socket.poll(100):
                frames = self.socket.recv_multipart()
                if self.identity is None:
                    self.identity = frames[0]
                message = coupling_pb2.Envelope()
                try:
                    message.ParseFromString(frames[1])
                except Exception:  # noqa: BLE001 -- any decode failure is the same verdict
                    raise CaseFailure(f"sent {len(frames[1])} bytes that are not an Envelope "
                                      f"while the coupler waited for {waiting_for}") from None
                self.arrays_from_frames(message, frames[2:])
                return message
            code = self.process.poll()
            if code is not None:
                raise CaseFailure(f"the participant exited with code {code} while the coupler "
                                  f"waited for {waiting_for}{self.last_words()}")
            if time.monotonic() > deadline:
                raise CaseFailure(f"no {waiting_for} within {timeout:g} s")

    def arrays_from_frames(self, message, frames):
        """Puts raw array frames into the repeated fields (so the cases read one form), after
        checking them against the header's counts."""
        kind = body_name(message)
        if not frames and not (self.raw and kind in ARRAY_FIELDS):
            return
        fields = ARRAY_FIELDS.get(kind, [])
        if not self.raw:
            raise CaseFailure(f"sent {kind} with {len(frames)} raw frames, but raw arrays were "
                              "not negotiated (Welcome.raw_arrays = false)")
        if len(frames) != len(fields):
            raise CaseFailure(f"sent {kind} with {len(frames)} array frames after the header, "
                              f"expected {len(fields)} ({', '.join(fields)})")
        inner = getattr(message, kind)
        for field, frame in zip(fields, frames):
            count = getattr(inner, field + "_values")
            if len(frame) != 8 * count:
                raise CaseFailure(f"sent {kind}.{field} as a frame of {len(frame)} bytes, but "
                                  f"{field}_values = {count} (8 bytes each)")
            if len(getattr(inner, field)) > 0:
                raise CaseFailure(f"sent {kind}.{field} both as a raw frame and a repeated field")
            getattr(inner, field).extend(np.frombuffer(frame, dtype="<f8").tolist())

    def expect(self, kind, timeout, waiting_for=None):
        message = self.receive(timeout, waiting_for or kind)
        if body_name(message) == "error":
            raise CaseFailure(f"answered with Error instead of {kind}: '{message.error.message}'")
        if body_name(message) != kind:
            raise CaseFailure(f"sent {body_name(message)} where {kind} was due")
        return getattr(message, kind)

    # --- the process ------------------------------------------------------------------------
    def wait_exit(self, timeout):
        """The exit code, or None when the process is still running after `timeout`."""
        try:
            return self.process.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            return None

    def output(self):
        self.log.flush()
        with open(self.log_path, errors="replace") as f:
            return "".join(f.readlines()[1:])  # without our "$ command" line

    def last_words(self):
        lines = [line for line in self.output().splitlines() if line.strip()]
        return f" (its last output: '{lines[-1].strip()}')" if lines else " (no output)"

    def close(self):
        """Ends the case: Shutdown if the participant still listens, then the process group."""
        if self.process.poll() is None and self.identity is not None:
            try:
                self.send(shutdown=coupling_pb2.Shutdown(success=False,
                                                         reason="conformance case finished"))
                self.wait_exit(3)
            except CaseFailure:
                pass
        if self.process.poll() is None:
            try:
                os.killpg(self.process.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            self.process.wait()
        self.socket.close(linger=0)
        self.context.term()
        self.log.close()


class Context:
    """What the cases share: role, scene, and (fluid) the interface the suite plays the solid
    with; (solid) the interface size learnt from Ready."""

    def __init__(self, role, scenario):
        self.role = role
        self.scenario = scenario
        self.interface = None
        if role == ROLE_FLUID:
            shell = scenario.shell
            sites = spherical_shell_sites(shell.middle_radius, shell.thickness)
            ids = interface_node_ids(sites, shell.middle_radius, shell.thickness,
                                     scenario.coupling.cutoff)
            center = np.array([shell.center.x, shell.center.y, shell.center.z])
            reference = (center + sites[ids].astype(np.float64)).ravel().tolist()
            self.interface = coupling_pb2.InterfaceNodes(
                node_ids=ids.tolist(), reference_positions=reference, node_mass=shell.density,
                initial_positions=reference, initial_velocities=[0.0] * len(reference))


# --- steps shared by the cases ----------------------------------------------------------------
def hello(session):
    h = session.expect("hello", CONNECT_SECONDS, "Hello (the first message)")
    session.raw_requested = "raw_arrays" in h.capabilities
    return h


def welcome(session):
    session.send(welcome=coupling_pb2.Welcome(protocol_version=PROTOCOL_VERSION,
                                              run_id="conformance",
                                              raw_arrays=session.raw_requested))
    session.raw = session.raw_requested


def set_up(session, ctx):
    """Handshake and Setup -> Ready; returns Ready and the interface size n."""
    hello(session)
    welcome(session)
    setup = coupling_pb2.Setup(scenario=ctx.scenario, fluid_present=True,
                               output_directory=os.path.dirname(session.log_path))
    if ctx.role == ROLE_FLUID:
        setup.interface.CopyFrom(ctx.interface)
    session.send(setup=setup)
    ready = session.expect("ready", SETUP_SECONDS, "Ready (answer to Setup)")
    interface = ready.interface if ctx.role == ROLE_SOLID else ctx.interface
    return ready, len(interface.node_ids), interface


def request(session, ctx, interface, step, values=None):
    """SolidStep (zero fluid forces) or FluidStep (the shell at rest); `values` replaces the
    force (solid) or position (fluid) array."""
    n3 = 3 * len(interface.node_ids)
    if ctx.role == ROLE_SOLID:
        forces = [0.0] * n3 if values is None else values
        session.send(solid_step=coupling_pb2.SolidStep(step=step, fluid_forces=forces,
                                                       want_observables=True))
    else:
        positions = list(interface.initial_positions) if values is None else values
        session.send(fluid_step=coupling_pb2.FluidStep(
            step=step, positions=positions, velocities=[0.0] * n3, want_observables=True))


def step(session, ctx, interface, number):
    request(session, ctx, interface, number)
    reply = session.expect(session.reply_kind, STEP_SECONDS,
                           f"{session.reply_kind} for step {number}")
    if reply.step != number:
        raise CaseFailure(f"answered the request for step {number} with step {reply.step}")
    return reply


def expect_refusal(session, what):
    """The participant must answer `what` with Error and exit non-zero."""
    message = session.receive(REACT_SECONDS, f"Error (answer to {what})")
    if body_name(message) != "error":
        raise CaseFailure(f"answered {what} with {body_name(message)} instead of Error "
                          "(it computed with bad input)")
    code = session.wait_exit(REACT_SECONDS)
    if code is None:
        raise CaseFailure(f"sent Error ('{message.error.message}') but was still running "
                          f"{REACT_SECONDS} s later")
    if code == 0:
        raise CaseFailure(f"sent Error ('{message.error.message}') but exited with code 0")
    return message.error.message, code


def finite(values):
    return bool(np.all(np.isfinite(np.asarray(values, dtype=np.float64))))


# --- the cases --------------------------------------------------------------------------------
def case_handshake(session, ctx):
    h = hello(session)
    if h.role != ctx.role:
        raise CaseFailure(f"Hello.role is {role_name(h.role)}, expected {role_name(ctx.role)}")
    if h.protocol_version != PROTOCOL_VERSION:
        raise CaseFailure(f"Hello.protocol_version is {h.protocol_version}, this suite tests "
                          f"version {PROTOCOL_VERSION}")
    if not re.fullmatch(r"\S+ \S.*", h.implementation):
        raise CaseFailure(f"Hello.implementation is '{h.implementation}', expected "
                          "'NAME VERSION'")
    welcome(session)
    return (f"{role_name(h.role)}, version {h.protocol_version}, '{h.implementation}', "
            f"capabilities [{', '.join(h.capabilities)}]"
            + ("; arrays as raw frames" if session.raw else ""))


def case_version_refusal(session, ctx):
    h = hello(session)
    reason = (f"protocol version {h.protocol_version} is not supported; this coupler speaks "
              f"version {h.protocol_version + 100} (conformance: version refusal)")
    session.send(error=coupling_pb2.Error(message=reason))
    code = session.wait_exit(REACT_SECONDS)
    if code is None:
        raise CaseFailure(f"still running {REACT_SECONDS} s after its Hello was refused")
    if code == 0:
        raise CaseFailure("exited with code 0 after its Hello was refused")
    if "is not supported" not in session.output():
        raise CaseFailure(f"exited with code {code} without showing the coupler's reason "
                          f"('{reason}'){session.last_words()}")
    return f"exit code {code}, reason shown"


def case_setup(session, ctx):
    ready, n, interface = set_up(session, ctx)
    if not ready.HasField("plan"):
        raise CaseFailure("Ready has no plan")
    if ctx.role == ROLE_SOLID:
        if n == 0:
            raise CaseFailure("Ready.interface has no nodes although Setup.fluid_present is true")
        for field in ("reference_positions", "initial_positions", "initial_velocities"):
            values = getattr(interface, field)
            if len(values) != 3 * n:
                raise CaseFailure(f"Ready.interface.{field} has {len(values)} values for {n} "
                                  f"node_ids (expected {3 * n})")
            if not finite(values):
                raise CaseFailure(f"Ready.interface.{field} holds non-finite values")
        if len(set(interface.node_ids)) != n:
            raise CaseFailure("Ready.interface.node_ids are not unique")
        if not (np.isfinite(interface.node_mass) and interface.node_mass > 0):
            raise CaseFailure(f"Ready.interface.node_mass = {interface.node_mass}, expected > 0")
    return f"{n} interface nodes, plan '{ready.plan.description}'"


def case_step_order(session, ctx):
    _, n, interface = set_up(session, ctx)
    for number in (1, 2):
        reply = step(session, ctx, interface, number)
        arrays = ({"positions": reply.positions, "velocities": reply.velocities}
                  if ctx.role == ROLE_SOLID else {"forces": reply.forces})
        for field, values in arrays.items():
            if len(values) != 3 * n:
                raise CaseFailure(f"{session.reply_kind}.{field} of step {number} has "
                                  f"{len(values)} values for {n} interface nodes")
            if not finite(values):
                raise CaseFailure(f"{session.reply_kind}.{field} of step {number} is not finite")
    request(session, ctx, interface, 7)
    message, code = expect_refusal(session, "a request for step 7 where step 3 was due")
    if not (re.search(r"\b3\b", message) and re.search(r"\b7\b", message)):
        raise CaseFailure(f"its Error does not name the expected step 3 and the requested "
                          f"step 7: '{message}'")
    return f"steps 1, 2 answered; step 7 refused: '{message}' (exit {code})"


def case_array_size(session, ctx):
    _, n, interface = set_up(session, ctx)
    field = "fluid_forces" if ctx.role == ROLE_SOLID else "positions"
    request(session, ctx, interface, 1, [0.0] * (3 * n - 3) if ctx.role == ROLE_SOLID
            else list(interface.initial_positions)[:-3])
    message, code = expect_refusal(session, f"a {session.step_kind} with {3 * n - 3} {field} "
                                            f"values for {n} interface nodes")
    return f"refused: '{message}' (exit {code})"


def case_non_finite(session, ctx):
    _, n, interface = set_up(session, ctx)
    node = n // 2
    if ctx.role == ROLE_SOLID:
        values, field = [0.0] * (3 * n), "fluid_forces"
    else:
        values, field = list(interface.initial_positions), "positions"
    values[3 * node + 1] = float("nan")
    request(session, ctx, interface, 1, values)
    message, code = expect_refusal(session, f"a {session.step_kind} with NaN in {field} (node "
                                            f"{node}, component y)")
    return f"refused: '{message}' (exit {code})"


def case_shutdown(session, ctx):
    _, _, interface = set_up(session, ctx)
    step(session, ctx, interface, 1)
    step(session, ctx, interface, 2)
    session.send(shutdown=coupling_pb2.Shutdown(success=True, reason="conformance: clean end"))
    goodbye = session.expect("goodbye", REACT_SECONDS, "Goodbye (answer to Shutdown)")
    if goodbye.steps != 2:
        raise CaseFailure(f"Goodbye.steps is {goodbye.steps} after 2 steps")
    code = session.wait_exit(REACT_SECONDS)
    if code is None:
        raise CaseFailure(f"said Goodbye but was still running {REACT_SECONDS} s later")
    if code != 0:
        raise CaseFailure(f"exited with code {code} after a successful Shutdown{session.last_words()}")
    return "Goodbye{steps: 2}, exit 0"


def case_early_shutdown(session, ctx):
    hello(session)
    welcome(session)
    # What the coupler does when the other participant fails its handshake.
    session.send(shutdown=coupling_pb2.Shutdown(success=False, reason="conformance: the other "
                                                                     "participant failed"))
    goodbye = session.expect("goodbye", REACT_SECONDS, "Goodbye (answer to Shutdown in place "
                                                       "of Setup)")
    if goodbye.steps != 0:
        raise CaseFailure(f"Goodbye.steps is {goodbye.steps} before any step")
    code = session.wait_exit(REACT_SECONDS)
    if code is None:
        raise CaseFailure(f"said Goodbye but was still running {REACT_SECONDS} s later")
    if code != 0:
        raise CaseFailure(f"exited with code {code} after Shutdown{session.last_words()}")
    return "Goodbye{steps: 0}, exit 0"


def case_coupler_gone(session, ctx):
    _, _, interface = set_up(session, ctx)
    step(session, ctx, interface, 1)
    before = len(session.output())
    # The coupler vanishes while the participant waits for step 2 (as if it were killed).
    session.socket.close(linger=0)
    start = time.monotonic()
    code = session.wait_exit(GONE_SECONDS)
    if code is None:
        raise CaseFailure(f"still running {GONE_SECONDS:g} s after the coupler closed its socket "
                          "(it does not notice a vanished coupler)")
    if code != 3:
        raise CaseFailure(f"exited with code {code} after the coupler went away, expected 3 "
                          f"(peer gone){session.last_words()}")
    said = session.output()[before:].strip()
    if not said:
        raise CaseFailure("exited with code 3 without a message")
    return f"exit 3 after {time.monotonic() - start:.1f} s: '{said.splitlines()[-1]}'"


CASES = [
    ("handshake", "Hello: role, protocol version, implementation", case_handshake),
    ("version-refusal", "a refused Hello ends the participant", case_version_refusal),
    ("setup", "Setup -> Ready with a plan and consistent arrays", case_setup),
    ("step-order", "steps in order; a wrong step is refused", case_step_order),
    ("array-size", "a wrong-size array is refused", case_array_size),
    ("non-finite", "a NaN input is refused", case_non_finite),
    ("shutdown", "Shutdown -> Goodbye, exit 0", case_shutdown),
    ("early-shutdown", "Shutdown in place of Setup -> Goodbye, exit 0", case_early_shutdown),
    ("coupler-gone", "a vanished coupler -> exit 3", case_coupler_gone),
]


def run_suite(role, command, scene=None, fragments=(), cases=None, logs=None):
    role_value = {"solid": ROLE_SOLID, "fluid": ROLE_FLUID}[role]
    scene = scene or DEFAULT_SCENES[role]
    try:
        scenario = load_scene(scene)
        text_format.Merge(DEFAULT_FRAGMENT, scenario)  # the suite's small shell, then the user's
        merge_fragments(scenario, fragments)
        ctx = Context(role_value, scenario)
    except (SceneError, ValueError) as e:
        print(f"conformance: {e}")
        return 2
    if role == "fluid" and not scenario.HasField("fluid"):
        print(f"conformance: the scene {scene} has no fluid block; a fluid needs one")
        return 2
    known = [name for name, _, _ in CASES]
    unknown = [c for c in cases or [] if c not in known]
    if unknown:
        print(f"conformance: unknown case {', '.join(unknown)} (cases: {', '.join(known)})")
        return 2
    keep_logs = logs is not None
    logs = logs or tempfile.mkdtemp(prefix="lbmlsm-conformance-")
    os.makedirs(logs, exist_ok=True)
    # ipc paths are limited to ~100 bytes: the sockets live in a short private directory.
    socket_dir = tempfile.mkdtemp(prefix="lbmlsm-cf-")
    try:
        return _run_cases(command, role, scene, ctx, cases, logs, keep_logs, socket_dir)
    except BaseException:
        # Interrupted (a signal raises SystemExit in scripts/lbmlsm, Ctrl-C KeyboardInterrupt):
        # the participant of the case in progress has been closed by its Session; no verdict,
        # so no temporary logs to point at either.
        if not keep_logs:
            shutil.rmtree(logs, ignore_errors=True)
        raise
    finally:
        shutil.rmtree(socket_dir, ignore_errors=True)


def _run_cases(command, role, scene, ctx, cases, logs, keep_logs, socket_dir):
    role_value = {"solid": ROLE_SOLID, "fluid": ROLE_FLUID}[role]
    shown = " ".join(shlex.quote(w) for w in command)
    print(f"conformance: {shown} as {role} (protocol version {PROTOCOL_VERSION}), scene "
          f"{os.path.basename(scene)}", flush=True)
    failed = []
    selected = [c for c in CASES if not cases or c[0] in cases]
    for name, _, function in selected:
        start = time.monotonic()
        session = None
        try:
            session = Session(command, role_value, socket_dir, name)
            detail = function(session, ctx)
            verdict = f"PASS {name}: {detail}"
        except CaseFailure as e:
            failed.append(name)
            verdict = f"FAIL {name}: {e}"
        finally:
            if session is not None:
                session.close()
                os.replace(session.log_path, os.path.join(logs, f"{name}.log"))
        print(f"{verdict} [{time.monotonic() - start:.1f} s]", flush=True)
    if failed:
        print(f"conformance: FAILED {len(failed)} of {len(selected)} cases "
              f"({', '.join(failed)}); participant logs in {logs}")
        return 1
    if keep_logs:
        print(f"conformance: PASSED all {len(selected)} cases; participant logs in {logs}")
    else:
        shutil.rmtree(logs, ignore_errors=True)
        print(f"conformance: PASSED all {len(selected)} cases")
    return 0
