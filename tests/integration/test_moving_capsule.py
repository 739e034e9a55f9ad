"""A fluid-filled capsule translating freely through the real processes (issue 10, "Moving
capsules"; docs/scenarios.md, "The fluid box of a moving capsule").

scenarios/translating_filled.textproto at small scale: R = 10, h = 4, E = 25/16, rho_s = 11.25,
eta = 1/6, v0 = 0.02 along x for 500 steps (10 nodes of travel), no wall, the default box.

1. The default box is the cube around the shell (2 (ceil(a) + padding) + 2 = 32 nodes) extended
   by the travel v0 x steps = 10 along +x only.
2. Initial state: shell and fluid move together, the fluid at f_eq(rho_0, v0): the total momentum
   at step 0 is (N_s M + M_f) v0.
3. Momentum: the solid receives at step n+1 the force the fluid computed at step n, and the
   coupling's exchange (Eqs. 14-16) conserves momentum up to what created and destroyed nodes
   carry (CouplingStepReport), so Q(n) = P_s + P_f + F(n) - sum_k<=n (created - destroyed
   momentum) is constant to round-off. Without the created/destroyed term P_s + P_f wanders by
   ~0.3 % of P (bursts of ~190 nodes, see 5).
4. The fluid's mean velocity stays v0 and its kinetic energy is that of the mean flow: the
   capsule's uniform translation is an exact steady state of the rigid problem (tests/fluid,
   test_moving_capsule.cpp); the elastic shell adds only small transients (tolerances below from
   the measured ones).
5. Node creation and destruction: the shell's centre is on a lattice node, so its coverage
   pattern repeats after each whole-node shift and every x-column of the cavity gains one node at
   its front and loses one at its back per node of travel: created = destroyed = N_col x travel,
   to within one burst (the phase of the threshold crossings at the start and end), N_col counted
   from the step-0 node types of the field output.
6. Restart from a checkpoint after 6 nodes of travel continues bit for bit.
7. The guard: a capsule whose fluid starts at rest (so its travel is only bounded, not known)
   in an explicit box with two nodes of room stops with a clear error at the step its front
   comes within one node of the face, instead of streaming through the periodic face.
"""
import math
import os
import re
import unittest

import numpy as np

from lbmlsm_testing import SCENARIOS, lbmlsm, observables, scratch, summary, write_scene

V0 = 0.02
STEPS = 500
SMALL = (f"steps: {STEPS} shell {{ middle_radius: 10 thickness: 4 }} "
         f"output {{ fields_every: {STEPS} checkpoint_every: 300 }}")


class TranslatingFilledCapsule(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.out = scratch("translating")
        cls.result = lbmlsm("run", f"{SCENARIOS}/translating_filled.textproto", "--out", cls.out,
                            "--quiet", "--set", SMALL)
        if cls.result.returncode != 0:
            print(cls.result.stdout, cls.result.stderr)
        cls.o = observables(cls.out)
        cls.s = summary(cls.out)
        solid = cls.s["plan"]["solid_solver"]
        cls.node_mass = 11.25
        cls.Ps = solid["node_count"] * cls.node_mass * cls.o["mean_velocity"]
        cls.Pf = cls.o["fluid_momentum"]

    def test_completed(self):
        self.assertEqual(self.result.returncode, 0, self.result.stderr)
        self.assertEqual(self.s["status"], "completed")
        self.assertEqual(self.s["processes"], ["solid_solver", "fluid_solver"])

    def test_default_box_covers_the_travel(self):
        with open(os.path.join(self.out, "fields_fluid.xmf")) as f:
            dims = re.search(r'Dimensions="(\d+) (\d+) (\d+)"', f.read()).groups()
        nz, ny, nx = map(int, dims)
        cube = 2 * (12 + 3) + 2  # a = 12, padding 3
        self.assertEqual((nx, ny, nz), (cube + math.ceil(V0 * STEPS), cube, cube))

    def test_initial_momentum_is_capsule_mass_times_v0(self):
        M_s = self.s["plan"]["solid_solver"]["node_count"] * self.node_mass
        M_f = self.o["fluid_mass"][0]
        P0 = self.Ps[0] + self.Pf[0]
        # f_eq(rho_0, v0) on every fluid node: P_f = rho_0 N v0; sums of ~7000 terms: 1e-12.
        self.assertAlmostEqual(M_f, self.o["fluid_nodes"][0] * 1.0, delta=1e-12 * M_f)
        np.testing.assert_allclose(P0, [(M_s + M_f) * V0, 0, 0], rtol=0, atol=1e-12 * M_s * V0)

    def test_total_momentum_conserved_up_to_created_and_destroyed_nodes(self):
        o = self.o
        net = np.cumsum(o["created_momentum"] - o["destroyed_momentum"], axis=0)
        Q = self.Ps + self.Pf + o["force_on_solid"] - net
        P0 = np.linalg.norm(self.Ps[0] + self.Pf[0])
        drift = np.abs(Q - Q[0]).max() / P0
        # Round-off of ~7000-term sums over 500 steps; measured 1.5e-14 (500 and 1000 steps).
        self.assertLess(drift, 2e-13)
        # The created/destroyed term is what makes it exact: without it the drift is ~1e-3.
        uncorrected = np.abs(self.Ps + self.Pf - (self.Ps[0] + self.Pf[0])).max() / P0
        self.assertGreater(uncorrected, 1e3 * drift)

    def test_fluid_moves_at_v0_with_the_mean_flow_energy(self):
        o = self.o
        u = self.Pf / o["fluid_mass"][:, None]
        # Measured max |u_x - v0| / v0 = 5.0e-4 (the node bursts of 5, ~9 % of the fluid at
        # once, and the shell's small pressure deformation); bound 2e-3.
        self.assertLess(np.abs(u[:, 0] - V0).max() / V0, 2e-3)
        # y -> -y and z -> -z symmetry of the scene: lateral momentum is round-off (3e-17).
        self.assertLess(np.abs(u[:, 1:]).max(), 1e-15)
        # The shell moves with it: measured max |v_x - v0| / v0 = 4e-5; bound 2e-4.
        self.assertLess(np.abs(o["mean_velocity"][:, 0] - V0).max() / V0, 2e-4)
        # Kinetic energy = (1/2) M_f |u|^2 plus the internal flow's, measured 2.1e-5 of it.
        ke_mean = 0.5 * o["fluid_mass"] * (u ** 2).sum(axis=1)
        self.assertLess(np.abs(o["fluid_kinetic_energy"] / ke_mean - 1).max(), 1e-4)
        # The capsule keeps its shape: mean radial displacement about the centre of mass,
        # measured 7.6e-4 nodes over 1000 steps (the O(v0^2) dynamic pressure); bound 5e-3.
        self.assertLess(np.abs(o["mean_radial_displacement"]).max(), 5e-3)
        # The centre density follows the capsule (the start centre node is covered after ~7
        # nodes of travel).
        self.assertTrue(np.all(np.isfinite(o["center_density"])))
        # ... and so does the centre of mean_link_radius: it varies only with the staircase's
        # phase (measured 7.71 .. 7.96; about a fixed centre it would reach ~12 after 10 nodes).
        r = o["mean_link_radius"]
        self.assertLess(np.abs(r - r[0]).max(), 0.5)

    def test_nodes_created_at_the_front_destroyed_at_the_back_at_v0_times_cross_section(self):
        import h5py
        o = self.o
        with open(os.path.join(self.out, "fields_fluid.xmf")) as f:
            nz, ny, nx = map(int, re.search(r'Dimensions="(\d+) (\d+) (\d+)"', f.read()).groups())
        with h5py.File(os.path.join(self.out, "fields_fluid.h5"), "r") as f:
            types = np.array(f["step_000000000/node_type"]).reshape(nz, ny, nx)
        columns = int(np.count_nonzero((types == 0).any(axis=2)))  # (y, z) columns with fluid
        travel = o["center_of_mass"][-1, 0] - o["center_of_mass"][0, 0]
        created, destroyed = o["created_nodes"].sum(), o["destroyed_nodes"].sum()
        # Bookkeeping: every conversion is reported.
        self.assertEqual(created - destroyed, o["fluid_nodes"][-1] - o["fluid_nodes"][0])
        # Rate |v0| x cross-section: one node per column per node of travel, +-1 burst.
        self.assertLessEqual(abs(created - columns * travel), columns)
        self.assertLessEqual(abs(destroyed - columns * travel), columns)
        self.assertGreater(columns, 150)  # pi b^2 ~ 200: the cavity's cross-section
        print(f"\n[ translate ] {columns} columns, travel {travel:.4f}, created {created}, "
              f"destroyed {destroyed}")


    def test_restart_after_travel_beyond_the_wall_thickness_is_bit_identical(self):
        # At step 300 the capsule has moved 6 nodes, more than h = 4: its cavity lies partly where
        # the initial state had vacuum. The fluid rebuilds the node types by moving the shell
        # there in half-node steps (in one jump it refused: "the created fluid node ... has no
        # interface LSM node within D"), then the checkpoint's node types are checked.
        out = scratch("translating-restart")
        r = lbmlsm("run", f"{SCENARIOS}/translating_filled.textproto", "--out", out, "--quiet",
                   "--set", SMALL, "--restart", os.path.join(self.out, "checkpoint_300.h5"))
        self.assertEqual(r.returncode, 0, r.stderr)
        o = observables(out)
        self.assertEqual(list(o["step"]), list(self.o["step"]))
        for key in ("fluid_momentum", "fluid_kinetic_energy", "created_nodes", "mean_velocity",
                    "center_of_mass", "force_on_solid"):
            np.testing.assert_array_equal(o[key][301:], self.o[key][301:], err_msg=key)

    def test_restart_with_other_steps_is_refused_naming_both_boxes(self):
        # The default box covers the path v0 x steps: 600 steps need a box longer along +x than
        # the checkpoint's (500 steps). Reading the 500-step state into it would misplace every
        # node; before the box was recorded this failed on a node count "written for another
        # scene", which did not say why.
        out = scratch("translating-restart-steps")
        longer = SMALL.replace(f"steps: {STEPS}", "steps: 600")
        r = lbmlsm("run", f"{SCENARIOS}/translating_filled.textproto", "--out", out, "--quiet",
                   "--set", longer, "--restart", os.path.join(self.out, "checkpoint_300.h5"))
        self.assertNotEqual(r.returncode, 0)
        error = summary(out)["error"]
        m = re.search(r"was written in a fluid box of (\d+) x 32 x 32 nodes from \(-15, -15, -15\), "
                      r"but this scene's box is (\d+) x 32 x 32 from \(-15, -15, -15\): without "
                      r"fluid.box, the box of a moving shell is sized from its path", error)
        self.assertIsNotNone(m, error)
        # 2 (ceil(a) + padding) + 2 = 32 nodes, plus the travel 0.02 x steps along +x.
        self.assertEqual(int(m.group(2)) - int(m.group(1)), 2)
        self.assertIn("must keep the `steps` of the run that wrote the checkpoint", error)


class BoxGuard(unittest.TestCase):
    def test_run_stops_before_the_fluid_leaves_the_box(self):
        out = scratch("box-guard")
        scene = write_scene(out, "guard.textproto", """
name: "guard"
steps: 200
shell { middle_radius: 8 thickness: 4 young_modulus: 1.5625 initial_velocity { x: 0.1 } }
fluid { initial_velocity { x: 0 } box { origin { x: -12 y: -12 z: -12 } nx: 25 ny: 25 nz: 25 } }
""")
        # Accepted before the run: with the fluid at rest the travel is only bounded.
        check = lbmlsm("check", scene)
        self.assertEqual(check.returncode, 0, check.stderr)
        result = lbmlsm("run", scene, "--out", os.path.join(out, "run"), "--quiet")
        self.assertNotEqual(result.returncode, 0)
        s = summary(os.path.join(out, "run"))
        self.assertEqual(s["status"], "failed")
        m = re.search(r"the capsule leaves the fluid box at step (\d+): interface LSM node \d+ at "
                      r"\(([-\d.]+), [-\d.e]+, [-\d.e]+\) is within one node of the box face x = 12 "
                      r"\(moving \+x; the box spans x in \[-12, 12\]\)", s["error"])
        self.assertIsNotNone(m, s["error"])
        # The front (x < 10 at the start) moves at ~0.1 M_s / (M_s + M_f) ~ 0.097: it passes
        # x = 11 at step ~15-25; the named node is past that line and the run stopped there.
        step, x = int(m.group(1)), float(m.group(2))
        self.assertGreater(x, 11.0)
        self.assertLess(x, 11.2)  # stopped at the first step it crossed (0.1 per step)
        self.assertEqual(s["steps"], step - 1)
        self.assertIn("Enlarge fluid.box along x", s["error"])

    def test_explicit_box_the_exact_travel_leaves_is_refused_before_the_run(self):
        result = lbmlsm("check", f"{SCENARIOS}/translating_filled.textproto", "--set",
                        "steps: 650 shell { middle_radius: 10 thickness: 4 } fluid { box { "
                        "origin { x: -14 y: -14 z: -14 } nx: 40 ny: 29 nz: 29 } }")
        self.assertNotEqual(result.returncode, 0)
        self.assertIn("after the run: the capsule translates by (13, 0, 0) in 650 steps",
                      result.stderr)
        self.assertIn("drop fluid.box (the default box is sized from the motion)", result.stderr)


if __name__ == "__main__":
    unittest.main()
