"""The walls of paper Sec. III B-C (Eqs. 18-19) through the real processes (coupler +
solid_solver, no fluid), small shell R = 10, h = 4 (leftmost nodes at x = -11):

1. HARD wall (E = 25/16, sigma = 0.2, wall at -13, cutoff -11), v0 = 0.02: the wall columns exist
   in observables.h5, /observables/mean_velocity reverses (x from -v0 to a positive rebound
   speed below v0), and kinetic + elastic + wall energy is conserved within the velocity-Verlet
   bound derived in tests/solid/test_wall.cpp for this shell (1.8e-3; measured there 1.8e-4).
2. ADHESIVE wall at the paper's stiffest parameters (eps = 1, sigma = 0.8, E = 25/4) with
   `shell { substeps: 1 }`: the run stops during the first contact with a clean failure that
   names the node, the wall and the substeps to use.
3. A restart from a checkpoint taken in contact with the ADHESIVE wall (automatic substeps,
   varying there) continues bit for bit: the checkpoint carries Eq. 19's switch state (the wall
   forces) and the substep choice is a function of the state.
4. Refused before the run: a wall inside the shell (naming wall.position), and any wall with the
   prescribed solid, which does not implement walls.
"""
import unittest

import numpy as np

from lbmlsm_testing import SCENARIOS, lbmlsm, observables, scratch

SHELL = ("shell { middle_radius: 10 thickness: 4 young_modulus: %s density: 11.25 "
         "initial_radial_strain: 0 initial_velocity { x: -0.02 y: 0 z: 0 } substeps: %d }")
V0 = 0.02


def run(name, steps, young, substeps, wall):
    out = scratch(name)
    result = lbmlsm("run", f"{SCENARIOS}/breathing_vacuo.textproto", "--out", out, "--quiet",
                    "--set", f"steps: {steps} " + SHELL % (young, substeps) + " " + wall)
    return out, result


class HardWall(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.out, cls.result = run("wall-hard", 650, 1.5625, 0,
                                  "wall { kind: HARD position: -13 sigma: 0.2 cutoff: -11 }")

    def test_rebound_and_columns(self):
        self.assertEqual(self.result.returncode, 0, self.result.stderr)
        o = observables(self.out)
        for column in ("contact_nodes", "wall_force", "wall_energy", "total_energy", "substeps"):
            self.assertIn(column, o)
        v = o["mean_velocity"][:, 0]
        self.assertAlmostEqual(v[0], -V0, delta=1e-12)
        self.assertGreater(o["contact_nodes"].max(), 0)
        self.assertGreater(o["wall_force"].max(), 0.0)  # pushes towards +x
        self.assertEqual(o["contact_nodes"][-1], 0, "left the wall")
        # Reversed: the paper's Fig. 8 rebound, slightly slower than v0 (ringing).
        self.assertGreater(v[-1], 0.5 * V0)
        self.assertLess(v[-1], V0)
        e = o["total_energy"]
        np.testing.assert_allclose(e, o["kinetic_energy"] + o["elastic_energy"] + o["wall_energy"],
                                   rtol=1e-12)
        self.assertLess(np.abs(e - e[0]).max(), 1.8e-3)


class AdhesiveWall(unittest.TestCase):
    def test_guard_stops_a_run_with_too_few_substeps(self):
        out, result = run("wall-guard", 400, 6.25, 1,
                          "wall { kind: ADHESIVE position: -13 sigma: 0.8 epsilon: 1 cutoff: -11 }")
        self.assertNotEqual(result.returncode, 0)
        self.assertRegex(result.stderr, r"run failed at step \d+")
        self.assertIn("node ", result.stderr)
        self.assertIn("ADHESIVE wall at r_x,w = -13", result.stderr)
        self.assertRegex(result.stderr, r"use shell \{ substeps: \d+ \}")
        # It stopped at the first unstable step: contact begins near step 50.
        o = observables(out)
        self.assertLess(len(o["step"]), 200)
        self.assertTrue(np.isfinite(o["total_energy"]).all())


class AdhesiveRestart(unittest.TestCase):
    def test_restart_in_contact_is_bit_for_bit(self):
        extra = ("wall { kind: ADHESIVE position: -13 sigma: 0.8 epsilon: 1 cutoff: -11 } "
                 "output { checkpoint_every: 150 observables_every: 1 }")
        a, result = run("wall-restart-a", 300, 6.25, 0, extra)
        self.assertEqual(result.returncode, 0, result.stderr)
        b = scratch("wall-restart-b")
        result = lbmlsm("run", f"{SCENARIOS}/breathing_vacuo.textproto", "--out", b, "--quiet",
                        "--set", "steps: 300 " + SHELL % (6.25, 0) + " " + extra,
                        "--restart", f"{a}/checkpoint_150.h5")
        self.assertEqual(result.returncode, 0, result.stderr)
        oa, ob = observables(a), observables(b)
        self.assertGreater(oa["contact_nodes"][150], 0, "the checkpoint is taken in contact")
        self.assertGreater(len(set(oa["substeps"][150:])), 1, "the substeps vary after it")
        for column, values in oa.items():
            np.testing.assert_array_equal(values, ob[column], err_msg=column)


class Refusals(unittest.TestCase):
    def test_wall_inside_the_shell(self):
        result = lbmlsm("check", f"{SCENARIOS}/breathing_vacuo.textproto", "--set",
                        "wall { position: -50 }")
        self.assertNotEqual(result.returncode, 0)
        self.assertIn("wall.position = -50", result.stderr)
        self.assertIn("outside the shell", result.stderr)

    def test_prescribed_solid_refuses_walls(self):
        result = lbmlsm("check", f"{SCENARIOS}/prescribed_oscillation.textproto", "--set",
                        "wall { }")
        self.assertNotEqual(result.returncode, 0)
        self.assertIn("prescribed_solid does not implement walls", result.stderr)


if __name__ == "__main__":
    unittest.main()
