"""Raw array frames (docs/protocol.md, "Raw array frames") against the real coupler, with scripted
participants in Python:

- negotiation: Welcome.raw_arrays answers the Hello capability "raw_arrays", and only it;
- forwarding: the bytes of the solid's position/velocity frames reach the fluid unchanged, and
  the fluid's force frame reaches the solid's next request unchanged (bit for bit: values chosen
  to expose any conversion: −0.0, subnormals, 1/3, huge), the header declaring the counts and
  that the coupler has checked them (arrays_checked);
- mixing: a raw solid with a fluid that did not ask for raw arrays gets the same doubles in the
  repeated fields (the coupler converts at the edge);
- refusal: a frame whose byte length differs from the header's count, a missing frame, and a
  NaN in a raw frame each stop the run with a clear error (exit code 1).
"""
import unittest

from lbmlsm_testing import IDS, ODD, XYZ, ScriptedRun, pack, protocol_modules, receive_frames, send_frames

pb = protocol_modules()


class RawFrames(ScriptedRun, unittest.TestCase):
    def start(self, name, steps, fluid_raw, solid_raw=True):
        solid_welcome, fluid_welcome, (setup, frames), fluid_setup = self.start_scripted(
            name, steps, ["raw_arrays"] if solid_raw else [], ["raw_arrays"] if fluid_raw else [])
        self.assertEqual(solid_welcome.raw_arrays, solid_raw)
        self.assertEqual(fluid_welcome.raw_arrays, fluid_raw)
        self.assertEqual((setup.WhichOneof("body"), frames), ("setup", []))
        self.assertEqual(list(fluid_setup.setup.interface.node_ids), IDS)

    def test_frames_are_forwarded_bit_for_bit(self):
        self.start("raw-forward", steps=2, fluid_raw=True)
        forces = ODD[::-1]
        for step in (1, 2):
            request, frames = receive_frames(self.solid)
            self.assertEqual(request.solid_step.step, step)
            self.assertEqual(len(frames), 1, "solid_step carries one array frame (fluid_forces)")
            self.assertEqual(request.solid_step.fluid_forces_values, 6)
            self.assertEqual(len(request.solid_step.fluid_forces), 0, "raw: the repeated field stays empty")
            # Step 1: the zero forces before the first fluid step; step 2: the fluid's frame.
            self.assertEqual(frames[0], pack([0.0] * 6) if step == 1 else pack(forces))
            # The coupler made or checked these values (docs/protocol.md, arrays_checked).
            self.assertTrue(request.solid_step.arrays_checked)
            positions, velocities = [x + step for x in XYZ], ODD
            send_frames(self.solid, [pack(positions), pack(velocities)],
                        solid_state=pb.SolidState(step=step, positions_values=6, velocities_values=6))
            request, frames = receive_frames(self.fluid)
            self.assertEqual((request.fluid_step.step, request.fluid_step.positions_values,
                              request.fluid_step.velocities_values), (step, 6, 6))
            self.assertEqual(frames, [pack(positions), pack(velocities)])  # the same bytes
            self.assertTrue(request.fluid_step.arrays_checked)  # checked before forwarding
            send_frames(self.fluid, [pack(forces)], fluid_forces=pb.FluidForces(step=step, forces_values=6))
        self.finish_scripted(0)

    def test_a_fluid_without_raw_arrays_gets_the_same_doubles(self):
        self.start("raw-mixed", steps=1, fluid_raw=False)
        receive_frames(self.solid)
        send_frames(self.solid, [pack(XYZ), pack(ODD)],
                    solid_state=pb.SolidState(step=1, positions_values=6, velocities_values=6))
        request, frames = receive_frames(self.fluid)
        self.assertEqual(frames, [])
        self.assertEqual(request.fluid_step.positions_values, 0)
        self.assertEqual(pack(request.fluid_step.positions), pack(XYZ))
        self.assertEqual(pack(request.fluid_step.velocities), pack(ODD))  # bit for bit, −0.0 too
        send_frames(self.fluid, fluid_forces=pb.FluidForces(step=1, forces=ODD))
        self.finish_scripted(0)

    def refused(self, name, frames, state, expected):
        self.start(name, steps=2, fluid_raw=True)
        receive_frames(self.solid)
        send_frames(self.solid, frames, solid_state=state)
        stderr = self.finish_scripted(1)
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
