"""The participant side of the lbmlsm coupling protocol (docs/protocol.md), in Python.

A participant is a solver plus this module. The solver implements three methods; everything
the protocol demands (connection, heartbeats, handshake, message order, step numbers, array
sizes, non-finite inputs, errors, shutdown, exit codes, command line) is done here, once, the
same way as the C++ participants do it (proto/src/participant.cpp, proto/src/channel.cpp).

Interface:

    class Solver:                      # what you write (see clients/python/prescribed_solid.py)
        name = "my_solid"              # Hello.implementation is "NAME VERSION"; NAME is the
        version = "0.1.0"              #   process name in summary.json
        role = ROLE_SOLID              # or ROLE_FLUID
        capabilities = ["rigid"]       # Hello.capabilities: the scene features it implements
                                       # (docs/protocol.md, Capabilities) and "checkpoint"
        def check(self, scenario) -> dict      # --check: validate the scene, return the plan
        def setup(self, setup) -> Ready        # build the model from Setup; raise to refuse
        def step(self, request) -> SolidState | FluidForces   # one coupling step

    main(SolverClass, argv=None) -> exit code
        The whole process: the command line below, then run_participant() or the --check path.
        SolverClass(args) gets the parsed arguments; an optional static
        SolverClass.add_arguments(parser) adds solver-specific options.

    run_participant(solver, endpoint, connect_timeout) -> exit code
        Connect, Hello/Welcome, Setup -> solver.setup -> Ready, then the step loop until
        Shutdown (answered with Goodbye). Failures map to exit codes as in participant.hpp.

    Participant, Channel               the two layers underneath, for participants that need a
                                       loop of their own (tests/integration/broken_participant.py)
    ParticipantError, ProtocolError, CouplerError, PeerGone, PeerTimeout
    check_finite(field, values, step)  raises ProtocolError naming the first non-finite value

Command-line contract (what scripts/lbmlsm relies on, = add_participant_options in C++):
    --coupler ENDPOINT         connect to the coupler and run (ipc://PATH or tcp://HOST:PORT)
    --curve-keys FILE          a tcp run's CURVE keys (lbmlsm_client.curve; docs/protocol.md)
    --check SCENE [--set FRAGMENT]...   validate the scene, print the plan as one JSON line, exit
    --connect-timeout SECONDS  give up when the coupler does not answer (default 60)
    --help
Exit codes: 0 success, 1 error, 2 usage, 3 the coupler went away, 130 interrupted.
"""
import argparse
import json
import math
import os
import signal
import sys
import time

import zmq
from zmq.utils.monitor import parse_monitor_message

from .curve import apply_participant_keys
from .protocol import (PROTOCOL_VERSION, ROLE_FLUID, ROLE_SOLID, ExitCode, body_name,
                       coupling_pb2, envelope, role_name)
from .scene import SceneError, load_scene

# ZMTP heartbeats as in channel.cpp: ZeroMQ's I/O thread answers them even while the solver
# computes, so a long step is never mistaken for a dead process, while a killed or frozen
# coupler is noticed within HEARTBEAT_TIMEOUT_MS.
HEARTBEAT_INTERVAL_MS = 1000
HEARTBEAT_TIMEOUT_MS = 5000
# A last Goodbye or Error is still delivered after close(), but a vanished coupler cannot make
# the process hang on exit.
LINGER_MS = 2000
# How often receive() looks at the socket monitor: bounds how late a disconnect is noticed.
POLL_SLICE_MS = 200


class ParticipantError(Exception):
    """A failure with a user-facing message: reported to the coupler, exit code 1."""


class ProtocolError(ParticipantError):
    """The coupler sent something the protocol does not allow at this point."""


class CouplerError(ParticipantError):
    """The coupler sent Error (e.g. it refused our Hello)."""


class PeerGone(ParticipantError):
    """The coupler disconnected (ended, was killed, stopped answering heartbeats): exit code 3."""


class PeerTimeout(ParticipantError):
    """No message within the allowed time."""


class Channel:
    """A DEALER socket connected to the coupler, one serialized Envelope per ZeroMQ message.

    A socket monitor turns a disconnection into PeerGone, as channel.cpp does: ZeroMQ itself
    would silently reconnect and leave receive() blocked forever.
    """

    def __init__(self, endpoint, heartbeat_timeout_ms=HEARTBEAT_TIMEOUT_MS,
                 detect_disconnect=True, curve_keys=None):
        self.endpoint = endpoint
        self.detect_disconnect = detect_disconnect
        self.wait_seconds = 0.0      # blocked in receive()
        self.exchange_seconds = 0.0  # (de)serialising and sending
        self._context = zmq.Context()
        self._socket = self._context.socket(zmq.DEALER)
        self._socket.setsockopt(zmq.LINGER, LINGER_MS)
        self._socket.setsockopt(zmq.HEARTBEAT_IVL, HEARTBEAT_INTERVAL_MS)
        self._socket.setsockopt(zmq.HEARTBEAT_TIMEOUT, heartbeat_timeout_ms)
        self._socket.setsockopt(zmq.HEARTBEAT_TTL, heartbeat_timeout_ms)
        if curve_keys:  # a tcp run's CURVE keys (docs/protocol.md, Security), before connect()
            apply_participant_keys(self._socket, curve_keys)
        elif endpoint.startswith("tcp://"):
            print(f"warning: connecting to {endpoint} without --curve-keys: the connection is "
                  "neither authenticated nor encrypted", file=sys.stderr)
        # The monitor must exist before connect() so that the CONNECTED event is not missed.
        self._monitor = self._socket.get_monitor_socket(
            zmq.EVENT_CONNECTED | zmq.EVENT_ACCEPTED | zmq.EVENT_DISCONNECTED
            | zmq.EVENT_HANDSHAKE_SUCCEEDED | zmq.EVENT_HANDSHAKE_FAILED_NO_DETAIL | zmq.EVENT_HANDSHAKE_FAILED_PROTOCOL
            | zmq.EVENT_HANDSHAKE_FAILED_AUTH)
        self._curve = bool(curve_keys)
        self._handshake_done = False
        self._connected = False
        self._gone = False
        self._refusal = None  # why the coupler refused our CURVE handshake
        try:
            self._socket.connect(endpoint)
        except zmq.ZMQError as e:
            raise ParticipantError(f"cannot connect to endpoint '{endpoint}': {e}") from None

    def _poll_monitor(self):
        while self._monitor.poll(0):
            parsed = parse_monitor_message(self._monitor.recv_multipart())
            event, value = parsed["event"], parsed["value"]
            if event in (zmq.EVENT_CONNECTED, zmq.EVENT_ACCEPTED):
                self._connected = True
            elif event == zmq.EVENT_HANDSHAKE_SUCCEEDED:
                self._handshake_done = True
            elif (event == zmq.EVENT_DISCONNECTED and self._connected and not self._handshake_done
                  and self.endpoint.startswith("tcp://")):
                # Closed before any handshake completed: refused (the mechanism-mismatch event
                # may be lost in the race with the close), not a coupler that went away.
                if self._refusal is None:
                    self._refusal = (
                        f"the coupler at {self.endpoint} closed the connection before the ZMTP "
                        "handshake completed: " + (
                            "the server key in --curve-keys is not this run's coupler's"
                            if self._curve else
                            "a tcp run is encrypted with CURVE, start this participant with the "
                            "run's --curve-keys FILE (or both sides --insecure)"))
            elif event == zmq.EVENT_DISCONNECTED and self._connected and self.detect_disconnect:
                self._gone = True
            elif event == zmq.EVENT_HANDSHAKE_FAILED_AUTH and self._refusal is None:
                self._refusal = (f"the coupler at {self.endpoint} refused this participant's CURVE "
                                 f"key (ZAP status {value}): start it with this run's --curve-keys "
                                 "file")
            elif (event == zmq.EVENT_HANDSHAKE_FAILED_NO_DETAIL and self._curve
                  and self._refusal is None):
                # What a client with the wrong server key sees (the coupler cannot decrypt it).
                self._refusal = (f"the coupler at {self.endpoint} closed the connection during "
                                 "the CURVE handshake: the server key in --curve-keys is not "
                                 "this run's coupler's")
            elif event == zmq.EVENT_HANDSHAKE_FAILED_PROTOCOL and self._refusal is None:
                self._refusal = (
                    f"the coupler at {self.endpoint} uses another security mechanism: a tcp run "
                    "is encrypted with CURVE, start this participant with the run's --curve-keys "
                    "FILE (or both sides --insecure)"
                    if value == zmq.PROTOCOL_ERROR_ZMTP_MECHANISM_MISMATCH else
                    f"the CURVE handshake with the coupler at {self.endpoint} failed (ZMTP "
                    f"protocol error {value:#x}): is the --curve-keys file this run's?")
        if self._refusal is not None:
            raise ParticipantError(self._refusal)

    def send(self, message):
        start = time.perf_counter()
        self._poll_monitor()
        if self._gone:
            raise PeerGone(f"cannot send {body_name(message)} to the coupler: it has disconnected")
        try:
            self._socket.send(message.SerializeToString())
        except zmq.ZMQError as e:
            raise PeerGone(f"cannot send {body_name(message)} to the coupler: {e}") from None
        self.exchange_seconds += time.perf_counter() - start

    def receive(self, timeout_seconds=None):
        """The next Envelope. timeout_seconds None waits forever (still noticing disconnects)."""
        start = time.perf_counter()
        poller = zmq.Poller()
        poller.register(self._socket, zmq.POLLIN)
        poller.register(self._monitor, zmq.POLLIN)
        while True:
            self._poll_monitor()
            if self._gone:
                self.wait_seconds += time.perf_counter() - start
                raise PeerGone("the coupler disconnected (process ended, was killed, or stopped "
                               "answering heartbeats)")
            slice_ms = POLL_SLICE_MS
            if timeout_seconds is not None:
                left_ms = 1000 * (timeout_seconds - (time.perf_counter() - start))
                if left_ms <= 0:
                    self.wait_seconds += time.perf_counter() - start
                    raise PeerTimeout(f"no message from the coupler within {timeout_seconds:g} s")
                slice_ms = min(slice_ms, int(left_ms) + 1)
            if self._socket in dict(poller.poll(slice_ms)):
                break
        self.wait_seconds += time.perf_counter() - start
        parse_start = time.perf_counter()
        frames = self._socket.recv_multipart()
        message = coupling_pb2.Envelope()
        try:
            message.ParseFromString(frames[0])
        except Exception:  # the protobuf runtime raises DecodeError or RuntimeWarning variants
            raise ProtocolError(f"malformed message from the coupler ({len(frames[0])} bytes): "
                                "not a lbmlsm.proto.Envelope") from None
        self.exchange_seconds += time.perf_counter() - parse_start
        return message

    def expect(self, kind, timeout_seconds=None):
        """receive(), turning the coupler's Error into CouplerError and another kind into
        ProtocolError."""
        message = self.receive(timeout_seconds)
        if body_name(message) == "error":
            raise CouplerError(f"coupler reported an error: {message.error.message}")
        if body_name(message) != kind:
            raise ProtocolError(f"protocol error: expected {kind} from the coupler, got "
                                f"{body_name(message)}")
        return message

    def close(self):
        self._socket.disable_monitor()
        self._monitor.close(linger=0)
        self._socket.close()
        self._context.term()


def check_finite(field, values, step):
    """Raises ProtocolError naming the first NaN/Inf in a node-major 3n array: computing with it
    would silently turn the run into garbage."""
    for index, value in enumerate(values):
        if not math.isfinite(value):
            raise ProtocolError(
                f"protocol error: non-finite input {field}[{index}] = {value} (interface node "
                f"{index // 3}, component {'xyz'[index % 3]}) at step {step}")


class Participant:
    """One connection to the coupler in protocol terms: handshake, Setup, Ready, the request of
    each step (checked), replies with their timings, Error, Goodbye."""

    protocol_version = PROTOCOL_VERSION  # what Hello announces

    def __init__(self, role, endpoint, implementation, capabilities=(), detect_disconnect=True,
                 curve_keys=None):
        self.role = role
        self.implementation = implementation
        self.capabilities = list(capabilities)
        self.channel = Channel(endpoint, detect_disconnect=detect_disconnect,
                               curve_keys=curve_keys)
        self.totals = coupling_pb2.StepTiming()
        self.value_count = None  # 3n once known: Ready (solid) or Setup.interface (fluid)
        self._last_wait = 0.0
        self._last_exchange = 0.0

    def handshake(self, timeout_seconds):
        self.channel.send(envelope(hello=coupling_pb2.Hello(
            role=self.role, protocol_version=self.protocol_version,
            implementation=self.implementation, capabilities=self.capabilities, pid=os.getpid())))
        try:
            return self.channel.expect("welcome", timeout_seconds).welcome
        except PeerTimeout:
            raise PeerTimeout(f"no answer from the coupler at {self.channel.endpoint} within "
                              f"{timeout_seconds:g} s (is it running?)") from None

    def receive_setup(self, timeout_seconds):
        """Setup, or None after a Shutdown in its place (the other participant failed its
        handshake), which has been answered with Goodbye."""
        message = self.channel.receive(timeout_seconds)
        if body_name(message) == "shutdown":
            self.send_goodbye(0)
            return None
        if body_name(message) == "error":
            raise CouplerError(f"coupler reported an error: {message.error.message}")
        if body_name(message) != "setup":
            raise ProtocolError("protocol error: expected setup or shutdown from the coupler, "
                                f"got {body_name(message)}")
        setup = message.setup
        if self.role == ROLE_FLUID:
            self.value_count = len(setup.interface.reference_positions)
        return setup

    def send_ready(self, ready):
        if self.role == ROLE_SOLID:
            self.value_count = 3 * len(ready.interface.node_ids)
        self.channel.send(envelope(ready=ready))

    def next_step(self, steps_done):
        """The request of step steps_done + 1 (SolidStep or FluidStep), checked; None after
        Shutdown, which has been answered with Goodbye."""
        wait_before, exchange_before = self.channel.wait_seconds, self.channel.exchange_seconds
        message = self.channel.receive(None)
        self._last_wait = self.channel.wait_seconds - wait_before
        self._last_exchange = self.channel.exchange_seconds - exchange_before
        kind = body_name(message)
        if kind == "error":
            raise CouplerError(f"coupler reported an error: {message.error.message}")
        if kind == "shutdown":
            self.send_goodbye(steps_done)
            return None
        expected = "solid_step" if self.role == ROLE_SOLID else "fluid_step"
        if kind != expected:
            raise ProtocolError(f"protocol error: expected {expected} or shutdown, got {kind}")
        request = getattr(message, kind)
        self.check_request(request, steps_done)
        return request

    def check_request(self, request, steps_done):
        """Step order, array sizes, finite values: a violation is answered with Error, never
        computed with."""
        self.check_step_order(request, steps_done)
        self.check_array_sizes(request)
        self.check_finite_values(request)

    def _arrays(self, request):
        if self.role == ROLE_SOLID:
            return {"solid_step.fluid_forces": request.fluid_forces}
        return {"fluid_step.positions": request.positions,
                "fluid_step.velocities": request.velocities}

    def check_step_order(self, request, steps_done):
        if request.step != steps_done + 1:
            raise ProtocolError(f"protocol error: expected step {steps_done + 1}, coupler sent "
                                f"step {request.step}")

    def check_array_sizes(self, request):
        n3 = self.value_count or 0
        if self.role == ROLE_SOLID:
            if len(request.fluid_forces) not in (0, n3):  # empty = no fluid force
                raise ProtocolError(f"protocol error: {len(request.fluid_forces)} fluid force "
                                    f"values for {n3 // 3} interface nodes (expected {n3})")
        elif len(request.positions) != n3 or len(request.velocities) != n3:
            raise ProtocolError(f"protocol error: {len(request.positions)} positions and "
                                f"{len(request.velocities)} velocities for {n3 // 3} "
                                f"interface nodes (expected {n3} each)")

    def check_finite_values(self, request):
        for field, values in self._arrays(request).items():
            check_finite(field, values, request.step)

    def send_reply(self, reply, compute_seconds):
        """Sends a SolidState or FluidForces with this step's timings (its own send time is
        counted in the next step, as in C++)."""
        reply.timing.compute_seconds = compute_seconds
        reply.timing.wait_seconds = self._last_wait
        reply.timing.exchange_seconds = self._last_exchange
        kind = "solid_state" if self.role == ROLE_SOLID else "fluid_forces"
        before = self.channel.exchange_seconds
        self.channel.send(envelope(**{kind: reply}))
        self.totals.compute_seconds += compute_seconds
        self.totals.wait_seconds += self._last_wait
        self.totals.exchange_seconds += (self._last_exchange + self.channel.exchange_seconds
                                         - before)

    def send_error(self, message, step):
        """Best effort: the coupler may already be gone."""
        try:
            self.channel.send(envelope(error=coupling_pb2.Error(message=message, step=step)))
        except ParticipantError:
            pass

    def send_goodbye(self, steps):
        try:
            self.channel.send(envelope(goodbye=coupling_pb2.Goodbye(totals=self.totals,
                                                                    steps=steps)))
        except ParticipantError:
            pass

    def close(self):
        self.channel.close()


class _Interrupted(Exception):
    pass


def _on_terminate(_signal, _frame):
    raise _Interrupted()


SETUP_TIMEOUT_FACTOR = 10.0


def run_participant(solver, endpoint, connect_timeout, participant_class=None, curve_keys=None):
    """The life of a participant process; returns its exit code (see the module docstring).
    The connection is a `participant_class` (default: the solver's `participant_class`
    attribute, else Participant), so a solver may refine one protocol rule. `curve_keys` is
    a tcp run's key file (--curve-keys)."""
    participant_class = participant_class or getattr(solver, "participant_class", Participant)
    name = solver.name
    steps_done = 0
    link = None
    signal.signal(signal.SIGTERM, _on_terminate)
    try:
        link = participant_class(solver.role, endpoint, f"{solver.name} {solver.version}",
                                 solver.capabilities, curve_keys=curve_keys)
        link.handshake(connect_timeout)
        # The fluid's Setup follows the solid's whole set-up: the coupler allows each set-up
        # SETUP_TIMEOUT_FACTOR connect timeouts (kSetupTimeoutFactor in channel.hpp).
        setup = link.receive_setup(connect_timeout * (SETUP_TIMEOUT_FACTOR + 1))
        if setup is None:
            return ExitCode.SUCCESS
        if setup.restart_file:  # only sent when capabilities list "checkpoint"
            steps_done = setup.restart_step
        link.send_ready(solver.setup(setup))
        while True:
            request = link.next_step(steps_done)
            if request is None:
                return ExitCode.SUCCESS
            start = time.perf_counter()
            reply = solver.step(request)
            reply.step = request.step
            link.send_reply(reply, time.perf_counter() - start)
            steps_done = request.step
    except PeerGone as e:
        print(f"{name}: the coupler went away at step {steps_done}: {e}", file=sys.stderr)
        return ExitCode.PEER_GONE
    except (KeyboardInterrupt, _Interrupted):
        print(f"{name}: interrupted at step {steps_done}", file=sys.stderr)
        return ExitCode.INTERRUPTED
    except Exception as e:  # noqa: BLE001 -- every failure is reported, with its message
        message = str(e) if isinstance(e, (ParticipantError, SceneError, ValueError)) else \
            f"{type(e).__name__}: {e}"
        if link is not None and not isinstance(e, CouplerError):
            link.send_error(message, steps_done)
        print(f"{name}: error at step {steps_done}: {message}", file=sys.stderr)
        return ExitCode.ERROR
    finally:
        if link is not None:
            link.close()


def participant_arguments(prog, description):
    """An argparse parser with the participant command-line contract."""
    parser = argparse.ArgumentParser(prog=prog, description=description,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--coupler", metavar="ENDPOINT",
                        help="coupler endpoint to connect to (ipc://... or tcp://...)")
    parser.add_argument("--curve-keys", metavar="FILE",
                        help="CURVE key file of a tcp run (made by `lbmlsm run`, mode 0600; "
                             "docs/protocol.md, Security)")
    parser.add_argument("--check", metavar="SCENE",
                        help="validate SCENE and print the plan as JSON, then exit")
    parser.add_argument("--set", action="append", default=[], metavar="FRAGMENT",
                        help="textproto fragment merged over the scene (with --check; repeatable)")
    parser.add_argument("--connect-timeout", type=float, default=60.0, metavar="SECONDS",
                        help="give up if the coupler does not answer (default 60)")
    return parser


def main(solver_class, argv=None):
    """Parses the command line and runs the participant or its --check; returns the exit code.

    solver_class(args) builds the solver from the parsed arguments; its class attribute `name`
    and docstring head --help, and an optional static add_arguments(parser) adds its own
    options."""
    parser = participant_arguments(solver_class.name, solver_class.__doc__)
    if hasattr(solver_class, "add_arguments"):
        solver_class.add_arguments(parser)
    args = parser.parse_args(argv)  # exits 2 on a usage error, 0 after --help
    solver = solver_class(args)
    if args.check:
        try:
            plan = solver.check(load_scene(args.check, args.set))
        except (ParticipantError, SceneError, ValueError) as e:
            print(f"{solver.name}: {e}", file=sys.stderr)
            return ExitCode.ERROR
        # The launcher compares these with what the scene needs (docs/protocol.md, Capabilities).
        plan.setdefault("capabilities", list(solver.capabilities))
        print(json.dumps(plan))
        return ExitCode.SUCCESS
    if not args.coupler:
        print(f"{solver.name}: --coupler ENDPOINT or --check SCENE is required (see --help)",
              file=sys.stderr)
        return ExitCode.USAGE
    return run_participant(solver, args.coupler, args.connect_timeout, curve_keys=args.curve_keys)
