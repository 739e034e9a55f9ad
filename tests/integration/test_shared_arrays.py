"""Shared-memory arrays (docs/protocol.md, "Shared-memory arrays") against the real coupler and
the real solvers:

- negotiation: Welcome.shared_arrays answers the Hello capabilities "raw_arrays" +
  "shared_arrays" on an ipc endpoint in a private directory, and only them;
- forwarding: scripted participants write their arrays into segments laid out as the page
  says (written here from the page, independently of the C++ code); the coupler forwards the
  solid's descriptors to the fluid unchanged (same segment, offset, sequence) and the fluid's
  to the solid, and the bytes read there are the bytes written (values chosen to expose any
  conversion: −0.0, subnormals, 1/3, huge); a fluid without shared arrays gets the same
  doubles as raw frames;
- refusal: out-of-range offset, a length other than the header's count, a wrong generation, a
  stale sequence, a path instead of a file name, a segment others can read, and descriptors
  without negotiation each stop the run (exit 1) with the exact message;
- cleanup: no segment file is left in the run directory after a normal run of the real
  solvers, nor after the fluid is killed mid-run (each writer unlinks its files once its peer
  has answered, so already during the run nothing is left to leave behind);
- the recorded trace of a shared-memory run equals, bit for bit, that of the same run with
  --no-shared-arrays (the replay of such a trace: test_record_replay.py, which runs with shared
  arrays now).
"""
import mmap
import os
import signal
import struct
import subprocess
import time
import unittest

import h5py
import numpy as np

from lbmlsm_testing import (BUILD, FILLED, ODD, SMALL, XYZ, ScriptedRun, lbmlsm, pack, protocol_modules,
                            receive_frames, scratch, send_frames, socket_directory)

pb = protocol_modules()

# The segment layout of docs/protocol.md.
HEADER, BANK_HEADER, BANKS = 4096, 64, 2


class Segment:
    """A writer's segment, made as the protocol page says: O_EXCL | O_NOFOLLOW, mode 0600."""

    def __init__(self, directory, name, generation=1, bank_bytes=4096, mode=0o600):
        self.name, self.generation, self.bank_bytes = name, generation, bank_bytes
        self.path = os.path.join(directory, name)
        fd = os.open(self.path, os.O_RDWR | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW, 0o600)
        os.fchmod(fd, mode)
        size = HEADER + BANKS * bank_bytes
        os.ftruncate(fd, size)
        self.map = mmap.mmap(fd, size)
        os.close(fd)
        self.map[0:40] = b"LBMLSMSA" + struct.pack("<4Q", generation, size, bank_bytes, BANKS)

    def write(self, sequence, arrays):
        """Message `sequence` in bank sequence mod 2: the arrays, then the sequence word."""
        bank = HEADER + (sequence % BANKS) * self.bank_bytes
        offset, descriptors = bank + BANK_HEADER, []
        for data in arrays:
            self.map[offset:offset + len(data)] = data
            descriptors.append(pb.SharedArray(segment=self.name, generation=self.generation, offset=offset,
                                              length=len(data), sequence=sequence))
            offset += (len(data) + 63) // 64 * 64
        self.map[bank:bank + 8] = struct.pack("<Q", sequence)
        return descriptors


MAPPED = {}


def read(directory, d):
    """The bytes a descriptor names, as a reader sees them: the segment is mapped when it is first
    named (its writer unlinks the file once we have answered) and kept."""
    if d.length == 0:
        return b""
    path = os.path.join(directory, d.segment)
    if path not in MAPPED:
        with open(path, "rb") as f:
            MAPPED[path] = mmap.mmap(f.fileno(), 0, prot=mmap.PROT_READ)
    return MAPPED[path][d.offset:d.offset + d.length]


SHARED = ["raw_arrays", "shared_arrays"]


class ScriptedParticipants(ScriptedRun, unittest.TestCase):
    def start(self, name, steps, fluid_capabilities=SHARED, solid_capabilities=SHARED):
        solid_welcome, fluid_welcome, _, _ = self.start_scripted(name, steps, solid_capabilities,
                                                                 fluid_capabilities)
        self.assertEqual(solid_welcome.shared_arrays, "shared_arrays" in solid_capabilities)
        self.assertEqual(fluid_welcome.shared_arrays, "shared_arrays" in fluid_capabilities)
        self.solid_segment = Segment(self.dir, "scripted-solid.g1.shm")
        self.fluid_segment = Segment(self.dir, "scripted-fluid.g1.shm")

    def finish(self, expected_code):
        stderr = self.finish_scripted(expected_code)
        # The coupler's own segments are gone (and its sockets): only the scripted files remain.
        self.assertEqual([f for f in os.listdir(self.dir) if not f.startswith("scripted-")], [])
        return stderr

    def test_descriptors_are_forwarded_and_the_bytes_arrive_exactly(self):
        self.start("shm-forward", steps=2)
        forces = ODD[::-1]
        for step in (1, 2):
            request, frames = receive_frames(self.solid)
            self.assertEqual((request.solid_step.step, frames, request.solid_step.fluid_forces_values),
                             (step, [], 6))
            (d,) = request.shared_arrays
            if step == 1:  # the zero forces before the first fluid step: from the coupler's segment
                self.assertTrue(d.segment.startswith("solid.sock.coupler-"), d.segment)
                self.assertEqual(read(self.dir, d), pack([0.0] * 6))
            else:  # the fluid's descriptor, forwarded as it was
                self.assertEqual(d, fluid_descriptor)
                self.assertEqual(read(self.dir, d), pack(forces))
                # The coupler unlinked its segment once the solid had answered over it.
                self.assertEqual([f for f in os.listdir(self.dir) if ".coupler-" in f], [])
            positions = [x + step for x in XYZ]
            sent = self.solid_segment.write(step, [pack(positions), pack(ODD)])
            send_frames(self.solid, shared=sent,
                        solid_state=pb.SolidState(step=step, positions_values=6, velocities_values=6))
            request, frames = receive_frames(self.fluid)
            self.assertEqual((request.fluid_step.step, frames), (step, []))
            self.assertEqual(list(request.shared_arrays), sent)  # same segment, offsets, sequence
            self.assertEqual([read(self.dir, d) for d in request.shared_arrays], [pack(positions), pack(ODD)])
            (fluid_descriptor,) = self.fluid_segment.write(step, [pack(forces)])
            send_frames(self.fluid, shared=[fluid_descriptor], fluid_forces=pb.FluidForces(step=step, forces_values=6))
        self.finish(0)

    def test_a_fluid_without_shared_arrays_gets_raw_frames(self):
        self.start("shm-mixed", steps=2, fluid_capabilities=["raw_arrays"])
        request, _ = receive_frames(self.solid)
        self.assertEqual(read(self.dir, request.shared_arrays[0]), pack([0.0] * 6))  # mapped now
        send_frames(self.solid, shared=self.solid_segment.write(1, [pack(XYZ), pack(ODD)]),
                    solid_state=pb.SolidState(step=1, positions_values=6, velocities_values=6))
        request, frames = receive_frames(self.fluid)
        self.assertEqual(list(request.shared_arrays), [])
        self.assertEqual(frames, [pack(XYZ), pack(ODD)])
        send_frames(self.fluid, [pack(ODD)], fluid_forces=pb.FluidForces(step=1, forces_values=6))
        # The raw frame goes on to the shared solid through the coupler's segment.
        request, frames = receive_frames(self.solid)
        (d,) = request.shared_arrays
        self.assertTrue(d.segment.startswith("solid.sock.coupler-"), d.segment)
        self.assertEqual((frames, read(self.dir, d)), ([], pack(ODD)))
        send_frames(self.solid, shared=self.solid_segment.write(2, [pack(XYZ), pack(ODD)]),
                    solid_state=pb.SolidState(step=2, positions_values=6, velocities_values=6))
        receive_frames(self.fluid)
        send_frames(self.fluid, [pack(ODD)], fluid_forces=pb.FluidForces(step=2, forces_values=6))
        self.finish(0)

    def refused(self, name, edit, expected):
        self.start(name, steps=2)
        receive_frames(self.solid)
        segment = self.solid_segment
        descriptors = segment.write(1, [pack(XYZ), pack(ODD)])
        edit(descriptors[0])
        send_frames(self.solid, shared=descriptors,
                    solid_state=pb.SolidState(step=1, positions_values=6, velocities_values=6))
        stderr = self.finish(1)
        self.assertIn("coupler: run failed at step 1: malformed message from scripted_solid: shared array "
                      "solid_state.positions " + expected.replace("SEG", segment.name), stderr)

    def test_an_offset_outside_the_banks_is_refused(self):
        def edit(d):
            d.offset = HEADER + 2 * 4096 - 40  # the last 40 bytes of bank 1: 48 do not fit
        self.refused("shm-offset", edit, f"at offset {HEADER + 2 * 4096 - 40} with length 48 is not inside one "
                     "bank's data of segment SEG (2 banks of 4096 bytes from offset 4096, data from byte 64 "
                     "of a bank, 8-aligned)")

    def test_an_offset_in_the_header_is_refused(self):
        def edit(d):
            d.offset = 8
        self.refused("shm-header", edit, "at offset 8 with length 48 is not inside one bank's data of segment SEG")

    def test_a_length_other_than_the_count_is_refused(self):
        def edit(d):
            d.length = 40
        self.refused("shm-length", edit, "has length 40 bytes, but the header declares 6 values (48 bytes)")

    def test_a_wrong_generation_is_refused(self):
        def edit(d):
            d.generation = 2
        self.refused("shm-generation", edit, "names generation 2 of segment SEG, which holds generation 1")

    def test_a_stale_sequence_is_refused(self):
        def edit(d):
            d.sequence = 3  # bank 1 holds message 1: as if the coupler read it after message 3 was due
        self.refused("shm-sequence", edit,
                     "has sequence 3, but bank 1 of segment SEG holds sequence 1 (overwritten, or not written yet)")

    def test_a_path_is_refused(self):
        def edit(d):
            d.segment = "../" + d.segment
        self.refused("shm-path", edit, "names segment '../SEG', which is not a file name in the run directory")

    def test_a_readable_segment_is_refused(self):
        self.start("shm-mode", steps=2)
        receive_frames(self.solid)
        segment = Segment(self.dir, "scripted-open.g1.shm", mode=0o644)
        send_frames(self.solid, shared=segment.write(1, [pack(XYZ), pack(ODD)]),
                    solid_state=pb.SolidState(step=1, positions_values=6, velocities_values=6))
        stderr = self.finish(1)
        self.assertIn(f"coupler: run failed at step 1: malformed message from scripted_solid: shared array solid_state.positions names "
                      f"{self.dir}/scripted-open.g1.shm, which is not a regular file of this user with mode 0600 "
                      f"(mode 644)", stderr)

    def test_descriptors_without_negotiation_are_refused(self):
        self.start("shm-unasked", steps=2, solid_capabilities=["raw_arrays"])
        receive_frames(self.solid)
        send_frames(self.solid, shared=self.solid_segment.write(1, [pack(XYZ), pack(ODD)]),
                    solid_state=pb.SolidState(step=1, positions_values=6, velocities_values=6))
        stderr = self.finish(1)
        self.assertIn("coupler: run failed at step 1: malformed message from scripted_solid: solid_state names shared arrays, which were "
                      "not negotiated (Welcome.shared_arrays)", stderr)


def segment_maps(pid):
    """The segment files process `pid` maps, as /proc shows them (" (deleted)" once unlinked)."""
    with open(f"/proc/{pid}/maps") as f:
        return sorted({line.split(None, 5)[5].strip() for line in f
                       if len(line.split(None, 5)) == 6 and ".shm" in line})


class RealSolvers(unittest.TestCase):
    def launch(self, name, steps):
        """coupler, solid_solver and fluid_solver started directly (not by the launcher, which
        removes its whole directory anyway): what the processes themselves leave."""
        out, directory = scratch(name), socket_directory()
        endpoints = {side: f"ipc://{directory}/{side}.sock" for side in ("solid", "fluid")}
        env = dict(os.environ, OMP_NUM_THREADS="1")
        coupler = subprocess.Popen(
            [os.path.join(BUILD, "bin", "coupler"), "--scene", FILLED, "--set", f"steps: {steps} {SMALL}",
             "--out", out, "--solid-endpoint", endpoints["solid"], "--fluid-endpoint", endpoints["fluid"],
             "--quiet"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
        solvers = {side: subprocess.Popen([os.path.join(BUILD, "bin", f"{side}_solver"), "--coupler", endpoints[side]],
                                          stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
                   for side in ("solid", "fluid")}
        return out, directory, coupler, solvers

    def test_nothing_is_left_after_a_run(self):
        out, directory, coupler, solvers = self.launch("shm-clean", steps=10)
        _, stderr = coupler.communicate(timeout=120)
        self.assertEqual(coupler.returncode, 0, stderr)
        for p in solvers.values():
            self.assertEqual(p.wait(timeout=30), 0)
        self.assertEqual(os.listdir(directory), [])
        with open(os.path.join(out, "summary.json")) as f:
            import json
            timing = json.load(f)["timing"]
        self.assertEqual((timing["solid_solver"]["arrays"], timing["fluid_solver"]["arrays"]), ("shared", "shared"))

    def test_nothing_is_left_after_a_killed_fluid(self):
        out, directory, coupler, solvers = self.launch("shm-killed", steps=100000)
        fluid = solvers["fluid"]
        # The solid maps its own segment, the coupler's (the zero forces of step 1) and the
        # fluid's; once all three show as deleted, every writer has unlinked its file: during the
        # run, not at its end.
        deadline, maps = time.monotonic() + 60, []
        while time.monotonic() < deadline:
            maps = segment_maps(solvers["solid"].pid)
            if len(maps) == 3 and all(m.endswith("(deleted)") for m in maps):
                break
            time.sleep(0.1)
        self.assertEqual([".coupler-" in m for m in maps], [False, True, False], maps)  # fluid, coupler, solid
        self.assertTrue(all(m.endswith("(deleted)") for m in maps), maps)
        self.assertEqual(sorted(os.listdir(directory)), ["fluid.sock", "solid.sock"])  # sockets only
        fluid.send_signal(signal.SIGKILL)
        fluid.wait()
        _, stderr = coupler.communicate(timeout=30)
        self.assertEqual(coupler.returncode, 3, stderr)  # the peer went away (docs/protocol.md)
        # Noticed on a receive ("fluid_solver disconnected (...)") or, when the kill lands while
        # the coupler sends, on the send ("cannot send ... to fluid_solver: it has disconnected").
        self.assertRegex(stderr, r"fluid_solver(: it has)? disconnected \(process ended")
        self.assertEqual(solvers["solid"].wait(timeout=30), 0)  # shut down by the coupler: exit 0
        self.assertEqual(os.listdir(directory), [])
        with h5py.File(os.path.join(out, "observables.h5"), "r") as f:  # readable outputs
            self.assertGreater(len(f["observables/step"]), 0)


class Trace(unittest.TestCase):
    def test_the_trace_is_the_same_as_with_raw_frames(self):
        traces = {}
        for mode in ("shared", "raw"):
            d = scratch(f"shm-trace-{mode}")
            traces[mode] = os.path.join(d, "trace.h5")
            r = lbmlsm("run", FILLED, "--out", os.path.join(d, "run"), "--quiet", "--set", f"steps: 10 {SMALL}",
                       "--record", traces[mode], "--threads", "1",
                       *(["--no-shared-arrays"] if mode == "raw" else []))
            self.assertEqual(r.returncode, 0, r.stderr)
            with open(os.path.join(d, "run", "summary.json")) as f:
                import json
                self.assertEqual(json.load(f)["timing"]["fluid_solver"]["arrays"],
                                 "shared" if mode == "shared" else "raw_frames")
        with h5py.File(traces["shared"], "r") as a, h5py.File(traces["raw"], "r") as b:
            for name in ("solid_state/positions", "solid_state/velocities", "fluid_forces/forces"):
                x, y = a[name][:], b[name][:]
                self.assertEqual(x.shape, (10, 2506, 3))
                self.assertTrue(np.array_equal(x.view(np.uint64), y.view(np.uint64)), name)  # bit for bit


if __name__ == "__main__":
    unittest.main()
