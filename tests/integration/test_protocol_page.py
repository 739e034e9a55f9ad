"""docs/protocol.md against what the coupler and the launcher do (issue 12).

Each test checks one statement of the page that an outside implementer found wrong, with
scripted participants (python3-zmq + the generated protocol modules) talking to the real
coupler, or the launcher with tests/integration/broken_participant.py as one side:

- Shutdown: a participant that says Goodbye is recorded with said_goodbye: true, whatever the
  other one does; the run's verdict is the coupler's exit code (a participant that exits 1 after
  the last step does not make the launcher report "run failed").
- Handshake: when the solid is refused, the already connected fluid gets Shutdown in place of
  Setup and exits 0 after its Goodbye; the refused solid is named after its Hello; a failure
  before any step names no step.
- Page statements: the --check plan's required `description`, the exit code 1 when the other
  side does not answer within --connect-timeout, the refusal of checkpoint_every for a
  participant without the `checkpoint` capability, the --step-timeout default, the usage of
  `lbmlsm conformance`, ipc endpoints named after the side (solid.sock, fluid.sock).
- Nothing left behind: however a run or the conformance suite ends, its TMPDIR is empty after.
"""
import json
import os
import signal
import subprocess
import sys
import time
import unittest

import zmq

from lbmlsm_testing import (LAUNCHER, REPO, SCENARIOS, SCRIPTED_CAPABILITIES, lbmlsm,
                            protocol_modules, receive, scratch,
                            send, socket_directory, summary)

BUILD = os.environ.get("LBMLSM_BUILD_DIR", os.path.join(REPO, "build"))
coupling_pb2 = protocol_modules()
FILLED = f"{SCENARIOS}/breathing_filled.textproto"
VACUO = f"{SCENARIOS}/breathing_vacuo.textproto"
PRESCRIBED = f"{SCENARIOS}/prescribed_oscillation.textproto"
SMALL = "shell { middle_radius: 8 thickness: 3 } output { progress_every_seconds: 0 }"
BROKEN = f"{sys.executable} {os.path.join(REPO, 'tests', 'integration', 'broken_participant.py')}"


def start_coupler(name, scene, fragment, fluid=True, *extra, connect_timeout=20):
    out = scratch(name)
    directory = socket_directory()
    endpoints = {"solid": f"ipc://{directory}/solid.sock", "fluid": f"ipc://{directory}/fluid.sock"}
    command = [os.path.join(BUILD, "bin", "coupler"), "--scene", scene, "--set", fragment,
               "--out", out, "--solid-endpoint", endpoints["solid"], "--quiet",
               "--connect-timeout", str(connect_timeout)]
    if fluid:
        command += ["--fluid-endpoint", endpoints["fluid"]]
    coupler = subprocess.Popen(command + list(extra), stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True)
    return coupler, out, endpoints, directory


def dealer(endpoint):
    socket = zmq.Context.instance().socket(zmq.DEALER)
    socket.setsockopt(zmq.LINGER, 1000)
    socket.setsockopt(zmq.RCVTIMEO, 20000)
    socket.connect(endpoint)
    return socket


def hello(socket, role, name):
    send(socket, hello=coupling_pb2.Hello(role=role, implementation=f"{name} 1",
                                          protocol_version=coupling_pb2.PROTOCOL_VERSION_CURRENT,
                                          capabilities=SCRIPTED_CAPABILITIES))
    return receive(socket)


XYZ = [0.0, 0.0, 2.0, 0.0, 0.0, -2.0]  # a two-node interface


def ready_solid(solid):
    send(solid, ready=coupling_pb2.Ready(interface=coupling_pb2.InterfaceNodes(
        node_ids=[1, 2], reference_positions=XYZ, initial_positions=XYZ,
        initial_velocities=[0.0] * 6, node_mass=1.0)))


class Shutdown(unittest.TestCase):
    def test_goodbye_is_recorded_for_the_participant_that_said_it(self):
        # The fluid says Goodbye and disconnects first; the solid then disconnects without one.
        # The coupler reads the solid's reply first, so by the time it reads the fluid's the
        # fluid is gone: its Goodbye, queued before the disconnect, must still count.
        coupler, out, endpoints, directory = start_coupler("goodbye", FILLED, "steps: 2 " + SMALL)
        solid, fluid = dealer(endpoints["solid"]), dealer(endpoints["fluid"])
        self.assertEqual(hello(solid, coupling_pb2.ROLE_SOLID, "scripted_solid").WhichOneof("body"),
                         "welcome")
        self.assertEqual(hello(fluid, coupling_pb2.ROLE_FLUID, "scripted_fluid").WhichOneof("body"),
                         "welcome")
        self.assertEqual(receive(solid).WhichOneof("body"), "setup")
        ready_solid(solid)
        self.assertEqual(receive(fluid).WhichOneof("body"), "setup")
        send(fluid, ready=coupling_pb2.Ready())
        for step in (1, 2):
            self.assertEqual(receive(solid).solid_step.step, step)
            send(solid, solid_state=coupling_pb2.SolidState(step=step, positions=XYZ,
                                                            velocities=[0.0] * 6))
            self.assertEqual(receive(fluid).fluid_step.step, step)
            send(fluid, fluid_forces=coupling_pb2.FluidForces(step=step, forces=[0.0] * 6))
        for socket in (solid, fluid):
            self.assertEqual(receive(socket).WhichOneof("body"), "shutdown")
        send(fluid, goodbye=coupling_pb2.Goodbye(steps=2))
        fluid.close()  # lingers until the Goodbye is delivered
        time.sleep(0.5)
        solid.close()  # no Goodbye
        _, stderr = coupler.communicate(timeout=30)
        self.assertEqual(coupler.returncode, 0, stderr)
        timing = summary(out)["timing"]
        self.assertEqual(summary(out)["status"], "completed")
        self.assertTrue(timing["scripted_fluid"]["said_goodbye"], timing)
        self.assertFalse(timing["scripted_solid"]["said_goodbye"], timing)

    def test_the_coupler_exit_code_is_the_verdict(self):
        # A solid that exits 1 on Shutdown without Goodbye, after a completed run: the coupler
        # exits 0, so does the launcher, with a warning naming the solid.
        out = scratch("verdict")
        r = lbmlsm("run", PRESCRIBED, "--out", out, "--set", "steps: 3 " + SMALL,
                   "--solid-command", f"{BROKEN} --bug exits-1-on-shutdown", timeout=120)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertNotIn("run failed", r.stderr)
        self.assertIn("lbmlsm: warning: solid_command exited with code 1 (the run completed: the "
                      "coupler exited 0)", r.stderr)
        s = summary(out)
        self.assertEqual(s["status"], "completed")
        self.assertFalse(s["timing"]["broken_participant"]["said_goodbye"])
        self.assertTrue(s["timing"]["fluid_solver"]["said_goodbye"])
        # The endpoints are named after the sides, not after our programs.
        with open(os.path.join(out, "processes.json")) as f:
            commands = {name: p["command"] for name, p in json.load(f).items()}
        self.assertRegex(commands["solid_command"][-1], r"^ipc://.*/lbmlsm-[^/]*/solid\.sock$")
        self.assertRegex(commands["fluid_solver"][-1], r"^ipc://.*/lbmlsm-[^/]*/fluid\.sock$")


class HandshakeFailure(unittest.TestCase):
    def test_a_refused_solid_shuts_the_connected_fluid_down(self):
        # The real fluid_solver connects first; the solid announces protocol version 2. The
        # fluid gets Welcome and Shutdown in place of Setup (as the solid does when the fluid
        # fails), answers Goodbye{steps: 0} and exits 0; the coupler exits 1 naming the solid
        # by its Hello, and no step.
        coupler, out, endpoints, _ = start_coupler("refused-solid", FILLED, "steps: 2 " + SMALL)
        fluid = subprocess.Popen([os.path.join(BUILD, "bin", "fluid_solver"), "--coupler",
                                  endpoints["fluid"]], stdout=subprocess.PIPE,
                                 stderr=subprocess.PIPE, text=True)
        time.sleep(0.5)
        solid = dealer(endpoints["solid"])
        send(solid, hello=coupling_pb2.Hello(role=coupling_pb2.ROLE_SOLID, protocol_version=2,
                                             implementation="refused_solid 7"))
        self.assertEqual(receive(solid).WhichOneof("body"), "error")
        solid.close()
        _, fluid_stderr = fluid.communicate(timeout=30)
        _, stderr = coupler.communicate(timeout=30)
        self.assertEqual(fluid.returncode, 0, fluid_stderr)
        self.assertNotIn("went away", fluid_stderr)
        self.assertEqual(coupler.returncode, 1, stderr)
        self.assertIn("coupler: run failed before the first step (0 steps done): refused "
                      "refused_solid: protocol version 2 is not supported", stderr)
        s = summary(out)
        self.assertEqual(s["processes"], ["refused_solid", "fluid_solver"])
        self.assertTrue(s["timing"]["fluid_solver"]["said_goodbye"])
        self.assertEqual(s["steps"], 0)


class PageStatements(unittest.TestCase):
    def test_a_plan_without_description_is_refused(self):
        # The page calls `description` the one required key of the --check plan.
        r = lbmlsm("run", PRESCRIBED, "--out", scratch("no-description"), "--set", "steps: 2 " + SMALL,
                   "--solid-command", f"{BROKEN} --bug no-description", timeout=60)
        self.assertEqual(r.returncode, 1, r.stderr)
        self.assertIn('has no "description"', r.stderr)

    def test_no_hello_or_no_welcome_within_the_connect_timeout_exits_1(self):
        coupler, out, endpoints, directory = start_coupler("no-hello", VACUO, "steps: 2 " + SMALL,
                                                           False, connect_timeout=1)
        _, stderr = coupler.communicate(timeout=30)
        self.assertEqual(coupler.returncode, 1, stderr)
        self.assertIn(f"solid_solver did not connect to {endpoints['solid']} within 1 s", stderr)
        self.assertEqual(os.listdir(directory), [])  # the coupler removed its socket file
        endpoint = f"ipc://{socket_directory()}/nobody.sock"
        for command in ([os.path.join(BUILD, "bin", "fluid_solver")],
                        [sys.executable, os.path.join(REPO, "clients", "python", "prescribed_solid.py")]):
            participant = subprocess.run(command + ["--coupler", endpoint, "--connect-timeout", "1"],
                                         capture_output=True, text=True, timeout=30,
                                         env=dict(os.environ, LBMLSM_PYTHON_PATH=os.path.join(BUILD, "python")))
            self.assertEqual(participant.returncode, 1, participant.stderr)
            self.assertIn(f"no answer from the coupler at {endpoint} within 1 s", participant.stderr)

    def test_checkpoints_without_the_capability_are_refused_after_the_handshake(self):
        coupler, out, endpoints, _ = start_coupler(
            "no-checkpoint", VACUO, "steps: 4 output { checkpoint_every: 2 } " + SMALL, False)
        solid = dealer(endpoints["solid"])
        self.assertEqual(hello(solid, coupling_pb2.ROLE_SOLID, "plain_solid").WhichOneof("body"),
                         "welcome")
        shutdown = receive(solid)  # in place of Setup
        self.assertEqual(shutdown.WhichOneof("body"), "shutdown")
        self.assertFalse(shutdown.shutdown.success)
        send(solid, goodbye=coupling_pb2.Goodbye())
        _, stderr = coupler.communicate(timeout=30)
        self.assertEqual(coupler.returncode, 1, stderr)
        self.assertIn("output.checkpoint_every = 2, but plain_solid cannot write checkpoints", stderr)

    def test_conformance_usage_shows_the_command(self):
        r = lbmlsm("conformance", "--help")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("-- COMMAND [ARGS...]", " ".join(r.stdout.split()))

    def test_the_step_timeout_default_is_the_pages(self):
        usage = subprocess.run([os.path.join(BUILD, "bin", "coupler"), "--help"], capture_output=True,
                               text=True).stdout
        self.assertIn("auto = 20 x the slowest reply so far, at least 30 s; 0 = no limit (default: auto)",
                      " ".join(usage.split()))
        with open(os.path.join(REPO, "docs", "protocol.md")) as f:
            page = " ".join(f.read().split())
        self.assertIn("`--step-timeout` for each step reply (default `auto`: 20 × the slowest step "
                      "reply so far, at least 30 s; `0` = no limit", page)



class NothingLeftBehind(unittest.TestCase):
    """Runs that end every way (completed, a killed peer, a connect timeout, SIGTERM to the
    launcher, the conformance suite passed and interrupted) with their own TMPDIR: each process
    that made an lbmlsm-* directory there removed it."""

    def test_the_temporary_directory_is_empty_afterwards(self):
        tmp = socket_directory()
        env = dict(os.environ, TMPDIR=tmp)
        long_run = "steps: 1000000 " + SMALL

        def start(name, scene, *extra):
            out = scratch(name)  # outside tmp
            process = subprocess.Popen([sys.executable, LAUNCHER, "run", scene, "--out", out,
                                        *extra], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                       text=True, env=env)
            return process, out

        def pids_once_running(out):
            deadline = time.monotonic() + 60
            while time.monotonic() < deadline and not os.path.exists(os.path.join(out, "observables.h5")):
                time.sleep(0.1)
            with open(os.path.join(out, "processes.json")) as f:
                return {name: p["pid"] for name, p in json.load(f).items()}

        r = lbmlsm("run", VACUO, "--out", scratch("left-completed"), "--set", "steps: 3 " + SMALL,
                   env=env, timeout=60)
        self.assertEqual(r.returncode, 0, r.stderr)

        killed, out = start("left-killed", FILLED, "--set", long_run, "--heartbeat-timeout", "2")
        os.kill(pids_once_running(out)["fluid_solver"], signal.SIGKILL)
        _, stderr = killed.communicate(timeout=60)
        self.assertIn("run failed: fluid_solver was killed by signal SIGKILL", stderr)

        r = lbmlsm("run", VACUO, "--out", scratch("left-timeout"), "--external", "solid",
                   "--connect-timeout", "1", env=env, timeout=60)
        self.assertEqual(r.returncode, 1, r.stderr)

        terminated, out = start("left-sigterm", VACUO, "--set", long_run)
        pids_once_running(out)
        terminated.send_signal(signal.SIGTERM)
        _, stderr = terminated.communicate(timeout=60)
        self.assertEqual(summary(out)["status"], "interrupted", stderr)

        solid = [os.path.join(BUILD, "bin", "solid_solver")]
        r = lbmlsm("conformance", "--role", "solid", "--case", "handshake", "--", *solid, env=env,
                   timeout=60)
        self.assertEqual(r.returncode, 0, r.stdout)
        # Interrupted while a case waits for a participant that hangs (coupler-gone: 10 s).
        suite = subprocess.Popen([sys.executable, LAUNCHER, "conformance", "--role", "solid",
                                  "--scene", PRESCRIBED, "--case", "coupler-gone", "--",
                                  *BROKEN.split(), "--bug", "hangs-on-coupler-loss"],
                                 stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
        time.sleep(2.0)
        suite.send_signal(signal.SIGTERM)
        suite.communicate(timeout=30)
        self.assertEqual(suite.returncode, 128 + signal.SIGTERM)

        self.assertEqual(os.listdir(tmp), [])


if __name__ == "__main__":
    unittest.main()
