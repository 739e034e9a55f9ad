"""Failure behaviour of a coupled run (issue 5).

- kill -9 of each process in turn (coupler, solid_solver, fluid_solver) and a hung (SIGSTOPped)
  fluid process: the run ends in under 10 s with a non-zero exit naming the process, the step
  and the last message it sent; observables.h5 and summary.json stay readable.
- A non-finite value in an exchanged array or an observable stops the run at that step, with
  the node (the solid's id), the field and the component named — checked with scripted
  participants (python3-zmq + protobuf generated from proto/) that send a NaN on purpose.
"""
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
import unittest

import h5py
import zmq

from lbmlsm_testing import LAUNCHER, REPO, SCENARIOS, protocol_modules, receive, scratch, send

BUILD = os.environ.get("LBMLSM_BUILD_DIR", os.path.join(REPO, "build"))
coupling_pb2 = protocol_modules()

FILLED = f"{SCENARIOS}/breathing_filled.textproto"
LONG_COUPLED = ("steps: 1000000 shell { middle_radius: 10 thickness: 4 } "
                "output { progress_every_seconds: 0 observables_every: 1 }")


def start_long_coupled_run(name, *extra):
    out = scratch(name)
    process = subprocess.Popen([sys.executable, LAUNCHER, "run", FILLED, "--out", out, "--set",
                                LONG_COUPLED, "--heartbeat-timeout", "2", *extra],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 90
    observables = os.path.join(out, "observables.h5")
    while time.monotonic() < deadline and not os.path.exists(observables):
        time.sleep(0.1)
    time.sleep(2.0)  # run a while, flush at least once
    with open(os.path.join(out, "processes.json")) as f:
        pids = {n: info["pid"] for n, info in json.load(f).items()}
    return process, out, pids


class KilledProcesses(unittest.TestCase):
    def end_after(self, process, action):
        action()
        start = time.monotonic()
        _, stderr = process.communicate(timeout=60)
        return time.monotonic() - start, stderr

    def assert_outputs_readable(self, out, status="failed"):
        with h5py.File(os.path.join(out, "observables.h5"), "r") as f:
            steps = f["observables/step"][:]
            self.assertGreater(len(steps), 1)
            self.assertEqual(len(f["observables/fluid_mass"][:]), len(steps))
        with open(os.path.join(out, "summary.json")) as f:
            s = json.load(f)
        self.assertEqual(s["status"], status)
        self.assertGreater(s["steps"], 0)
        return s

    def test_killed_fluid(self):
        process, out, pids = start_long_coupled_run("kill-fluid")
        elapsed, stderr = self.end_after(process, lambda: os.kill(pids["fluid_solver"], signal.SIGKILL))
        self.assertLess(elapsed, 10.0, stderr)
        self.assertNotEqual(process.returncode, 0)
        self.assertIn("fluid_solver was killed by signal SIGKILL", stderr)
        s = self.assert_outputs_readable(out)
        self.assertIn("fluid_solver", s["error"])
        self.assertRegex(s["error"], r"the last message from fluid_solver was fluid_forces of step \d+")
        self.assertRegex(stderr, r"run failed at step \d+")

    def test_killed_solid(self):
        process, out, pids = start_long_coupled_run("kill-solid-coupled")
        elapsed, stderr = self.end_after(process, lambda: os.kill(pids["solid_solver"], signal.SIGKILL))
        self.assertLess(elapsed, 10.0, stderr)
        self.assertNotEqual(process.returncode, 0)
        self.assertIn("solid_solver was killed by signal SIGKILL", stderr)
        s = self.assert_outputs_readable(out)
        self.assertRegex(s["error"], r"the last message from solid_solver was solid_state of step \d+")

    def test_killed_coupler(self):
        process, out, pids = start_long_coupled_run("kill-coupler-coupled")
        elapsed, stderr = self.end_after(process, lambda: os.kill(pids["coupler"], signal.SIGKILL))
        self.assertLess(elapsed, 10.0, stderr)
        self.assertNotEqual(process.returncode, 0)
        self.assertIn("coupler was killed by signal SIGKILL", stderr)
        self.assertIn("fluid_solver: the coupler went away", stderr)
        self.assertIn("solid_solver: the coupler went away", stderr)
        # The running summary the coupler left behind, marked failed by the launcher.
        s = self.assert_outputs_readable(out)
        self.assertIn("coupler was killed by signal SIGKILL", s["error"])

    def test_hung_fluid(self):
        # SIGSTOP freezes every thread, ZeroMQ's heartbeats included: a hang, as the coupler sees it.
        process, out, pids = start_long_coupled_run("hang-fluid")
        try:
            elapsed, stderr = self.end_after(process, lambda: os.kill(pids["fluid_solver"], signal.SIGSTOP))
        finally:
            try:
                os.kill(pids["fluid_solver"], signal.SIGKILL)
            except ProcessLookupError:
                pass
        self.assertLess(elapsed, 10.0, stderr)
        self.assertNotEqual(process.returncode, 0)
        s = self.assert_outputs_readable(out)
        self.assertIn("fluid_solver", s["error"])


def connect(endpoint, role, name):
    socket = zmq.Context.instance().socket(zmq.DEALER)
    socket.setsockopt(zmq.LINGER, 0)
    socket.setsockopt(zmq.RCVTIMEO, 20000)
    socket.connect(endpoint)
    send(socket, hello=coupling_pb2.Hello(role=role, protocol_version=coupling_pb2.PROTOCOL_VERSION_CURRENT,
                                          implementation=f"{name} 1"))
    assert receive(socket).WhichOneof("body") == "welcome"
    return socket


class NonFiniteValues(unittest.TestCase):
    def start_coupler(self, name, scene, fragment, fluid, *extra):
        out = scratch(name)
        directory = tempfile.mkdtemp(prefix="lbmlsm-")
        endpoints = {"solid": f"ipc://{directory}/solid.sock", "fluid": f"ipc://{directory}/fluid.sock"}
        command = [os.path.join(BUILD, "bin", "coupler"), "--scene", scene, "--set", fragment,
                   "--out", out, "--solid-endpoint", endpoints["solid"], "--quiet", "--connect-timeout", "20"]
        if fluid:
            command += ["--fluid-endpoint", endpoints["fluid"]]
        command += list(extra)
        coupler = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        time.sleep(0.3)
        return coupler, out, endpoints

    def test_nan_velocity_names_node_field_and_step(self):
        coupler, out, endpoints = self.start_coupler("nan-array", FILLED,
                                                     "steps: 10 shell { middle_radius: 8 thickness: 3 }", True)
        solid = connect(endpoints["solid"], coupling_pb2.ROLE_SOLID, "scripted_solid")
        fluid = connect(endpoints["fluid"], coupling_pb2.ROLE_FLUID, "scripted_fluid")
        self.assertEqual(receive(solid).WhichOneof("body"), "setup")
        ids = [101, 205]
        xyz = [0.0, 0.0, 2.0, 0.0, 0.0, -2.0]
        send(solid, ready=coupling_pb2.Ready(interface=coupling_pb2.InterfaceNodes(
            node_ids=ids, reference_positions=xyz, initial_positions=xyz,
            initial_velocities=[0.0] * 6, node_mass=1.0)))
        self.assertEqual(receive(fluid).WhichOneof("body"), "setup")
        send(fluid, ready=coupling_pb2.Ready())
        for step in (1, 2, 3):
            request = receive(solid)
            self.assertEqual(request.solid_step.step, step)
            velocities = [0.0] * 6
            if step == 3:
                velocities[4] = float("nan")  # node 205, component y
            send(solid, solid_state=coupling_pb2.SolidState(step=step, positions=xyz, velocities=velocities))
            if step < 3:
                request = receive(fluid)
                self.assertEqual(request.fluid_step.step, step)
                send(fluid, fluid_forces=coupling_pb2.FluidForces(step=step, forces=[0.0] * 6))
        for socket in (solid, fluid):
            self.assertEqual(receive(socket).WhichOneof("body"), "shutdown")
            send(socket, goodbye=coupling_pb2.Goodbye())
        _, stderr = coupler.communicate(timeout=30)
        self.assertEqual(coupler.returncode, 1)
        message = ("scripted_solid sent a non-finite velocity value (nan) at step 3 for interface node "
                   "205 (index 1), component y")
        self.assertIn(message, stderr)
        with open(os.path.join(out, "summary.json")) as f:
            s = json.load(f)
        self.assertEqual(s["status"], "failed")
        self.assertEqual(s["steps"], 2)
        self.assertIn(message, s["error"])

    def test_infinite_observable_names_the_field(self):
        coupler, out, endpoints = self.start_coupler(
            "nan-observable", f"{SCENARIOS}/breathing_vacuo.textproto",
            "steps: 10 shell { middle_radius: 8 thickness: 3 } output { observables_every: 1 }", False)
        solid = connect(endpoints["solid"], coupling_pb2.ROLE_SOLID, "scripted_solid")
        self.assertEqual(receive(solid).WhichOneof("body"), "setup")
        send(solid, ready=coupling_pb2.Ready())
        for step in (1, 2):
            receive(solid)
            observables = coupling_pb2.SolidObservables(kinetic_energy=float("inf") if step == 2 else 1.0)
            send(solid, solid_state=coupling_pb2.SolidState(step=step, observables=observables))
        self.assertEqual(receive(solid).WhichOneof("body"), "shutdown")
        send(solid, goodbye=coupling_pb2.Goodbye())
        _, stderr = coupler.communicate(timeout=30)
        self.assertEqual(coupler.returncode, 1)
        self.assertIn("scripted_solid reported a non-finite value in its observables at step 2: "
                      "kinetic_energy = inf", stderr)

    def test_step_timeout_names_the_silent_participant(self):
        # A participant that answers heartbeats but never its step (a deadlocked solver).
        coupler, out, endpoints = self.start_coupler(
            "step-timeout", f"{SCENARIOS}/breathing_vacuo.textproto",
            "steps: 10 shell { middle_radius: 8 thickness: 3 }", False, "--step-timeout", "2")
        solid = connect(endpoints["solid"], coupling_pb2.ROLE_SOLID, "scripted_solid")
        self.assertEqual(receive(solid).WhichOneof("body"), "setup")
        send(solid, ready=coupling_pb2.Ready())
        receive(solid)
        send(solid, solid_state=coupling_pb2.SolidState(step=1))
        self.assertEqual(receive(solid).solid_step.step, 2)
        start = time.monotonic()
        _, stderr = coupler.communicate(timeout=30)
        self.assertLess(time.monotonic() - start, 10)
        self.assertEqual(coupler.returncode, 1)
        self.assertIn("no message from scripted_solid within 2 s; the last message from scripted_solid "
                      "was solid_state of step 1", stderr)


if __name__ == "__main__":
    unittest.main()
