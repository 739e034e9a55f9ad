"""Protocol checks against the real coupler with a scripted participant written in Python
(Debian python3-zmq + python3-protobuf, messages generated from proto/ at build time into
BUILD/python, found through clients/python/lbmlsm_client):
a version mismatch is refused with a clear error, a wrong role is refused, a participant that
answers the wrong step is a protocol error naming both steps.
"""
import os
import subprocess
import sys
import time
import unittest

import zmq

from lbmlsm_testing import (REPO, SCENARIOS, SCRIPTED_CAPABILITIES, receive, scratch, send,
                            socket_directory)

BUILD = os.environ.get("LBMLSM_BUILD_DIR", os.path.join(REPO, "build"))
sys.path.insert(0, os.path.join(REPO, "clients", "python"))
from lbmlsm_client.protocol import coupling_pb2  # noqa: E402


def start_coupler(name):
    out = scratch(name)
    endpoint = f"ipc://{socket_directory()}/solid.sock"
    coupler = subprocess.Popen(
        [os.path.join(BUILD, "bin", "coupler"), "--scene", f"{SCENARIOS}/breathing_vacuo.textproto",
         "--set", "steps: 5 shell { middle_radius: 8 thickness: 3 }", "--out", out,
         "--solid-endpoint", endpoint, "--quiet", "--connect-timeout", "20"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(0.3)
    context = zmq.Context.instance()
    socket = context.socket(zmq.DEALER)
    socket.setsockopt(zmq.LINGER, 0)
    socket.setsockopt(zmq.RCVTIMEO, 20000)
    socket.connect(endpoint)
    return coupler, socket


class Protocol(unittest.TestCase):
    def test_version_mismatch_is_refused(self):
        coupler, socket = start_coupler("version")
        send(socket, hello=coupling_pb2.Hello(role=coupling_pb2.ROLE_SOLID, protocol_version=2,
                                              implementation="fake_solid 9"))
        reply = receive(socket)
        self.assertEqual(reply.WhichOneof("body"), "error")
        self.assertIn("protocol version 2 is not supported", reply.error.message)
        self.assertIn("version 1", reply.error.message)
        _, stderr = coupler.communicate(timeout=30)
        self.assertNotEqual(coupler.returncode, 0)
        self.assertIn("protocol version 2 is not supported", stderr)

    def test_wrong_role_is_refused(self):
        coupler, socket = start_coupler("role")
        send(socket, hello=coupling_pb2.Hello(role=coupling_pb2.ROLE_FLUID,
                                              protocol_version=coupling_pb2.PROTOCOL_VERSION_CURRENT))
        reply = receive(socket)
        self.assertEqual(reply.WhichOneof("body"), "error")
        self.assertIn("ROLE_FLUID", reply.error.message)
        coupler.communicate(timeout=30)
        self.assertNotEqual(coupler.returncode, 0)

    def test_scripted_solid_completes_a_run_and_wrong_step_is_caught(self):
        coupler, socket = start_coupler("scripted")
        send(socket, hello=coupling_pb2.Hello(role=coupling_pb2.ROLE_SOLID,
                                              protocol_version=coupling_pb2.PROTOCOL_VERSION_CURRENT,
                                              implementation="scripted_solid 1",
                                              capabilities=SCRIPTED_CAPABILITIES))
        self.assertEqual(receive(socket).WhichOneof("body"), "welcome")
        setup = receive(socket)
        self.assertEqual(setup.WhichOneof("body"), "setup")
        self.assertEqual(setup.setup.scenario.shell.middle_radius, 8)
        self.assertFalse(setup.setup.fluid_present)
        send(socket, ready=coupling_pb2.Ready())
        request = receive(socket)
        self.assertEqual(request.solid_step.step, 1)
        send(socket, solid_state=coupling_pb2.SolidState(step=1))
        request = receive(socket)
        self.assertEqual(request.solid_step.step, 2)
        send(socket, solid_state=coupling_pb2.SolidState(step=7))  # runs ahead: refused
        shutdown = receive(socket)
        self.assertEqual(shutdown.WhichOneof("body"), "shutdown")
        self.assertFalse(shutdown.shutdown.success)
        send(socket, goodbye=coupling_pb2.Goodbye())
        _, stderr = coupler.communicate(timeout=30)
        self.assertNotEqual(coupler.returncode, 0)
        self.assertIn("solid answered step 7 to a request for step 2", stderr)


if __name__ == "__main__":
    unittest.main()
