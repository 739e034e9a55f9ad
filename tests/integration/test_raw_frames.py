"""Raw array frames (docs/protocol.md, "Raw array frames") against the real coupler, with scripted
participants in Python:

- negotiation: Welcome.raw_arrays answers the Hello capability "raw_arrays", and only it;
- forwarding: the bytes of the solid's position/velocity frames reach the fluid unchanged, and
  the fluid's force frame reaches the solid's next request unchanged (bit for bit: values chosen
  to expose any conversion: −0.0, subnormals, 1/3, huge), the header declaring the counts;
- mixing: a raw solid with a fluid that did not ask for raw arrays gets the same doubles in the
  repeated fields (the coupler converts at the edge);
- refusal: a frame whose byte length differs from the header's count, a missing frame, and a
  NaN in a raw frame each stop the run with a clear error (exit code 1).
"""
import os
import struct
import subprocess
import time
import unittest

import zmq

from lbmlsm_testing import (REPO, SCENARIOS, SCRIPTED_CAPABILITIES, scratch, socket_directory,
                            protocol_modules)

BUILD = os.environ.get("LBMLSM_BUILD_DIR", os.path.join(REPO, "build"))
pb = protocol_modules()
FILLED = f"{SCENARIOS}/breathing_filled.textproto"
IDS = [101, 205]
XYZ = [0.0, 0.0, 2.0, 0.0, 0.0, -2.0]
# Values that any decimal or float32 round trip, or a byte-order slip, would change.
ODD = [-0.0, 5e-324, 1.0 / 3.0, 1.7976931348623157e308, -2.2250738585072014e-308, 0.1]


def pack(values):
    return struct.pack(f"<{len(values)}d", *values)


def unpack(frame):
    return list(struct.unpack(f"<{len(frame) // 8}d", frame))


def send(socket, arrays=None, **body):
    """One message: the Envelope and, when `arrays` is given, one raw frame per array (bytes)."""
    (name, message), = body.items()
    envelope = pb.Envelope()
    getattr(envelope, name).CopyFrom(message)
    socket.send_multipart([envelope.SerializeToString()] + list(arrays or []))


def receive(socket):
    """(Envelope, [array frames as bytes])."""
    frames = socket.recv_multipart()
    envelope = pb.Envelope()
    envelope.ParseFromString(frames[0])
    return envelope, frames[1:]


def connect(endpoint, role, name, raw):
    socket = zmq.Context.instance().socket(zmq.DEALER)
    socket.setsockopt(zmq.LINGER, 0)
    socket.setsockopt(zmq.RCVTIMEO, 20000)
    socket.connect(endpoint)
    send(socket, hello=pb.Hello(role=role, protocol_version=pb.PROTOCOL_VERSION_CURRENT,
                                implementation=f"{name} 1",
                                capabilities=(["raw_arrays"] if raw else []) + SCRIPTED_CAPABILITIES))
    welcome, _ = receive(socket)
    assert welcome.WhichOneof("body") == "welcome", welcome
    return socket, welcome.welcome


class RawFrames(unittest.TestCase):
    def start(self, name, steps, fluid_raw, solid_raw=True):
        out = scratch(name)
        directory = socket_directory()
        solid_endpoint, fluid_endpoint = f"ipc://{directory}/solid.sock", f"ipc://{directory}/fluid.sock"
        self.coupler = subprocess.Popen(
            [os.path.join(BUILD, "bin", "coupler"), "--scene", FILLED, "--set",
             f"steps: {steps} shell {{ middle_radius: 8 thickness: 3 }}", "--out", out,
             "--solid-endpoint", solid_endpoint, "--fluid-endpoint", fluid_endpoint, "--quiet",
             "--connect-timeout", "20"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        time.sleep(0.3)
        self.solid, solid_welcome = connect(solid_endpoint, pb.ROLE_SOLID, "scripted_solid", solid_raw)
        self.fluid, fluid_welcome = connect(fluid_endpoint, pb.ROLE_FLUID, "scripted_fluid", fluid_raw)
        self.assertEqual(solid_welcome.raw_arrays, solid_raw)
        self.assertEqual(fluid_welcome.raw_arrays, fluid_raw)
        setup, frames = receive(self.solid)
        self.assertEqual((setup.WhichOneof("body"), frames), ("setup", []))
        send(self.solid, ready=pb.Ready(interface=pb.InterfaceNodes(
            node_ids=IDS, reference_positions=XYZ, initial_positions=XYZ, initial_velocities=[0.0] * 6,
            node_mass=1.0)))
        setup, _ = receive(self.fluid)
        self.assertEqual(list(setup.setup.interface.node_ids), IDS)
        send(self.fluid, ready=pb.Ready())

    def finish(self, expected_code):
        for socket in (self.solid, self.fluid):
            message, _ = receive(socket)
            self.assertEqual(message.WhichOneof("body"), "shutdown")
            send(socket, goodbye=pb.Goodbye())
            socket.close()
        _, stderr = self.coupler.communicate(timeout=30)
        self.assertEqual(self.coupler.returncode, expected_code, stderr)
        return stderr

    def test_frames_are_forwarded_bit_for_bit(self):
        self.start("raw-forward", steps=2, fluid_raw=True)
        forces = ODD[::-1]
        for step in (1, 2):
            request, frames = receive(self.solid)
            self.assertEqual(request.solid_step.step, step)
            self.assertEqual(len(frames), 1, "solid_step carries one array frame (fluid_forces)")
            self.assertEqual(request.solid_step.fluid_forces_values, 6)
            self.assertEqual(len(request.solid_step.fluid_forces), 0, "raw: the repeated field stays empty")
            # Step 1: the zero forces before the first fluid step; step 2: the fluid's frame.
            self.assertEqual(frames[0], pack([0.0] * 6) if step == 1 else pack(forces))
            positions, velocities = [x + step for x in XYZ], ODD
            send(self.solid, [pack(positions), pack(velocities)],
                 solid_state=pb.SolidState(step=step, positions_values=6, velocities_values=6))
            request, frames = receive(self.fluid)
            self.assertEqual((request.fluid_step.step, request.fluid_step.positions_values,
                              request.fluid_step.velocities_values), (step, 6, 6))
            self.assertEqual(frames, [pack(positions), pack(velocities)])  # the same bytes
            send(self.fluid, [pack(forces)], fluid_forces=pb.FluidForces(step=step, forces_values=6))
        self.finish(0)

    def test_a_fluid_without_raw_arrays_gets_the_same_doubles(self):
        self.start("raw-mixed", steps=1, fluid_raw=False)
        receive(self.solid)
        send(self.solid, [pack(XYZ), pack(ODD)],
             solid_state=pb.SolidState(step=1, positions_values=6, velocities_values=6))
        request, frames = receive(self.fluid)
        self.assertEqual(frames, [])
        self.assertEqual(request.fluid_step.positions_values, 0)
        self.assertEqual(pack(request.fluid_step.positions), pack(XYZ))
        self.assertEqual(pack(request.fluid_step.velocities), pack(ODD))  # bit for bit, −0.0 too
        send(self.fluid, fluid_forces=pb.FluidForces(step=1, forces=ODD))
        self.finish(0)

    def refused(self, name, frames, state, expected):
        self.start(name, steps=2, fluid_raw=True)
        receive(self.solid)
        send(self.solid, frames, solid_state=state)
        stderr = self.finish(1)
        self.assertIn(expected, stderr)

    def test_a_frame_shorter_than_declared_is_refused(self):
        self.refused("raw-short", [pack(XYZ[:5]), pack(XYZ)],
                     pb.SolidState(step=1, positions_values=6, velocities_values=6),
                     "malformed message from scripted_solid: solid_state.positions_values = 6 declares "
                     "48 bytes, array frame 1 has 40 bytes")

    def test_a_missing_frame_is_refused(self):
        self.refused("raw-missing", [pack(XYZ)], pb.SolidState(step=1, positions_values=6, velocities_values=6),
                     "malformed message from scripted_solid: solid_state has 2 array frames, the message "
                     "carries 1 frames after the header")

    def test_counts_without_frames_are_refused(self):
        self.refused("raw-noframes", [], pb.SolidState(step=1, positions_values=6, velocities_values=6),
                     "malformed message from scripted_solid: solid_state.positions_values = 6, but no "
                     "array frames follow the header")

    def test_nan_in_a_raw_frame_names_the_node(self):
        velocities = [0.0] * 6
        velocities[4] = float("nan")
        self.refused("raw-nan", [pack(XYZ), pack(velocities)],
                     pb.SolidState(step=1, positions_values=6, velocities_values=6),
                     "scripted_solid sent a non-finite velocity value (nan) at step 1 for interface node "
                     "205 (index 1), component y")


if __name__ == "__main__":
    unittest.main()
