"""Record a small coupled run (`lbmlsm run --record`) and replay each side against the trace
(`lbmlsm replay`): the same build must reproduce every exchanged array bit for bit, and a
trace altered in one value must be caught at that step and node.

Scene: breathing_filled at R = 12, h = 4, 30 steps (7320 interface nodes, about 1 s of coupling).
"""
import os
import re
import shutil
import unittest

import h5py
import numpy as np

from lbmlsm_testing import SCENARIOS, lbmlsm, observables, scratch

SCENE = f"{SCENARIOS}/breathing_filled.textproto"
SMALL = "steps: 30 shell { middle_radius: 12 thickness: 4 }"
MATCHED = re.compile(r"^replay: matched 30 steps bit for bit \(max \|diff\| = 0\)$")


def last_line(text):
    lines = [line for line in text.splitlines() if line.strip()]
    return lines[-1] if lines else ""


class RecordReplay(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.dir = scratch("record-replay")
        cls.out = os.path.join(cls.dir, "run")
        cls.trace = os.path.join(cls.dir, "trace.h5")
        # Two threads whatever the machine, so that the replay with one thread below differs.
        cls.result = lbmlsm("run", SCENE, "--out", cls.out, "--quiet", "--set", SMALL, "--record", cls.trace,
                            "--threads", "2")
        if cls.result.returncode != 0:
            print(cls.result.stdout, cls.result.stderr)

    def test_exchanged_arrays_obey_velocity_verlet(self):
        """The exchanged arrays themselves against the solid's integrator (Eq. 11), node by node.

        With one LSM substep per coupling step (Δt = 1; this scene's shell has ω_max Δt ≈ 0.83)
        and the fluid force G_n of step n → n+1 held constant over the step (Fig. 2), velocity
        Verlet gives exactly, whatever the spring forces:
            (x_{n+1} − x_{n−1}) / 2 − v_n = (G_n − G_{n−1}) / (4 M),
        G_n = /fluid_forces/forces of step n (the solid's input of step n + 1), G_0 = 0. So the
        velocities the solid sends must be those of its positions, and the force it applies must
        be the force the fluid sent: a 1 % error in either (the mutation check's
        wall_velocity_sent, fluid_force_on_solid) breaks this by 1.8e-4 and 1.1e-7, against
        round-off of a few ulps of |x| ≈ 14 (measured 8.9e-16)."""
        self.assertEqual(self.result.returncode, 0, self.result.stderr)
        with h5py.File(self.trace, "r") as f:
            m = float(f["interface"].attrs["node_mass"])
            x = np.concatenate([f["interface/initial_positions"][:][None], f["solid_state/positions"][:]])
            v = np.concatenate([f["interface/initial_velocities"][:][None], f["solid_state/velocities"][:]])
            forces = f["fluid_forces/forces"][:]
            self.assertEqual(list(f["steps/step"][:]), list(range(1, 31)))
        self.assertEqual(m, 11.25)  # M = ρ_s Δx³ of the scene
        g = np.concatenate([np.zeros_like(forces[:1]), forces])
        n = np.arange(1, len(x) - 1)
        residual = (x[n + 1] - x[n - 1]) / 2 - v[n] - (g[n] - g[n - 1]) / (4 * m)
        self.assertGreater(np.abs(g[n] - g[n - 1]).max() / (4 * m), 1e-6)  # the force term is seen
        self.assertLess(np.abs(residual).max(), 2e-14, "velocities or forces inconsistent with Eq. 11 "
                        "(or the scene no longer runs one LSM substep per coupling step)")

    def test_replay_from_a_checkpoint(self):
        # --record-steps 11:30 of a run that checkpoints at step 10: replay needs --restart.
        out = os.path.join(self.dir, "checkpointed")
        trace = os.path.join(self.dir, "trace-11-30.h5")
        r = lbmlsm("run", SCENE, "--out", out, "--quiet", "--set", SMALL, "--set",
                   "output { checkpoint_every: 10 }", "--record", trace, "--record-steps", "11:30")
        self.assertEqual(r.returncode, 0, r.stderr)
        r = lbmlsm("replay", trace, "--side", "fluid")
        self.assertNotEqual(r.returncode, 0)
        self.assertIn("--restart DIR/checkpoint_{A-1}.h5", r.stderr)
        for side in ("fluid", "solid"):
            r = lbmlsm("replay", trace, "--side", side, "--restart", os.path.join(out, "checkpoint_10.h5"))
            self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
            self.assertEqual(last_line(r.stdout), "replay: matched 20 steps bit for bit (max |diff| = 0)")
        # A checkpoint of another step does not fit the trace.
        r = lbmlsm("replay", trace, "--side", "fluid", "--restart", os.path.join(out, "checkpoint_20.h5"))
        self.assertNotEqual(r.returncode, 0)
        self.assertIn("starts at step 11, the replay at step 21", r.stderr)

    def tampered(self, name, row, index, component, change):
        """A copy of the trace with one value of /fluid_forces/forces changed by `change`."""
        path = os.path.join(self.dir, name)
        shutil.copy(self.trace, path)
        with h5py.File(path, "r+") as f:
            forces = f["fluid_forces/forces"]
            values = forces[row]
            before = values[index, component]
            values[index, component] = change(before)
            self.assertNotEqual(values[index, component], before)
            forces[row] = values
            node = int(f["interface/node_ids"][index])
        return path, node

    def test_trace_holds_the_exchanged_data(self):
        self.assertEqual(self.result.returncode, 0, self.result.stderr)
        o = observables(self.out)
        with h5py.File(self.trace, "r") as f:
            self.assertEqual(f.attrs["format"], b"lbmlsm-trace")
            self.assertEqual(f.attrs["status"], b"completed")
            np.testing.assert_array_equal(f["steps/step"][:], np.arange(1, 31))
            n = len(f["interface/node_ids"])
            self.assertGreater(n, 1000)
            for name in ("solid_state/positions", "solid_state/velocities", "fluid_forces/forces"):
                d = f[name]
                self.assertEqual(d.shape, (30, n, 3), name)
                self.assertEqual(d.compression, "gzip", name)
                self.assertTrue(d.shuffle, name)
            for name in ("setup/solid", "setup/fluid", "ready/solid", "ready/fluid"):
                self.assertGreater(len(f[name]), 0, name)
            for side in ("solid", "fluid"):
                for t in ("compute", "exchange", "wait", "coupler_wait"):
                    values = f[f"steps/{side}_{t}_seconds"][:]
                    self.assertEqual(len(values), 30)
                    self.assertTrue(np.all(values >= 0), (side, t))
                self.assertGreater(f[f"steps/{side}_compute_seconds"][:].sum(), 0)
            # The recorded forces are the ones the fluid sent: their sum is the fluid's own
            # force_on_solid observable (Σ of the forces sent) at every step.
            columns = f["fluid_forces/observables"].attrs["columns"].decode().split(",")
            fluid_obs = f["fluid_forces/observables"][:]
            k = columns.index("force_on_solid.x")
            sums = f["fluid_forces/forces"][:].sum(axis=1)
            np.testing.assert_allclose(sums, fluid_obs[:, k:k + 3], rtol=0, atol=1e-12)
            self.assertGreater(np.abs(f["fluid_forces/forces"][-1]).max(), 0)
            # The recorded solid observables are the series of observables.h5 (rows 1.. = steps).
            columns = f["solid_state/observables"].attrs["columns"].decode().split(",")
            mrd = f["solid_state/observables"][:, columns.index("mean_radial_displacement")]
            np.testing.assert_array_equal(mrd, o["mean_radial_displacement"][1:])
            # The interface's initial positions are the solid's t = 0 state.
            self.assertEqual(f["interface/initial_positions"].shape, (n, 3))

    def test_replay_fluid_bit_for_bit(self):
        r = lbmlsm("replay", self.trace, "--side", "fluid")
        self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
        self.assertRegex(last_line(r.stdout), MATCHED)

    def test_replay_solid_bit_for_bit(self):
        r = lbmlsm("replay", self.trace, "--side", "solid")
        self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
        self.assertRegex(last_line(r.stdout), MATCHED)

    def test_replay_with_another_thread_count_is_bit_for_bit(self):
        # The solvers' reductions use fixed-order blocks (docs/output.md, "Determinism"), so even
        # the observables do not depend on the thread count.
        with h5py.File(self.trace, "r") as f:
            self.assertEqual(f.attrs["omp_num_threads"], 2)
        for side in ("fluid", "solid"):
            r = lbmlsm("replay", self.trace, "--side", side, "--threads", "1")
            self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
            self.assertIn("OMP_NUM_THREADS=1", r.stdout)
            self.assertRegex(last_line(r.stdout), MATCHED)

    def test_tampered_force_is_found_at_its_step_and_node(self):
        # Row 6 = step 7. Index 3000 is an inner-surface node with a non-zero fluid force.
        path, node = self.tampered("tampered.h5", 6, 3000, 1, lambda v: v + 1.0)
        fluid = lbmlsm("replay", path, "--side", "fluid")
        self.assertNotEqual(fluid.returncode, 0, fluid.stdout)
        self.assertIn(f"MISMATCH at step 7 in FluidForces.forces: node {node} (interface index 3000) "
                      f"component y", fluid.stdout)
        self.assertNotRegex(last_line(fluid.stdout), r"matched 30")
        # The solid gets that force in step 8's request: its reply differs from step 8 on.
        solid = lbmlsm("replay", path, "--side", "solid")
        self.assertNotEqual(solid.returncode, 0, solid.stdout)
        self.assertIn("MISMATCH at step 8 in SolidState.", solid.stdout)

    def test_tolerance_accepts_round_off_but_bit_for_bit_does_not(self):
        path, node = self.tampered("roundoff.h5", 11, 3000, 0, lambda v: v * (1 + 4e-16) if v != 0 else 1e-300)
        exact = lbmlsm("replay", path, "--side", "fluid", "--quiet")
        self.assertNotEqual(exact.returncode, 0, exact.stdout)
        self.assertIn(f"MISMATCH at step 12 in FluidForces.forces: node {node} ", exact.stdout)
        loose = lbmlsm("replay", path, "--side", "fluid", "--quiet", "--tolerance", "1e-12")
        self.assertEqual(loose.returncode, 0, loose.stdout + loose.stderr)
        self.assertRegex(last_line(loose.stdout),
                         r"^replay: matched 30 steps to relative tolerance 1e-12 \(max \|diff\| = [0-9.e+-]+,")


if __name__ == "__main__":
    unittest.main()
