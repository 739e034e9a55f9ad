"""Helpers for the end-to-end tests: run scripts/lbmlsm, read its outputs.

Nothing is left in the temporary directory: scratch() outputs go to a directory of this test
process (or to $LBMLSM_TEST_OUTPUT, kept), socket_directory() makes the short private
directories for ipc endpoints; both are removed when the test process exits."""
import atexit
import json
import os
import shutil
import subprocess
import sys
import tempfile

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
