"""Helpers for the end-to-end tests: run scripts/lbmlsm, read its outputs.

Nothing is left in the temporary directory: scratch() outputs go to a directory of this test
process (or to $LBMLSM_TEST_OUTPUT, kept), socket_directory() makes the short private
directories for ipc endpoints; both are removed when the test process exits."""
import atexit
import json
import os
import shutil
import struct
import subprocess
import sys
import tempfile
import time

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
LAUNCHER = os.path.join(REPO, "scripts", "lbmlsm")
SCENARIOS = os.path.join(REPO, "scenarios")


# Hello.capabilities of the scripted participants of these tests: every scene capability
# (docs/protocol.md, Capabilities), as they stand in for ours whatever the scene sets.
SCRIPTED_CAPABILITIES = ["initial_radial_strain", "initial_velocity", "substeps", "wall",
                         "surface_correction",
                         "fluid.initial_density_perturbation"]


def lbmlsm(*args, timeout=600, **kwargs):
    """Runs `scripts/lbmlsm ARGS`; returns the CompletedProcess (text output)."""
    return subprocess.run([sys.executable, LAUNCHER] + list(args), capture_output=True, text=True,
                          timeout=timeout, **kwargs)


def removed_at_exit(path):
    atexit.register(shutil.rmtree, path, True)
    return path


_OUTPUTS = []


def scratch(name):
    """An output directory for one run; under $LBMLSM_TEST_OUTPUT (kept) or removed at exit."""
    base = os.environ.get("LBMLSM_TEST_OUTPUT")
    if not base:
        if not _OUTPUTS:
            _OUTPUTS.append(removed_at_exit(tempfile.mkdtemp(prefix="lbmlsm-it-")))
        base = _OUTPUTS[0]
    path = os.path.join(base, f"lbmlsm-it-{os.getpid()}-{name}")
    os.makedirs(path, exist_ok=True)
    return path


def socket_directory():
    """A fresh directory for ipc endpoints (short: ipc paths are length-limited), removed at exit."""
    return removed_at_exit(tempfile.mkdtemp(prefix="lbmlsm-"))


def write_scene(directory, name, text):
    path = os.path.join(directory, name)
    with open(path, "w") as f:
        f.write(text)
    return path


def summary(out):
    with open(os.path.join(out, "summary.json")) as f:
        return json.load(f)


def observables(out):
    import h5py
    import numpy as np
    with h5py.File(os.path.join(out, "observables.h5"), "r") as f:
        return {k: np.array(v) for k, v in f["observables"].items()}


def protocol_modules():
    """The Python protocol modules generated at build time (clients/python/lbmlsm_client)."""
    if os.path.join(REPO, "clients", "python") not in sys.path:
        sys.path.insert(0, os.path.join(REPO, "clients", "python"))
    from lbmlsm_client.protocol import coupling_pb2
    return coupling_pb2


def send(socket, **body):
    """Sends one Envelope with the given body, e.g. send(s, hello=Hello(...))."""
    envelope = protocol_modules().Envelope()
    for name, message in body.items():
        getattr(envelope, name).CopyFrom(message)
    socket.send(envelope.SerializeToString())


def receive(socket):
    """Receives one Envelope."""
    envelope = protocol_modules().Envelope()
    envelope.ParseFromString(socket.recv())
    return envelope


# Scripted participants with array frames (docs/protocol.md, "Raw array frames" and
# "Shared-memory arrays"): test_raw_frames.py and test_shared_arrays.py.

BUILD = os.environ.get("LBMLSM_BUILD_DIR", os.path.join(REPO, "build"))
FILLED = os.path.join(SCENARIOS, "breathing_filled.textproto")
SMALL = "shell { middle_radius: 8 thickness: 3 }"
# A two-node interface, as the scripted solid declares it in Ready.
IDS = [101, 205]
XYZ = [0.0, 0.0, 2.0, 0.0, 0.0, -2.0]
# Values that any decimal or float32 round trip, or a byte-order slip, would change.
ODD = [-0.0, 5e-324, 1.0 / 3.0, 1.7976931348623157e308, -2.2250738585072014e-308, 0.1]


def pack(values):
    """Doubles as a raw array frame carries them (little-endian)."""
    return struct.pack(f"<{len(values)}d", *values)


def send_frames(socket, frames=(), shared=(), **body):
    """One message: the Envelope with one body (e.g. solid_state=SolidState(...)) and the
    descriptors `shared`, then one raw frame per entry of `frames` (bytes)."""
    (name, message), = body.items()
    envelope = protocol_modules().Envelope()
    getattr(envelope, name).CopyFrom(message)
    envelope.shared_arrays.extend(shared)
    socket.send_multipart([envelope.SerializeToString()] + list(frames))


def receive_frames(socket):
    """(Envelope, [array frames as bytes])."""
    frames = socket.recv_multipart()
    envelope = protocol_modules().Envelope()
    envelope.ParseFromString(frames[0])
    return envelope, frames[1:]


def connect_scripted(endpoint, role, name, capabilities):
    """A scripted participant's DEALER socket after Hello (`capabilities` added to
    SCRIPTED_CAPABILITIES) and Welcome: (socket, Welcome)."""
    import zmq
    pb = protocol_modules()
    socket = zmq.Context.instance().socket(zmq.DEALER)
    socket.setsockopt(zmq.LINGER, 0)
    socket.setsockopt(zmq.RCVTIMEO, 20000)
    socket.connect(endpoint)
    send_frames(socket, hello=pb.Hello(role=role, protocol_version=pb.PROTOCOL_VERSION_CURRENT,
                                       implementation=f"{name} 1",
                                       capabilities=list(capabilities) + SCRIPTED_CAPABILITIES))
    welcome, _ = receive_frames(socket)
    if welcome.WhichOneof("body") != "welcome":
        raise AssertionError(f"{name}: expected welcome, got {welcome}")
    return socket, welcome.welcome


class ScriptedRun:
    """Mixin for unittest.TestCase: the real coupler on FILLED + SMALL, with the test as both
    participants ("scripted_solid" declaring the IDS/XYZ interface, "scripted_fluid")."""

    def start_scripted(self, name, steps, solid_capabilities, fluid_capabilities):
        """Starts the coupler, connects both, answers both Setups with Ready. Sets self.dir (the
        private endpoint directory), self.coupler, self.solid, self.fluid; returns
        (solid Welcome, fluid Welcome, (solid Setup, its frames), fluid Setup)."""
        pb = protocol_modules()
        out = scratch(name)
        self.dir = socket_directory()
        solid_endpoint, fluid_endpoint = f"ipc://{self.dir}/solid.sock", f"ipc://{self.dir}/fluid.sock"
        self.coupler = subprocess.Popen(
            [os.path.join(BUILD, "bin", "coupler"), "--scene", FILLED, "--set", f"steps: {steps} {SMALL}",
             "--out", out, "--solid-endpoint", solid_endpoint, "--fluid-endpoint", fluid_endpoint, "--quiet",
             "--connect-timeout", "20"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        time.sleep(0.3)
        self.solid, solid_welcome = connect_scripted(solid_endpoint, pb.ROLE_SOLID, "scripted_solid",
                                                     solid_capabilities)
        self.fluid, fluid_welcome = connect_scripted(fluid_endpoint, pb.ROLE_FLUID, "scripted_fluid",
                                                     fluid_capabilities)
        solid_setup = receive_frames(self.solid)
        send_frames(self.solid, ready=pb.Ready(interface=pb.InterfaceNodes(
            node_ids=IDS, reference_positions=XYZ, initial_positions=XYZ, initial_velocities=[0.0] * 6,
            node_mass=1.0)))
        fluid_setup, _ = receive_frames(self.fluid)
        send_frames(self.fluid, ready=pb.Ready())
        return solid_welcome, fluid_welcome, solid_setup, fluid_setup

    def finish_scripted(self, expected_code):
        """Both participants receive Shutdown and say Goodbye; the coupler must exit with
        `expected_code`. Returns its stderr."""
        pb = protocol_modules()
        for socket in (self.solid, self.fluid):
            message, _ = receive_frames(socket)
            self.assertEqual(message.WhichOneof("body"), "shutdown")
            send_frames(socket, goodbye=pb.Goodbye())
            socket.close()
        _, stderr = self.coupler.communicate(timeout=30)
        self.assertEqual(self.coupler.returncode, expected_code, stderr)
        return stderr
