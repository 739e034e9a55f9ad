"""Failure behaviour of a coupled run (issue 5).

- kill -9 of each process in turn (coupler, solid_solver, fluid_solver) and a hung (SIGSTOPped)
  fluid process: the run ends in under 10 s with a non-zero exit naming the process, the step
  and the last message it sent; observables.h5 and summary.json stay readable.
  The rule for a dead solver (docs/design.md, Error handling): the run fails at step S, the
  step in progress; the dead process's last message is its reply to step S - 1, the summary
  counts S - 1 steps and observables.h5 ends at step S - 1. The failure is injected right
  after a running summary was written (every second), so S - 1 lies between the steps of that
  summary and those plus what the run can do in the time until the kill.
- A non-finite value in an exchanged array or an observable stops the run at that step, with
  the node (the solid's id), the field and the component named — checked with scripted
  participants (python3-zmq + protobuf generated from proto/) that send a NaN on purpose.
"""
import json
import math
import os
import re
import signal
import subprocess
import sys
import time
import unittest

import h5py

from lbmlsm_testing import (BUILD, LAUNCHER, SCENARIOS, connect_scripted, protocol_modules, receive,
                            scratch, send, socket_directory)

coupling_pb2 = protocol_modules()

FILLED = f"{SCENARIOS}/breathing_filled.textproto"
LONG_COUPLED = ("steps: 1000000 shell { middle_radius: 10 thickness: 4 } "
                "output { progress_every_seconds: 0 observables_every: 1 }")


def running_steps(out):
    """Steps counted by the coupler's running summary.json (0 while there is none yet)."""
    try:
        with open(os.path.join(out, "summary.json")) as f:
            s = json.load(f)
    except (OSError, ValueError):  # not written yet, or caught mid-rewrite
        return 0
    return s.get("steps", 0) if s.get("status") == "running" else 0


def start_long_coupled_run(name, *extra):
    out = scratch(name)
    process = subprocess.Popen([sys.executable, LAUNCHER, "run", FILLED, "--out", out, "--set",
                                LONG_COUPLED, "--heartbeat-timeout", "2", *extra],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    # Until the coupler's running summary counts steps (set-up can take minutes on a loaded
    # machine: a fixed wait for observables.h5 alone raced the first summary there).
    deadline = time.monotonic() + 300
    observables = os.path.join(out, "observables.h5")
    while time.monotonic() < deadline and not (os.path.exists(observables)
                                               and running_steps(out) >= 2):
        if process.poll() is not None:
            raise AssertionError(f"the run ended before it started stepping: {process.communicate()}")
        time.sleep(0.1)
    time.sleep(2.0)  # run a while, flush at least once
    with open(os.path.join(out, "processes.json")) as f:
        pids = {n: info["pid"] for n, info in json.load(f).items()}
    return process, out, pids


def inject_after_summary_write(out, action):
    """Waits for the coupler's next running summary, then calls action() at once. Returns the
    steps that summary counts and the most steps the run can have done after it before the
    action: the time since the write at the run's mean rate, times 5 (the rate varies from
    step to step, and the first steps are the slow ones), plus the step in progress."""
    path = os.path.join(out, "summary.json")
    previous = written = os.stat(path).st_mtime_ns
    deadline = time.monotonic() + 10
    while written == previous and time.monotonic() < deadline:
        time.sleep(0.002)
        written = os.stat(path).st_mtime_ns
    with open(path) as f:
        s = json.load(f)
    action()
    since_write = time.time() - written * 1e-9  # (the file may be rewritten after the action)
    assert s["status"] == "running", s["status"]
    return s["steps"], math.ceil(5 * s["steps_per_second"] * since_write) + 1


class KilledProcesses(unittest.TestCase):
    def end_after(self, process, out, action):
        before, margin = inject_after_summary_write(out, action)
        start = time.monotonic()
        _, stderr = process.communicate(timeout=60)
        return time.monotonic() - start, stderr, before, margin

    def assert_outputs_readable(self, out, status="failed"):
        with h5py.File(os.path.join(out, "observables.h5"), "r") as f:
            steps = f["observables/step"][:]
            self.assertGreater(len(steps), 1)
            self.assertEqual(len(f["observables/fluid_mass"][:]), len(steps))
        with open(os.path.join(out, "summary.json")) as f:
            s = json.load(f)
        self.assertEqual(s["status"], status)
        self.assertGreater(s["steps"], 0)
        return s, steps

    def assert_dead_solver_reported(self, stderr, out, dead, alive, before, margin, elapsed):
        """The rule for a solver that died during step S (module docstring); returns S."""
        message = {"fluid_solver": "fluid_forces", "solid_solver": "solid_state"}
        failed = re.search(r"coupler: run failed at step (\d+): ", stderr)
        self.assertIsNotNone(failed, stderr)
        step = int(failed.group(1))
        # Within the window of the injection.
        self.assertGreaterEqual(step - 1, before, stderr)
        self.assertLessEqual(step - 1, before + margin, stderr)
        s, rows = self.assert_outputs_readable(out)
        # The dead process's last message, and how long before the failure it came: at most
        # the time from the kill to the end of the run plus the step in progress.
        last = re.search(rf"the last message from {dead} was {message[dead]} of step {step - 1}, "
                         rf"([0-9.]+) s before \(after step {step - 1}\)$", s["error"])
        self.assertIsNotNone(last, s["error"])
        self.assertLessEqual(float(last.group(1)), elapsed + 1.0)
        self.assertIn(s["error"], stderr)
        self.assertEqual(s["steps"], step - 1)
        self.assertEqual(rows[-1], step - 1)
        # The survivor had answered the step it was asked: the solid is asked before the fluid.
        alive_step = step if alive == "solid_solver" else step - 1
        self.assertEqual(s["last_messages"], {dead: f"{message[dead]} of step {step - 1}",
                                              alive: f"{message[alive]} of step {alive_step}"})
        self.assertIn(f"lbmlsm: coupler says: {s['error']} (status failed, {step - 1} steps done)",
                      stderr)
        return step

    def test_killed_fluid(self):
        process, out, pids = start_long_coupled_run("kill-fluid")
        elapsed, stderr, before, margin = self.end_after(
            process, out, lambda: os.kill(pids["fluid_solver"], signal.SIGKILL))
        self.assertLess(elapsed, 10.0, stderr)
        self.assertNotEqual(process.returncode, 0)
        # The launcher names it as the culprit, even when it saw the coupler's exit (code 3,
        # peer gone) first: a process killed by a signal is the cause, the others follow.
        self.assertIn("lbmlsm: run failed: fluid_solver was killed by signal SIGKILL", stderr)
        self.assert_dead_solver_reported(stderr, out, "fluid_solver", "solid_solver", before, margin,
                                         elapsed)

    def test_killed_solid(self):
        process, out, pids = start_long_coupled_run("kill-solid-coupled")
        elapsed, stderr, before, margin = self.end_after(
            process, out, lambda: os.kill(pids["solid_solver"], signal.SIGKILL))
        self.assertLess(elapsed, 10.0, stderr)
        self.assertNotEqual(process.returncode, 0)
        # The launcher names it as the culprit, even when it saw the coupler's exit (code 3,
        # peer gone) first: a process killed by a signal is the cause, the others follow.
        self.assertIn("lbmlsm: run failed: solid_solver was killed by signal SIGKILL", stderr)
        self.assert_dead_solver_reported(stderr, out, "solid_solver", "fluid_solver", before, margin,
                                         elapsed)

    def test_killed_coupler(self):
        process, out, pids = start_long_coupled_run("kill-coupler-coupled")
        elapsed, stderr, before, margin = self.end_after(
            process, out, lambda: os.kill(pids["coupler"], signal.SIGKILL))
        self.assertLess(elapsed, 10.0, stderr)
        self.assertNotEqual(process.returncode, 0)
        self.assertIn("lbmlsm: run failed: coupler was killed by signal SIGKILL", stderr)
        # Each solver names the last step it computed: the solid is asked for step S first,
        # then the fluid, so the fluid is at S or S - 1, and both within the injection window.
        went = {name: re.search(rf"{name}: the coupler went away at step (\d+): ", stderr)
                for name in ("solid_solver", "fluid_solver")}
        for name, match in went.items():
            self.assertIsNotNone(match, f"{name}: {stderr}")
        solid, fluid = (int(went[n].group(1)) for n in ("solid_solver", "fluid_solver"))
        self.assertIn(solid - fluid, (0, 1), stderr)
        self.assertGreaterEqual(fluid, before, stderr)
        self.assertLessEqual(solid, before + margin, stderr)
        # The running summary the coupler left behind, marked failed by the launcher: the
        # steps of its last rewrite (the one seen before the kill, or one written just after).
        s, rows = self.assert_outputs_readable(out)
        self.assertEqual(s["error"], "coupler was killed by signal SIGKILL")
        self.assertGreaterEqual(s["steps"], before)
        self.assertLessEqual(s["steps"], fluid)
        self.assertLessEqual(rows[-1], fluid)  # flushed rows: only completed steps

    def test_hung_fluid(self):
        # SIGSTOP freezes every thread, ZeroMQ's heartbeats included: a hang, as the coupler sees it.
        process, out, pids = start_long_coupled_run("hang-fluid")
        try:
            elapsed, stderr, before, margin = self.end_after(
                process, out, lambda: os.kill(pids["fluid_solver"], signal.SIGSTOP))
        finally:
            try:
                os.kill(pids["fluid_solver"], signal.SIGKILL)
            except ProcessLookupError:
                pass
        self.assertLess(elapsed, 10.0, stderr)
        self.assertNotEqual(process.returncode, 0)
        s, rows = self.assert_outputs_readable(out)
        self.assertIn("fluid_solver", s["error"])
        failed = re.search(r"coupler: run failed at step (\d+): ", stderr)
        self.assertIsNotNone(failed, stderr)
        step = int(failed.group(1))
        self.assertGreaterEqual(step - 1, before, stderr)
        self.assertLessEqual(step - 1, before + margin, stderr)
        # Its last message came before it was stopped, at least the heartbeat timeout (2 s)
        # before the failure (printed to 0.1 s).
        last = re.search(rf"the last message from fluid_solver was fluid_forces of step {step - 1}, "
                         rf"([0-9.]+) s before", s["error"])
        self.assertIsNotNone(last, s["error"])
        self.assertGreaterEqual(float(last.group(1)), 2.0 - 0.05)
        self.assertEqual(s["steps"], step - 1)
        self.assertEqual(rows[-1], step - 1)


def connect(endpoint, role, name):
    """A scripted participant's socket after Hello (SCRIPTED_CAPABILITIES) and Welcome."""
    return connect_scripted(endpoint, role, name, [])[0]


class NonFiniteValues(unittest.TestCase):
    def start_coupler(self, name, scene, fragment, fluid, *extra):
        out = scratch(name)
        directory = socket_directory()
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
        self.assertIn("coupler: run failed at step 3: " + message, stderr)
        with open(os.path.join(out, "summary.json")) as f:
            s = json.load(f)
        self.assertEqual(s["status"], "failed")
        self.assertEqual(s["steps"], 2)
        self.assertIn(message, s["error"])
        self.assertEqual(s["last_messages"], {"scripted_solid": "solid_state of step 3",
                                              "scripted_fluid": "fluid_forces of step 2"})

    def test_ready_with_short_initial_velocities_is_refused(self):
        # Found by branch i11-fuzz's fuzz targets: the coupler checked only reference_positions
        # against node_ids and forwarded the interface; the fluid then read 3n initial velocities
        # from a shorter array.
        coupler, out, endpoints = self.start_coupler("short-interface", FILLED,
                                                     "steps: 10 shell { middle_radius: 8 thickness: 3 }", True)
        solid = connect(endpoints["solid"], coupling_pb2.ROLE_SOLID, "scripted_solid")
        fluid = connect(endpoints["fluid"], coupling_pb2.ROLE_FLUID, "scripted_fluid")
        self.assertEqual(receive(solid).WhichOneof("body"), "setup")
        xyz = [0.0, 0.0, 2.0, 0.0, 0.0, -2.0]
        send(solid, ready=coupling_pb2.Ready(interface=coupling_pb2.InterfaceNodes(
            node_ids=[101, 205], reference_positions=xyz, initial_positions=xyz,
            initial_velocities=[0.0] * 5, node_mass=1.0)))
        for socket in (solid, fluid):  # no Setup reaches the fluid: both are shut down
            self.assertEqual(receive(socket).WhichOneof("body"), "shutdown")
            send(socket, goodbye=coupling_pb2.Goodbye())
        _, stderr = coupler.communicate(timeout=30)
        self.assertEqual(coupler.returncode, 1)
        self.assertIn("protocol error: scripted_solid sent 5 interface initial velocity values for 2 "
                      "interface nodes (expected 6)", stderr)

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
        self.assertIn("coupler: run failed at step 2: scripted_solid reported a non-finite value in "
                      "its observables at step 2: kinetic_energy = inf", stderr)
        with open(os.path.join(out, "summary.json")) as f:
            s = json.load(f)
        self.assertEqual(s["steps"], 1)
        self.assertEqual(s["last_messages"], {"scripted_solid": "solid_state of step 2"})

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
        self.assertIn("coupler: run failed at step 2: ", stderr)
        with open(os.path.join(out, "summary.json")) as f:
            s = json.load(f)
        self.assertEqual(s["steps"], 1)
        self.assertEqual(s["last_messages"], {"scripted_solid": "solid_state of step 1"})


if __name__ == "__main__":
    unittest.main()
